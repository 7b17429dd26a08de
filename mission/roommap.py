"""The room map (design section 4 (docs/design.md)): YAML parsed and validated once into frozen dataclasses.

Every rule violation raises :class:`MapError` whose text is one line naming the file, the key path and
the offending value. Nothing else escapes :func:`load_map` for a bad file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from .errors import MapError
from .geometry import Box, Cylinder, FloatArray, Obstacle, ObstacleArrays, room_interior_distance
from .safety import NORMAL, SafetyProfile

Point = tuple[float, float, float]

_TOP_KEYS = {"name", "description", "room", "start", "goal", "places", "obstacles", "imported_from"}
_ROOM_KEYS = {"size"}
_CYLINDER_KEYS = {"shape", "name", "center", "radius", "height", "base"}
_BOX_KEYS = {"shape", "name", "center", "size", "height", "base", "yaw_deg"}
_MAX_FILE_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class RoomMap:
    """A validated room: its extent, named places and obstacles, in the room frame (ENU, metres)."""

    name: str
    size_m: Point
    obstacles: tuple[Obstacle, ...]
    places: Mapping[str, Point]
    start: Point | None = None
    goal: Point | None = None
    description: str = ""
    source: str = "<memory>"
    _arrays: ObstacleArrays = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "places", MappingProxyType(dict(self.places)))
        object.__setattr__(self, "_arrays", ObstacleArrays.from_obstacles(self.obstacles))

    @property
    def arrays(self) -> ObstacleArrays:
        return self._arrays

    @property
    def dock(self) -> Point:
        """Where the vehicle lives: ``places.dock``, else the map's ``start``."""
        if "dock" in self.places:
            return self.places["dock"]
        if self.start is not None:
            return self.start
        raise MapError(self.source, "places.dock", "the map has neither places.dock nor start",
                       has_value=False)

    def obstacle_distance(self, points: FloatArray) -> FloatArray:
        """Signed distance from points (..., 3) to the nearest obstacle surface (inf without obstacles)."""
        points = np.asarray(points, dtype=float)
        if len(self._arrays) == 0:
            return np.full(points.shape[:-1], np.inf)
        return self._arrays.sdf(points).min(axis=-1)

    def clearance_margin(self, points: FloatArray, profile: SafetyProfile = NORMAL) -> FloatArray:
        """How far each point is inside the allowed space, in metres (negative: a rule is broken).

        The allowed space keeps ``profile.clearance_m`` from every obstacle surface, the walls and the
        ceiling, and stays at least ``profile.floor_m`` above the floor.
        """
        points = np.asarray(points, dtype=float)
        faces = room_interior_distance(points, np.asarray(self.size_m))
        c = profile.clearance_m
        walls = np.minimum(faces[..., [0, 1, 2, 3, 5]].min(axis=-1) - c, faces[..., 4] - profile.floor_m)
        return np.minimum(walls, self.obstacle_distance(points) - c)

    def is_free(self, points: FloatArray, profile: SafetyProfile = NORMAL) -> np.ndarray:
        return self.clearance_margin(points, profile) >= 0.0

    def resolve(self, spec: str) -> Point:
        """A point given as ``X,Y,Z`` or as the name of a place (``start``/``goal`` count too)."""
        if spec in self.places:
            return self.places[spec]
        if spec == "start" and self.start is not None:
            return self.start
        if spec == "goal" and self.goal is not None:
            return self.goal
        parts = spec.split(",")
        if len(parts) == 3:
            try:
                values = tuple(float(p) for p in parts)
            except ValueError:
                values = ()
            if len(values) == 3 and all(math.isfinite(v) for v in values):
                return values  # type: ignore[return-value]
        known = sorted(set(self.places) | {k for k, v in (("start", self.start), ("goal", self.goal)) if v})
        raise MapError(self.source, "places", f"no place named {spec!r} and not X,Y,Z; places are "
                       f"{', '.join(known) or 'none'}", has_value=False)

    def check_point(self, key: str, point: Point, profile: SafetyProfile = NORMAL) -> None:
        """Raise MapError if ``point`` lies outside the room or breaks the clearance rules."""
        p = np.asarray(point, dtype=float)
        if np.any(p < 0.0) or np.any(p > np.asarray(self.size_m)):
            raise MapError(self.source, key, f"lies outside the room {list(self.size_m)}", list(point))
        faces = room_interior_distance(p, np.asarray(self.size_m))
        if faces[[0, 1, 2, 3, 5]].min() < profile.clearance_m or faces[4] < profile.floor_m:
            raise MapError(self.source, key, f"is closer than {profile.clearance_m:.2f} m to a wall or the "
                           f"ceiling, or lower than {profile.floor_m:.2f} m", list(point))
        if len(self.obstacles):
            d = self._arrays.sdf(p)
            i = int(np.argmin(d))
            if d[i] < profile.clearance_m:
                raise MapError(self.source, key, f"lies inside obstacles[{i}] inflated by "
                               f"{profile.clearance_m:.2f} m (distance {d[i]:.3f} m)", list(point))



# ----------------------------------------------------------------------------------------------------
# Loading and validation


class FieldParser:
    """Typed fields of a YAML document, each failure one :class:`MapError` naming the file, key and value
    (maps here; the SITL's world files reuse it)."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, message: str, value: object = None, *, has_value: bool = True) -> MapError:
        return MapError(self.source, key, message, value, has_value=has_value)

    def mapping(self, key: str, value: Any, allowed: set[str], required: set[str]) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key or "<top>", f"must be a mapping, not {type(value).__name__}", value)
        for k in value:
            if not isinstance(k, str):
                raise self.fail(key or "<top>", "keys must be strings", k)
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                raise self.fail(where, f"unknown key; expected one of {', '.join(sorted(allowed))}",
                                has_value=False)
        for k in sorted(required):
            if k not in value:
                raise self.fail(f"{key}.{k}" if key else k, "is required", has_value=False)
        return value

    def number(self, key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(key, f"must be a number, not {type(value).__name__}", value)
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(key, "must be finite", value)
        return number

    def positive(self, key: str, value: Any) -> float:
        number = self.number(key, value)
        if number <= 0.0:
            raise self.fail(key, "must be > 0", value)
        return number

    def vector(self, key: str, value: Any, n: int) -> tuple[float, ...]:
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.fail(key, f"must be a list of {n} numbers", value)
        return tuple(self.number(f"{key}[{i}]", v) for i, v in enumerate(value))

    def text(self, key: str, value: Any) -> str:
        if not isinstance(value, str):
            raise self.fail(key, f"must be a string, not {type(value).__name__}", value)
        return value

    def obstacle(self, key: str, raw: Any) -> Obstacle:
        if not isinstance(raw, dict):
            raise self.fail(key, f"must be a mapping, not {type(raw).__name__}", raw)
        shape = raw.get("shape")
        if shape == "cylinder":
            d = self.mapping(key, raw, _CYLINDER_KEYS, {"shape", "center", "radius", "height"})
            cx, cy = self.vector(f"{key}.center", d["center"], 2)
            base = self.number(f"{key}.base", d.get("base", 0.0))
            if "name" in d:
                self.text(f"{key}.name", d["name"])
            return Cylinder((cx, cy), self.positive(f"{key}.radius", d["radius"]),
                            self.positive(f"{key}.height", d["height"]), base)
        if shape == "box":
            d = self.mapping(key, raw, _BOX_KEYS, {"shape", "center", "size", "height"})
            cx, cy = self.vector(f"{key}.center", d["center"], 2)
            sx, sy = self.vector(f"{key}.size", d["size"], 2)
            for i, s in enumerate((sx, sy)):
                if s <= 0.0:
                    raise self.fail(f"{key}.size[{i}]", "must be > 0", s)
            if "name" in d:
                self.text(f"{key}.name", d["name"])
            yaw = math.radians(self.number(f"{key}.yaw_deg", d.get("yaw_deg", 0.0)))
            return Box((cx, cy), (sx, sy), self.positive(f"{key}.height", d["height"]), yaw,
                       self.number(f"{key}.base", d.get("base", 0.0)))
        if "shape" not in raw:
            raise self.fail(f"{key}.shape", "is required (cylinder or box)", has_value=False)
        raise self.fail(f"{key}.shape", "unknown shape; expected cylinder or box", shape)


def parse_map(data: Any, source: str = "<memory>", profile: SafetyProfile = NORMAL) -> RoomMap:
    """Validate already-loaded YAML data into a :class:`RoomMap` (raises :class:`MapError`)."""
    p = FieldParser(source)
    top = p.mapping("", data, _TOP_KEYS, {"room"})
    name = p.text("name", top["name"]) if "name" in top else Path(source).stem
    description = p.text("description", top["description"]) if "description" in top else ""
    room = p.mapping("room", top["room"], _ROOM_KEYS, {"size"})
    size = p.vector("room.size", room["size"], 3)
    for i, s in enumerate(size):
        if s <= 0.0:
            raise p.fail(f"room.size[{i}]", "must be > 0", s)

    raw_obstacles = top.get("obstacles", [])
    if raw_obstacles is None:
        raw_obstacles = []
    if not isinstance(raw_obstacles, list):
        raise p.fail("obstacles", "must be a list", raw_obstacles)
    obstacles = tuple(p.obstacle(f"obstacles[{i}]", o) for i, o in enumerate(raw_obstacles))
    for i, o in enumerate(obstacles):
        cx, cy = o.center_xy_m
        r = o.footprint_radius_m()
        if (cx + r <= 0.0 or cx - r >= size[0] or cy + r <= 0.0 or cy - r >= size[1]
                or o.top_m <= 0.0 or o.base_m >= size[2]):
            raise p.fail(f"obstacles[{i}]", "lies wholly outside the room", list(o.center_xy_m))

    raw_places = top.get("places", {}) or {}
    if not isinstance(raw_places, dict):
        raise p.fail("places", "must be a mapping of name: [x, y, z]", raw_places)
    places: dict[str, Point] = {}
    for k, v in raw_places.items():
        if not isinstance(k, str) or not k:
            raise p.fail("places", "place names must be non-empty strings", k)
        places[k] = p.vector(f"places.{k}", v, 3)  # type: ignore[assignment]
    start = p.vector("start", top["start"], 3) if "start" in top else None
    goal = p.vector("goal", top["goal"], 3) if "goal" in top else None

    room_map = RoomMap(name=name, size_m=size, obstacles=obstacles, places=places,  # type: ignore[arg-type]
                       start=start, goal=goal, description=description, source=source)  # type: ignore[arg-type]
    for key, point in (("start", start), ("goal", goal), *((f"places.{k}", v) for k, v in places.items())):
        if point is not None:
            room_map.check_point(key, point, profile)  # type: ignore[arg-type]
    return room_map


def read_yaml_file(path: str | Path, what: str = "map", max_bytes: int = _MAX_FILE_BYTES) -> Any:
    """The YAML document of a ``what`` file (a map, a world, ...). Raises :class:`MapError` with one clear
    line for a missing, unreadable, oversized, binary, non-UTF-8, malformed or empty file."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise MapError(source, "", "no such file", has_value=False) from None
    except IsADirectoryError:
        raise MapError(source, "", f"is a directory, not a {what} file", has_value=False) from None
    except OSError as exc:
        raise MapError(source, "", f"cannot read: {exc.strerror}", has_value=False) from None
    if len(raw) > max_bytes:
        raise MapError(source, "", f"is {len(raw)} bytes; a {what} is at most {max_bytes}",
                       has_value=False)
    if b"\x00" in raw:
        raise MapError(source, "", "is a binary file, not YAML text", has_value=False)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MapError(source, "", f"is not UTF-8 text (byte {exc.start})", has_value=False) from None
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        raise MapError(source, "", f"YAML syntax error at {where}{exc.problem}", has_value=False) from None
    except yaml.YAMLError as exc:
        raise MapError(source, "", f"YAML error: {str(exc).splitlines()[0]}", has_value=False) from None
    if data is None:
        raise MapError(source, "", "is empty", has_value=False)
    return data


def load_map(path: str | Path, profile: SafetyProfile = NORMAL) -> RoomMap:
    """Read and validate a room map file. Raises :class:`MapError` with one clear line."""
    return parse_map(read_yaml_file(path, "map"), str(path), profile)
