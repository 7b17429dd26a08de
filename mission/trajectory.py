"""Timing a path: a speed profile along the spline that respects v_max, a_max and the tilt limit.

The path is tabulated by arc length (about 1 cm apart). The speed limit at each point is the smallest of
``v_max`` and the speed at which the centripetal acceleration ``v^2 * curvature`` reaches the acceleration
budget; a forward and a backward pass then limit the tangential acceleration so that the total acceleration
(tangential and centripetal) stays within the budget ("friction circle"). The budget is
``min(a_max, g * sin(tilt_max))``: with ``|a| <= g sin(theta)``, the thrust tilt
``atan(|a_xy| / (g + a_z))`` can never exceed ``theta`` (seed Eq. 19). The trajectory starts and ends at rest.

A position-dependent speed cap (``speed_limit``: the map's slow zones, the clearance a night profile
trades for speed) lowers the limit at each table point before the passes, so the vehicle has braked to
the cap by the first point inside a slow zone; the cap is kept in the table (``speed_cap_m_s``) for the
setpoint stream, which never feeds forward a faster velocity (:meth:`Trajectory.speed_cap_at`).
``cap_lead_m`` moves every cap that much earlier along the path (each point takes the lowest cap of the
next ``cap_lead_m``): a flight controller trails a commanded deceleration by a tenth of a second or more,
and a path timed to reach 0.5 m/s exactly at a zone's edge was flown into it at 0.64-0.67 m/s.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .geometry import FloatArray

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class TrajectorySample:
    """Reference at one instant, room frame (ENU): position, velocity, acceleration, heading."""

    time_s: float
    position_m: FloatArray
    velocity_m_s: FloatArray
    acceleration_m_s2: FloatArray
    yaw_rad: float


@dataclass(frozen=True)
class Trajectory:
    """A timed path: tables over arc length ``s_m`` of position, tangent, curvature vector, speed, time."""

    s_m: FloatArray  # (N,)
    position_m: FloatArray  # (N, 3)
    tangent: FloatArray  # (N, 3) unit
    curvature_1_m: FloatArray  # (N, 3) dT/ds
    speed_m_s: FloatArray  # (N,)
    time_s: FloatArray  # (N,) increasing
    accel_tangential_m_s2: FloatArray  # (N,)
    yaw_rad: FloatArray  # (N,) heading along the path (ENU, CCW from east)
    speed_cap_m_s: FloatArray | None = None  # (N,) the position-dependent cap (None: only v_max)

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1])

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def speed_cap_at(self, t_s: float) -> float:
        """The position-dependent speed cap (m/s) around time ``t_s``: the smaller of the caps at the two
        table points around it (inf without a cap)."""
        if self.speed_cap_m_s is None:
            return math.inf
        t = min(max(float(t_s), 0.0), self.duration_s)
        i = int(np.clip(np.searchsorted(self.time_s, t, side="right") - 1, 0, len(self.s_m) - 2))
        return float(min(self.speed_cap_m_s[i], self.speed_cap_m_s[i + 1]))

    def sample(self, t_s: float) -> TrajectorySample:
        """The reference at time ``t_s`` (clamped to [0, duration])."""
        p, v, a, yaw = self.sample_many(np.array([t_s], dtype=float))
        return TrajectorySample(float(min(max(t_s, 0.0), self.duration_s)), p[0], v[0], a[0], float(yaw[0]))

    def sample_many(self, t_s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Position, velocity, acceleration (each (M, 3)) and yaw (M,) at times ``t_s`` (M,)."""
        t = np.clip(np.asarray(t_s, dtype=float), 0.0, self.duration_s)
        # constant tangential acceleration within each table interval: exact kinematics
        i = np.clip(np.searchsorted(self.time_s, t, side="right") - 1, 0, len(self.s_m) - 2)
        tau = t - self.time_s[i]
        v0, v1 = self.speed_m_s[i], self.speed_m_s[i + 1]
        ds = self.s_m[i + 1] - self.s_m[i]
        a = (v1 * v1 - v0 * v0) / np.maximum(2.0 * ds, 1e-12)
        s = np.minimum(self.s_m[i] + v0 * tau + 0.5 * a * tau * tau, self.s_m[i + 1])
        v = np.clip(v0 + a * tau, 0.0, None)
        pos = np.stack([np.interp(s, self.s_m, self.position_m[:, k]) for k in range(3)], axis=1)
        tan = np.stack([np.interp(s, self.s_m, self.tangent[:, k]) for k in range(3)], axis=1)
        tan /= np.maximum(np.linalg.norm(tan, axis=1, keepdims=True), 1e-12)
        kap = np.stack([np.interp(s, self.s_m, self.curvature_1_m[:, k]) for k in range(3)], axis=1)
        yaw = np.interp(s, self.s_m, np.unwrap(self.yaw_rad))
        yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        return pos, tan * v[:, None], tan * a[:, None] + kap * (v * v)[:, None], yaw

    def max_tilt_rad(self) -> float:
        """Largest thrust tilt ``atan(|a_xy| / (g + a_z))`` along the trajectory (seed Eq. 19)."""
        acc = self.curvature_1_m * (self.speed_m_s**2)[:, None] + self.tangent * self.accel_tangential_m_s2[:, None]
        return float(np.max(np.arctan2(np.hypot(acc[:, 0], acc[:, 1]), GRAVITY_M_S2 + acc[:, 2])))


def time_path(points_m: FloatArray, v_max_m_s: float, a_max_m_s2: float, tilt_max_deg: float,
              spacing_m: float = 0.01, speed_limit: Callable[[FloatArray], FloatArray] | None = None,
              cap_lead_m: float = 0.0) -> Trajectory:
    """Time-parameterise a dense path (N, 3) so that it starts and ends at rest within the limits.

    ``speed_limit`` maps table positions (N, 3) to a speed cap (N,) in m/s (inf: none); ``cap_lead_m``
    applies each cap that far before it along the path (module docstring)."""
    if v_max_m_s <= 0 or a_max_m_s2 <= 0 or not 0 < tilt_max_deg < 90:
        raise ValueError("v_max and a_max must be > 0 and tilt_max in (0, 90) deg")
    pts = _resample(np.asarray(points_m, dtype=float), spacing_m)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n = len(pts)
    if n < 3:
        pts = np.array([pts[0], 0.5 * (pts[0] + pts[-1]), pts[-1]])
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        n = 3
    tangent = np.gradient(pts, s, axis=0) if s[-1] > 0 else np.tile([1.0, 0.0, 0.0], (n, 1))
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    curvature = np.gradient(tangent, s, axis=0) if s[-1] > 0 else np.zeros((n, 3))
    # smooth the curvature over a few centimetres: finite differences of a sampled spline are noisy
    kernel = np.ones(5) / 5.0
    padded = np.pad(curvature, ((2, 2), (0, 0)), mode="edge")  # keeps n rows however short the path
    curvature = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(3)], axis=1)
    kappa = np.linalg.norm(curvature, axis=1)
    a_lim = min(a_max_m_s2, GRAVITY_M_S2 * math.sin(math.radians(tilt_max_deg)))
    v_lim = np.minimum(v_max_m_s, np.sqrt(a_lim / np.maximum(kappa, 1e-9)))
    cap = None
    if speed_limit is not None:
        cap = np.asarray(speed_limit(pts), dtype=float).reshape(n)
        if np.any(cap <= 0.0) or np.any(np.isnan(cap)):
            raise ValueError("the speed cap must be > 0 along the whole path")
        if cap_lead_m > 0.0 and np.any(np.isfinite(cap)):
            cap = _lowest_ahead(cap, s, cap_lead_m)
        v_lim = np.minimum(v_lim, cap)
    v = v_lim.copy()
    v[0] = v[-1] = 0.0
    step = np.diff(s)
    for i in range(n - 1):  # forward: accelerate within what curvature leaves of the budget
        at = math.sqrt(max(a_lim**2 - (v[i] ** 2 * kappa[i]) ** 2, 0.0))
        v[i + 1] = min(v[i + 1], math.sqrt(v[i] ** 2 + 2.0 * at * step[i]))
    for i in range(n - 1, 0, -1):  # backward: brake in time
        at = math.sqrt(max(a_lim**2 - (v[i] ** 2 * kappa[i]) ** 2, 0.0))
        v[i - 1] = min(v[i - 1], math.sqrt(v[i] ** 2 + 2.0 * at * step[i - 1]))
    avg = 0.5 * (v[1:] + v[:-1])
    dt = np.where(avg > 1e-9, step / np.maximum(avg, 1e-9), 0.0)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    a_seg = (v[1:] ** 2 - v[:-1] ** 2) / np.maximum(2.0 * step, 1e-12)  # constant within each interval
    accel_t = np.concatenate([a_seg, a_seg[-1:]]) if len(a_seg) else np.zeros(n)
    yaw = np.arctan2(tangent[:, 1], tangent[:, 0])
    horizontal = np.hypot(tangent[:, 0], tangent[:, 1]) > 0.2
    if np.any(horizontal):  # steep climbs keep the last horizontal heading
        idx = np.where(horizontal, np.arange(n), -1)
        idx = np.maximum.accumulate(idx)
        first = int(np.argmax(horizontal))
        idx[idx < 0] = first
        yaw = yaw[idx]
    else:
        yaw = np.zeros(n)
    return Trajectory(s, pts, tangent, curvature, v, t, accel_t, yaw, cap)


def _resample(points: FloatArray, spacing_m: float) -> FloatArray:
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return points[[0, -1]]
    count = max(int(math.ceil(s[-1] / spacing_m)), 2)
    target = np.linspace(0.0, s[-1], count + 1)
    return np.stack([np.interp(target, s, points[:, i]) for i in range(3)], axis=1)


def _lowest_ahead(values: FloatArray, s_m: FloatArray, lead_m: float) -> FloatArray:
    """At each table point the lowest of ``values`` from there to ``lead_m`` further along (arc length
    ``s_m``, ascending): a cap that starts ``lead_m`` early."""
    idx = np.arange(len(s_m))
    end = np.searchsorted(s_m, s_m + lead_m, side="right")  # one past the last point within the lead
    out = values.copy()
    for k in range(1, int(np.max(end - idx))):  # about lead / spacing shifted copies (30 for 0.3 m at 1 cm)
        ahead = np.minimum(idx + k, len(s_m) - 1)
        out = np.where(idx + k < end, np.minimum(out, values[ahead]), out)
    return out
