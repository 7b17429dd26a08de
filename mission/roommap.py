"""The room map (design section 4 (docs/design.md)): YAML parsed and validated once into frozen dataclasses.

The format (walls with doors, named obstacles, no-overfly furniture, zones, places with a heading) and its
validation live in :mod:`mission.mapformat`; docs/maps.md describes them. A bad file raises
:class:`MapError`, one line naming the file, the key path and the offending value; a file with several
problems raises :class:`~mission.errors.MapErrors` (a ``MapError``) with one line per problem. Nothing
else escapes :func:`load_map` for a bad file.

Geometry for planning: the physical obstacles (``obstacles``: the map's obstacle entries in file order,
then the walls' boxes) plus, for planning and verification only, a column over each no-overfly piece up to
the ceiling and the edges of each keep-out zone (``planning_arrays``); keep-out zones also count with
their exact prism distance in :meth:`RoomMap.clearance_margin`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import yaml

from .errors import MapError
from .geometry import FloatArray, Obstacle, ObstacleArrays, room_interior_distance
from .mapformat.fields import FieldParser
from .mapformat.walls import Wall
from .mapformat.zones import Zone, ZoneKind
from .safety import NORMAL, SafetyProfile

__all__ = ["FieldParser", "MapError", "Point", "RoomMap", "load_map", "parse_map", "read_yaml_file"]

Point = tuple[float, float, float]
_MAX_FILE_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class RoomMap:
    """A validated room: its extent, named places and obstacles, in the room frame (ENU, metres).

    ``obstacles`` are physical (what the vehicle can hit): the map's obstacle entries in file order, then
    the walls' boxes. ``obstacle_names`` labels them (empty: ``obstacles[i]``); ``no_overfly`` lists the
    indices the vehicle never flies over; ``place_yaw_deg`` the heading (room frame, CCW from east) to
    hold at a place, for the places that give one.
    """

    name: str
    size_m: Point
    obstacles: tuple[Obstacle, ...]
    places: Mapping[str, Point]
    start: Point | None = None
    goal: Point | None = None
    description: str = ""
    source: str = "<memory>"
    obstacle_names: tuple[str, ...] = ()
    no_overfly: tuple[int, ...] = ()
    zones: tuple[Zone, ...] = ()
    walls: tuple[Wall, ...] = ()
    place_yaw_deg: Mapping[str, float] = field(default_factory=dict)
    imported_from: Mapping[str, Any] | None = None
    _arrays: ObstacleArrays = field(init=False, repr=False, compare=False)
    _planning: ObstacleArrays = field(init=False, repr=False, compare=False)
    _planning_names: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "places", MappingProxyType(dict(self.places)))
        object.__setattr__(self, "place_yaw_deg", MappingProxyType(dict(self.place_yaw_deg)))
        object.__setattr__(self, "_arrays", ObstacleArrays.from_obstacles(self.obstacles))
        extra: list[Obstacle] = []
        names = [self.name_of(i) for i in range(len(self.obstacles))]
        for i in self.no_overfly:  # the footprint up to the ceiling: grown by the clearance, never flown over
            o = self.obstacles[i]
            extra.append(replace(o, height_m=max(self.size_m[2] - o.base_m, o.height_m)))
            names.append(f"{self.name_of(i)} (no_overfly)")
        for z in self.zones:
            if z.kind is ZoneKind.KEEP_OUT:
                boxes = z.edge_boxes()
                extra.extend(boxes)
                names.extend([f"keep-out zone {z.label}"] * len(boxes))
        planning = ObstacleArrays.from_obstacles(self.obstacles + tuple(extra)) if extra else self._arrays
        object.__setattr__(self, "_planning", planning)
        object.__setattr__(self, "_planning_names", tuple(names))

    @property
    def arrays(self) -> ObstacleArrays:
        """The physical obstacles as arrays (collisions, sensing)."""
        return self._arrays

    @property
    def planning_arrays(self) -> ObstacleArrays:
        """What planning and verification keep the clearance from: the physical obstacles, a column over
        every no-overfly piece up to the ceiling and the edges of every keep-out zone."""
        return self._planning

    def name_of(self, index: int) -> str:
        """The name of physical obstacle ``index`` (``obstacles[i]`` when it has none)."""
        if index < len(self.obstacle_names) and self.obstacle_names[index]:
            return self.obstacle_names[index]
        return f"obstacles[{index}]"

    def planning_name(self, index: int) -> str:
        """The name of row ``index`` of :attr:`planning_arrays` (an obstacle, a no-overfly column, a zone)."""
        return self._planning_names[index] if index < len(self._planning_names) else self.name_of(index)

    @property
    def keep_out_zones(self) -> tuple[Zone, ...]:
        return tuple(z for z in self.zones if z.kind is ZoneKind.KEEP_OUT)

    @property
    def slow_zones(self) -> tuple[Zone, ...]:
        return tuple(z for z in self.zones if z.kind is ZoneKind.SLOW)

    @property
    def dock(self) -> Point:
        """Where the vehicle lives: ``places.dock``, else the map's ``start``."""
        if "dock" in self.places:
            return self.places["dock"]
        if self.start is not None:
            return self.start
        raise MapError(self.source, "places.dock", "the map has neither places.dock nor start",
                       has_value=False)

    def place_yaw_rad(self, place: str) -> float | None:
        """The heading to hold at ``place`` (room frame, rad), or None when the place gives none."""
        yaw = self.place_yaw_deg.get(place)
        return None if yaw is None else math.radians(yaw)

    def obstacle_distance(self, points: FloatArray) -> FloatArray:
        """Signed distance from points (..., 3) to the nearest physical obstacle surface (inf without any)."""
        points = np.asarray(points, dtype=float)
        if len(self._arrays) == 0:
            return np.full(points.shape[:-1], np.inf)
        return self._arrays.sdf(points).min(axis=-1)

    def keep_distance(self, points: FloatArray, *, no_overfly: bool = True) -> FloatArray:
        """Signed distance from points (..., 3) to what the clearance is kept from: obstacles, keep-out zones
        (exact prisms) and, with ``no_overfly``, the no-overfly columns; metres (inf when there is nothing)."""
        points = np.asarray(points, dtype=float)
        arrays = self._planning if no_overfly else self._arrays
        d = np.full(points.shape[:-1], np.inf)
        if len(arrays):
            d = arrays.sdf(points).min(axis=-1)
        for z in self.keep_out_zones:
            d = np.minimum(d, z.sdf(points))
        return d

    def planning_margin(self, points: FloatArray, profile: SafetyProfile = NORMAL) -> FloatArray:
        """How far each point is inside the space a plan may use, in metres (negative: a rule is broken).

        That space keeps ``profile.clearance_m`` from every obstacle surface, no-overfly column, keep-out
        zone, the walls and the ceiling, and stays at least ``profile.floor_m`` above the floor. Planning
        and the dense verification keep to it. For a profile that trades margin for speed (low-light) the
        clearance here is the least it ever accepts, ``profile.tight_clearance_m`` (where it is that close
        the plan is slow; :func:`mission.verify.verify_speed` checks the speed).
        """
        return self._margin(points, profile, no_overfly=True)

    def clearance_margin(self, points: FloatArray, profile: SafetyProfile = NORMAL) -> FloatArray:
        """Like :meth:`planning_margin` without the no-overfly columns: the clearance from what the vehicle
        can touch (and keep-out zones), in metres. What the companion watches in flight: drifting over a
        sofa is not a near-contact, drifting into it is. A plan never goes over a no-overfly piece."""
        return self._margin(points, profile, no_overfly=False)

    def _margin(self, points: FloatArray, profile: SafetyProfile, *, no_overfly: bool) -> FloatArray:
        points = np.asarray(points, dtype=float)
        faces = room_interior_distance(points, np.asarray(self.size_m))
        c = profile.tight_clearance_m  # a profile that trades margin for speed may come this close, slowly
        walls = np.minimum(faces[..., [0, 1, 2, 3, 5]].min(axis=-1) - c, faces[..., 4] - profile.floor_m)
        return np.minimum(walls, self.keep_distance(points, no_overfly=no_overfly) - c)

    def surface_distance(self, points: FloatArray) -> FloatArray:
        """Distance from points (..., 3) to the nearest surface the clearance is kept from (obstacles,
        no-overfly columns, keep-out zones, the room's walls and ceiling; not the floor), metres."""
        points = np.asarray(points, dtype=float)
        faces = room_interior_distance(points, np.asarray(self.size_m))
        return np.minimum(faces[..., [0, 1, 2, 3, 5]].min(axis=-1), self.keep_distance(points))

    def speed_limit_m_s(self, points: FloatArray) -> FloatArray:
        """The slow zones' speed cap at points (..., 3) (inf outside every slow zone), m/s."""
        points = np.asarray(points, dtype=float)
        cap = np.full(points.shape[:-1], np.inf)
        for z in self.slow_zones:
            assert z.speed_m_s is not None
            cap = np.where(z.contains(points), np.minimum(cap, z.speed_m_s), cap)
        return cap

    def is_free(self, points: FloatArray, profile: SafetyProfile = NORMAL) -> np.ndarray:
        """Whether points may be on a plan (:meth:`planning_margin` >= 0)."""
        return self.planning_margin(points, profile) >= 0.0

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
        shown = [float(v) for v in point]
        if np.any(p < 0.0) or np.any(p > np.asarray(self.size_m)):
            raise MapError(self.source, key, f"lies outside the room {list(self.size_m)}", shown)
        faces = room_interior_distance(p, np.asarray(self.size_m))
        if faces[[0, 1, 2, 3, 5]].min() < profile.clearance_m or faces[4] < profile.floor_m:
            raise MapError(self.source, key, f"is closer than {profile.clearance_m:.2f} m to a wall or the "
                           f"ceiling, or lower than {profile.floor_m:.2f} m", shown)
        for z in self.keep_out_zones:
            d = float(z.sdf(p))
            if d < profile.clearance_m:
                raise MapError(self.source, key, f"lies inside keep-out zone {z.label} grown by "
                               f"{profile.clearance_m:.2f} m (distance {d:.3f} m)", shown)
        if len(self._planning):
            dist = self._planning.sdf(p)
            i = int(np.argmin(dist))
            if dist[i] < profile.clearance_m:
                name = self.planning_name(i)
                what = (f"the no-overfly column of {name.removesuffix(' (no_overfly)')}"
                        if name.endswith(" (no_overfly)") else name)
                raise MapError(self.source, key, f"lies inside {what} inflated by "
                               f"{profile.clearance_m:.2f} m (distance {dist[i]:.3f} m)", shown)


# ----------------------------------------------------------------------------------------------------
# Loading


def parse_map(data: Any, source: str = "<memory>", profile: SafetyProfile = NORMAL) -> RoomMap:
    """Validate already-loaded YAML data into a :class:`RoomMap`.

    Raises :class:`MapError` for one problem, :class:`~mission.errors.MapErrors` (one line per problem)
    for several; every problem of the document is found in one pass.
    """
    from .mapformat.parse import parse_document

    return parse_document(data, source, profile)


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
    """Read and validate a room map file. Raises :class:`MapError` (one line per problem)."""
    return parse_map(read_yaml_file(path, "map"), str(path), profile)
