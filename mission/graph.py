"""A graph search through the free space, used to seed the harmony memory (not to replace WCA-HS).

Homes have walls and doors: five waypoints drawn uniformly in the room almost never thread a 0.9 m door
with 0.35 m clearance on each side. So before WCA-HS runs, an A* search over a voxel grid finds a route
through the free space, string pulling shortens it, and :func:`seed_waypoints` places K waypoints along it
such that the spline through them is feasible. Those seeds (and jittered copies) go into the harmony
memory; WCA-HS then optimises as usual.

The grid is relaxed: a voxel counts as free if its centre is within half a voxel diagonal of the allowed
space, so no passage narrower than the grid is lost; routes through gaps that turn out too narrow are
repaired by closing their voxels and searching again (if that fails, a strict grid, free voxel centres
keeping the clearance, is searched). Points on
the route are then pushed back into the allowed space along the clearance gradient, and legs that dip
below the margin are split (:func:`mend`), so everything handed on is free.

:func:`free_routes` finds several routes through different corridors (homotopy classes) for
:mod:`mission.corridors`.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ._kernels import margins as _margins_kernel
from ._kernels import point_margin
from .broadphase import ClearanceField
from .geometry import FloatArray

MAX_REPAIRS = 24
_NEIGHBOURS = np.array([(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                        if (dx, dy, dz) != (0, 0, 0)], dtype=np.int64)


def field_margins(field: ClearanceField, points: FloatArray) -> FloatArray:
    """Clearance margins of points (..., 3) through the compiled broad phase."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
    t = field.table
    out = _margins_kernel(pts, field.cells, field.shape[0], field.shape[1], field.cell_m, t.kind, t.cx, t.cy,
                          t.cos_yaw, t.sin_yaw, t.hx, t.hy, t.base, t.top, float(field.size_m[0]),
                          float(field.size_m[1]), float(field.size_m[2]), field.clearance_m, field.floor_m,
                          field.influence_m)
    return out.reshape(np.asarray(points).shape[:-1])


@dataclass(frozen=True)
class VoxelGrid:
    origin_m: FloatArray  # centre of voxel (0, 0, 0)
    step_m: float
    free: np.ndarray  # (nx, ny, nz) int8: 1 free, 0 blocked, -1 not classified yet

    def index_of(self, p: FloatArray) -> tuple[int, int, int]:
        i = np.rint((np.asarray(p) - self.origin_m) / self.step_m).astype(int)
        i = np.clip(i, 0, np.array(self.free.shape) - 1)
        return int(i[0]), int(i[1]), int(i[2])

    def centre(self, idx: np.ndarray) -> FloatArray:
        return self.origin_m + np.asarray(idx, dtype=float) * self.step_m


def _relaxed_threshold(step_m: float) -> float:
    return -0.5 * math.sqrt(3.0) * step_m


def _grid_frame(field: ClearanceField, step_m: float) -> tuple[FloatArray, np.ndarray]:
    size = field.size_m
    lo = np.array([field.clearance_m, field.clearance_m, field.floor_m])
    hi = size - field.clearance_m
    counts = np.maximum(np.floor((hi - lo) / step_m).astype(int) + 1, 1)
    origin = lo + 0.5 * ((hi - lo) - (counts - 1) * step_m)
    return origin, counts


@njit(cache=True, nogil=True)  # a replan in flight must not hold the mission thread
def _astar(free, penalty, h_weight, start, goal, neighbours, origin, step, threshold, cells, cnx, cny, cell_m, kind,
           ocx, ocy, cyaw, syaw, hx, hy, base, top, size_x, size_y, size_z, clearance, floor,
           influence):  # pragma: no cover
    """A* over the voxel grid. ``free`` is int8: 1 free, 0 blocked, -1 not yet known; unknown voxels are
    classified when the search first reaches them (margin of the centre >= ``threshold``), so only the
    explored part of a large floor is ever evaluated. A step into voxel ``v`` costs its length times
    ``1 + penalty[v]`` (``penalty`` flat, >= 0, so the straight-line heuristic stays admissible); the
    heuristic is multiplied by ``h_weight`` (1: exact A*; above 1: weighted A*, faster, at most that factor
    longer)."""
    nx, ny, nz = free.shape
    n = nx * ny * nz
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    s = (start[0] * ny + start[1]) * nz + start[2]
    t = (goal[0] * ny + goal[1]) * nz + goal[2]
    g[s] = 0.0
    steps = np.empty(neighbours.shape[0])
    for k in range(neighbours.shape[0]):
        steps[k] = math.sqrt(float(neighbours[k, 0] ** 2 + neighbours[k, 1] ** 2 + neighbours[k, 2] ** 2))
    gx, gy, gz = goal[0], goal[1], goal[2]
    heap = [(h_weight * math.sqrt(float((start[0] - gx) ** 2 + (start[1] - gy) ** 2 + (start[2] - gz) ** 2)), s)]
    while len(heap) > 0:
        f, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == t:
            break
        closed[cur] = True
        cz = cur % nz
        cy = (cur // nz) % ny
        cx = cur // (ny * nz)
        for k in range(neighbours.shape[0]):
            x = cx + neighbours[k, 0]
            y = cy + neighbours[k, 1]
            z = cz + neighbours[k, 2]
            if x < 0 or y < 0 or z < 0 or x >= nx or y >= ny or z >= nz:
                continue
            if free[x, y, z] < 0:
                m = point_margin(origin[0] + x * step, origin[1] + y * step, origin[2] + z * step, cells, cnx,
                                 cny, cell_m, kind, ocx, ocy, cyaw, syaw, hx, hy, base, top, size_x, size_y, size_z,
                                 clearance, floor, influence)
                free[x, y, z] = 1 if m >= threshold else 0
            if free[x, y, z] == 0:
                continue
            nb = (x * ny + y) * nz + z
            if closed[nb]:
                continue
            cand = g[cur] + steps[k] * (1.0 + penalty[nb])
            if cand < g[nb]:
                g[nb] = cand
                parent[nb] = cur
                h = h_weight * math.sqrt(float((x - gx) ** 2 + (y - gy) ** 2 + (z - gz) ** 2))
                heapq.heappush(heap, (cand + h, nb))
    if parent[t] == -1 and s != t:
        return np.empty((0, 3), dtype=np.int64)
    path = []
    cur = t
    while cur != -1:
        path.append(cur)
        cur = parent[cur]
    out = np.empty((len(path), 3), dtype=np.int64)
    for i in range(len(path)):
        c = path[len(path) - 1 - i]
        out[i, 0] = c // (ny * nz)
        out[i, 1] = (c // nz) % ny
        out[i, 2] = c % nz
    return out


def push_free(field: ClearanceField, points: FloatArray, target_m: float, iterations: int = 30) -> FloatArray:
    """Move points (N, 3) up the clearance gradient until their margin reaches ``target_m``.

    A step is taken only where it raises the point's margin; elsewhere the point stays and its step is
    halved (in a pinch between two obstacles the gradient flips sides, and a full step would jump across
    a narrow free band), so no point ever ends less clear than it started."""
    pts = np.array(points, dtype=float)
    eps = 1e-3
    offsets = np.concatenate([np.eye(3), -np.eye(3)]) * eps
    m = field_margins(field, pts)
    scale = np.ones(len(pts))
    for _ in range(iterations):
        low = np.flatnonzero((m < target_m) & (scale > 0.01))
        if len(low) == 0:
            break
        probe = field_margins(field, pts[low][:, None, :] + offsets[None])
        grad = (probe[:, :3] - probe[:, 3:]) / (2 * eps)
        norm = np.linalg.norm(grad, axis=1, keepdims=True)
        grad = np.where(norm > 1e-9, grad / np.maximum(norm, 1e-9), 0.0)
        trial = pts[low] + grad * (np.clip(target_m - m[low], 0.005, 0.05) * scale[low])[:, None]
        new = field_margins(field, trial)
        better = new > m[low]
        pts[low[better]] = trial[better]
        m[low[better]] = new[better]
        scale[low[~better]] *= 0.5
    return pts


def segment_free(field: ClearanceField, a: FloatArray, b: FloatArray, min_margin_m: float,
                 spacing_m: float = 0.02) -> bool:
    n = max(int(math.ceil(float(np.linalg.norm(b - a)) / spacing_m)), 1)
    t = np.linspace(0.0, 1.0, n + 1)[:, None]
    return bool(np.all(field_margins(field, a + t * (b - a)) >= min_margin_m))


def shortcut(field: ClearanceField, points: FloatArray, min_margin_m: float) -> FloatArray:
    """Greedy string pulling: keep a vertex only where the straight segment past it is not free."""
    out = [points[0]]
    i = 0
    n = len(points)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not segment_free(field, points[i], points[j], min_margin_m):
            j = (i + j) // 2 if j - i > 8 else j - 1
        out.append(points[j])
        i = j
    return mend(field, np.array(out), min_margin_m)


def mend(field: ClearanceField, points: FloatArray, min_margin_m: float, rounds: int = 5,
         spacing_m: float = 0.02) -> FloatArray:
    """Split every leg of a polyline (N, 3) whose samples (``spacing_m`` apart) dip below ``min_margin_m``
    at its midpoint, pushed out to ``min_margin_m + 0.01``; up to ``rounds`` times. Legs between two
    points pushed apart (the two sides of a gap) are the ones string pulling keeps unchecked."""
    pts = np.asarray(points, dtype=float)
    for _ in range(rounds):
        _, owner, ok = _leg_samples(field, pts, spacing_m, min_margin_m)
        bad = np.unique(owner[~ok])
        if len(bad) == 0:
            break
        mids = push_free(field, 0.5 * (pts[bad] + pts[bad + 1]), min_margin_m + 0.01)
        pts = np.insert(pts, bad + 1, mids, axis=0)
    return pts


def _search(field: ClearanceField, grid: VoxelGrid, s: np.ndarray, g: np.ndarray, penalty: np.ndarray,
            h_weight: float, threshold_m: float) -> np.ndarray:
    t = field.table
    return _astar(grid.free, penalty, h_weight, s, g, _NEIGHBOURS, grid.origin_m, grid.step_m, threshold_m,
                  field.cells, field.shape[0], field.shape[1], field.cell_m, t.kind, t.cx, t.cy, t.cos_yaw,
                  t.sin_yaw, t.hx, t.hy, t.base, t.top, float(field.size_m[0]), float(field.size_m[1]),
                  float(field.size_m[2]), field.clearance_m, field.floor_m, field.influence_m)


def _pushed(field: ClearanceField, grid: VoxelGrid, cells: np.ndarray, start_m: FloatArray, goal_m: FloatArray,
            margin_m: float) -> tuple[FloatArray, np.ndarray]:
    """The voxel route's points pushed into the allowed space, and which inner cells could not be."""
    pts = grid.centre(cells)
    pts[0] = start_m
    pts[-1] = goal_m
    inner = push_free(field, pts[1:-1], margin_m + 0.02) if len(pts) > 2 else pts[1:-1]
    pts = np.concatenate([pts[:1], inner, pts[-1:]])
    # a point that stays inside, or a leg that crosses a thin blocked wall between two pushed points
    stuck = np.zeros(len(pts), dtype=bool)
    stuck[1:-1] = field_margins(field, inner) < 0.0
    _, owner, ok = _leg_samples(field, pts, 0.02, 0.0)
    bad = np.unique(owner[~ok])
    stuck[bad] = True
    stuck[bad + 1] = True
    return pts, stuck[1:-1]


def _leg_samples(field: ClearanceField, pts: FloatArray, spacing_m: float, min_margin_m: float,
                 ) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    """Samples along every leg of a polyline (at most ``spacing_m`` apart), the leg each belongs to, and
    whether each keeps ``min_margin_m``."""
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    counts = np.maximum(np.ceil(legs / spacing_m).astype(int), 1)
    owner = np.repeat(np.arange(len(legs)), counts)
    t = (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)) / np.repeat(counts, counts)
    samples = pts[owner] + t[:, None] * (pts[owner + 1] - pts[owner])
    return samples, owner, field_margins(field, samples) >= min_margin_m


def free_route(field: ClearanceField, start_m: FloatArray, goal_m: FloatArray, step_m: float = 0.1,
               margin_m: float = 0.03) -> FloatArray | None:
    """A short polyline from start to goal through the allowed space (all points margin >= margin_m
    except where start or goal themselves are closer), or None if the grid finds no route."""
    routes = free_routes(field, start_m, goal_m, 1, step_m=step_m, margin_m=margin_m)
    return routes[0] if routes else None


def free_routes(field: ClearanceField, start_m: FloatArray, goal_m: FloatArray, count: int, step_m: float = 0.1,
                margin_m: float = 0.03, penalty_radius_m: float = 0.35, penalty: float = 1.0,
                alternative_h_weight: float = 1.5) -> list[FloatArray]:
    """Up to ``count`` routes through different corridors, the first the grid's shortest (as free_route).

    After each route, voxels within ``penalty_radius_m`` of it (away from the ends) cost ``1 + penalty``
    times more to enter, so the next search prefers another corridor when one is not much longer; a route
    that runs where the previous ones ran is still returned (the caller compares them). Every A* shares one
    voxel grid, so voxels are classified once. The grid is relaxed (see the module docstring); where it lets
    a route through a gap that is too narrow (a point there cannot be pushed to a margin >= 0, or the leg
    between two pushed points crosses a blocked sliver), those voxels and their face neighbours are closed
    and the search runs again, at most ``MAX_REPAIRS`` times per route. If that finds no route, a strict
    grid (a voxel is free if its centre keeps the clearance) is searched. The first route is exact A*; the others use a
    weighted heuristic (``alternative_h_weight``): they only have to find the other corridors, and string
    pulling straightens them.
    """
    for threshold in (_relaxed_threshold(step_m), 0.0):
        routes = _routes_on_grid(field, start_m, goal_m, count, step_m, threshold, margin_m, penalty_radius_m,
                                 penalty, alternative_h_weight)
        if routes:
            return routes
    return []


def _routes_on_grid(field: ClearanceField, start_m: FloatArray, goal_m: FloatArray, count: int, step_m: float,
                    threshold_m: float, margin_m: float, penalty_radius_m: float, penalty: float,
                    alternative_h_weight: float) -> list[FloatArray]:
    origin, counts = _grid_frame(field, step_m)
    grid = VoxelGrid(origin, step_m, np.full(tuple(int(c) for c in counts), -1, dtype=np.int8))
    s = np.array(grid.index_of(start_m), dtype=np.int64)
    g = np.array(grid.index_of(goal_m), dtype=np.int64)
    grid.free[tuple(s)] = 1
    grid.free[tuple(g)] = 1
    cost = np.zeros(grid.free.size)
    reach = int(math.ceil(penalty_radius_m / step_m))
    ends = np.array([s, g])
    routes: list[FloatArray] = []
    for n in range(count):
        for _repair in range(MAX_REPAIRS + 1):
            cells = _search(field, grid, s, g, cost, 1.0 if n == 0 else alternative_h_weight, threshold_m)
            if len(cells) == 0:
                return routes
            pts, stuck = _pushed(field, grid, cells, start_m, goal_m, margin_m)
            if not np.any(stuck):
                break
            # the relaxed grid let the route through a gap too narrow for the clearance: close those voxels
            # and the rest of the sliver
            _close(field, grid, cells[1:-1][stuck])
        else:
            return routes
        routes.append(shortcut(field, pts, margin_m))  # string pulling thins the dense voxel route out
        _add_penalty(cost, grid.free.shape, cells, ends, reach, penalty)
    return routes


def _close(field: ClearanceField, grid: VoxelGrid, cells: np.ndarray) -> None:
    """Close ``cells`` and their face neighbours, and in the columns of those every voxel that is free
    only by the relaxation (centre margin < 0): a pinch between tall obstacles is a sliver all the way up."""
    free = grid.free
    faces = np.concatenate([np.zeros((1, 3), dtype=np.int64), np.eye(3, dtype=np.int64), -np.eye(3, dtype=np.int64)])
    near = (cells[:, None, :] + faces[None]).reshape(-1, 3)
    near = near[np.all((near >= 0) & (near < np.array(free.shape)), axis=1)]
    free[tuple(near.T)] = 0
    columns = np.unique(near[:, :2], axis=0)
    nz = free.shape[2]
    idx = np.concatenate([np.repeat(columns, nz, axis=0), np.tile(np.arange(nz), len(columns))[:, None]], axis=1)
    pinched = field_margins(field, grid.centre(idx)) < 0.0
    free[tuple(idx[pinched].T)] = 0


def _add_penalty(cost: np.ndarray, shape: tuple[int, ...], cells: np.ndarray, ends: np.ndarray, reach: int,
                 penalty: float) -> None:
    """Raise the step cost of the voxels within ``reach`` voxels of ``cells`` (not near the two ends)."""
    span = np.arange(-reach, reach + 1)
    offsets = np.stack(np.meshgrid(span, span, span, indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = offsets[np.linalg.norm(offsets, axis=1) <= reach]
    far = np.min(np.linalg.norm(cells[:, None, :] - ends[None], axis=2), axis=1) > 2 * reach
    near = (cells[far][:, None, :] + offsets[None]).reshape(-1, 3)
    near = near[np.all((near >= 0) & (near < np.array(shape)), axis=1)]
    flat = np.unique(np.ravel_multi_index(near.T, shape))
    cost[flat] += penalty
