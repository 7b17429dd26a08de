"""Is the map where the flight controller thinks it is? The room frame used while on the ground, and the
comparison of a reported position with the map's dock or a landmark place (pure, but for the keeper's lock).

The frame a flight will use: ``frame.origin`` pinned in the config, else the alignment made at the dock
(:meth:`FrameAlignment.from_dock`). Before a flight, the daemon has a dock alignment only once someone
ran ``companion frame check`` on the dock (or after a flight, the flight's own). With a pinned frame the
dock check measures the map's error directly; with dock alignment the dock defines the frame (its check
is zero by construction) and a second landmark is what tells how far off the map is, including its yaw:
the angle between the dock-to-landmark vector in the map and as reported.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from mission.frames import FrameAlignment, wrap_pi

Vec3 = tuple[float, float, float]


class FrameKind:
    PINNED = "pinned"
    DOCK = "aligned at the dock"


@dataclass(frozen=True)
class GroundFrame:
    """The room frame in use on the ground, and where it came from."""

    alignment: FrameAlignment
    kind: str
    dock_local_ned_m: Vec3 | None = None  # the reading the dock alignment was made from
    time_s: float = 0.0


@dataclass(frozen=True)
class FrameOffset:
    """Reported minus expected, room frame (metres, degrees)."""

    reference: str  # "dock" or the landmark's name
    expected_m: Vec3
    reported_m: Vec3
    frame: str
    yaw_error_deg: float | None = None  # reported heading - expected heading, or the two-point map yaw
    yaw_source: str = ""
    vertical_checked: bool = True  # on the dock it sits on the floor; at a landmark it stands anywhere

    @property
    def error_m(self) -> Vec3:
        e = np.subtract(self.reported_m, self.expected_m)
        return (float(e[0]), float(e[1]), float(e[2]))

    @property
    def horizontal_m(self) -> float:
        return float(math.hypot(*self.error_m[:2]))

    def to_dict(self) -> dict[str, Any]:
        return {"reference": self.reference, "frame": self.frame, "expected_m": list(self.expected_m),
                "reported_m": list(self.reported_m), "error_m": list(self.error_m),
                "horizontal_m": self.horizontal_m,
                "vertical_m": abs(self.error_m[2]) if self.vertical_checked else None,
                "yaw_error_deg": self.yaw_error_deg, "yaw_source": self.yaw_source}


def dock_floor(dock_m: Vec3) -> Vec3:
    """Where the vehicle sits on the dock: under the dock hover point, on the floor (as the alignment)."""
    return (float(dock_m[0]), float(dock_m[1]), 0.0)


def dock_offset(frame: GroundFrame, position_ned_m: Vec3, yaw_ned_rad: float | None, dock_m: Vec3,
                dock_yaw_deg: float | None) -> FrameOffset:
    """The drone on the dock: its reported position (and heading, if the dock's is known) against the map."""
    reported = _vec(frame.alignment.local_ned_to_room(np.asarray(position_ned_m)))
    yaw_error = None
    if dock_yaw_deg is not None and yaw_ned_rad is not None:
        room_yaw = frame.alignment.ned_yaw_to_room(yaw_ned_rad)
        yaw_error = math.degrees(wrap_pi(room_yaw - math.radians(dock_yaw_deg)))
    return FrameOffset("dock", dock_floor(dock_m), reported, frame.kind, yaw_error,
                       "heading on the dock" if yaw_error is not None else "")


def landmark_offset(frame: GroundFrame, position_ned_m: Vec3, name: str, place_m: Vec3,
                    dock_m: Vec3) -> FrameOffset:
    """The drone put at place ``name`` (on a table, on the floor under it, held there: its height is not
    compared): its reported position against the map; with a dock reading in the same frame, also the
    map's yaw error from the two points."""
    reported = _vec(frame.alignment.local_ned_to_room(np.asarray(position_ned_m)))
    yaw_error = None
    if frame.dock_local_ned_m is not None:
        dock_reported = frame.alignment.local_ned_to_room(np.asarray(frame.dock_local_ned_m))
        yaw_error = two_point_yaw_deg(dock_floor(dock_m), place_m, _vec(dock_reported), reported)
    return FrameOffset(name, place_m, reported, frame.kind, yaw_error,
                       "dock to landmark" if yaw_error is not None else "", vertical_checked=False)


def two_point_yaw_deg(a_map: Vec3, b_map: Vec3, a_reported: Vec3, b_reported: Vec3,
                      min_baseline_m: float = 0.5) -> float | None:
    """Angle (degrees, CCW) from the map's a->b to the reported a->b; None when the points are too close."""
    m = np.subtract(b_map, a_map)[:2]
    r = np.subtract(b_reported, a_reported)[:2]
    if np.hypot(*m) < min_baseline_m or np.hypot(*r) < min_baseline_m:
        return None
    return math.degrees(wrap_pi(math.atan2(r[1], r[0]) - math.atan2(m[1], m[0])))


class FrameKeeper:
    """The daemon's ground frame: pinned, or the newest dock alignment (a frame check or a flight)."""

    def __init__(self, pinned: FrameAlignment | None):
        self._pinned = pinned
        self._dock: GroundFrame | None = None
        self._lock = threading.Lock()

    def align_at_dock(self, dock_m: Vec3, position_ned_m: Vec3, yaw_deg: float, now_s: float) -> GroundFrame:
        alignment = FrameAlignment.from_dock(np.asarray(dock_floor(dock_m)), np.asarray(position_ned_m), yaw_deg)
        frame = GroundFrame(alignment, FrameKind.DOCK, _vec(position_ned_m), now_s)
        with self._lock:
            self._dock = frame
        return frame

    def current(self, flight: tuple[FrameAlignment, float] | None = None) -> GroundFrame | None:
        """Pinned; else the newer of the last dock check and the last flight's alignment (its start time)."""
        if self._pinned is not None:
            return GroundFrame(self._pinned, FrameKind.PINNED)
        with self._lock:
            dock = self._dock
        if flight is not None and (dock is None or flight[1] > dock.time_s):
            return GroundFrame(flight[0], FrameKind.DOCK, None, flight[1])
        return dock

    @property
    def pinned(self) -> bool:
        return self._pinned is not None


def _vec(a: Any) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))
