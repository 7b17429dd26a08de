"""Setpoint generation (pure): sources that give a room-frame setpoint for a time (hold a point, follow a
timed trajectory, a straight trapezoidal line for takeoff/landing approach) and the conversion to a MAVLink
SET_POSITION_TARGET_LOCAL_NED (through ``mission.frames.FrameAlignment``). The thread that streams them is
:class:`companion.streamer.Streamer`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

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
