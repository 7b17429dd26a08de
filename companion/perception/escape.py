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
RETREAT_SCALES = (1.0, 0.75, 0.5)
RETREAT_TIE_M = 0.05  # retreat candidates this close in distance from the person's path count as equal


def move_is_free(room_map: RoomMap, start_m: FloatArray, end_m: FloatArray, profile: SafetyProfile,
                 keepouts: Sequence[Keepout] = (), no_overfly: bool = False) -> bool:
    """The straight move keeps the map clearances (with ``no_overfly``, the no-overfly columns too: where it
    ends is then a start the planner accepts), and ends outside every keep-out it did not start in."""
    end = np.asarray(end_m, dtype=float)
    if not _moves_free(room_map, np.asarray(start_m, dtype=float), end[None, :], profile, keepouts)[0]:
        return False
    return not no_overfly or float(room_map.planning_margin(end[None, :], profile)[0]) >= 0.0


def braking_point(position_m: FloatArray, velocity_m_s: Vec3, brake_accel_m_s2: float) -> FloatArray:
    """Where a vehicle moving at ``velocity_m_s`` (horizontal part) stops when it brakes at
    ``brake_accel_m_s2``: ``position + v |v| / (2 a)`` (m, room frame)."""
    v = np.array([velocity_m_s[0], velocity_m_s[1], 0.0])
    return np.asarray(position_m, dtype=float) + v * (float(np.hypot(v[0], v[1])) / (2.0 * brake_accel_m_s2))


def retreat_setpoint(room_map: RoomMap, position_m: Vec3, person_xy_m: tuple[float, float],
                     person_velocity_xy_m_s: tuple[float, float], profile: SafetyProfile, distance_m: float,
                     keepouts: Sequence[Keepout] = (), moving_speed_m_s: float = 0.3,
                     velocity_m_s: Vec3 = (0.0, 0.0, 0.0), brake_accel_m_s2: float = 1.0,
                     horizon_s: float = 2.0, keep_side_of_xy_m: tuple[float, float] | None = None) -> Vec3 | None:
    """A point ``distance_m`` (or three quarters or half of it) away, never toward the person, free on the map.

    Candidates: the preferred direction, off the walking person's line (perpendicular to the velocity, on
    the vehicle's side), for a standing person straight away from them; then that direction turned by 30,
    60, 90 and 120 degrees either way; each at the full, three-quarter and half distance. Of the free ones
    the one farthest from the person's path over ``2 horizon_s`` (a standing person: from the person) wins;
    within ``RETREAT_TIE_M`` of each other, the earlier in that order. (Measured: taking the first free
    candidate, full distance before half, the vehicle backed away south-east, ahead of someone walking
    south, four times in a row into the corner, where they came within 0.27 m; half a metre straight off
    their line was free.) Every direction is first tried for an end point outside the
    no-overfly columns (the replan that follows starts there), then for any free end point. None when no
    direction is free (cornered). A vehicle still moving (``velocity_m_s``, braking at ``brake_accel_m_s2``)
    does not turn on the spot: it carries on to its braking point (:func:`braking_point`) and then follows
    the move shifted by that overshoot, so the braking and the shifted move must keep the map clearances
    too (measured: backing away at 0.8 m/s past the bedroom door, the straight move kept 0.39 m from the
    jamb; the vehicle, carried 0.2 m on by its speed, flew parallel to it and touched the jamb).

    Off a walker's line, the side is the one of ``keep_side_of_xy_m`` (the retreat already being flown, see
    :class:`~companion.perception.reaction.ReactionState`) or else the one the vehicle stops on (its braking
    point): never the side of the vehicle's own position alone. (Measured: someone walked at 1.4 m/s straight
    at a vehicle that straddled their line; their tracked position jittered 0.1 m either side of it, ten
    retreats in 1.3 s alternated east and west, the vehicle stood still and they walked into it.)
    """
    x = np.asarray(position_m, dtype=float)
    p = np.asarray(person_xy_m, dtype=float)
    v = np.asarray(person_velocity_xy_m_s, dtype=float)
    away = x[:2] - p
    away_norm = float(np.hypot(*away))
    away = away / away_norm if away_norm > 1e-6 else np.array([1.0, 0.0])
    speed = float(np.hypot(*v))
    stop = braking_point(x, velocity_m_s, brake_accel_m_s2)
    if speed > moving_speed_m_s:
        perp = np.array([-v[1], v[0]]) / speed
        side_of = stop[:2] if keep_side_of_xy_m is None else np.asarray(keep_side_of_xy_m, dtype=float)
        base = perp if float(perp @ (side_of - p)) >= 0.0 else -perp
    else:
        base = away
    theta0 = math.atan2(base[1], base[0])
    carried = float(np.linalg.norm(stop - x)) > 0.01
    # every candidate (direction, then distance, in order), never toward the person
    ends = []
    for off in RETREAT_OFFSETS_DEG:
        th = theta0 + math.radians(off)
        d = np.array([math.cos(th), math.sin(th)])
        if float(d @ (p - x[:2])) > 0.0:
            continue
        for scale in RETREAT_SCALES:
            end = x.copy()
            end[:2] += distance_m * scale * d
            ends.append(end)
    if not ends:
        return None
    end_pts = np.asarray(ends)
    free = _moves_free(room_map, x, end_pts, profile, keepouts)
    if carried:  # braking to its stopping point, then the move shifted by the overshoot
        free &= _moves_free(room_map, x, stop[None, :], profile)[0]
        free &= _moves_free(room_map, stop, end_pts + (stop - x), profile)
    startable = room_map.planning_margin(end_pts, profile) >= 0.0
    # the person's path over twice the horizon: a walker's whole pass by the vehicle
    swept_end = p + (v * 2.0 * horizon_s if speed > moving_speed_m_s else 0.0)
    gaps = segment_distance(end_pts[:, :2], p, swept_end)
    for usable in (free & startable, free):  # first where a plan may start (not over the dining table), then anywhere
        best: tuple[float, int] | None = None
        for i in np.flatnonzero(usable):
            if best is None or gaps[i] > best[0] + RETREAT_TIE_M:
                best = (float(gaps[i]), int(i))
        if best is not None:
            end = end_pts[best[1]]
            return (float(end[0]), float(end[1]), float(end[2]))
    return None


def _moves_free(room_map: RoomMap, start_m: FloatArray, ends_m: FloatArray, profile: SafetyProfile,
                keepouts: Sequence[Keepout] = ()) -> NDArray[np.bool_]:
    """:func:`move_is_free` (without the no-overfly end check) for many straight moves at once, from
    ``start_m`` to each row of ``ends_m``: one map query for all of them (a retreat decision tries up to 27
    moves, and one query each cost 20 ms a decision)."""
    ends = np.asarray(ends_m, dtype=float)
    begins = np.broadcast_to(np.asarray(start_m, dtype=float), ends.shape)
    n = max(2, int(math.ceil(float(np.max(np.linalg.norm(ends - begins, axis=1))) / CHECK_STEP_M)) + 1)
    f = np.linspace(0.0, 1.0, n)
    pts = begins[:, None, :] + f[None, :, None] * (ends - begins)[:, None, :]  # (moves, n, 3)
    ok = np.min(room_map.clearance_margin(pts.reshape(-1, 3), profile).reshape(len(ends), n), axis=1) >= 0.0
    for k in keepouts:
        a, b = np.asarray(k.a_xy_m, float), np.asarray(k.b_xy_m, float)
        d = segment_distance(pts[:, :, :2].reshape(-1, 2), a, b).reshape(len(ends), n)
        ok &= ~(d[:, -1] < np.minimum(k.radius_m, d[:, 0]))  # we may leave a keep-out we are in, never go deeper
    return ok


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
