"""The SITL's world: what the companion's map does not know (extra obstacles and moving actors).

A world file (YAML) adds to the room map the SITL flies in::

    name: hallway-crossing            # optional
    description: free text            # optional
    map: apartment                    # optional: the map's ``name`` this world belongs to (checked)
    obstacles:                        # the map's obstacle format; lie in the true world only
      - {shape: box, center: [5.0, 3.0], size: [0.5, 0.5], height: 0.9}
    actors:
      - {kind: person, radius: 0.25, height: 1.7, path: [[1, 3], [5, 3]], speed_m_s: 1.0,
         start_s: 5, pauses: [{at: 1, s: 10}], loop: false, start_after: boot}

Actors are vertical cylinders (``radius`` m, from the floor up to ``height`` m) that walk their ``path``
(room frame x, y in metres) at ``speed_m_s``, in simulated seconds from the SITL's start, or with
``start_after: takeoff`` from the vehicle's first takeoff (the moment it first leaves the ground armed; the
SITL says when, in a STATUSTEXT "world: actors start at takeoff, t=S s"; until then such an actor stands at
its first point). A scripted walk then meets the vehicle however long the companion took to start, plan
and arm. Before ``start_s`` an actor stands at its first point; ``pauses`` make it wait ``s`` seconds
each time it reaches path point ``at``; ``loop: true`` walks the path back and forth for ever, else it
stops at the last point.
A path of one point is someone standing still.

Pure: no sockets, clocks or printing. Validation raises :class:`~mission.errors.MapError` (one line:
file, key path, value), like the map loader.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from mission.geometry import Box, Obstacle
from mission.roommap import FieldParser, RoomMap, parse_map, read_yaml_file

_TOP_KEYS = {"name", "description", "map", "obstacles", "actors"}
_ACTOR_KEYS = {"kind", "radius", "height", "path", "speed_m_s", "start_s", "pauses", "loop", "start_after"}
_PAUSE_KEYS = {"at", "s"}
_MAX_FILE_BYTES = 4 * 1024 * 1024


class ActorKind(Enum):
    PERSON = "person"
    PET = "pet"
    OBJECT = "object"


class StartAfter(Enum):
    """What an actor's ``start_s`` counts from."""

    BOOT = "boot"  # the SITL's start (time_boot_ms 0)
    TAKEOFF = "takeoff"  # the vehicle's first takeoff


TAKEOFF_TEXT = "world: actors start at takeoff, t={:.3f} s"  # the SITL's STATUSTEXT (boot seconds)


@dataclass(frozen=True)
class Pause:
    """Wait ``duration_s`` seconds each time the actor reaches path point ``at_index``."""

    at_index: int
    duration_s: float


@dataclass(frozen=True)
class Actor:
    """A moving vertical cylinder; :meth:`position_xy_m` gives where it is at a simulated time."""

    kind: ActorKind
    radius_m: float
    height_m: float
    path_xy_m: tuple[tuple[float, float], ...]
    speed_m_s: float = 1.0
    start_s: float = 0.0
    pauses: tuple[Pause, ...] = ()
    loop: bool = False
    start_after: StartAfter = StartAfter.BOOT
    _knot_t: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _knots: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t, pts = _timeline(self.path_xy_m, self.speed_m_s, self.pauses, self.loop)
        object.__setattr__(self, "_knot_t", tuple(t))
        object.__setattr__(self, "_knots", tuple(pts))

    @property
    def period_s(self) -> float:
        """Duration of one walk (one way without ``loop``, there and back with it), pauses included."""
        return self._knot_t[-1]

    def clock_s(self, boot_s: float, takeoff_s: float | None) -> float:
        """This actor's time at the SITL's ``boot_s``: ``boot_s`` itself, or with ``start_after: takeoff`` the
        seconds since ``takeoff_s`` (minus infinity before the takeoff, or without one)."""
        if self.start_after is StartAfter.BOOT:
            return boot_s
        return -math.inf if takeoff_s is None else boot_s - takeoff_s

    def position_xy_m(self, time_s: float) -> tuple[float, float]:
        """Room-frame (x, y) in metres at time ``time_s`` of the actor's clock (:meth:`clock_s`)."""
        tau = time_s - self.start_s
        knots, times = self._knots, self._knot_t
        period = times[-1]
        if tau <= 0.0 or period <= 0.0:
            return knots[0]
        if self.loop:
            tau = math.fmod(tau, period)
        elif tau >= period:
            return knots[-1]
        i = bisect.bisect_right(times, tau)  # times[i - 1] <= tau < times[i]
        t0, t1 = times[i - 1], times[i]
        (x0, y0), (x1, y1) = knots[i - 1], knots[i]
        f = (tau - t0) / (t1 - t0) if t1 > t0 else 1.0
        return x0 + f * (x1 - x0), y0 + f * (y1 - y0)

    def velocity_xy_m_s(self, time_s: float, dt_s: float = 1e-3) -> tuple[float, float]:
        """Room-frame velocity (m/s) at ``time_s`` of its clock (backward difference over ``dt_s``)."""
        if not math.isfinite(time_s):
            return 0.0, 0.0
        x1, y1 = self.position_xy_m(time_s)
        x0, y0 = self.position_xy_m(time_s - dt_s)
        return (x1 - x0) / dt_s, (y1 - y0) / dt_s


def _timeline(path: tuple[tuple[float, float], ...], speed_m_s: float, pauses: tuple[Pause, ...],
              loop: bool) -> tuple[list[float], list[tuple[float, float]]]:
    """Knot times (s from ``start_s``) and positions of one walk; linear in between."""
    wait = [0.0] * len(path)
    for p in pauses:
        wait[p.at_index] += p.duration_s
    order = list(range(len(path)))
    if loop and len(path) > 1:
        order += list(range(len(path) - 2, -1, -1))  # back to the first point; the cycle then repeats
    times: list[float] = []
    points: list[tuple[float, float]] = []
    t = 0.0
    for k, i in enumerate(order):
        if k > 0:
            a, b = path[order[k - 1]], path[i]
            t += math.hypot(b[0] - a[0], b[1] - a[1]) / speed_m_s
        times.append(t)
        points.append(path[i])
        closes_cycle = loop and k == len(order) - 1 and k > 0  # the first point's pause opens the next
        if wait[i] > 0.0 and not closes_cycle:
            t += wait[i]
            times.append(t)
            points.append(path[i])
    return times, points


@dataclass(frozen=True)
class World:
    """Extra obstacles and actors of one run (room frame ENU, metres)."""

    obstacles: tuple[Obstacle, ...] = ()
    actors: tuple[Actor, ...] = ()
    name: str = ""
    description: str = ""
    source: str = "<memory>"

    def obstacle_names(self) -> list[str]:
        """Collision names of the extra obstacles: ``extra[K] (box|cylinder)``."""
        return [f"extra[{k}] ({'box' if isinstance(o, Box) else 'cylinder'})"
                for k, o in enumerate(self.obstacles)]

    @property
    def starts_at_takeoff(self) -> bool:
        return any(a.start_after is StartAfter.TAKEOFF for a in self.actors)

    def actor_names(self) -> list[str]:
        """Collision names of the actors: ``KIND actors[K]`` (e.g. ``person actors[0]``)."""
        return [f"{a.kind.value} actors[{k}]" for k, a in enumerate(self.actors)]


def with_extras(room_map: RoomMap, world: World) -> RoomMap:
    """The true room: ``room_map``'s obstacles followed by the world's extra obstacles."""
    if not world.obstacles:
        return room_map
    return RoomMap(name=room_map.name, size_m=room_map.size_m, obstacles=room_map.obstacles + world.obstacles,
                   places=room_map.places, start=room_map.start, goal=room_map.goal,
                   description=room_map.description, source=room_map.source)


# ----------------------------------------------------------------------------------------------------
# validation


class _Checker(FieldParser):
    """The map's field parser, plus lower bounds and the actor entries of a world file."""

    def number(self, key: str, value: Any, minimum: float | None = None, strict: bool = False) -> float:
        number = super().number(key, value)
        if minimum is not None and (number <= minimum if strict else number < minimum):
            raise self.fail(key, f"must be {'>' if strict else '>='} {minimum:g}", value)
        return number

    def actor(self, key: str, raw: Any, size_m: tuple[float, float, float]) -> Actor:
        d = self.mapping(key, raw, _ACTOR_KEYS, {"kind", "radius", "height", "path"})
        kinds = [k.value for k in ActorKind]
        if d["kind"] not in kinds:
            raise self.fail(f"{key}.kind", f"unknown kind; expected one of {', '.join(kinds)}", d["kind"])
        radius = self.number(f"{key}.radius", d["radius"], 0.0, strict=True)
        height = self.number(f"{key}.height", d["height"], 0.0, strict=True)
        raw_path = d["path"]
        if not isinstance(raw_path, list) or not raw_path:
            raise self.fail(f"{key}.path", "must be a non-empty list of [x, y] points", raw_path)
        path: list[tuple[float, float]] = []
        for i, p in enumerate(raw_path):
            where = f"{key}.path[{i}]"
            if not isinstance(p, list | tuple) or len(p) != 2:
                raise self.fail(where, "must be a list of 2 numbers", p)
            x, y = (self.number(f"{where}[{j}]", v) for j, v in enumerate(p))
            if not (0.0 <= x <= size_m[0] and 0.0 <= y <= size_m[1]):
                raise self.fail(where, f"lies outside the room {list(size_m[:2])}", [x, y])
            path.append((x, y))
        speed = self.number(f"{key}.speed_m_s", d.get("speed_m_s", 1.0), 0.0, strict=True)
        start = self.number(f"{key}.start_s", d.get("start_s", 0.0), 0.0)
        loop = d.get("loop", False)
        if not isinstance(loop, bool):
            raise self.fail(f"{key}.loop", "must be true or false", loop)
        after = d.get("start_after", StartAfter.BOOT.value)
        if after not in [a.value for a in StartAfter]:
            raise self.fail(f"{key}.start_after", f"must be one of {', '.join(a.value for a in StartAfter)}",
                            after)
        raw_pauses = d.get("pauses", []) or []
        if not isinstance(raw_pauses, list):
            raise self.fail(f"{key}.pauses", "must be a list of {at: INDEX, s: SECONDS}", raw_pauses)
        pauses = []
        for i, rp in enumerate(raw_pauses):
            where = f"{key}.pauses[{i}]"
            pd = self.mapping(where, rp, _PAUSE_KEYS, _PAUSE_KEYS)
            at = pd["at"]
            if isinstance(at, bool) or not isinstance(at, int) or not 0 <= at < len(path):
                raise self.fail(f"{where}.at", f"must be a path index 0..{len(path) - 1}", at)
            pauses.append(Pause(at, self.number(f"{where}.s", pd["s"], 0.0, strict=True)))
        return Actor(ActorKind(d["kind"]), radius, height, tuple(path), speed, start, tuple(pauses), loop,
                     StartAfter(after))


def parse_world(data: Any, room_map: RoomMap, source: str = "<memory>") -> World:
    """Validate loaded YAML ``data`` against ``room_map`` into a :class:`World` (raises MapError)."""
    c = _Checker(source)
    if data is None:
        raise c.fail("", "is empty", has_value=False)
    top = c.mapping("", data, _TOP_KEYS, set())
    name = c.text("name", top["name"]) if "name" in top else Path(source).stem
    description = c.text("description", top["description"]) if "description" in top else ""
    if "map" in top and c.text("map", top["map"]) != room_map.name:
        raise c.fail("map", f"this world is for another map; the SITL flies {room_map.name!r}", top["map"])
    raw_obstacles = top.get("obstacles", []) or []
    if not isinstance(raw_obstacles, list):
        raise c.fail("obstacles", "must be a list", raw_obstacles)
    # the map's own rules (shapes, keys, sizes, inside the room), with this file's name in the errors
    as_map = parse_map({"room": {"size": list(room_map.size_m)}, "obstacles": raw_obstacles}, source)
    raw_actors = top.get("actors", []) or []
    if not isinstance(raw_actors, list):
        raise c.fail("actors", "must be a list", raw_actors)
    actors = tuple(c.actor(f"actors[{i}]", a, room_map.size_m) for i, a in enumerate(raw_actors))
    return World(as_map.obstacles, actors, name, description, source)


def load_world(path: str | Path, room_map: RoomMap) -> World:
    """Read and validate a world file for ``room_map``. Raises MapError with one clear line."""
    return parse_world(read_yaml_file(path, "world", _MAX_FILE_BYTES), room_map, str(path))
