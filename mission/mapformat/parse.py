"""The whole map document -> :class:`~mission.roommap.RoomMap`, collecting every problem on the way.

Field problems (types, keys, sizes) are collected entry by entry and field by field; then, if the room
itself is valid, the geometric rules (:mod:`mission.mapformat.checks`). All problems are raised together
(:func:`mission.errors.raise_all`): one ``MapError``, or a ``MapErrors`` with one line per problem.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import raise_all
from ..geometry import Obstacle
from ..roommap import Point, RoomMap
from ..safety import NORMAL, SafetyProfile
from . import checks
from .fields import Problems
from .obstacles import ParsedObstacle, entry_label, parse_obstacle
from .walls import Wall, parse_wall
from .zones import Zone, parse_zone

TOP_KEYS = {"name", "description", "room", "start", "goal", "places", "obstacles", "walls", "zones",
            "imported_from"}
PLACE_KEYS = {"position", "yaw_deg"}
_FALLBACK_HEIGHT_M = 2.5  # only to parse walls and zones of a map whose room is broken


def parse_document(data: Any, source: str = "<memory>", profile: SafetyProfile = NORMAL) -> RoomMap:
    p = Problems(source)
    top = p.keys("", data, TOP_KEYS, {"room"})
    if top is None:
        raise_all(p.errors)
    assert top is not None
    name = p.attempt(p.text, "name", top["name"]) if "name" in top else Path(source).stem
    description = p.attempt(p.text, "description", top["description"]) if "description" in top else ""
    size = _room(p, top["room"]) if "room" in top else None
    height = size[2] if size is not None else _FALLBACK_HEIGHT_M

    parsed = _list(p, top, "obstacles", lambda key, label, raw: parse_obstacle(p, key, raw, label))
    walls = _list(p, top, "walls", lambda key, label, raw: parse_wall(p, key, label, raw, height))
    zones = _list(p, top, "zones", lambda key, label, raw: parse_zone(p, key, label, raw, height))
    places, yaws = _places(p, top.get("places", {}))
    start = p.attempt(p.vector, "start", top["start"], 3) if "start" in top else None
    goal = p.attempt(p.vector, "goal", top["goal"], 3) if "goal" in top else None
    imported = top.get("imported_from")
    if imported is not None and not isinstance(imported, dict):
        p.add("imported_from", "must be a mapping", imported)
        imported = None
    if size is None or name is None or description is None:
        raise_all(p.errors)

    obstacles: list[Obstacle] = [o.obstacle for o in parsed]
    names = [o.label for o in parsed]
    no_overfly = tuple(i for i, o in enumerate(parsed) if o.no_overfly)
    for w in walls:
        boxes = w.boxes()
        obstacles.extend(boxes)
        names.extend([w.label] * len(boxes))
    assert size is not None
    room_map = RoomMap(name=name or "", size_m=size, obstacles=tuple(obstacles), places=places,
                       start=start, goal=goal, description=description or "",  # type: ignore[arg-type]
                       source=source, obstacle_names=tuple(names), no_overfly=no_overfly, zones=tuple(zones),
                       walls=tuple(walls), place_yaw_deg=yaws, imported_from=imported)
    checks.check_geometry(p, room_map, parsed, walls, zones)
    checks.check_points(p, room_map, profile)
    raise_all(p.errors)
    return room_map


def _room(p: Problems, raw: Any) -> Point | None:
    room = p.keys("room", raw, {"size"}, {"size"})
    if room is None or "size" not in room:
        return None
    size = p.attempt(p.vector, "room.size", room["size"], 3)
    if size is None:
        return None
    bad = False
    for i, s in enumerate(size):
        if s <= 0.0:
            p.add(f"room.size[{i}]", "must be > 0", s)
            bad = True
    return None if bad else size  # type: ignore[return-value]


def _list(p: Problems, top: dict[str, Any], collection: str, parse: Any) -> list[Any]:
    raw = top.get(collection, []) or []
    if not isinstance(raw, list):
        p.add(collection, "must be a list", raw)
        return []
    out = []
    seen: dict[str, int] = {}
    for i, entry in enumerate(raw):
        key, label = entry_label(collection, i, entry)
        if label in seen and key != f"{collection}[{i}]":
            p.add(f"{collection}[{i}].name", f"is already the name of {collection}[{seen[label]}]", label)
            key, label = f"{collection}[{i}]", f"{collection}[{i}]"
        seen.setdefault(label, i)
        item = parse(key, label, entry)
        if item is not None:
            out.append(item)
    return out


def _places(p: Problems, raw: Any) -> tuple[dict[str, Point], dict[str, float]]:
    places: dict[str, Point] = {}
    yaws: dict[str, float] = {}
    if raw is None:
        return places, yaws
    if not isinstance(raw, dict):
        p.add("places", "must be a mapping of name: [x, y, z] or name: {position: [x, y, z], yaw_deg: A}", raw)
        return places, yaws
    for k, v in raw.items():
        if not isinstance(k, str) or not k:
            p.add("places", "place names must be non-empty strings", k)
            continue
        key = f"places.{k}"
        if isinstance(v, dict):
            d = p.keys(key, v, PLACE_KEYS, {"position"})
            if d is None:
                continue
            position = p.attempt(p.vector, f"{key}.position", d["position"], 3) if "position" in d else None
            if "yaw_deg" in d:
                yaw = p.attempt(p.number, f"{key}.yaw_deg", d["yaw_deg"])
                if yaw is not None:
                    yaws[k] = yaw
        else:
            position = p.attempt(p.vector, key, v, 3)
        if position is not None:
            places[k] = position  # type: ignore[assignment]
    return places, yaws


__all__ = ["ParsedObstacle", "Wall", "Zone", "parse_document"]
