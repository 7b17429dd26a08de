"""Zones: ``{name, kind: keep_out|slow, polygon: [[x, y], ...], base: 0, top: ROOM, speed_m_s: 0.4}``.

A zone is a vertical prism over a simple polygon, from ``base`` to ``top`` (metres). ``keep_out`` is an
obstacle for planning and verification (the vehicle centre keeps the clearance from it); ``slow`` caps the
speed while the vehicle centre is inside it (``speed_m_s``). Pure geometry, vectorised over points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from ..geometry import Box, FloatArray
from .fields import Problems

ZONE_KEYS = {"name", "kind", "polygon", "base", "top", "speed_m_s"}
EDGE_THICKNESS_M = 1e-3  # keep-out edges as thin boxes for the compiled cost (see Zone.edge_boxes)


class ZoneKind(Enum):
    KEEP_OUT = "keep_out"
    SLOW = "slow"


@dataclass(frozen=True)
class Zone:
    label: str
    kind: ZoneKind
    polygon_m: tuple[tuple[float, float], ...]
    base_m: float
    top_m: float
    speed_m_s: float | None = None  # slow zones only

    def horizontal_sdf(self, points: FloatArray) -> FloatArray:
        """Signed horizontal distance (m) from points (..., >=2) to the polygon: negative inside."""
        return polygon_sdf(np.asarray(points, dtype=float)[..., :2], np.asarray(self.polygon_m, dtype=float))

    def sdf(self, points: FloatArray) -> FloatArray:
        """Exact signed distance (m) from points (..., 3) to the zone's prism."""
        pts = np.asarray(points, dtype=float)
        d_h = self.horizontal_sdf(pts)
        d_v = np.maximum(self.base_m - pts[..., 2], pts[..., 2] - self.top_m)
        return np.hypot(np.maximum(d_h, 0.0), np.maximum(d_v, 0.0)) + np.minimum(np.maximum(d_h, d_v), 0.0)

    def contains(self, points: FloatArray) -> np.ndarray:
        """Which points (..., 3) lie inside the prism (boundary included)."""
        return self.sdf(points) <= 0.0

    def edge_boxes(self) -> list[Box]:
        """The polygon's edges as thin boxes from base to top. Grown by the clearance they keep the vehicle
        out of the zone wherever it comes from (outside, it has to cross an edge to get in); the exact
        prism distance (:meth:`sdf`) is what verification uses."""
        out = []
        ring = self.polygon_m + self.polygon_m[:1]
        for (x0, y0), (x1, y1) in zip(ring, ring[1:], strict=False):
            length = math.hypot(x1 - x0, y1 - y0)
            out.append(Box((0.5 * (x0 + x1), 0.5 * (y0 + y1)), (length + EDGE_THICKNESS_M, EDGE_THICKNESS_M),
                           self.top_m - self.base_m, math.atan2(y1 - y0, x1 - x0), self.base_m))
        return out


def polygon_sdf(xy: FloatArray, polygon: FloatArray) -> FloatArray:
    """Signed distance from points (..., 2) to a simple polygon (M, 2): negative inside (even-odd rule)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    p = xy[..., None, :]  # (..., 1, 2)
    e = b - a  # (M, 2)
    w = p - a
    t = np.clip(np.sum(w * e, axis=-1) / np.maximum(np.sum(e * e, axis=-1), 1e-18), 0.0, 1.0)
    dist = np.linalg.norm(w - t[..., None] * e, axis=-1).min(axis=-1)
    y = xy[..., 1][..., None]
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    x_at = a[:, 0] + (y - a[:, 1]) * e[:, 0] / np.where(e[:, 1] == 0.0, 1.0, e[:, 1])
    inside = (np.sum(crosses & (xy[..., 0][..., None] < x_at), axis=-1) % 2) == 1
    return np.where(inside, -dist, dist)


def polygon_area_m2(polygon: tuple[tuple[float, float], ...]) -> float:
    pts = np.asarray(polygon, dtype=float)
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _segments_cross(p1: tuple[float, float], p2: tuple[float, float], q1: tuple[float, float],
                    q2: tuple[float, float]) -> bool:
    def orient(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return d1 * d2 < 0 and d3 * d4 < 0


def self_crossing(polygon: tuple[tuple[float, float], ...]) -> tuple[int, int] | None:
    """Two non-adjacent edges (indices) that cross, or None for a simple polygon."""
    n = len(polygon)
    edges = [(polygon[i], polygon[(i + 1) % n]) for i in range(n)]
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if _segments_cross(*edges[i], *edges[j]):
                return i, j
    return None


def parse_zone(p: Problems, key: str, label: str, raw: Any, room_height_m: float) -> Zone | None:
    """One zone entry; every bad field is recorded in ``p``; None if unusable."""
    d = p.keys(key, raw, ZONE_KEYS, {"kind", "polygon"})
    if d is None:
        return None
    before = len(p.errors)
    if "name" in d:
        p.attempt(p.text, f"{key}.name", d["name"])
    kinds = [k.value for k in ZoneKind]
    kind = None
    if "kind" in d:
        if d["kind"] in kinds:
            kind = ZoneKind(d["kind"])
        else:
            p.add(f"{key}.kind", f"unknown kind; expected one of {', '.join(kinds)}", d["kind"])
    polygon = p.attempt(p.points, f"{key}.polygon", d["polygon"], 3) if "polygon" in d else None
    base = p.attempt(p.number, f"{key}.base", d.get("base", 0.0))
    top = p.attempt(p.number, f"{key}.top", d.get("top", room_height_m))
    if base is not None and top is not None and top <= base:
        p.add(f"{key}.top", f"must be above base ({base:g} m)", top)
    speed = None
    if kind is ZoneKind.SLOW:
        if "speed_m_s" not in d:
            p.add(f"{key}.speed_m_s", "is required for a slow zone", has_value=False)
        else:
            speed = p.attempt(p.positive, f"{key}.speed_m_s", d["speed_m_s"])
    elif "speed_m_s" in d and kind is ZoneKind.KEEP_OUT:
        p.add(f"{key}.speed_m_s", "only a slow zone has a speed", d["speed_m_s"])
    if polygon is not None:
        if (crossing := self_crossing(polygon)) is not None:
            p.add(f"{key}.polygon", f"edges {crossing[0]} and {crossing[1]} cross; the polygon must be simple",
                  has_value=False)
        elif polygon_area_m2(polygon) < 1e-6:
            p.add(f"{key}.polygon", "encloses no area", [list(q) for q in polygon])
    if len(p.errors) > before or kind is None or polygon is None or base is None or top is None:
        return None
    return Zone(label, kind, polygon, base, top, speed)
