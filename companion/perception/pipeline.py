"""The perception pipeline the executor drives: messages in, a live obstacle layer and decisions out.

No sockets, no clock: every call takes the companion's time (``now_s``, seconds, monotonic). Feed every
MAVLink message from the autopilot link or an extra sensing input to :meth:`Perception.on_message`
(it picks ``LOCAL_POSITION_NED``, ``ATTITUDE``, ``OBSTACLE_DISTANCE`` and ``DISTANCE_SENSOR``, from any
component), and call :meth:`Perception.react` once per control tick.

Time: poses are stamped with the flight controller's ``time_boot_ms`` mapped onto the companion clock
(:class:`~companion.perception.pose.ClockOffset`); a scan is stamped with its ``time_usec`` mapped the same
way when the sensor shares the flight controller's boot clock (``scan_clock="message"``, the SITL and a
sensor behind the flight controller), else with its arrival time minus ``sensor_delay_s``
(``scan_clock="arrival"``, a sensor process with its own clock).
"""

from __future__ import annotations

import logging
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.perception.decode import (
    DecodeError,
    VerticalDirection,
    decode_distance_sensor,
    decode_obstacle_distance,
)
from companion.perception.placement import MapExplainer, PlacedScan, place_scan, place_vertical
from companion.perception.pose import ClockOffset, PoseHistory
from companion.perception.reaction import Decision, ReactionState, Situation, decide
from companion.perception.settings import SensingConfig
from companion.perception.tracking import Track, Tracker, cluster_points
from mission.frames import FrameAlignment
from mission.roommap import RoomMap
from mission.safety import NORMAL, SafetyProfile

log = logging.getLogger(__name__)
Vec3 = tuple[float, float, float]
DEFAULT_CONFIG = SensingConfig()
IDENTITY = FrameAlignment()


@dataclass(frozen=True)
class ScanResult:
    """One processed scan: the placed returns split into explained / unexplained, and the tracks after it."""

    time_s: float
    explained_m: np.ndarray = field(compare=False)  # (K1, 3)
    unexplained_m: np.ndarray = field(compare=False)  # (K2, 3)
    tracks: tuple[Track, ...] = ()
    scan: PlacedScan | None = field(default=None, compare=False)


SCAN_INTERVALS = 20  # scan arrival intervals kept for the median


class Perception:
    """Live obstacle layer + reaction state for one flight (see the module text)."""

    def __init__(self, room_map: RoomMap, config: SensingConfig = DEFAULT_CONFIG, profile: SafetyProfile = NORMAL,
                 alignment: FrameAlignment = IDENTITY, scan_clock: str = "message"):
        if scan_clock not in ("message", "arrival"):
            raise ValueError(f"scan_clock: must be message or arrival (got {scan_clock!r})")
        self.room_map, self.config, self.profile, self.alignment = room_map, config, profile, alignment
        self.scan_clock = scan_clock
        self.poses = PoseHistory(max_extrapolation_s=config.pose_max_extrapolation_s)
        self.fc_clock = ClockOffset()
        self.explainer = MapExplainer(room_map, config.explained_tolerance_m, config.vertical_band_m,
                                      config.explained_tolerance_max_m, config.noise_sigmas)
        self.tracker = Tracker(config)
        self.state = ReactionState()
        self.last: ScanResult | None = None
        self.last_scan_s: float | None = None  # arrival time of the last usable scan
        self.height_above_ground_m: float | None = None
        self.below_unexplained: bool = False  # the down range hits something the map does not have
        self.dropped_scans = 0
        self._scan_intervals: deque[float] = deque(maxlen=SCAN_INTERVALS)  # last arrival intervals (s)
        self._north_room_rad = alignment.ned_yaw_to_room(0.0)

    # ---- input

    def on_message(self, msg: Any, now_s: float) -> ScanResult | None:
        """Feed one MAVLink message; returns the :class:`ScanResult` when it was a usable scan."""
        name = msg.get_type()
        if name == "LOCAL_POSITION_NED":
            t = self._fc_time(msg.time_boot_ms * 1e-3, now_s)
            self.poses.add_local_position_ned(msg, self.alignment, t)
        elif name == "ATTITUDE":
            t = self._fc_time(msg.time_boot_ms * 1e-3, now_s)
            self.poses.add_attitude(msg, self.alignment, t)
        elif name == "OBSTACLE_DISTANCE":
            try:
                scan = decode_obstacle_distance(msg, self._scan_time(msg.time_usec * 1e-6, now_s))
            except DecodeError as exc:
                self.dropped_scans += 1
                log.warning("dropped %s", exc)
                return None
            return self.on_scan(scan, now_s)
        elif name == "DISTANCE_SENSOR":
            try:
                reading = decode_distance_sensor(msg, self._scan_time(msg.time_boot_ms * 1e-3, now_s))
            except DecodeError as exc:
                log.warning("dropped %s", exc)
                return None
            if reading.direction is VerticalDirection.HORIZONTAL:
                return self.on_scan(reading.to_scan(), now_s)
            pose = self.poses.at(reading.time_s)
            hit = place_vertical(reading, pose) if pose is not None else None
            if hit is not None and reading.direction is VerticalDirection.DOWN:
                self.height_above_ground_m = reading.range_m
                self.below_unexplained = not self.explainer.vertical_explained(hit)
        return None

    def _fc_time(self, boot_s: float, now_s: float) -> float:
        self.fc_clock.observe(boot_s, now_s)
        t = self.fc_clock.to_local(boot_s)
        return now_s if t is None else t

    def _scan_time(self, stamp_s: float, now_s: float) -> float:
        if self.scan_clock == "message" and stamp_s > 0.0:
            t = self.fc_clock.to_local(stamp_s)
            if t is not None and abs(t - now_s) < 5.0:  # a stamp on another clock: fall back to arrival
                return t
        return now_s - self.config.sensor_delay_s

    def on_scan(self, scan: Any, now_s: float) -> ScanResult | None:
        """Place, separate, cluster and track one decoded scan (``scan.time_s`` on the companion clock)."""
        pose = self.poses.at(scan.time_s)
        if pose is None:
            self.dropped_scans += 1
            return None
        placed = place_scan(scan, pose, self._north_room_rad, self.config.sensor_forward_m)
        mask = self.explainer.explained(placed.points_m, learn=True)
        unexplained = placed.points_m[~mask]
        clusters = cluster_points(unexplained[:, :2], placed.origin_m[:2], self.config.cluster_gap_m,
                                  self.config.min_cluster_points)
        tracks = tuple(self.tracker.update(clusters, placed))
        if self.last_scan_s is not None and now_s > self.last_scan_s:
            self._scan_intervals.append(now_s - self.last_scan_s)
        self.last_scan_s = now_s
        self.last = ScanResult(placed.time_s, placed.points_m[mask], unexplained, tracks, placed)
        return self.last

    # ---- output

    @property
    def tracks(self) -> tuple[Track, ...]:
        return tuple(self.tracker.tracks)

    @property
    def confirm_delay_s(self) -> float:
        """How long a new obstacle waits for its confirmation: ``confirm_scans - 1`` times the median interval
        of the last scans (s); 0 before two scans came."""
        if not self._scan_intervals:
            return 0.0
        return (self.config.confirm_scans - 1) * float(np.median(self._scan_intervals))

    @property
    def confirmed_tracks(self) -> tuple[Track, ...]:
        """The tracks the reaction acts on: seen in ``confirm_scans`` scans in a row (once, then for good)."""
        return tuple(tr for tr in self.tracker.tracks if tr.confirmed)

    def react(self, now_s: float, position_m: Vec3, velocity_m_s: Vec3, path_ahead_m: np.ndarray | None,
              cruise_speed_m_s: float, *, in_flight: bool = True, return_feasible: bool = True) -> Decision:
        """One tick of the reaction rules; keeps the hysteresis state between ticks."""
        sit = Situation(now_s, position_m, velocity_m_s, path_ahead_m, cruise_speed_m_s, self.confirmed_tracks,
                        None if self.last is None else self.last.scan, self.last_scan_s, in_flight,
                        return_feasible, self.confirm_delay_s)
        decision, self.state = decide(self.state, sit, self.config, self.profile, self.room_map)
        return decision

    def nearest_unexplained_m(self, position_m: Vec3) -> float:
        """Horizontal distance from ``position_m`` to the nearest unexplained return of the last scan (m)."""
        if self.last is None or len(self.last.unexplained_m) == 0:
            return math.inf
        d = self.last.unexplained_m[:, :2] - np.asarray(position_m[:2])
        return float(np.min(np.hypot(d[:, 0], d[:, 1])))
