"""Exact distances along rays to the room's walls and to vertical prisms (pure, vectorised numpy).

Primitives are vertical prisms like the map's obstacles: cylinders and boxes yawed about z, from ``base``
to ``top`` (room frame ENU, metres). A horizontal ray at height ``z`` hits a prism only if
``base <= z <= top``. All rays against all primitives are evaluated at once, shape (rays, primitives).
A ray starting inside a primitive has distance 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mission.geometry import Box, Cylinder, FloatArray, Obstacle

_TINY = 1e-12


@dataclass(frozen=True)
class Primitives:
    """Structure of arrays; ``kind`` 0 = cylinder (``hx`` = radius), 1 = box (half sizes ``hx``, ``hy``)."""

    kind: FloatArray
    cx: FloatArray
    cy: FloatArray
    cos_yaw: FloatArray
    sin_yaw: FloatArray
    hx: FloatArray
    hy: FloatArray
    base: FloatArray
    top: FloatArray

    @staticmethod
    def from_rows(rows: Sequence[tuple[float, ...]]) -> Primitives:
        table = np.array(rows, dtype=float).reshape(-1, 9)
        return Primitives(*(np.ascontiguousarray(table[:, i]) for i in range(9)))

    @staticmethod
    def from_obstacles(obstacles: Sequence[Obstacle]) -> Primitives:
        rows = []
        for o in obstacles:
            if isinstance(o, Cylinder):
                rows.append((0.0, *o.center_xy_m, 1.0, 0.0, o.radius_m, o.radius_m, o.base_m, o.top_m))
            elif isinstance(o, Box):
                rows.append((1.0, *o.center_xy_m, float(np.cos(o.yaw_rad)), float(np.sin(o.yaw_rad)),
                             0.5 * o.size_xy_m[0], 0.5 * o.size_xy_m[1], o.base_m, o.top_m))
        return Primitives.from_rows(rows)

    @staticmethod
    def cylinders(cx: FloatArray, cy: FloatArray, radius: FloatArray, base: FloatArray, top: FloatArray
                  ) -> Primitives:
        n = len(cx)
        return Primitives(np.zeros(n), np.asarray(cx, float), np.asarray(cy, float), np.ones(n), np.zeros(n),
                          np.asarray(radius, float), np.asarray(radius, float), np.asarray(base, float),
                          np.asarray(top, float))

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    def concat(self, other: Primitives) -> Primitives:
        if len(other) == 0:
            return self
        if len(self) == 0:
            return other
        return Primitives(*(np.concatenate([getattr(self, f), getattr(other, f)])
                            for f in self.__dataclass_fields__))

    def select(self, mask: np.ndarray) -> Primitives:
        return Primitives(*(getattr(self, f)[mask] for f in self.__dataclass_fields__))


def ray_distances(origin_xy_m: tuple[float, float], z_m: float, directions_rad: FloatArray,
                  prims: Primitives, room_size_m: tuple[float, float, float] | None) -> FloatArray:
    """Distance (m) along each horizontal ray to the nearest wall or primitive covering height ``z_m``.

    ``directions_rad`` are room-frame angles (counter-clockwise from +x east), shape (R,). Without walls
    (``room_size_m`` None) a ray that hits nothing has distance inf.
    """
    return Scene(prims, room_size_m).cast(origin_xy_m, z_m, directions_rad)


class Scene:
    """Static primitives split into cylinders and boxes once, with the subset covering a height cached,
    so a scan costs a few numpy operations on (rays, primitives) arrays; moving cylinders (actors) are
    passed to :meth:`cast` as arrays."""

    def __init__(self, prims: Primitives, room_size_m: tuple[float, float, float] | None) -> None:
        self.room_size_m = room_size_m
        box = prims.kind > 0.5 if len(prims) else np.zeros(0, dtype=bool)
        self.cylinders = prims.select(~box)
        self.boxes = prims.select(box)
        self._cache: dict[bytes, tuple[Primitives, Primitives]] = {}

    def _covering(self, z_m: float) -> tuple[Primitives, Primitives]:
        c, b = self.cylinders, self.boxes
        mc = (c.base <= z_m) & (z_m <= c.top)
        mb = (b.base <= z_m) & (z_m <= b.top)
        key = mc.tobytes() + b"|" + mb.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            if len(self._cache) > 64:
                self._cache.clear()
            hit = self._cache[key] = (c.select(mc), b.select(mb))
        return hit

    def cast(self, origin_xy_m: tuple[float, float], z_m: float, directions_rad: FloatArray,
             moving: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None) -> FloatArray:
        """Distances (m) of horizontal rays at height ``z_m``; ``moving`` = (cx, cy, radius, top) of
        cylinders standing on the floor (actors)."""
        px, py = float(origin_xy_m[0]), float(origin_xy_m[1])
        dx = np.cos(directions_rad)
        dy = np.sin(directions_rad)
        best = _walls(px, py, dx, dy, self.room_size_m)
        cyl, box = self._covering(z_m)
        if len(cyl):
            best = np.minimum(best, _cylinders(px, py, dx, dy, cyl.cx, cyl.cy, cyl.hx))
        if moving is not None and len(moving[0]):
            cx, cy, r, top = moving
            up = (top >= z_m) & (z_m >= 0.0)
            if up.any():
                best = np.minimum(best, _cylinders(px, py, dx, dy, cx[up], cy[up], r[up]))
        if len(box):
            best = np.minimum(best, _boxes(px, py, dx, dy, box))
        return best


def _walls(px: float, py: float, dx: FloatArray, dy: FloatArray,
           size: tuple[float, float, float] | None) -> FloatArray:
    if size is None:
        return np.full(dx.shape, np.inf)
    # a direction component below _TINY becomes +_TINY: its wall lies "beyond" 1e12 m, never the nearest
    sx = np.where(np.abs(dx) < _TINY, _TINY, dx)
    sy = np.where(np.abs(dy) < _TINY, _TINY, dy)
    tx = np.where(sx > 0.0, size[0] - px, -px) / sx
    ty = np.where(sy > 0.0, size[1] - py, -py) / sy
    return np.maximum(np.minimum(tx, ty), 0.0)


def _cylinders(px: float, py: float, dx: FloatArray, dy: FloatArray, cx: FloatArray, cy: FloatArray,
               radius: FloatArray) -> FloatArray:
    ox = px - cx
    oy = py - cy
    b = dx[:, None] * ox + dy[:, None] * oy  # (R, N)
    q = ox * ox + oy * oy - radius * radius  # (N,): < 0 inside
    disc = b * b - q
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    t = np.where((disc >= 0.0) & (t >= 0.0), t, np.inf)
    t = np.where(q <= 0.0, 0.0, t)
    return t.min(axis=1)


def _boxes(px: float, py: float, dx: FloatArray, dy: FloatArray, b: Primitives) -> FloatArray:
    ox = px - b.cx
    oy = py - b.cy
    lx = b.cos_yaw * ox + b.sin_yaw * oy  # (N,) ray origin in each box's frame
    ly = -b.sin_yaw * ox + b.cos_yaw * oy
    ldx = dx[:, None] * b.cos_yaw + dy[:, None] * b.sin_yaw  # (R, N)
    ldy = -dx[:, None] * b.sin_yaw + dy[:, None] * b.cos_yaw
    ldx[np.abs(ldx) < _TINY] = _TINY
    ldy[np.abs(ldy) < _TINY] = _TINY
    inv_x = 1.0 / ldx
    inv_y = 1.0 / ldy
    t1x, t2x = (-b.hx - lx) * inv_x, (b.hx - lx) * inv_x
    t1y, t2y = (-b.hy - ly) * inv_y, (b.hy - ly) * inv_y
    near = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))
    far = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
    t = np.where((near <= far) & (far >= 0.0), np.maximum(near, 0.0), np.inf)
    return t.min(axis=1)


def footprint_contains(x_m: float, y_m: float, prims: Primitives) -> np.ndarray:
    """Which primitives' footprints contain the point (x, y) (boundary included), shape (N,)."""
    ox = x_m - prims.cx
    oy = y_m - prims.cy
    lx = prims.cos_yaw * ox + prims.sin_yaw * oy
    ly = -prims.sin_yaw * ox + prims.cos_yaw * oy
    in_box = (np.abs(lx) <= prims.hx) & (np.abs(ly) <= prims.hy)
    in_cyl = ox * ox + oy * oy <= prims.hx * prims.hx
    return np.where(prims.kind > 0.5, in_box, in_cyl)


def vertical_distances(position_m: tuple[float, float, float], prims: Primitives,
                       ceiling_m: float | None) -> tuple[float, float]:
    """(down, up) distances (m) from ``position_m`` to the floor or the top of what lies below, and to
    the ceiling or the base of what lies above (inf up without a ceiling)."""
    x, y, z = (float(c) for c in position_m)
    floor = 0.0
    roof = ceiling_m if ceiling_m is not None else np.inf
    if len(prims):
        over = footprint_contains(x, y, prims)
        tops = prims.top[over & (prims.top <= z)]
        bases = prims.base[over & (prims.base >= z)]
        if tops.size:
            floor = max(floor, float(tops.max()))
        if bases.size:
            roof = min(roof, float(bases.min()))
    return max(z - floor, 0.0), max(float(roof) - z, 0.0)
