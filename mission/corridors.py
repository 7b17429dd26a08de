"""Corridors: alternative free-space routes, tightened into elastic bands and turned into spline waypoints.

The voxel route of :mod:`mission.graph` is the grid's shortest, which is not always the shortest corridor
(homotopy class) once the grid's 26-neighbour metric is replaced by true lengths. So :func:`find_corridors`
asks the route search for a few routes through different corridors (each next search pays more for the
voxels near the previous routes) and ranks their string-pulled polylines by length.

:func:`tighten` turns a route into an elastic band (points 0.1 m apart pulled towards their neighbours'
midpoint and pushed out to a clearance margin, never closer to the obstacles than they were);
:func:`band_waypoints` places K spline waypoints along it; :func:`spline_on_band` searches for the K (and,
if needed, a band held farther from the obstacles) whose spline passes the dense check: the
"route-smoothed" candidate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .broadphase import ClearanceField
from .geometry import FloatArray
from .graph import field_margins, free_routes, push_free, shortcut
from .roommap import RoomMap
from .safety import SafetyProfile
from .spline import polyline_length, resample_polyline
from .verify import VerifyResult, dense_spline_points, verify_path


@dataclass(frozen=True)
class Corridor:
    """One free-space route: its string-pulled polyline (N, 3) and length, metres."""

    index: int  # order in which the route search found it (0: the grid's shortest route)
    route_m: FloatArray
    length_m: float


def tighten(field: ClearanceField, route_m: FloatArray, target_m: float, spacing_m: float = 0.1,
            iterations: int = 40) -> FloatArray:
    """An elastic band along ``route_m`` (N, 3): inner points ``spacing_m`` apart, each iteration moved
    halfway towards their neighbours' midpoint (across the band only, so the spacing stays), then up the
    clearance gradient towards margin ``target_m``; a
    move is kept only where it leaves the point's margin at least ``min(target_m, its margin before)``, so
    the band is never less clear than the route. Then string-pulled at margin ``target_m - 0.01``."""
    pts = resample_polyline(route_m, spacing_m)
    if len(pts) < 3:
        return np.asarray(route_m, dtype=float)
    margin = field_margins(field, pts)
    for _ in range(iterations):
        move = 0.5 * (pts[:-2] + pts[2:]) - pts[1:-1]
        along = pts[2:] - pts[:-2]
        along /= np.maximum(np.linalg.norm(along, axis=1, keepdims=True), 1e-9)
        move -= np.sum(move * along, axis=1, keepdims=True) * along  # across the band only: spacing stays
        inner = pts[1:-1] + 0.5 * move
        pts, margin = _accept(field, pts, margin, inner, target_m)
        pts, margin = _accept(field, pts, margin, push_free(field, pts[1:-1], target_m, iterations=2), target_m)
    return shortcut(field, pts, target_m - 0.01)


def _accept(field: ClearanceField, pts: FloatArray, margin: FloatArray, inner: FloatArray, target_m: float,
            ) -> tuple[FloatArray, FloatArray]:
    new = field_margins(field, inner)
    ok = new >= np.minimum(target_m, margin[1:-1])
    out, m = pts.copy(), margin.copy()
    out[1:-1][ok] = inner[ok]
    m[1:-1][ok] = new[ok]
    return out, m


def find_corridors(field: ClearanceField, start_m: FloatArray, goal_m: FloatArray, count: int,
                   margin_m: float) -> list[Corridor]:
    """Up to ``count`` routes through (mostly) different corridors, shortest first; a route within 2 % of
    the length of an earlier one and everywhere within 0.25 m of it is dropped."""
    out: list[Corridor] = []
    for i, route in enumerate(free_routes(field, start_m, goal_m, count, margin_m=margin_m)):
        length = float(polyline_length(route))
        if any(_same_corridor(route, length, c) for c in out):
            continue
        out.append(Corridor(i, route, length))
    return sorted(out, key=lambda c: c.length_m)


def _same_corridor(route: FloatArray, length: float, other: Corridor) -> bool:
    if abs(length - other.length_m) > 0.02 * other.length_m:
        return False
    a = resample_polyline(route, 0.1)
    b = resample_polyline(other.route_m, 0.1)
    gap = np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2), axis=1)
    return bool(np.max(gap) < 0.25)


def band_waypoints(band_m: FloatArray, k: int) -> FloatArray:
    """K waypoints (K, 3) evenly spaced by arc length along a band (ends excluded)."""
    dense = resample_polyline(band_m, 0.01)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    at = np.searchsorted(s, np.linspace(0.0, s[-1], k + 2)[1:-1]).clip(0, len(dense) - 1)
    return dense[at]


def spline_on_band(room_map: RoomMap, field: ClearanceField, corridor: Corridor, start_m: FloatArray,
                   goal_m: FloatArray, profile: SafetyProfile, band_margin_m: float,
                   ) -> tuple[FloatArray, FloatArray, VerifyResult] | None:
    """Waypoints (K, 3), dense points and check of the first spline along the corridor that verifies.

    Tries waypoints about 0.6, 0.4, 0.25 and 0.15 m apart along the band, then the same along bands held
    0.05 and 0.1 m farther from the obstacles; None if none of them verifies.
    """
    for extra in (0.0, 0.05, 0.1):
        band = tighten(field, corridor.route_m, band_margin_m + extra)
        length = float(polyline_length(band))
        for spacing in (0.6, 0.4, 0.25, 0.15):
            k = max(int(np.ceil(length / spacing)) - 1, 1)
            wp = band_waypoints(band, k)
            points = dense_spline_points(start_m, wp, goal_m)
            check = verify_path(room_map, points, profile)
            if check.ok:
                return wp, points, check
    return None
