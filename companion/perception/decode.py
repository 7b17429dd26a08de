"""MAVLink range messages decoded into typed scans (metres, radians), whatever their source component.

``OBSTACLE_DISTANCE`` (id 330): ``distances[72]`` in cm. Per bin: 0 means touching (an obstacle at the
sensor, range 0), ``max_distance + 1`` means nothing seen up to ``max_distance``, 65535 means unknown (not
measured), any other value outside ``[min_distance, max_distance]`` is dropped (invalid). Bin ``i`` looks
``angle_offset + i * increment`` degrees clockwise; ``increment_f`` (float degrees) wins over the integer
``increment`` when it is non-zero. ``frame`` BODY_FRD: angles from the vehicle's nose; GLOBAL and the LOCAL
NED frames: angles from the flight controller's north (MAVLink's default is north-aligned).

``DISTANCE_SENSOR`` (id 132): one range in cm; ``orientation`` 25 looks down, 24 up, 0..7 in 45 degree steps
clockwise from the nose (those become a one-bin scan through :meth:`RangeReading.to_scan`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

UNKNOWN_CM = 65535
MAV_FRAME_BODY_FRD = 12
NORTH_ALIGNED_FRAMES = frozenset({0, 1, 3, 5, 6, 10, 11})  # GLOBAL*, LOCAL_NED, GLOBAL_TERRAIN_ALT*
ROTATION_PITCH_90 = 24  # up
ROTATION_PITCH_270 = 25  # down


class DecodeError(ValueError):
    """A range message that cannot be used; ``str`` is one line naming the field and the value."""


class BinState(enum.IntEnum):
    """What one bin of a scan says."""

    RETURN = 0  # an obstacle at ranges_m[i] (0 for touching)
    NOTHING = 1  # nothing up to max_range_m
    UNKNOWN = 2  # not measured (65535)
    INVALID = 3  # outside [min, max]: dropped


class ScanFrame(enum.Enum):
    BODY = "body_frd"  # bearings clockwise from the vehicle's nose
    NORTH = "north"  # bearings clockwise from the flight controller's north


class VerticalDirection(enum.Enum):
    DOWN = "down"
    UP = "up"
    HORIZONTAL = "horizontal"


@dataclass(frozen=True)
class ObstacleScan:
    """A horizontal scan: per bin a bearing (rad, clockwise), a state and a range (m).

    ``ranges_m`` is NaN where the state is not RETURN (inf would hide the NOTHING/UNKNOWN difference).
    ``half_width_rad`` is half of one bin's angular width. ``time_s`` is the message's own timestamp.
    """

    time_s: float
    frame: ScanFrame
    bearings_rad: NDArray[np.float64] = field(compare=False)
    ranges_m: NDArray[np.float64] = field(compare=False)
    states: NDArray[np.int8] = field(compare=False)
    half_width_rad: float
    min_range_m: float
    max_range_m: float
    source: tuple[int, int] = (0, 0)  # (system id, component id)

    @property
    def observed(self) -> NDArray[np.bool_]:
        """Bins that measured something (a return or free space up to the max range)."""
        return (self.states == BinState.RETURN) | (self.states == BinState.NOTHING)

    @property
    def n_returns(self) -> int:
        return int(np.count_nonzero(self.states == BinState.RETURN))


@dataclass(frozen=True)
class RangeReading:
    """One ``DISTANCE_SENSOR`` range: ``range_m`` is None when out of [min, max]."""

    time_s: float
    range_m: float | None
    min_range_m: float
    max_range_m: float
    direction: VerticalDirection
    bearing_rad: float = 0.0  # clockwise from the nose, for HORIZONTAL readings
    half_width_rad: float = math.radians(22.5)
    source: tuple[int, int] = (0, 0)

    def to_scan(self) -> ObstacleScan:
        """A horizontal reading as a one-bin body-frame scan."""
        if self.direction is not VerticalDirection.HORIZONTAL:
            raise DecodeError(f"DISTANCE_SENSOR.orientation: a {self.direction.value} reading is not a scan")
        state = BinState.RETURN if self.range_m is not None else BinState.INVALID
        return ObstacleScan(self.time_s, ScanFrame.BODY, np.array([self.bearing_rad]),
                            np.array([self.range_m if self.range_m is not None else np.nan]),
                            np.array([state], dtype=np.int8), self.half_width_rad, self.min_range_m,
                            self.max_range_m, self.source)


def _source(msg: Any) -> tuple[int, int]:
    try:
        return int(msg.get_srcSystem()), int(msg.get_srcComponent())
    except AttributeError:
        return (0, 0)


def decode_obstacle_distance(msg: Any, time_s: float | None = None) -> ObstacleScan:
    """Decode an ``OBSTACLE_DISTANCE`` message object (or anything with its fields).

    ``time_s`` overrides the message's ``time_usec`` (for sensors whose clock is not the flight controller's).
    Raises :class:`DecodeError` for a message that describes no usable geometry.
    """
    distances = np.asarray(list(msg.distances), dtype=np.int64)
    min_cm, max_cm = int(msg.min_distance), int(msg.max_distance)
    if max_cm <= 0 or min_cm > max_cm:
        raise DecodeError(f"OBSTACLE_DISTANCE: min_distance/max_distance: need 0 <= min <= max, max > 0 "
                          f"(got {min_cm}, {max_cm})")
    increment_f = float(getattr(msg, "increment_f", 0.0) or 0.0)
    increment_deg = increment_f if increment_f != 0.0 else float(msg.increment)
    if not math.isfinite(increment_deg) or increment_deg <= 0.0:
        raise DecodeError(f"OBSTACLE_DISTANCE: increment/increment_f: must be > 0 (got {increment_deg!r})")
    offset_deg = float(getattr(msg, "angle_offset", 0.0) or 0.0)
    if not math.isfinite(offset_deg):
        raise DecodeError(f"OBSTACLE_DISTANCE: angle_offset: must be finite (got {offset_deg!r})")
    frame_id = int(getattr(msg, "frame", 0))
    if frame_id == MAV_FRAME_BODY_FRD:
        frame = ScanFrame.BODY
    elif frame_id in NORTH_ALIGNED_FRAMES:
        frame = ScanFrame.NORTH
    else:
        raise DecodeError(f"OBSTACLE_DISTANCE: frame: unsupported {frame_id} (BODY_FRD 12 or north-aligned)")
    n = min(len(distances), int(math.floor(360.0 / increment_deg + 1e-9)))  # bins past a full turn: unused
    distances = distances[:n]
    states = np.full(n, BinState.INVALID, dtype=np.int8)
    states[distances == UNKNOWN_CM] = BinState.UNKNOWN
    states[distances == max_cm + 1] = BinState.NOTHING
    in_range = (distances >= min_cm) & (distances <= max_cm)
    states[in_range | (distances == 0)] = BinState.RETURN
    ranges = np.where(states == BinState.RETURN, distances / 100.0, np.nan)
    bearings = np.radians(offset_deg + increment_deg * np.arange(n))
    stamp = float(msg.time_usec) * 1e-6 if time_s is None else float(time_s)
    return ObstacleScan(stamp, frame, bearings, ranges, states, math.radians(increment_deg) / 2.0,
                        min_cm / 100.0, max_cm / 100.0, _source(msg))


def decode_distance_sensor(msg: Any, time_s: float | None = None) -> RangeReading:
    """Decode a ``DISTANCE_SENSOR`` message object (or anything with its fields)."""
    min_cm, max_cm, cur = int(msg.min_distance), int(msg.max_distance), int(msg.current_distance)
    if max_cm <= 0 or min_cm > max_cm:
        raise DecodeError(f"DISTANCE_SENSOR: min_distance/max_distance: need 0 <= min <= max, max > 0 "
                          f"(got {min_cm}, {max_cm})")
    orientation = int(msg.orientation)
    if orientation == ROTATION_PITCH_270:
        direction, bearing = VerticalDirection.DOWN, 0.0
    elif orientation == ROTATION_PITCH_90:
        direction, bearing = VerticalDirection.UP, 0.0
    elif 0 <= orientation <= 7:
        direction, bearing = VerticalDirection.HORIZONTAL, math.radians(45.0 * orientation)
    else:
        raise DecodeError(f"DISTANCE_SENSOR.orientation: unsupported {orientation} (0..7, 24 up, 25 down)")
    fov = float(getattr(msg, "horizontal_fov", 0.0) or 0.0)
    half = fov / 2.0 if 0.0 < fov < math.tau else math.radians(22.5)
    value = cur / 100.0 if min_cm <= cur <= max_cm else None
    stamp = float(msg.time_boot_ms) * 1e-3 if time_s is None else float(time_s)
    return RangeReading(stamp, value, min_cm / 100.0, max_cm / 100.0, direction, bearing, half, _source(msg))
