"""The speed governor: how fast the vehicle may fly given the free distance ahead along its path.

Rule (PX4's collision-prevention rule, applied in Offboard where PX4's own does not act): the free distance
``d`` ahead must exceed ``stop_margin + v T + v^2 / (2 a)`` with ``T = sensor_delay + control_delay (+ data
age)`` and ``a`` the braking deceleration. With ``D = d - stop_margin`` the largest such ``v`` solves
``v^2 / (2 a) + v T - D = 0``:  ``v = a (sqrt(T^2 + 2 D / a) - T)``  (0 when ``D <= 0``).

The free distance is measured along the planned path: the arc length from the vehicle to the first path
point whose required clearance to an obstacle is broken. Obstacles are discs (a static obstacle: its radius
plus the vehicle clearance) and capsules (a moving person swept along its velocity over a time horizon,
plus the vehicle clearance and the person clearance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from companion.perception.settings import SensingConfig

FloatArray = NDArray[np.float64]
PATH_STEP_M = 0.05
INSIDE_SLACK_M = 0.01


def allowed_speed_m_s(free_distance_m: float, config: SensingConfig, data_age_s: float = 0.0) -> float:
    """The largest speed (m/s) that can still stop ``stop_margin_m`` short of ``free_distance_m``."""
    if math.isinf(free_distance_m) and free_distance_m > 0:
        return math.inf
    usable = free_distance_m - config.stop_margin_m
    if not usable > 0.0:
        return 0.0
    a = config.brake_accel_m_s2
    t = config.reaction_time_s + max(data_age_s, 0.0)
    return max(0.0, a * (math.sqrt(t * t + 2.0 * usable / a) - t))  # subnormal t: t * t underflows below t


def stopping_distance_m(speed_m_s: float, config: SensingConfig, data_age_s: float = 0.0) -> float:
    """``stop_margin + v T + v^2 / (2 a)``: the free distance that speed needs (m)."""
    v = max(speed_m_s, 0.0)
    t = config.reaction_time_s + max(data_age_s, 0.0)
    return config.stop_margin_m + v * t + v * v / (2.0 * config.brake_accel_m_s2)


@dataclass(frozen=True)
class Keepout:
    """A segment ``a -> b`` (a disc when ``a == b``) that the vehicle centre keeps ``radius_m`` from."""

    a_xy_m: tuple[float, float]
    b_xy_m: tuple[float, float]
    radius_m: float
    track_id: int = 0


def densify(path_m: FloatArray, step_m: float = PATH_STEP_M) -> tuple[FloatArray, FloatArray]:
    """Points (N, 2) at most ``step_m`` apart along a polyline (M, 2 or 3), and their arc lengths (N,)."""
    p = np.asarray(path_m, dtype=float)[:, :2]
    if len(p) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    seg = np.hypot(*np.diff(p, axis=0).T) if len(p) > 1 else np.zeros(0)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0.0:
        return p[:1], s[:1]
    n = max(2, int(math.ceil(s[-1] / step_m)) + 1)
    si = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(si, s, p[:, 0]), np.interp(si, s, p[:, 1])], axis=1), si


def segment_distance(points_xy: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance (N,) from points (N, 2) to the segment a-b."""
    ab = b - a
    denom = float(ab @ ab)
    if denom <= 1e-12:
        return np.hypot(points_xy[:, 0] - a[0], points_xy[:, 1] - a[1])
    t = np.clip(((points_xy - a) @ ab) / denom, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.hypot(points_xy[:, 0] - closest[:, 0], points_xy[:, 1] - closest[:, 1])


@dataclass(frozen=True)
class FreeDistance:
    distance_m: float  # inf when nothing blocks the path within its length
    track_id: int = 0  # the keep-out that blocks first (0: none)


def free_distance_along(path_m: FloatArray, keepouts: list[Keepout], max_m: float = math.inf) -> FreeDistance:
    """Arc length along ``path_m`` (from its first point, the vehicle) to the first broken keep-out.

    A vehicle already inside a keep-out is free to move out of it: then only path points deeper than the
    vehicle is now (by more than 1 cm) count as broken.
    """
    pts, s = densify(path_m)
    if len(keepouts) == 0 or len(pts) == 0:
        return FreeDistance(math.inf)
    keep = s <= max_m
    pts, s = pts[keep], s[keep]
    best, best_id = math.inf, 0
    for k in keepouts:
        d = segment_distance(pts, np.asarray(k.a_xy_m, float), np.asarray(k.b_xy_m, float))
        # already inside a keep-out: moving out (or along at the same distance) is free, deeper is not; for a
        # swept (walking) keep-out, "deeper" also counts toward where the obstacle is now (following someone
        # who walks away along their own line came within 0.76 m of them in the SITL)
        inside = d[0] < k.radius_m
        hit_mask = d < (float(d[0]) - INSIDE_SLACK_M if inside else k.radius_m)
        if inside and k.a_xy_m != k.b_xy_m:
            now = np.hypot(pts[:, 0] - k.a_xy_m[0], pts[:, 1] - k.a_xy_m[1])
            hit_mask |= (now < k.radius_m) & (now < float(now[0]) - INSIDE_SLACK_M)
        hit = np.flatnonzero(hit_mask)
        if len(hit) and s[hit[0]] < best:
            best, best_id = float(s[hit[0]]), k.track_id
    return FreeDistance(best, best_id)
