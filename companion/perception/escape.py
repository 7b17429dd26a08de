"""Where to go when a person comes too close (a retreat setpoint) or when blocked for good (a landing spot).

Both are checked against the static map with ``mission``'s exact distances (``RoomMap.clearance_margin``,
densely, every 2 cm along the move) and against the keep-outs of the tracked obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from companion.perception.governor import Keepout, segment_distance
from mission.roommap import RoomMap
from mission.safety import SafetyProfile

FloatArray = NDArray[np.float64]
Vec3 = tuple[float, float, float]
CHECK_STEP_M = 0.02
RETREAT_OFFSETS_DEG = (0.0, 30.0, -30.0, 60.0, -60.0, 90.0, -90.0, 120.0, -120.0)


def _segment(a: FloatArray, b: FloatArray) -> FloatArray:
    n = max(2, int(math.ceil(float(np.linalg.norm(b - a)) / CHECK_STEP_M)) + 1)
    return np.linspace(a, b, n)


def move_is_free(room_map: RoomMap, start_m: FloatArray, end_m: FloatArray, profile: SafetyProfile,
                 keepouts: Sequence[Keepout] = (), no_overfly: bool = False) -> bool:
    """The straight move keeps the map clearances (with ``no_overfly``, the no-overfly columns too: where it
    ends is then a start the planner accepts), and ends outside every keep-out it did not start in."""
    pts = _segment(np.asarray(start_m, float), np.asarray(end_m, float))
    if float(np.min(room_map.clearance_margin(pts, profile))) < 0.0:
        return False
    if no_overfly and float(np.min(room_map.planning_margin(pts[-1:], profile))) < 0.0:
        return False
    for k in keepouts:
        a, b = np.asarray(k.a_xy_m, float), np.asarray(k.b_xy_m, float)
        d = segment_distance(pts[:, :2], a, b)
        if d[-1] < min(k.radius_m, d[0]):  # we may leave a keep-out we are in, never go deeper
            return False
    return True


def retreat_setpoint(room_map: RoomMap, position_m: Vec3, person_xy_m: tuple[float, float],
                     person_velocity_xy_m_s: tuple[float, float], profile: SafetyProfile, distance_m: float,
                     keepouts: Sequence[Keepout] = (), moving_speed_m_s: float = 0.3) -> Vec3 | None:
    """A point ``distance_m`` (or half of it) away, never toward the person, free on the map.

    Preferred direction: off the walking person's line (perpendicular to the velocity, on the vehicle's
    side); for a standing person straight away from them. Then the preferred direction turned by
    30, 60, 90 and 120 degrees either way. Every direction is first tried for an end point outside the
    no-overfly columns (the replan that follows starts there), then for any free end point. None when no
    direction is free (cornered).
    """
    x = np.asarray(position_m, dtype=float)
    p = np.asarray(person_xy_m, dtype=float)
    v = np.asarray(person_velocity_xy_m_s, dtype=float)
    away = x[:2] - p
    away_norm = float(np.hypot(*away))
    away = away / away_norm if away_norm > 1e-6 else np.array([1.0, 0.0])
    speed = float(np.hypot(*v))
    if speed > moving_speed_m_s:
        perp = np.array([-v[1], v[0]]) / speed
        side = float(perp @ away)
        base = perp if side >= 0.0 else -perp
        if abs(side) < 0.2:  # right on the person's line: pick the perpendicular that also backs off
            base = perp if float(perp @ away) + 1e-9 >= 0.0 else -perp
    else:
        base = away
    theta0 = math.atan2(base[1], base[0])
    for no_overfly in (True, False):  # first where a plan may start (not over the dining table), then anywhere
        for scale in (1.0, 0.5):
            for off in RETREAT_OFFSETS_DEG:
                th = theta0 + math.radians(off)
                d = np.array([math.cos(th), math.sin(th)])
                if float(d @ (p - x[:2])) > 0.0:  # never toward the person
                    continue
                end = x.copy()
                end[:2] += distance_m * scale * d
                if move_is_free(room_map, x, end, profile, keepouts, no_overfly):
                    return (float(end[0]), float(end[1]), float(end[2]))
    return None


def landing_spot(room_map: RoomMap, position_m: Vec3, profile: SafetyProfile, keepouts: Sequence[Keepout] = (),
                 max_radius_m: float = 3.0) -> Vec3 | None:
    """The nearest floor point whose column is free (map clearance) and reachable in a straight move.

    Candidates lie on rings of 0.25 m steps around the vehicle (16 bearings each), nearest first.
    Returns ``(x, y, 0.0)`` or None when nothing within ``max_radius_m`` is free.
    """
    x = np.asarray(position_m, dtype=float)
    z_low = profile.floor_m
    column = np.linspace(z_low, max(x[2], z_low), 8)
    for ring in np.arange(0.0, max_radius_m + 1e-9, 0.25):
        n = 1 if ring == 0.0 else 16
        for k in range(n):
            th = 2.0 * math.pi * k / n
            xy = x[:2] + ring * np.array([math.cos(th), math.sin(th)])
            col = np.column_stack([np.full(len(column), xy[0]), np.full(len(column), xy[1]), column])
            if float(np.min(room_map.clearance_margin(col, profile))) < 0.0:
                continue
            above = np.array([xy[0], xy[1], x[2]])
            if ring > 0.0 and not move_is_free(room_map, x, above, profile, keepouts):
                continue
            if any(float(segment_distance(xy[None, :], np.asarray(k_.a_xy_m), np.asarray(k_.b_xy_m))[0])
                   < k_.radius_m for k_ in keepouts):
                continue
            return (float(xy[0]), float(xy[1]), 0.0)
    return None
