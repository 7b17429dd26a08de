"""Setpoint generation (pure) and the steady-rate setpoint streamer (thin shell over the link).

Pure part: sources that give a room-frame setpoint for a time (hold a point, follow a timed trajectory,
a straight trapezoidal line for takeoff/landing approach), the conversion to a MAVLink
SET_POSITION_TARGET_LOCAL_NED (through ``mission.frames.FrameAlignment``), and the absolute-deadline
schedule. Shell part: :class:`Streamer`, a thread that sends one setpoint per period and never stops while
the vehicle is in the companion's control mode unless told to hand control back.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from companion.clock import Clock
from companion.interfaces import Link
from mission.frames import FrameAlignment

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class TrajectorySample:
    """Same shape as ``mission.planner``'s sample: room frame, SI units."""

    position_m: np.ndarray
    velocity_m_s: np.ndarray
    acceleration_m_s2: np.ndarray
    yaw_rad: float


class Trajectory(Protocol):
    duration_s: float

    def sample(self, t_s: float) -> Any: ...


@dataclass(frozen=True)
class RoomSetpoint:
    """A setpoint in the room frame (ENU); yaw counter-clockwise from east, always finite."""

    position_m: Vec3
    velocity_m_s: Vec3
    acceleration_m_s2: Vec3
    yaw_rad: float


class Source(Protocol):
    def sample(self, t_s: float) -> RoomSetpoint: ...


@dataclass(frozen=True)
class HoldSource:
    """Hold a point with zero velocity (the seed for the stream, holding, hovering)."""

    position_m: Vec3
    yaw_rad: float

    def sample(self, t_s: float) -> RoomSetpoint:
        return RoomSetpoint(self.position_m, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), _finite_yaw(self.yaw_rad))


class LineTrajectory:
    """A straight line from ``start`` to ``goal`` with a trapezoidal (or triangular) speed profile."""

    def __init__(self, start_m: Vec3, goal_m: Vec3, v_max_m_s: float, a_max_m_s2: float):
        self.start = np.asarray(start_m, dtype=float)
        self.goal = np.asarray(goal_m, dtype=float)
        delta = self.goal - self.start
        self.length_m = float(np.linalg.norm(delta))
        self.direction = delta / self.length_m if self.length_m > 1e-9 else np.zeros(3)
        v, a = float(v_max_m_s), float(a_max_m_s2)
        if self.length_m < v * v / a:  # triangular
            v = math.sqrt(self.length_m * a)
        self._v, self._a = v, a
        self._t_acc = v / a if a > 0 else 0.0
        d_acc = 0.5 * a * self._t_acc**2
        self._t_cruise = (self.length_m - 2 * d_acc) / v if v > 0 else 0.0
        self.duration_s = 2 * self._t_acc + max(0.0, self._t_cruise)
        self.yaw_rad = math.atan2(delta[1], delta[0]) if np.hypot(delta[0], delta[1]) > 1e-6 else 0.0

    def _profile(self, t: float) -> tuple[float, float, float]:
        t = min(max(t, 0.0), self.duration_s)
        a, v, ta, tc = self._a, self._v, self._t_acc, max(0.0, self._t_cruise)
        if t < ta:
            return 0.5 * a * t * t, a * t, a
        if t < ta + tc:
            return 0.5 * a * ta * ta + v * (t - ta), v, 0.0
        if t < self.duration_s:
            td = self.duration_s - t
            return self.length_m - 0.5 * a * td * td, a * td, -a
        return self.length_m, 0.0, 0.0

    def sample(self, t_s: float) -> TrajectorySample:
        s, v, a = self._profile(t_s)
        return TrajectorySample(self.start + self.direction * s, self.direction * v, self.direction * a,
                                self.yaw_rad)


def capped_velocity(trajectory: Trajectory, tau_s: float, velocity_m_s: np.ndarray) -> np.ndarray:
    """``velocity_m_s`` scaled down to the trajectory's position-dependent speed cap around ``tau_s`` (the
    map's slow zones: ``mission.trajectory.Trajectory.speed_cap_at``); unchanged without a cap."""
    cap_at = getattr(trajectory, "speed_cap_at", None)
    if cap_at is None:
        return velocity_m_s
    cap = float(cap_at(tau_s))
    speed = float(np.linalg.norm(velocity_m_s))
    return velocity_m_s * (cap / speed) if speed > cap else velocity_m_s


class TrajectorySource:
    """Follow a timed trajectory from clock time ``t0_s``; holds its end point after ``duration_s``.

    ``yaw_mode``: "path" turns the nose along the horizontal velocity (kept when slow, so it stays finite);
    "fixed" keeps ``yaw_rad``. The velocity feed-forward never exceeds the trajectory's speed cap (slow
    zones), whatever the trajectory's own velocity says.

    :meth:`pause` takes a silence of the stream out of the trajectory's time: after the companion stalled
    (a loaded computer; in simulated time a stall of the wall clock is ``speedup`` times longer), the
    reference goes on from where the stream left off instead of jumping to where it would have been. The
    flight controller held the last setpoint meanwhile; a jump would have it race a step of up to
    ``stall * speed`` to catch up, faster than planned, in a slow zone too.
    """

    def __init__(self, trajectory: Trajectory, t0_s: float, yaw_rad: float, yaw_mode: str = "fixed",
                 min_yaw_speed_m_s: float = 0.15):
        self.trajectory = trajectory
        self.t0_s = t0_s
        self.yaw_mode = yaw_mode
        self._yaw = _finite_yaw(yaw_rad)
        self._min_speed = min_yaw_speed_m_s

    def pause(self, from_s: float, to_s: float) -> None:
        """Nothing was streamed between clock times ``from_s`` and ``to_s``: the trajectory waits that long."""
        from_s = max(from_s, self.t0_s)  # a silence before the trajectory began is none of its time
        if to_s > from_s:
            self.t0_s += to_s - from_s

    def progress(self, t_s: float) -> float:
        d = float(self.trajectory.duration_s)
        return 1.0 if d <= 0 else min(1.0, max(0.0, (t_s - self.t0_s) / d))

    def finished(self, t_s: float) -> bool:
        return t_s - self.t0_s >= float(self.trajectory.duration_s)

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Commanded position and velocity at clock time ``t_s`` (no side effects)."""
        d = float(self.trajectory.duration_s)
        tau = min(max(t_s - self.t0_s, 0.0), d)
        s = self.trajectory.sample(tau)
        vel = np.zeros(3) if t_s - self.t0_s >= d else np.asarray(s.velocity_m_s, dtype=float)
        return np.asarray(s.position_m, dtype=float), capped_velocity(self.trajectory, tau, vel)

    def reference_many(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Commanded positions (M, 3) and velocities (M, 3) at clock times ``t_s`` (M,), vectorised
        when the trajectory offers ``sample_many`` (mission.trajectory.Trajectory does)."""
        d = float(self.trajectory.duration_s)
        tau = np.clip(np.asarray(t_s, dtype=float) - self.t0_s, 0.0, d)
        many = getattr(self.trajectory, "sample_many", None)
        if many is not None:
            pos, vel = many(tau)[:2]
            pos, vel = np.asarray(pos, dtype=float), np.array(vel, dtype=float)
        else:
            refs = [self.reference(self.t0_s + t) for t in tau]
            pos, vel = np.array([r[0] for r in refs]), np.array([r[1] for r in refs])
        vel[tau >= d] = 0.0
        if getattr(self.trajectory, "speed_cap_m_s", None) is not None:  # a capped mission trajectory
            vel = np.array([capped_velocity(self.trajectory, float(t), v) for t, v in zip(tau, vel, strict=True)],
                           dtype=float).reshape(-1, 3)
        return pos, vel

    def sample(self, t_s: float) -> RoomSetpoint:
        tau = min(max(t_s - self.t0_s, 0.0), float(self.trajectory.duration_s))
        s = self.trajectory.sample(tau)
        vel = capped_velocity(self.trajectory, tau, np.asarray(s.velocity_m_s, dtype=float))
        acc = np.asarray(s.acceleration_m_s2, dtype=float)
        if t_s - self.t0_s >= float(self.trajectory.duration_s):
            vel = np.zeros(3)
            acc = np.zeros(3)
        if self.yaw_mode == "path" and math.hypot(vel[0], vel[1]) > self._min_speed:
            self._yaw = math.atan2(vel[1], vel[0])
        return RoomSetpoint(_vec(s.position_m), _vec(vel), _vec(acc), _finite_yaw(self._yaw))


def _finite_yaw(yaw: float) -> float:
    return float(yaw) if math.isfinite(yaw) else 0.0


def _vec(a: Any) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def to_mavlink(sp: RoomSetpoint, alignment: FrameAlignment, type_mask: int, time_boot_ms: int,
               target_system: int, target_component: int = 1) -> Any:
    """Room-frame setpoint -> SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED), yaw always finite."""
    p = alignment.room_to_local_ned(np.asarray(sp.position_m))
    v = alignment.room_vector_to_ned(np.asarray(sp.velocity_m_s))
    a = alignment.room_vector_to_ned(np.asarray(sp.acceleration_m_s2))
    yaw = alignment.room_yaw_to_ned(sp.yaw_rad)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        time_boot_ms & 0xFFFFFFFF, target_system, target_component, mavlink.MAV_FRAME_LOCAL_NED, type_mask,
        float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
        float(a[0]), float(a[1]), float(a[2]), float(yaw), 0.0)


class DeadlineSchedule:
    """Absolute-deadline ticks ``t0 + k * period``; a late tick skips to the next future deadline.

    Sleeping "period after the last send" drifts and stretches under load; this does not.
    """

    def __init__(self, t0_s: float, period_s: float):
        self.t0_s = t0_s
        self.period_s = period_s
        self.k = 0
        self.missed = 0

    def next_deadline(self, now_s: float) -> float:
        self.k += 1
        deadline = self.t0_s + self.k * self.period_s
        if now_s > deadline + self.period_s:  # more than one whole period late: skip, do not burst
            skip = int((now_s - deadline) // self.period_s) + 1  # to the first deadline after now
            self.k += skip
            self.missed += skip
            deadline = self.t0_s + self.k * self.period_s
        return deadline


@dataclass(frozen=True)
class StreamStats:
    sent: int
    missed_ticks: int
    last_sent_s: float | None
    intervals_s: tuple[float, ...]  # the most recent send intervals
    stalls: int = 0  # sends later than the stall threshold (the trajectory waited, see Streamer)
    stalled_s: float = 0.0  # clock time the trajectory waited for the stream, in all
    keepalives: int = 0  # the last setpoint sent again while the clock stood still


LOOK_AT_MAX_SPEED_M_S = 0.15  # set_look_at turns the nose only while the setpoint is this slow
LOOK_AT_MIN_DISTANCE_M = 0.3  # ... and the point is at least this far from it
KEEPALIVE_MAX_RATE = 20.0  # keep-alives at most every keepalive_periods / 20 periods of wall time


class Streamer:
    """Sends the current source's setpoint at ``rate_hz`` on the link from its own thread.

    A send later than ``stall_periods`` periods after the previous one is a stall of the stream: a source
    that can (``pause(from_s, to_s)``, the trajectory sources) is told, so its reference resumes where the
    stream left off (counted in ``stalls`` and ``stalled_s``).

    Keep-alive. On the autopilot's clock the stream's own time can stand still while the flight controller's
    runs on: after the companion was stopped (a loaded computer), the clock is ahead of the messages still
    queued in the socket and waits for them (``AutopilotClock.max_lead_s``). The flight controller must hear
    from us all the same (PX4 declares offboard loss after ``COM_OF_LOSS_T``): when ``keepalive_periods``
    periods of wall time (at the clock's measured rate, taken within 1 and ``KEEPALIVE_MAX_RATE``) pass
    without the next deadline coming, the last setpoint is sent again unchanged (counted in ``keepalives``).
    On the wall clock this never happens.
    """

    def __init__(self, link: Link, clock: Clock, alignment_getter: Callable[[], FrameAlignment], type_mask: int,
                 rate_hz: float = 20.0,
                 keep_intervals: int = 20000, realtime_priority: int = 0, stall_periods: float = 2.5,
                 keepalive_periods: float = 2.0):
        self._link = link
        self._clock = clock
        self._alignment = alignment_getter
        self._mask = type_mask
        self.period_s = 1.0 / rate_hz
        self.stall_s = stall_periods * self.period_s
        self.stalls = 0
        self.stalled_s = 0.0
        self.keepalive_periods = keepalive_periods
        self.keepalives = 0
        self._last_msg: Any = None
        self._look_at_xy_m: tuple[float, float] | None = None
        self._source: Source | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sent = 0
        self._last_sent_s: float | None = None
        self._intervals: list[float] = []
        self._keep = keep_intervals
        self._schedule: DeadlineSchedule | None = None
        self.realtime_priority = realtime_priority
        self.last_setpoint: RoomSetpoint | None = None
        self.started_s: float | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def set_source(self, source: Source) -> None:
        with self._lock:
            self._source = source

    @property
    def source(self) -> Source | None:
        with self._lock:
            return self._source

    def start(self, source: Source) -> None:
        self.set_source(source)
        if self.running:
            return
        self._stop.clear()
        self.set_look_at(None)
        self.started_s = self._clock.now()
        self._thread = threading.Thread(target=self._run, name="setpoint-streamer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop streaming: only when handing control back (hold/land mode, yield) or after disarm."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._thread = None

    def set_look_at(self, xy_m: tuple[float, float] | None) -> None:
        """Turn the nose to ``xy_m`` (room frame) while the setpoint stands (nearly) still; None: the source's
        own yaw. Sensing sets it while holding or backing away for a person, to keep them in view."""
        with self._lock:
            self._look_at_xy_m = xy_m

    def _aimed(self, sp: RoomSetpoint) -> RoomSetpoint:
        with self._lock:
            look = self._look_at_xy_m
        if look is None or math.hypot(sp.velocity_m_s[0], sp.velocity_m_s[1]) > LOOK_AT_MAX_SPEED_M_S:
            return sp
        dx, dy = look[0] - sp.position_m[0], look[1] - sp.position_m[1]
        if math.hypot(dx, dy) < LOOK_AT_MIN_DISTANCE_M:
            return sp
        return replace(sp, yaw_rad=math.atan2(dy, dx))

    def stats(self) -> StreamStats:
        with self._lock:
            return StreamStats(self._sent, self._schedule.missed if self._schedule else 0, self._last_sent_s,
                               tuple(self._intervals[-self._keep:]), self.stalls, self.stalled_s,
                               self.keepalives)

    def streamed_for_s(self) -> float:
        return 0.0 if self.started_s is None or not self.running else self._clock.now() - self.started_s

    def _realtime(self) -> None:
        """Best effort: SCHED_FIFO for this thread (needs CAP_SYS_NICE, e.g. systemd
        ``CPUSchedulingPolicy=fifo`` or ``AmbientCapabilities=CAP_SYS_NICE``); else a lower nice value."""
        import os

        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.realtime_priority))
            return
        except (AttributeError, PermissionError, OSError) as exc:
            log.info("setpoint streamer: no SCHED_FIFO (%s); running at normal priority", exc)

    def _run(self) -> None:
        if self.realtime_priority > 0:
            self._realtime()
        clock = self._clock
        schedule = DeadlineSchedule(clock.now(), self.period_s)
        self._schedule = schedule
        deadline = schedule.t0_s
        while not self._stop.is_set():
            now = clock.now()
            source = self.source
            if source is not None:
                last = self._last_sent_s
                pause = getattr(source, "pause", None)
                if last is not None and now - last > self.stall_s and pause is not None:
                    pause(last + self.period_s, now)  # the reference waits for the stream
                    self.stalls += 1
                    self.stalled_s += now - last - self.period_s
                sp = self._aimed(source.sample(now))
                target = self._link.target_system or 1
                msg = to_mavlink(sp, self._alignment(), self._mask, int(now * 1000), target, 1)
                self._link.send(msg)  # a failed send is recorded by the link; the stream keeps going
                self._last_msg = msg
                with self._lock:
                    if self._last_sent_s is not None:
                        self._intervals.append(now - self._last_sent_s)
                        if len(self._intervals) > 2 * self._keep:
                            del self._intervals[: self._keep]
                    self._last_sent_s = now
                    self._sent += 1
                    self.last_setpoint = sp
            deadline = schedule.next_deadline(clock.now())
            if not self._sleep_until(deadline):
                break

    def _sleep_until(self, deadline_s: float) -> bool:
        """Sleep to the next deadline, sending keep-alives while the clock stands still (see the class text);
        False when stopped."""
        clock = self._clock
        while True:
            # the clock's rate, within [1, KEEPALIVE_MAX_RATE]: its measurement means least while it stands still
            rate = min(max(clock.rate, 1.0), KEEPALIVE_MAX_RATE)
            keepalive_wall_s = self.keepalive_periods * self.period_s / rate
            if not clock.sleep_until(deadline_s, self._stop, max_wall_s=keepalive_wall_s):
                return False
            if clock.now() >= deadline_s:
                return True
            if self._last_msg is not None and self.source is not None:
                self._link.send(self._last_msg)
                self.keepalives += 1
