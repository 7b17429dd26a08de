"""Geometric rules of a parsed map: everything inside the room and under the ceiling, places reachable
in principle (inside the room, clear of everything by the clearance). Each broken rule is one problem."""

from __future__ import annotations

import math

from ..geometry import Box, Cylinder, Obstacle
from ..roommap import RoomMap
from ..safety import SafetyProfile
from .fields import Problems
from .obstacles import ParsedObstacle
from .walls import Wall
from .zones import Zone

TOLERANCE_M = 1e-6


def footprint_extent(o: Obstacle) -> tuple[float, float, float, float]:
    """The footprint's bounding rectangle (x_min, x_max, y_min, y_max), metres."""
    cx, cy = o.center_xy_m
    if isinstance(o, Cylinder):
        ex = ey = o.radius_m
    else:
        assert isinstance(o, Box)
        hx, hy = 0.5 * o.size_xy_m[0], 0.5 * o.size_xy_m[1]
        c, s = abs(math.cos(o.yaw_rad)), abs(math.sin(o.yaw_rad))
        ex, ey = c * hx + s * hy, s * hx + c * hy
    return cx - ex, cx + ex, cy - ey, cy + ey


def _fmt(v: float) -> str:
    return f"{round(v, 3):g}"


def check_obstacle(p: Problems, key: str, o: Obstacle, size: tuple[float, float, float]) -> None:
    x0, x1, y0, y1 = footprint_extent(o)
    X, Y, Z = size
    center = [float(v) for v in o.center_xy_m]
    if x1 <= 0.0 or x0 >= X or y1 <= 0.0 or y0 >= Y or o.top_m <= 0.0 or o.base_m >= Z:
        p.add(key, "lies wholly outside the room", center)
        return
    if x0 < -TOLERANCE_M or x1 > X + TOLERANCE_M or y0 < -TOLERANCE_M or y1 > Y + TOLERANCE_M:
        p.add(key, f"lies partly outside the room: its footprint spans x {_fmt(x0)} to {_fmt(x1)} m, "
              f"y {_fmt(y0)} to {_fmt(y1)} m; the room is {_fmt(X)} x {_fmt(Y)} m", center)
    if o.top_m > Z + TOLERANCE_M:
        p.add(key, f"goes through the ceiling: its top is at {_fmt(o.top_m)} m, the ceiling at {_fmt(Z)} m "
              "(base + height)", o.height_m)
    if o.base_m < -TOLERANCE_M:
        p.add(f"{key}.base", "is below the floor", o.base_m)


def _check_points_inside(p: Problems, key: str, points: tuple[tuple[float, float], ...],
                         size: tuple[float, float, float]) -> None:
    X, Y, _ = size
    for i, (x, y) in enumerate(points):
        if not (-TOLERANCE_M <= x <= X + TOLERANCE_M and -TOLERANCE_M <= y <= Y + TOLERANCE_M):
            p.add(f"{key}[{i}]", f"lies outside the room {_fmt(X)} x {_fmt(Y)} m", [x, y])


def check_wall(p: Problems, key: str, wall: Wall, size: tuple[float, float, float]) -> None:
    _check_points_inside(p, f"{key}.points", wall.points_m, size)
    top = wall.base_m + wall.height_m
    if top > size[2] + TOLERANCE_M:
        p.add(f"{key}.height", f"goes through the ceiling: its top is at {_fmt(top)} m, the ceiling at "
              f"{_fmt(size[2])} m", wall.height_m)
    if wall.base_m < -TOLERANCE_M:
        p.add(f"{key}.base", "is below the floor", wall.base_m)


def check_zone(p: Problems, key: str, zone: Zone, size: tuple[float, float, float]) -> None:
    _check_points_inside(p, f"{key}.polygon", zone.polygon_m, size)
    if zone.top_m > size[2] + TOLERANCE_M:
        p.add(f"{key}.top", f"is above the ceiling ({_fmt(size[2])} m)", zone.top_m)
    if zone.base_m < -TOLERANCE_M:
        p.add(f"{key}.base", "is below the floor", zone.base_m)


def check_geometry(p: Problems, room_map: RoomMap, obstacles: list[ParsedObstacle], walls: list[Wall],
                   zones: list[Zone]) -> None:
    size = room_map.size_m
    for o in obstacles:
        check_obstacle(p, _key("obstacles", o.label), o.obstacle, size)
    for w in walls:
        check_wall(p, _key("walls", w.label), w, size)
    for z in zones:
        check_zone(p, _key("zones", z.label), z, size)


def check_points(p: Problems, room_map: RoomMap, profile: SafetyProfile) -> None:
    named = [("start", room_map.start), ("goal", room_map.goal),
             *((f"places.{k}", v) for k, v in room_map.places.items())]
    for key, point in named:
        if point is not None:
            p.attempt(room_map.check_point, key, point, profile.tight())


def _key(collection: str, label: str) -> str:
    """``obstacles[sofa]`` for a named entry, ``obstacles[3]`` (already its label) for an unnamed one."""
    return label if label.startswith(f"{collection}[") else f"{collection}[{label}]"
