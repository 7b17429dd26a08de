"""The independent dense check: every point of a path, at most 1 cm apart, keeps the clearances.

It uses the map's exact signed distances to every obstacle, every no-overfly column (the piece's footprint
up to the ceiling) and every keep-out zone (its exact prism) (no broad phase, no cost-function shortcuts),
so a bug in the optimised cost cannot make an unsafe path look feasible. :func:`verify_speed` checks a timed
trajectory against the slow zones and, for a profile that trades margin for speed, against the speed its
clearance allows (docs/maps.md, "Night").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import FloatArray, room_interior_distance
from .roommap import RoomMap
from .safety import NORMAL, SafetyProfile
from .spline import SplineBatch
from .trajectory import Trajectory

DENSE_SPACING_M = 0.01
NEAR_M = 3.0  # distances beyond this are reported as this (they break no clearance rule)


@dataclass(frozen=True)
class VerifyResult:
    ok: bool
    length_m: float
    min_margin_m: float  # smallest margin beyond the required clearances (negative: violated)
    min_clearance_m: float  # smallest true distance from the vehicle centre to an obstacle, wall or ceiling
    worst_point_m: tuple[float, float, float]
    max_spacing_m: float
    points_checked: int
    worst_what: str = ""  # what is nearest at the worst point: an obstacle's name, "wall", "ceiling", ...

    def describe(self) -> str:
        if self.ok:
            return f"clear by {self.min_margin_m:.3f} m"
        if self.max_spacing_m > DENSE_SPACING_M + 1e-9:
            return f"points {self.max_spacing_m:.3f} m apart, more than {DENSE_SPACING_M} m"
        x, y, z = self.worst_point_m
        near = f" near {self.worst_what}" if self.worst_what else ""
        return f"clearance broken by {-self.min_margin_m:.3f} m at ({x:.2f}, {y:.2f}, {z:.2f}){near}"


def dense_spline_points(start_m: FloatArray, waypoints_m: FloatArray, goal_m: FloatArray,
                        spacing_m: float = DENSE_SPACING_M) -> FloatArray:
    """The spline through start, waypoints (K, 3) and goal, sampled so that points are <= spacing apart."""
    knots = np.concatenate([np.asarray(start_m, float)[None], np.asarray(waypoints_m, float).reshape(-1, 3),
                            np.asarray(goal_m, float)[None]])
    spline = SplineBatch.through(knots)
    step = 0.5 * spacing_m
    for _ in range(6):
        parts = []
        for i, h in enumerate(spline.h[0]):
            count = max(int(np.ceil(h / step)), 1)
            u = np.arange(count + (i == len(spline.h[0]) - 1)) / count
            sub = SplineBatch(spline.y[:, i:i + 2], spline.h[:, i:i + 1], spline.m[:, i:i + 2])
            parts.append(sub.sample_segments(u)[0][0, 0])
        points = np.concatenate(parts)
        if np.max(np.linalg.norm(np.diff(points, axis=0), axis=1), initial=0.0) <= spacing_m:
            return points
        step *= 0.5
    return points


def verify_path(room_map: RoomMap, points_m: FloatArray, profile: SafetyProfile = NORMAL,
                chunk: int = 256) -> VerifyResult:
    """Check a path given as points (N, 3) that should be at most 1 cm apart.

    Distances are exact, to every obstacle (no broad-phase grid, no cost-function shortcuts); only obstacles
    farther than ``NEAR_M`` from a whole 256-point stretch are skipped, so margins and clearances above
    ``NEAR_M`` are reported as ``NEAR_M``.
    """
    pts = np.asarray(points_m, dtype=float)
    spacing = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    max_spacing = float(spacing.max(initial=0.0))
    margins = np.empty(len(pts))
    clear = np.empty(len(pts))
    size = np.asarray(room_map.size_m, dtype=float)
    arrays = room_map.planning_arrays
    zones = room_map.keep_out_zones
    c = profile.clearance_m
    for i in range(0, len(pts), chunk):
        block = pts[i:i + chunk]
        faces = room_interior_distance(block, size)
        sides = faces[:, [0, 1, 2, 3, 5]].min(axis=-1)  # walls and ceiling (the floor has its own rule)
        walls = np.minimum(sides - c, faces[:, 4] - profile.floor_m)
        # exact distances to every obstacle that can come within NEAR_M of this stretch of path (footprint
        # circle against the stretch's bounding box); the others are farther than that from every point
        lo, hi = block[:, :2].min(axis=0), block[:, :2].max(axis=0)
        gap = np.hypot(np.maximum(np.maximum(lo[0] - arrays.cx, arrays.cx - hi[0]), 0.0),
                       np.maximum(np.maximum(lo[1] - arrays.cy, arrays.cy - hi[1]), 0.0)) - arrays.reach
        near = np.flatnonzero(gap <= NEAR_M)
        if len(near):
            obstacle = arrays.take(near).sdf(block).min(axis=-1)
        else:
            obstacle = np.full(len(block), np.inf)
        for zone in zones:
            obstacle = np.minimum(obstacle, zone.sdf(block))
        obstacle = np.minimum(obstacle, NEAR_M)  # the exact value wherever it matters (below NEAR_M)
        margins[i:i + chunk] = np.minimum(walls, obstacle - c)
        clear[i:i + chunk] = np.minimum(sides, obstacle)
    worst = int(np.argmin(margins))
    ok = bool(margins[worst] >= 0.0 and max_spacing <= DENSE_SPACING_M + 1e-9 and np.all(np.isfinite(pts)))
    return VerifyResult(ok, float(spacing.sum()), float(margins[worst]), float(clear.min()),
                        tuple(float(c) for c in pts[worst]), max_spacing, len(pts),  # type: ignore[arg-type]
                        "" if ok else nearest_thing(room_map, pts[worst], profile))


def nearest_thing(room_map: RoomMap, point_m: FloatArray, profile: SafetyProfile = NORMAL) -> str:
    """What breaks the clearance rules most at ``point_m``: an obstacle's (or zone's) name, "a wall",
    "the ceiling" or "the floor"."""
    p = np.asarray(point_m, dtype=float)
    faces = room_interior_distance(p, np.asarray(room_map.size_m, dtype=float))
    c = profile.clearance_m
    candidates = [(float(faces[[0, 1, 2, 3]].min()) - c, "a wall of the room"), (float(faces[5]) - c, "the ceiling"),
                  (float(faces[4]) - profile.floor_m, "the floor")]
    if len(room_map.planning_arrays):
        d = room_map.planning_arrays.sdf(p)
        i = int(np.argmin(d))
        candidates.append((float(d[i]) - c, room_map.planning_name(i)))
    for zone in room_map.keep_out_zones:
        candidates.append((float(zone.sdf(p)) - c, f"keep-out zone {zone.label}"))
    return min(candidates)[1]


@dataclass(frozen=True)
class SpeedCheck:
    ok: bool
    worst_excess_m_s: float  # largest speed above what is allowed (<= 0 when ok)
    worst_point_m: tuple[float, float, float]
    allowed_m_s: float  # what was allowed there

    def describe(self) -> str:
        x, y, z = self.worst_point_m
        return (f"{self.worst_excess_m_s:.3f} m/s too fast at ({x:.2f}, {y:.2f}, {z:.2f}), where "
                f"{self.allowed_m_s:.2f} m/s is allowed")


def allowed_speed_m_s(room_map: RoomMap, points_m: FloatArray, profile: SafetyProfile,
                      trade: SafetyProfile | None = None) -> FloatArray:
    """The speed allowed at points (N, 3): the profile's limit, the slow zones' caps and, when ``trade``
    (a profile that trades margin for speed) is given, what the clearance there allows
    (``SafetyProfile.speed_for_clearance``)."""
    pts = np.asarray(points_m, dtype=float)
    allowed = np.minimum(profile.v_max_m_s, room_map.speed_limit_m_s(pts))
    if trade is not None and trade.trades_margin:
        allowed = np.minimum(allowed, trade.speed_for_clearance(room_map.surface_distance(pts)))
    return allowed


def verify_speed(room_map: RoomMap, trajectory: Trajectory, profile: SafetyProfile,
                 trade: SafetyProfile | None = None, tolerance_m_s: float = 1e-6) -> SpeedCheck:
    """Check every table point of ``trajectory`` (about 1 cm apart) against :func:`allowed_speed_m_s`."""
    allowed = allowed_speed_m_s(room_map, trajectory.position_m, profile, trade)
    excess = trajectory.speed_m_s - allowed
    i = int(np.argmax(excess))
    return SpeedCheck(bool(excess[i] <= tolerance_m_s), float(excess[i]),
                      tuple(float(c) for c in trajectory.position_m[i]), float(allowed[i]))  # type: ignore[arg-type]
