"""An independent reference for the shortest safe path on maps of full-height cylinders (bench and tests).

It shares nothing with the planner's search (no voxel grid, no A*, no spline, no broad phase): when every
obstacle is a vertical cylinder from the floor to the ceiling, the vehicle can only go around them, and the
shortest path keeping the clearance ``c`` is, seen from above, the shortest path in the room rectangle
(shrunk by ``c``) among disks of radius ``r + c``. That path is made of straight tangent segments and arcs of
the inflated circles; we build the tangent visibility graph (start, goal, every bitangent of two circles,
every tangent from start/goal to a circle, arcs between neighbouring tangent points on a circle) and run
Dijkstra on it. Height only adds ``dz``: any path's 3D length is at least ``sqrt(L_xy^2 + dz^2)``, and the path
whose height changes linearly with its horizontal arc length attains that bound (floor and ceiling are
planes, so it stays between them). The result is exact for the inflated disks; we inflate by a further
``extra_m`` (3 mm) so that the path passes :func:`mission.verify.verify_path` (checked here, points <= 1 cm
apart, exact distances) instead of touching the boundary.

``reference_path(room_map, start, goal)`` returns ``Reference(length_m, points_m, verified_margin_m)``;
it raises ValueError on maps with other obstacles (boxes, cylinders lower than the ceiling or lifted off
the floor), and returns None when no path exists.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from mission.geometry import Cylinder
from mission.roommap import RoomMap
from mission.safety import NORMAL, SafetyProfile
from mission.spline import resample_polyline
from mission.verify import verify_path

_EPS = 1e-7


@dataclass(frozen=True)
class Reference:
    length_m: float  # of the verified 3D polyline (points <= 1 cm apart)
    points_m: np.ndarray  # (N, 3)
    verified_margin_m: float  # smallest clearance margin verify_path measured (>= 0)


def _circles(room_map: RoomMap, clearance_m: float, extra_m: float) -> tuple[np.ndarray, np.ndarray]:
    centres, radii = [], []
    for i, o in enumerate(room_map.obstacles):
        if not isinstance(o, Cylinder) or o.base_m > 1e-9 or o.top_m < room_map.size_m[2] - 1e-9:
            raise ValueError(f"obstacles[{i}]: the reference needs full-height cylinders only")
        centres.append(o.center_xy_m)
        radii.append(o.radius_m + clearance_m + extra_m)
    return np.asarray(centres, dtype=float).reshape(-1, 2), np.asarray(radii, dtype=float)


def _segments_clear(p: np.ndarray, q: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """For segments p[i] -> q[i] (M, 2): True where no disk is entered (tangency allowed)."""
    d = q - p
    dd = np.maximum((d * d).sum(axis=1), 1e-18)
    rel = centres[None, :, :] - p[:, None, :]  # (M, C, 2)
    t = np.clip((rel * d[:, None, :]).sum(axis=2) / dd[:, None], 0.0, 1.0)
    closest = p[:, None, :] + t[..., None] * d[:, None, :]
    dist = np.linalg.norm(closest - centres[None], axis=2)
    return np.all(dist >= radii[None] - _EPS, axis=1)


def _inside(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.all((points >= lo - _EPS) & (points <= hi + _EPS), axis=-1)


def _tangent_points_from(p: np.ndarray, centres: np.ndarray, radii: np.ndarray) -> list[tuple[int, float]]:
    out = []
    for j, (c, r) in enumerate(zip(centres, radii, strict=True)):
        v = p - c
        d = float(np.hypot(*v))
        if d <= r:
            continue
        base, half = math.atan2(v[1], v[0]), math.acos(r / d)
        out += [(j, base + half), (j, base - half)]
    return out


def _bitangents(centres: np.ndarray, radii: np.ndarray) -> list[tuple[int, float, int, float]]:
    out = []
    n = len(radii)
    for a in range(n):
        for b in range(a + 1, n):
            u = centres[b] - centres[a]
            d = float(np.hypot(*u))
            if d < 1e-12:
                continue
            u = u / d
            for sign in (1.0, -1.0):  # outer (same side) and inner (crossing) tangents
                c = (radii[a] - sign * radii[b]) / d
                if c * c > 1.0:
                    continue
                h = math.sqrt(max(0.0, 1.0 - c * c))
                for k in (1.0, -1.0):
                    nx, ny = c * u[0] - k * h * u[1], c * u[1] + k * h * u[0]
                    ang = math.atan2(ny, nx)
                    out.append((a, ang, b, ang if sign > 0 else ang + math.pi))
    return out


def reference_path(room_map: RoomMap, start_m, goal_m, profile: SafetyProfile = NORMAL,  # type: ignore[no-untyped-def]
                   extra_m: float = 0.003, arc_step_m: float = 0.005) -> Reference | None:
    """The shortest verified path from start to goal (see the module docstring), or None if there is none."""
    centres, radii = _circles(room_map, profile.clearance_m, extra_m)
    s3, g3 = np.asarray(start_m, dtype=float), np.asarray(goal_m, dtype=float)
    s, g = s3[:2], g3[:2]
    size = np.asarray(room_map.size_m, dtype=float)
    lo, hi = np.full(2, profile.clearance_m + extra_m), size[:2] - profile.clearance_m - extra_m

    def point(node: tuple[int, float]) -> np.ndarray:
        j, ang = node
        return centres[j] + radii[j] * np.array([math.cos(ang), math.sin(ang)])

    # candidate straight edges: (node_a, node_b), node = ("S"|"G") or (circle, angle)
    raw: list[tuple[object, object]] = [("S", "G")]
    for key, p in (("S", s), ("G", g)):
        raw += [(key, t) for t in _tangent_points_from(p, centres, radii)]
    raw += [((a, aa), (b, bb)) for a, aa, b, bb in _bitangents(centres, radii)]
    pts = {"S": s, "G": g}

    def xy(node: object) -> np.ndarray:
        return pts[node] if isinstance(node, str) else point(node)  # type: ignore[arg-type, index]

    p = np.array([xy(a) for a, _ in raw])
    q = np.array([xy(b) for _, b in raw])
    ok = _segments_clear(p, q, centres, radii) & _inside(p, lo, hi) & _inside(q, lo, hi)
    nodes: dict[object, int] = {}
    edges: dict[int, list[tuple[int, float]]] = {}

    def node_id(node: object) -> int:
        if isinstance(node, tuple):
            node = (node[0], round(math.remainder(node[1], 2 * math.pi), 12))
        if node not in nodes:
            nodes[node] = len(nodes)
        return nodes[node]

    def link(a: int, b: int, w: float) -> None:
        edges.setdefault(a, []).append((b, w))
        edges.setdefault(b, []).append((a, w))

    for (a, b), good, pa, qb in zip(raw, ok, p, q, strict=True):
        if good:
            link(node_id(a), node_id(b), float(np.hypot(*(qb - pa))))
    # arcs between angularly neighbouring tangent points of each circle
    by_circle: dict[int, list[tuple[float, int]]] = {}
    for node, idx in nodes.items():
        if isinstance(node, tuple):
            by_circle.setdefault(node[0], []).append((node[1] % (2 * math.pi), idx))
    arcs: dict[tuple[int, int], tuple[int, float, float]] = {}
    for j, items in by_circle.items():
        items.sort()
        for k in range(len(items) if len(items) > 1 else 0):
            a0, ia = items[k]
            a1, ib = items[(k + 1) % len(items)]
            span = (a1 - a0) % (2 * math.pi)
            count = max(int(math.ceil(radii[j] * span / 0.02)), 2)
            ang = a0 + np.linspace(0.0, span, count + 1)
            arc = centres[j] + radii[j] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
            others = np.delete(np.arange(len(radii)), j)
            dist = np.linalg.norm(arc[:, None, :] - centres[others][None], axis=2)
            if np.all(dist >= radii[others][None] - _EPS) and np.all(_inside(arc, lo, hi)):
                link(ia, ib, float(radii[j] * span))
                arcs[(ia, ib)] = (j, a0, span)
                arcs[(ib, ia)] = (j, a0 + span, -span)
    start_id, goal_id = nodes.get("S"), nodes.get("G")
    if start_id is None or goal_id is None:
        return None
    dist_to = {start_id: 0.0}
    parent: dict[int, int] = {}
    heap = [(0.0, start_id)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == goal_id:
            break
        if d > dist_to.get(u, math.inf):
            continue
        for v, w in edges.get(u, []):
            nd = d + w
            if nd < dist_to.get(v, math.inf) - 1e-12:
                dist_to[v] = nd
                parent[v] = u
                heapq.heappush(heap, (nd, v))
    if goal_id not in dist_to:
        return None
    chain = [goal_id]
    while chain[-1] != start_id:
        chain.append(parent[chain[-1]])
    chain.reverse()
    inverse = {idx: node for node, idx in nodes.items()}
    poly = [xy(inverse[chain[0]])]
    for a, b in zip(chain, chain[1:], strict=False):
        if (a, b) in arcs and isinstance(inverse[a], tuple) and isinstance(inverse[b], tuple) \
                and inverse[a][0] == inverse[b][0]:  # type: ignore[index]
            j, a0, span = arcs[(a, b)]
            count = max(int(math.ceil(radii[j] * abs(span) / arc_step_m)), 1)
            ang = a0 + np.linspace(0.0, span, count + 1)[1:]
            poly += list(centres[j] + radii[j] * np.stack([np.cos(ang), np.sin(ang)], axis=1))
        else:
            poly.append(xy(inverse[b]))
    flat = np.asarray(poly)
    run = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(flat, axis=0), axis=1))])
    z = s3[2] + (g3[2] - s3[2]) * run / max(run[-1], 1e-12)
    points = resample_polyline(np.column_stack([flat, z]), 0.009)
    check = verify_path(room_map, points, profile)
    if not check.ok:
        raise AssertionError(f"reference path failed the dense check: {check.describe()}")
    return Reference(check.length_m, points, check.min_margin_m)
