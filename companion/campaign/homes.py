"""Random homes in the room-map format (docs/maps.md), drawn from a seeded ``numpy.random.Generator``.

A home is one rectangular flat split into 2-4 rooms by interior walls with doors, furnished with boxes and
cylinders of realistic sizes (low tables the drone may fly over, tall shelves it cannot, seats and beds
``no_overfly``), with a dock and 2-4 places. Every home returned passes the map validation
(:func:`mission.roommap.parse_map`) and every place is reachable from the dock
(:func:`mission.reach.unreachable_places`); a draw that fails either is discarded and the next draw of the
same generator is taken, so a seed always gives the same home. The distribution (every range and
probability) is documented in docs/campaign.md; the constants below are its single source. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from mission.broadphase import ClearanceField
from mission.errors import MapError
from mission.graph import free_route
from mission.reach import ROUTE_MARGIN_M, targets
from mission.roommap import RoomMap, parse_map
from mission.safety import NORMAL

FLAT_X_M = (6.0, 12.0)
FLAT_Y_M = (5.0, 9.0)
FLAT_Z_M = (2.4, 2.8)
ROOMS_P = {2: 0.4, 3: 0.35, 4: 0.25}  # number of rooms -> probability
MIN_ROOM_M = 2.5  # no room narrower than this in x or y
WALL_THICKNESS_M = (0.10, 0.15)
DOOR_WIDTH_M = (0.8, 1.0)
DOOR_HEIGHT_M = (2.0, 2.2)  # capped at the ceiling
DOOR_END_M = 0.3  # a door's edge keeps this far from its segment's ends
FURNITURE_PER_ROOM = (1, 3)  # inclusive
PLACES = (2, 4)  # inclusive, besides the dock
PLACE_Z_M = (0.9, 1.3)
DOCK_Z_M = 1.0
DOOR_KEEP_M = 1.0  # no furniture within this of a door's centre (footprint to centre)
FREE_MARGIN_M = 0.25  # places and the dock keep this beyond the clearance from every obstacle and wall
MAX_DRAWS = 200

# name, shape, footprint x range (or radius), footprint y range, height range (or None: from the ceiling),
# no_overfly, weight. Heights of "tall" pieces are the ceiling minus 0.2-0.5 m: too little room above.
CATALOGUE: tuple[tuple[str, str, tuple[float, float], tuple[float, float], tuple[float, float] | None,
                       bool, float], ...] = (
    ("coffee table", "box", (0.8, 1.2), (0.5, 0.7), (0.40, 0.50), False, 1.0),
    ("desk", "box", (1.0, 1.6), (0.6, 0.8), (0.72, 0.78), False, 1.0),
    ("dining table", "box", (1.2, 1.8), (0.8, 1.0), (0.72, 0.78), True, 1.0),
    ("sofa", "box", (1.6, 2.2), (0.8, 1.0), (0.75, 0.90), True, 1.0),
    ("armchair", "box", (0.7, 0.9), (0.7, 0.9), (0.80, 1.00), True, 1.0),
    ("bed", "box", (1.4, 2.0), (1.9, 2.1), (0.50, 0.65), True, 0.8),
    ("shelf", "box", (0.3, 0.4), (0.8, 1.6), None, False, 1.0),
    ("wardrobe", "box", (0.55, 0.65), (1.0, 1.8), None, False, 0.6),
    ("floor lamp", "cylinder", (0.15, 0.25), (0.0, 0.0), (1.5, 1.8), False, 0.8),
    ("plant", "cylinder", (0.2, 0.35), (0.0, 0.0), (0.6, 1.4), False, 0.8),
)
TALL_GAP_M = (0.2, 0.5)


@dataclass(frozen=True)
class Cell:
    """One room: its rectangle in the flat, metres, and its name."""

    name: str
    x0_m: float
    y0_m: float
    x1_m: float
    y1_m: float


@dataclass(frozen=True)
class Home:
    """One generated home: its map document, the YAML text, and the validated map."""

    document: dict[str, Any]
    yaml_text: str
    room_map: RoomMap
    cells: tuple[Cell, ...]  # the rooms, as rectangles
    draws: int  # how many draws of the generator it took (1 when the first was valid)

    @property
    def places(self) -> tuple[str, ...]:
        """The places a mission may fly to (every place but the dock), in file order."""
        return tuple(p for p in self.room_map.places if p != "dock")


def _u(rng: np.random.Generator, lo_hi: tuple[float, float], digits: int = 2) -> float:
    return round(float(rng.uniform(lo_hi[0], lo_hi[1])), digits)


def _layout(rng: np.random.Generator, size: tuple[float, float, float]
            ) -> tuple[list[Cell], list[dict[str, Any]], list[tuple[float, float]]]:
    """Rooms, interior walls (with doors) and door centres of a flat of ``size`` (x, y, z) metres."""
    sx, sy, sz = size
    n = int(rng.choice(list(ROOMS_P), p=list(ROOMS_P.values())))
    a = _u(rng, (MIN_ROOM_M, sx - MIN_ROOM_M), 1)  # the west | east wall
    walls: list[dict[str, Any]] = []
    doors: list[tuple[float, float]] = []

    def wall(name: str, p0: tuple[float, float], p1: tuple[float, float], lo: float, hi: float) -> None:
        """A straight wall with one door whose centre lies in [lo, hi] along it (metres from p0)."""
        width = _u(rng, DOOR_WIDTH_M)
        span_lo, span_hi = lo + width / 2 + DOOR_END_M, hi - width / 2 - DOOR_END_M
        at = _u(rng, (span_lo, max(span_lo, span_hi)))
        door = {"at": at, "width": width, "height": min(_u(rng, DOOR_HEIGHT_M), sz)}
        walls.append({"name": name, "points": [list(p0), list(p1)], "thickness": _u(rng, WALL_THICKNESS_M),
                      "height": sz, "doors": [door]})
        length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        t = at / length
        doors.append((round(p0[0] + t * (p1[0] - p0[0]), 3), round(p0[1] + t * (p1[1] - p0[1]), 3)))

    if n == 2:
        wall("middle wall", (a, 0.0), (a, sy), 0.0, sy)
        return [Cell("west", 0.0, 0.0, a, sy), Cell("east", a, 0.0, sx, sy)], walls, doors
    b = _u(rng, (MIN_ROOM_M - 0.5, sy - MIN_ROOM_M + 0.5), 1)  # the east rooms' dividing wall
    if n == 3:
        wall("middle wall", (a, 0.0), (a, sy), 0.0, sy)
        wall("east wall", (a, b), (sx, b), 0.0, sx - a)
        return [Cell("west", 0.0, 0.0, a, sy), Cell("south-east", a, 0.0, sx, b),
                Cell("north-east", a, b, sx, sy)], walls, doors
    c = _u(rng, (MIN_ROOM_M - 0.5, sy - MIN_ROOM_M + 0.5), 1)  # the west rooms' dividing wall
    low = min(b, c)
    wall("middle wall", (a, 0.0), (a, sy), 0.0, low)  # its door joins the two south rooms
    wall("east wall", (a, b), (sx, b), 0.0, sx - a)
    wall("west wall", (0.0, c), (a, c), 0.0, a)
    return [Cell("south-west", 0.0, 0.0, a, c), Cell("north-west", 0.0, c, a, sy),
            Cell("south-east", a, 0.0, sx, b), Cell("north-east", a, b, sx, sy)], walls, doors


def _piece(rng: np.random.Generator, cell: Cell, size_z: float, placed: list[tuple[float, ...]],
           doors: list[tuple[float, float]]) -> dict[str, Any] | None:
    """One piece of furniture drawn from the catalogue, inside ``cell`` and clear of doors and the pieces
    already ``placed`` (footprint boxes x0, y0, x1, y1); None when 20 tries find no spot."""
    weights = np.array([c[6] for c in CATALOGUE])
    kind, shape, fx, fy, fz, no_overfly, _w = CATALOGUE[int(rng.choice(len(CATALOGUE), p=weights / weights.sum()))]
    height = _u(rng, fz) if fz is not None else round(size_z - _u(rng, TALL_GAP_M), 2)
    if shape == "box":
        w, d = _u(rng, fx), _u(rng, fy)
        if rng.random() < 0.5:
            w, d = d, w
        hx, hy = w / 2, d / 2
    else:
        r = _u(rng, fx)
        hx = hy = r
    inset = 0.15  # from the room's walls (their half thickness and a little air)
    for _ in range(20):
        lo_x, hi_x = cell.x0_m + inset + hx, cell.x1_m - inset - hx
        lo_y, hi_y = cell.y0_m + inset + hy, cell.y1_m - inset - hy
        if lo_x >= hi_x or lo_y >= hi_y:
            return None
        cx, cy = _u(rng, (lo_x, hi_x)), _u(rng, (lo_y, hi_y))
        box = (cx - hx, cy - hy, cx + hx, cy + hy)
        if any(np.hypot(max(box[0] - dx, 0, dx - box[2]), max(box[1] - dy, 0, dy - box[3])) < DOOR_KEEP_M
               for dx, dy in doors):
            continue
        if any(box[0] < p[2] + 0.1 and p[0] < box[2] + 0.1 and box[1] < p[3] + 0.1 and p[1] < box[3] + 0.1
               for p in placed):
            continue
        placed.append(box)
        entry: dict[str, Any] = {"name": kind, "shape": shape, "center": [cx, cy]}
        if shape == "box":
            entry["size"] = [round(2 * hx, 2), round(2 * hy, 2)]
        else:
            entry["radius"] = hx
        entry["height"] = height
        if no_overfly:
            entry["no_overfly"] = True
        return entry
    return None


def _free_point(rng: np.random.Generator, room_map: RoomMap, cell: Cell, z_m: float,
                taken: list[tuple[float, float, float]]) -> tuple[float, float, float] | None:
    """A hover point in ``cell`` at ``z_m`` that keeps FREE_MARGIN_M beyond the clearance from everything
    (checked also at 0.5 m, so the floor below is free to take off and land), 1.5 m from points taken."""
    for _ in range(40):
        p = (_u(rng, (cell.x0_m + 0.5, cell.x1_m - 0.5)), _u(rng, (cell.y0_m + 0.5, cell.y1_m - 0.5)), z_m)
        probes = np.array([p, (p[0], p[1], 0.5)])
        if float(np.min(room_map.planning_margin(probes))) < FREE_MARGIN_M:
            continue
        if any(np.hypot(p[0] - q[0], p[1] - q[1]) < 1.5 for q in taken):
            continue
        return p
    return None


def _draw_once(rng: np.random.Generator) -> tuple[dict[str, Any], list[Cell]] | None:
    """One draw of a home document (None when furniture or places found no room: the caller redraws)."""
    size = (_u(rng, FLAT_X_M, 1), _u(rng, FLAT_Y_M, 1), _u(rng, FLAT_Z_M, 2))
    cells, walls, doors = _layout(rng, size)
    placed: list[tuple[float, ...]] = []
    obstacles: list[dict[str, Any]] = []
    counts: dict[str, int] = {}
    for cell in cells:
        for _ in range(int(rng.integers(FURNITURE_PER_ROOM[0], FURNITURE_PER_ROOM[1] + 1))):
            piece = _piece(rng, cell, size[2], placed, doors)
            if piece is None:
                continue
            counts[piece["name"]] = counts.get(piece["name"], 0) + 1
            if counts[piece["name"]] > 1:
                piece["name"] = f"{piece['name']} {counts[piece['name']]}"
            obstacles.append(piece)
    doc: dict[str, Any] = {"name": "home", "room": {"size": list(size)}, "walls": walls, "obstacles": obstacles}
    try:
        bare = parse_map({**doc, "places": {}}, "<home>")
    except MapError:
        return None
    dock_cell = cells[int(rng.integers(len(cells)))]
    taken: list[tuple[float, float, float]] = []
    dock = _free_point(rng, bare, dock_cell, DOCK_Z_M, taken)
    if dock is None:
        return None
    taken.append(dock)
    places: dict[str, list[float]] = {"dock": list(dock)}
    n_places = int(rng.integers(PLACES[0], PLACES[1] + 1))
    order = [cells[int(i)] for i in rng.permutation(len(cells))]
    for k in range(n_places):
        cell = order[k % len(order)]
        p = _free_point(rng, bare, cell, _u(rng, PLACE_Z_M), taken)
        if p is None:
            continue
        taken.append(p)
        places[f"{cell.name}-{k + 1}"] = list(p)
    if len(places) - 1 < PLACES[0]:
        return None
    return {"name": doc["name"], "room": doc["room"], "places": places, "walls": walls,
            "obstacles": obstacles}, cells


def all_reachable(room_map: RoomMap) -> bool:
    """Whether the route search of ``mission map check`` (:mod:`mission.reach`: the same field, margin and
    targets) reaches every place from the dock; without the explanation of what blocks, which a redraw
    does not need."""
    field = ClearanceField.build(room_map, NORMAL.tight())
    dock = np.asarray(room_map.places["dock"])
    return all(free_route(field, dock, np.asarray(goal), margin_m=ROUTE_MARGIN_M) is not None
               for _key, goal in targets(room_map))


def generate_home(rng: np.random.Generator, name: str = "home") -> Home:
    """The next valid home of ``rng``: draws until one passes validation and reachability (at most
    MAX_DRAWS; raises RuntimeError beyond, which the documented distribution makes practically impossible)."""
    for draws in range(1, MAX_DRAWS + 1):
        drawn = _draw_once(rng)
        if drawn is None:
            continue
        doc, cells = drawn
        doc["name"] = name
        text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)
        try:
            room_map = parse_map(yaml.safe_load(text), f"<{name}>")
        except MapError:
            continue
        if not all_reachable(room_map):
            continue
        return Home(doc, text, room_map, tuple(cells), draws)
    raise RuntimeError(f"no valid home in {MAX_DRAWS} draws")
