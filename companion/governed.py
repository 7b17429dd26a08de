"""A trajectory followed no faster than a speed limit: the setpoint source behind SLOW, CREEP and HOLD.

:class:`GovernedSource` plays a planned trajectory through a time warp: its own trajectory time ``tau``
advances at ``rate`` (0..1) times the clock, so the setpoint stays on the planned path, the commanded
velocity is the planned one times ``rate`` (position and velocity consistent), and the speed along the path is
``rate * |v_planned(tau)|``. A new limit never jumps: that speed moves toward ``min(|v_planned|, limit)`` by
at most ``accel_m_s2`` (the perception governor's braking deceleration), so a HOLD (limit 0) is a smooth stop
on the path and a GO after it a smooth start; where the plan itself speeds up under a limit, the rate falls
so that the speed along the path stays at the limit. Pure: time comes in as arguments; a lock makes
it safe to sample from the streamer thread while the mission thread changes the limit.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from companion.setpoints import RoomSetpoint, Trajectory, TrajectorySource, _finite_yaw, _vec


class GovernedSource(TrajectorySource):
    """Follow ``trajectory`` from clock time ``t0_s`` at no more than :meth:`set_speed_limit` m/s."""

    def __init__(self, trajectory: Trajectory, t0_s: float, yaw_rad: float, yaw_mode: str = "fixed",
                 accel_m_s2: float = 1.0):
        super().__init__(trajectory, t0_s, yaw_rad, yaw_mode)
        self.accel_m_s2 = float(accel_m_s2)
        self._lock = threading.Lock()
        self._t_s = t0_s  # clock time of the state below
        self._tau_s = 0.0  # trajectory time reached
        self._rate = 1.0  # d tau / d t
        self._limit_m_s = math.inf

    # ---- the limit

    def set_speed_limit(self, limit_m_s: float, now_s: float) -> None:
        """From ``now_s`` on, approach ``limit_m_s`` (m/s along the path; 0 stops, inf is the planned speed)."""
        with self._lock:
            self._advance(now_s)
            self._limit_m_s = max(0.0, float(limit_m_s))

    @property
    def speed_limit_m_s(self) -> float:
        return self._limit_m_s

    @property
    def rate(self) -> float:
        return self._rate

    def pause(self, from_s: float, to_s: float) -> None:
        """Nothing was streamed between clock times ``from_s`` and ``to_s``: ``tau`` does not advance over it
        (what the mission thread already read inside it is taken back; the rate is kept)."""
        from_s = max(from_s, self.t0_s)
        if not to_s > from_s:
            return
        with self._lock:
            self._advance(from_s)
            if self._t_s > from_s:  # advanced into the silence by another reader: take that back
                self._tau_s = max(0.0, self._tau_s - self._rate * (min(self._t_s, to_s) - from_s))
            self._t_s = max(self._t_s, to_s)

    def tau_at(self, t_s: float) -> float:
        """Trajectory time (s) reached at clock time ``t_s``, extrapolated with the current rate."""
        with self._lock:
            return self._tau_extrapolated(t_s)

    # ---- the warp

    def _duration(self) -> float:
        return float(self.trajectory.duration_s)

    def _planned_speed(self, tau_s: float) -> float:
        v = np.asarray(self.trajectory.sample(tau_s).velocity_m_s, dtype=float)
        return float(np.linalg.norm(v))

    def _advance(self, t_s: float) -> None:
        """Integrate ``tau`` and ``rate`` from the stored time to ``t_s`` (a past ``t_s`` changes nothing)."""
        dt = t_s - self._t_s
        if dt <= 0.0:
            return
        steps = max(1, int(math.ceil(dt / 0.02)))
        h = dt / steps
        for _ in range(steps):
            if self._tau_s >= self._duration():
                break
            speed = self._planned_speed(self._tau_s)
            if speed < 1e-6:  # the planned start (or a standstill): nothing to scale yet
                self._rate = 1.0 if self._limit_m_s > 0.0 else 0.0
            else:
                u = self._rate * speed  # the speed along the path now
                target = min(speed, self._limit_m_s)
                u += float(np.clip(target - u, -self.accel_m_s2 * h, self.accel_m_s2 * h))
                self._rate = min(1.0, max(0.0, u / speed))
            self._tau_s = min(self._duration(), self._tau_s + self._rate * h)
        self._t_s = t_s

    def _tau_extrapolated(self, t_s: float) -> float:
        if t_s >= self._t_s:
            self._advance(t_s)
            return self._tau_s
        return max(0.0, self._tau_s - self._rate * (self._t_s - t_s))

    # ---- TrajectorySource's interface, on trajectory time

    def progress(self, t_s: float) -> float:
        d = self._duration()
        return 1.0 if d <= 0 else min(1.0, self.tau_at(t_s) / d)

    def finished(self, t_s: float) -> bool:
        return self.tau_at(t_s) >= self._duration()

    def reference(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            tau, rate = self._tau_extrapolated(t_s), self._rate
        s = self.trajectory.sample(tau)
        vel = np.zeros(3) if tau >= self._duration() else np.asarray(s.velocity_m_s, dtype=float) * rate
        return np.asarray(s.position_m, dtype=float), vel

    def reference_many(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at clock times ``t_s``: the future at the current rate (no braking)."""
        t = np.asarray(t_s, dtype=float)
        with self._lock:
            self._tau_extrapolated(float(np.min(t)) if len(t) else self._t_s)
            t_ref, tau0, rate = self._t_s, self._tau_s, self._rate
        tau = np.clip(tau0 + rate * (t - t_ref), 0.0, self._duration())
        pos, vel = self._sample_many(tau)
        vel = vel * rate
        vel[tau >= self._duration()] = 0.0
        return pos, vel

    def _sample_many(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        many = getattr(self.trajectory, "sample_many", None)
        if many is not None:
            pos, vel = many(tau)[:2]
            return np.asarray(pos, dtype=float), np.array(vel, dtype=float)
        samples = [self.trajectory.sample(float(x)) for x in tau]
        return (np.array([np.asarray(s.position_m, float) for s in samples]).reshape(-1, 3),
                np.array([np.asarray(s.velocity_m_s, float) for s in samples]).reshape(-1, 3))

    def path_ahead(self, t_s: float, step_s: float = 0.1) -> np.ndarray:
        """The rest of the planned path from where the setpoint is at ``t_s`` (M, 3), room frame."""
        tau0 = self.tau_at(t_s)
        d = self._duration()
        n = max(2, int(math.ceil((d - tau0) / step_s)) + 1)
        return self._sample_many(np.linspace(tau0, d, n))[0]

    def sample(self, t_s: float) -> RoomSetpoint:
        with self._lock:
            tau, rate = self._tau_extrapolated(t_s), self._rate
        s = self.trajectory.sample(tau)
        done = tau >= self._duration()
        vel = np.zeros(3) if done else np.asarray(s.velocity_m_s, dtype=float) * rate
        acc = np.zeros(3) if done else np.asarray(s.acceleration_m_s2, dtype=float) * rate * rate
        if self.yaw_mode == "path" and math.hypot(vel[0], vel[1]) > self._min_speed:
            self._yaw = math.atan2(vel[1], vel[0])
        return RoomSetpoint(_vec(s.position_m), _vec(vel), _vec(acc), _finite_yaw(self._yaw))
