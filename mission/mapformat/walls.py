"""Walls as polylines with doors: ``{name?, points: [[x, y], ...], thickness, height, base, doors}``.

A wall is a chain of straight segments; each door sits on one segment, ``at`` metres along the polyline
from its first point to the door's centre, ``width`` wide and ``height`` high (above the door the wall
goes on: a lintel). Internally every segment becomes box primitives: the solid stretches between its
doors at the wall's full height, and a lintel box over each door lower than the wall. At an inner corner
both segments are lengthened by half the thickness so that the corner is closed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..geometry import Box
from .fields import Problems

WALL_KEYS = {"name", "points", "thickness", "height", "base", "doors"}
DOOR_KEYS = {"at", "width", "height"}
DEFAULT_THICKNESS_M = 0.12
_EPS_M = 1e-9


@dataclass(frozen=True)
class Door:
    """An opening ``width_m`` wide centred ``at_m`` along its wall, from the wall's base to ``height_m``."""

    at_m: float
    width_m: float
    height_m: float
    segment: int  # which segment of the polyline holds it


@dataclass(frozen=True)
class Wall:
    label: str
    points_m: tuple[tuple[float, float], ...]
    thickness_m: float
    height_m: float
    base_m: float
    doors: tuple[Door, ...]

    def segment_starts_m(self) -> list[float]:
        """Distance along the polyline to the start of each segment, plus its total length at the end."""
        out = [0.0]
        for (x0, y0), (x1, y1) in zip(self.points_m, self.points_m[1:], strict=False):
            out.append(out[-1] + math.hypot(x1 - x0, y1 - y0))
        return out

    def door_ends_m(self, door: Door) -> tuple[tuple[float, float], tuple[float, float]]:
        """The two edge points (x, y) of a door's opening on the wall's centre line."""
        starts = self.segment_starts_m()
        (x0, y0), (x1, y1) = self.points_m[door.segment], self.points_m[door.segment + 1]
        length = starts[door.segment + 1] - starts[door.segment]
        ux, uy = (x1 - x0) / length, (y1 - y0) / length
        a = door.at_m - starts[door.segment] - 0.5 * door.width_m
        b = a + door.width_m
        return (x0 + ux * a, y0 + uy * a), (x0 + ux * b, y0 + uy * b)

    def boxes(self) -> list[Box]:
        """The wall as box primitives (solid stretches and lintels), segment by segment."""
        out: list[Box] = []
        starts = self.segment_starts_m()
        last = len(self.points_m) - 2
        top = self.base_m + self.height_m
        for i, ((x0, y0), (x1, y1)) in enumerate(zip(self.points_m, self.points_m[1:], strict=False)):
            length = starts[i + 1] - starts[i]
            ux, uy = (x1 - x0) / length, (y1 - y0) / length
            lo = -0.5 * self.thickness_m if i > 0 else 0.0  # close inner corners
            hi = length + (0.5 * self.thickness_m if i < last else 0.0)
            doors = sorted((d for d in self.doors if d.segment == i), key=lambda d: d.at_m)
            cursor = lo
            for d in doors:
                a = d.at_m - starts[i] - 0.5 * d.width_m
                b = a + d.width_m
                if a - cursor > _EPS_M:
                    out.append(self._box(x0, y0, ux, uy, cursor, a, self.base_m, top))
                if top - d.height_m > _EPS_M:  # the lintel
                    out.append(self._box(x0, y0, ux, uy, a, b, self.base_m + d.height_m, top))
                cursor = b
            if hi - cursor > _EPS_M:
                out.append(self._box(x0, y0, ux, uy, cursor, hi, self.base_m, top))
        return out

    def _box(self, x0: float, y0: float, ux: float, uy: float, a: float, b: float, base: float,
             top: float) -> Box:
        mid = 0.5 * (a + b)
        center = (x0 + ux * mid, y0 + uy * mid)
        length = b - a
        # axis-aligned segments become unrotated boxes (exact numbers, as if written by hand)
        if abs(uy) < 1e-12:
            return Box(center, (length, self.thickness_m), top - base, 0.0, base)
        if abs(ux) < 1e-12:
            return Box(center, (self.thickness_m, length), top - base, 0.0, base)
        return Box(center, (length, self.thickness_m), top - base, math.atan2(uy, ux), base)


def parse_wall(p: Problems, key: str, label: str, raw: Any, room_height_m: float) -> Wall | None:
    """One wall entry; every bad field or misfit door is recorded in ``p``; None if unusable."""
    d = p.keys(key, raw, WALL_KEYS, {"points"})
    if d is None:
        return None
    before = len(p.errors)
    if "name" in d:
        p.attempt(p.text, f"{key}.name", d["name"])
    points = p.attempt(p.points, f"{key}.points", d["points"], 2) if "points" in d else None
    thickness = p.attempt(p.positive, f"{key}.thickness", d.get("thickness", DEFAULT_THICKNESS_M))
    base = p.attempt(p.number, f"{key}.base", d.get("base", 0.0))
    height = p.attempt(p.positive, f"{key}.height", d.get("height", room_height_m - (base or 0.0)))
    if points is not None:
        for i, (a, b) in enumerate(zip(points, points[1:], strict=False)):
            if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6:
                p.add(f"{key}.points[{i + 1}]", f"repeats points[{i}]; a segment needs two different points",
                      list(b))
    if len(p.errors) > before or points is None or thickness is None or height is None or base is None:
        return None
    wall = Wall(label, points, thickness, height, base, ())
    raw_doors = d.get("doors", []) or []
    if not isinstance(raw_doors, list):
        p.add(f"{key}.doors", "must be a list of {at, width, height}", raw_doors)
        return wall
    doors: list[Door] = []
    for i, rd in enumerate(raw_doors):
        door = _door(p, f"{key}.doors[{i}]", rd, wall)
        if door is not None:
            doors.append(door)
    doors.sort(key=lambda dr: dr.at_m)
    for first, second in zip(doors, doors[1:], strict=False):
        if second.at_m - 0.5 * second.width_m < first.at_m + 0.5 * first.width_m - _EPS_M:
            p.add(f"{key}.doors", f"the doors at {first.at_m:g} m and {second.at_m:g} m overlap", has_value=False)
    return Wall(label, points, thickness, height, base, tuple(doors))


def _door(p: Problems, key: str, raw: Any, wall: Wall) -> Door | None:
    d = p.keys(key, raw, DOOR_KEYS, {"at", "width"})
    if d is None:
        return None
    before = len(p.errors)
    at = p.attempt(p.number, f"{key}.at", d["at"]) if "at" in d else None
    width = p.attempt(p.positive, f"{key}.width", d["width"]) if "width" in d else None
    height = p.attempt(p.positive, f"{key}.height", d.get("height", wall.height_m))
    if len(p.errors) > before or at is None or width is None or height is None:
        return None
    if height > wall.height_m + _EPS_M:
        p.add(f"{key}.height", f"is higher than its wall ({wall.height_m:g} m)", height)
        return None
    starts = wall.segment_starts_m()
    total = starts[-1]
    if not 0.0 <= at <= total:
        p.add(f"{key}.at", f"is not on the wall: the wall is {total:g} m long", at)
        return None
    segment = max(i for i in range(len(starts) - 1) if starts[i] <= at + _EPS_M)
    segment = min(segment, len(starts) - 2)
    s0, s1 = starts[segment], starts[segment + 1]
    if at - 0.5 * width < s0 - _EPS_M or at + 0.5 * width > s1 + _EPS_M:
        p.add(key, f"does not fit its wall segment: a {width:g} m door centred at {at:g} m needs "
              f"{at - 0.5 * width:g} to {at + 0.5 * width:g} m, segment {segment} spans {s0:g} to {s1:g} m",
              {"at": at, "width": width})
        return None
    return Door(at, width, height, segment)
