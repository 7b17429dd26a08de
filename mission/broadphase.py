"""Broad phase for clearance queries: a uniform grid over the floor plan.

Each cell lists the obstacles whose footprint, grown by an influence radius, reaches the cell. A query
point only looks at its cell's list, so the cost of a clearance query grows with the local obstacle
density, not with the number of obstacles on the floor. Exactness: for every obstacle not in a point's
cell list, the true distance is greater than the influence radius, and the query reports
``min(true distance, influence radius)``, which is all a clearance penalty needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import FloatArray, ObstacleArrays
from .roommap import RoomMap
from .safety import NORMAL, SafetyProfile


@dataclass(frozen=True)
class ClearanceField:
    """Fast clearance margin queries for one map and safety profile.

    ``margin(points)`` equals ``room_map.planning_margin(points, profile)`` wherever that is below
    ``influence_m - clearance``, and is at least that value elsewhere, except deep inside a keep-out zone:
    the field sees a keep-out zone as its edges (a path from outside has to cross one to get in).
    """

    size_m: FloatArray
    clearance_m: float
    floor_m: float
    influence_m: float
    cell_m: float
    shape: tuple[int, int]
    table: ObstacleArrays  # obstacles plus one sentinel row (index N) far outside the room
    cells: np.ndarray  # (nx * ny, k) obstacle indices, padded with the sentinel index

    @staticmethod
    def build(room_map: RoomMap, profile: SafetyProfile = NORMAL, *, influence_m: float | None = None,
              cell_m: float = 0.25) -> ClearanceField:
        size = np.asarray(room_map.size_m, dtype=float)
        clearance = profile.clearance_m
        influence = clearance + 0.05 if influence_m is None else influence_m
        nx = max(int(np.ceil(size[0] / cell_m)), 1)
        ny = max(int(np.ceil(size[1] / cell_m)), 1)
        arrays = room_map.planning_arrays  # obstacles, no-overfly columns, keep-out zone edges
        n = len(arrays)
        cell_of: list[np.ndarray] = []  # (cell, obstacle) pairs, obstacle by obstacle
        if n:
            grow = arrays.reach + influence
            ix0 = np.clip(np.floor((arrays.cx - grow) / cell_m).astype(int), 0, nx - 1)
            ix1 = np.clip(np.floor((arrays.cx + grow) / cell_m).astype(int), 0, nx - 1)
            iy0 = np.clip(np.floor((arrays.cy - grow) / cell_m).astype(int), 0, ny - 1)
            iy1 = np.clip(np.floor((arrays.cy + grow) / cell_m).astype(int), 0, ny - 1)
            for j in range(n):
                # distance from the obstacle centre to each cell rectangle of its bounding block
                ix = np.arange(ix0[j], ix1[j] + 1)
                iy = np.arange(iy0[j], iy1[j] + 1)
                dx = np.maximum(np.maximum(ix * cell_m - arrays.cx[j], 0.0), arrays.cx[j] - (ix + 1) * cell_m)
                dy = np.maximum(np.maximum(iy * cell_m - arrays.cy[j], 0.0), arrays.cy[j] - (iy + 1) * cell_m)
                near = np.hypot(dx[:, None], dy[None, :]) <= grow[j]
                cell_of.append((ix[:, None] * ny + iy[None, :])[near])
        owner = np.repeat(np.arange(n), [len(c) for c in cell_of]) if n else np.zeros(0, dtype=int)
        flat = np.concatenate(cell_of) if cell_of else np.zeros(0, dtype=int)
        order = np.argsort(flat, kind="stable")  # by cell; within a cell, by obstacle index
        flat, owner = flat[order], owner[order]
        counts = np.bincount(flat, minlength=nx * ny)
        width = max(1, int(counts.max()) if counts.size else 1)
        first = np.concatenate(([0], np.cumsum(counts)[:-1]))
        cells = np.full((nx * ny, width), n, dtype=np.intp)
        cells[flat, np.arange(flat.size) - first[flat]] = owner
        sentinel = ObstacleArrays(*(np.array([v]) for v in (0.0, -1e6, -1e6, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0)))
        table = ObstacleArrays(*(np.concatenate([getattr(arrays, f), getattr(sentinel, f)])
                                 for f in ObstacleArrays.__dataclass_fields__))
        return ClearanceField(size, clearance, profile.floor_m, influence, cell_m, (nx, ny), table, cells)

    def table_rows(self) -> FloatArray:
        """The obstacle table as one C-contiguous ``(N + 1, 10)`` array (columns in ObstacleArrays order)."""
        t = self.table
        return np.ascontiguousarray(np.stack([getattr(t, f) for f in ObstacleArrays.__dataclass_fields__],
                                             axis=1))

    @property
    def max_per_cell(self) -> int:
        return int(self.cells.shape[1])

    def obstacle_distance(self, points: FloatArray) -> FloatArray:
        """min(signed distance to the nearest obstacle, influence) for points (..., 3)."""
        nx, ny = self.shape
        ix = np.clip((points[..., 0] / self.cell_m).astype(np.intp), 0, nx - 1)
        iy = np.clip((points[..., 1] / self.cell_m).astype(np.intp), 0, ny - 1)
        idx = self.cells[ix * ny + iy]  # (..., k)
        rows = self.table.take(idx)
        d = ObstacleArrays.sdf_rows(points[..., None, :], rows).min(axis=-1)
        return np.minimum(d, self.influence_m)

    def margin(self, points: FloatArray) -> FloatArray:
        """Clearance margin (metres inside the allowed space; negative = violation) for points (..., 3)."""
        c = self.clearance_m
        x, y, z = points[..., 0], points[..., 1], points[..., 2]
        walls = np.minimum(np.minimum(x, self.size_m[0] - x), np.minimum(y, self.size_m[1] - y)) - c
        walls = np.minimum(walls, np.minimum(self.size_m[2] - z - c, z - self.floor_m))
        return np.minimum(walls, self.obstacle_distance(points) - c)
