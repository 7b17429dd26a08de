"""A short history of the vehicle's pose (room frame), interpolated at a scan's timestamp.

Position comes from ``LOCAL_POSITION_NED`` and yaw from ``ATTITUDE`` (both through the frame alignment of
``mission.frames``); they arrive at different times, so each has its own buffer. Times are seconds on one
clock chosen by the caller (the pipeline uses the companion's monotonic clock). A query between two samples
interpolates linearly (yaw along the shorter arc); slightly past the newest sample it extrapolates with the
last velocity for at most ``max_extrapolation_s``; anything else is unknown (None).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from mission.frames import FrameAlignment, wrap_pi

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class Pose:
    """Vehicle pose in the room frame: position (m, ENU) and yaw (rad, counter-clockwise from east)."""

    time_s: float
    position_m: Vec3
    yaw_rad: float


class _Series:
    def __init__(self, capacity: int):
        self.times: deque[float] = deque(maxlen=capacity)
        self.values: deque[np.ndarray] = deque(maxlen=capacity)

    def add(self, t: float, value: np.ndarray) -> None:
        if self.times and t <= self.times[-1]:
            if t == self.times[-1]:
                self.values[-1] = value
            return  # out-of-order samples are dropped: the history only moves forward
        self.times.append(t)
        self.values.append(value)

    def at(self, t: float, max_extrapolation_s: float, angle: bool) -> np.ndarray | None:
        if not self.times or t < self.times[0]:
            return None
        if t >= self.times[-1]:
            if t - self.times[-1] > max_extrapolation_s:
                return None
            if len(self.times) < 2:
                return self.values[-1]
            i = len(self.times) - 1
        else:
            times = np.fromiter(self.times, float, len(self.times))
            i = int(np.searchsorted(times, t, side="right"))
        t0, t1 = self.times[i - 1], self.times[i]
        v0, v1 = self.values[i - 1], self.values[i]
        f = (t - t0) / (t1 - t0)
        delta = v1 - v0
        if angle:
            delta = np.array([wrap_pi(float(delta[0]))])
        out = v0 + f * delta
        return np.array([wrap_pi(float(out[0]))]) if angle else out


class PoseHistory:
    """Position and yaw buffers (``capacity`` samples each, about 3 s at 30 Hz)."""

    def __init__(self, capacity: int = 100, max_extrapolation_s: float = 0.2):
        self._position = _Series(capacity)
        self._yaw = _Series(capacity)
        self.max_extrapolation_s = max_extrapolation_s

    def add_position(self, time_s: float, position_m: Any) -> None:
        self._position.add(float(time_s), np.asarray(position_m, dtype=float).reshape(3))

    def add_yaw(self, time_s: float, yaw_rad: float) -> None:
        self._yaw.add(float(time_s), np.array([wrap_pi(float(yaw_rad))]))

    def add_local_position_ned(self, msg: Any, alignment: FrameAlignment, time_s: float) -> None:
        """A ``LOCAL_POSITION_NED`` message object, stamped ``time_s`` on the history's clock."""
        self.add_position(time_s, alignment.local_ned_to_room(np.array([msg.x, msg.y, msg.z], dtype=float)))

    def add_attitude(self, msg: Any, alignment: FrameAlignment, time_s: float) -> None:
        """An ``ATTITUDE`` message object (yaw clockwise from the FC's north), stamped ``time_s``."""
        self.add_yaw(time_s, alignment.ned_yaw_to_room(float(msg.yaw)))

    def at(self, time_s: float) -> Pose | None:
        """The pose at ``time_s``, or None when the history does not cover it."""
        p = self._position.at(time_s, self.max_extrapolation_s, angle=False)
        yaw = self._yaw.at(time_s, self.max_extrapolation_s, angle=True)
        if p is None or yaw is None:
            return None
        return Pose(time_s, (float(p[0]), float(p[1]), float(p[2])), float(yaw[0]))

    def latest(self) -> Pose | None:
        if not self._position.times or not self._yaw.times:
            return None
        t = min(self._position.times[-1], self._yaw.times[-1])
        return self.at(t)


class ClockOffset:
    """Maps a remote clock (the flight controller's boot time) onto the local one.

    The offset is the smallest ``local - remote`` seen over the last ``window_s`` of local time: the sample
    with the least transport delay. The window lets the offset follow a remote clock that runs slower than
    ours (a simulator at 0.6x real time on a loaded machine fell 5 s behind in a minute; with an all-time
    minimum every scan then looked 5 s old, and a 2 s window still made fresh scans look 0.8 s old). Over
    0.5 s a 30 Hz stream gives 15 samples to find the least delayed one.
    """

    def __init__(self, window_s: float = 0.5) -> None:
        self.offset_s: float | None = None
        self.window_s = window_s
        self._recent: deque[tuple[float, float]] = deque()  # (local_s, offset), offsets increasing

    def observe(self, remote_s: float, local_s: float) -> None:
        d = local_s - remote_s
        recent = self._recent
        while recent and recent[-1][1] >= d:
            recent.pop()
        recent.append((local_s, d))
        while recent[0][0] < local_s - self.window_s:
            recent.popleft()
        self.offset_s = recent[0][1]

    def to_local(self, remote_s: float) -> float | None:
        return None if self.offset_s is None else remote_s + self.offset_s

