"""The map format of docs/maps.md: walls with doors, names, no-overfly, zones, places with a heading, and
validation that reports every problem, one exact line each."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.errors import MapError, MapErrors
from mission.geometry import Box
from mission.reach import reach_table, unreachable_places
from mission.roommap import load_map, parse_map

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"

# a 6 x 5 x 2.5 m flat: an L-shaped wall with a door on each leg, a sofa, a lamp, a slow and a keep-out zone
FLAT = {
    "name": "flat",
    "room": {"size": [6.0, 5.0, 2.5]},
    "places": {"dock": [0.8, 0.8, 1.0], "desk": {"position": [5.0, 4.0, 1.2], "yaw_deg": 90}},
    "walls": [{"name": "hall wall", "points": [[3.0, 0.0], [3.0, 3.0], [6.0, 3.0]], "thickness": 0.1,
               "height": 2.5, "doors": [{"at": 1.5, "width": 0.9, "height": 2.0},
                                        {"at": 4.5, "width": 0.8}]}],
    "obstacles": [{"name": "sofa", "shape": "box", "center": [1.5, 4.2], "size": [1.6, 0.8], "height": 0.8,
                   "no_overfly": True},
                  {"name": "lamp", "shape": "cylinder", "center": [0.5, 2.5], "radius": 0.2, "height": 1.6}],
    "zones": [{"name": "by the sofa", "kind": "slow", "polygon": [[0.5, 3.2], [2.5, 3.2], [2.5, 4.9], [0.5, 4.9]],
               "speed_m_s": 0.3},
              {"name": "cables", "kind": "keep_out", "polygon": [[4.0, 0.3], [5.5, 0.3], [5.5, 1.0]], "top": 0.8}],
}


def flat(**changes):  # type: ignore[no-untyped-def]
    data = copy.deepcopy(FLAT)
    data.update(changes)
    return data


def test_the_flat_parses_walls_into_boxes_split_around_doors_with_lintels():
    m = parse_map(FLAT, "flat.yaml")
    walls = [o for o, n in zip(m.obstacles, m.obstacle_names, strict=True) if n == "hall wall"]
    # leg 1 (x = 3, y 0..3, lengthened by 0.05 at the corner): 0..1.05 | door 1.05..1.95 (lintel 2.0..2.5) |
    # 1.95..3.05; leg 2 (y = 3, x 3..6, from 2.95): 2.95..4.1 | door 4.1..4.9, full height | 4.9..6.0
    expected = [Box((3.0, 0.525), (0.1, 1.05), 2.5), Box((3.0, 1.5), (0.1, 0.9), 0.5, 0.0, 2.0),
                Box((3.0, 2.5), (0.1, 1.1), 2.5), Box((3.525, 3.0), (1.15, 0.1), 2.5),
                Box((5.45, 3.0), (1.1, 0.1), 2.5)]
    assert len(walls) == len(expected)
    for got, want in zip(walls, expected, strict=True):
        assert got.center_xy_m == pytest.approx(want.center_xy_m) and got.size_xy_m == pytest.approx(want.size_xy_m)
        assert (got.height_m, got.base_m, got.yaw_rad) == pytest.approx((want.height_m, want.base_m, 0.0))
    assert m.obstacle_names[:2] == ("sofa", "lamp") and m.no_overfly == (0,)
    assert m.places["desk"] == (5.0, 4.0, 1.2) and m.place_yaw_deg == {"desk": 90.0}
    assert m.place_yaw_rad("desk") == pytest.approx(np.pi / 2) and m.place_yaw_rad("dock") is None


def test_the_shipped_apartment_keeps_its_old_geometry():
    """The rewrite (walls with doors, names) is the same 14 boxes and cylinders as the flat list it replaced."""
    m = load_map(ROOMS / "apartment.yaml")
    old_walls = [((6.0, 0.775), (0.12, 1.55)), ((6.0, 5.225), (0.12, 5.55)), ((7.275, 5.0), (2.55, 0.12)),
                 ((10.725, 5.0), (2.55, 0.12))]
    walls = m.obstacles[10:]
    assert len(m.obstacles) == 14 and len(walls) == 4
    for o, (center, size) in zip(walls, old_walls, strict=True):
        assert isinstance(o, Box) and o.center_xy_m == pytest.approx(center) and o.size_xy_m == pytest.approx(size)
        assert (o.height_m, o.base_m, o.yaw_rad) == (2.6, 0.0, 0.0)
    assert [m.name_of(i) for i in m.no_overfly] == ["sofa", "dining table", "bed"]
    assert [(z.label, z.speed_m_s) for z in m.slow_zones] == [("by the sofa", 0.5), ("by the bed", 0.3)]


def test_a_keep_out_zone_counts_with_its_exact_prism_and_a_slow_zone_caps_speed():
    m = parse_map(FLAT, "flat.yaml")
    inside, beside, above = [5.0, 0.5, 0.4], [5.0, 0.5 - 0.2 - 0.3, 0.4], [5.0, 0.5, 0.8 + 0.5]
    margins = m.clearance_margin(np.array([inside, above]))
    assert margins[0] < -0.35 and margins[1] == pytest.approx(0.5 - 0.35)
    assert m.clearance_margin(np.array([beside]))[0] < 0.0  # 0.2 m from the edge y = 0.3
    caps = m.speed_limit_m_s(np.array([[1.5, 3.5, 1.0], [4.0, 4.0, 1.0]]))
    assert caps[0] == 0.3 and caps[1] == np.inf


def _problems(data, source="m.yaml"):  # type: ignore[no-untyped-def]
    """The lines ``mission map check`` prints: every problem of the file, else every place the route search
    cannot reach from the dock."""
    try:
        room_map = parse_map(data, source)
    except MapError as err:
        return [p.line for p in err.problems]
    return [p.line for p in unreachable_places(room_map)]


def _edit(path, value):  # type: ignore[no-untyped-def]
    data = copy.deepcopy(FLAT)
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    if isinstance(node, list):
        node[int(keys[-1])] = value
    else:
        node[keys[-1]] = value
    return data


RULES = [
    ("named obstacle in the key", _edit("obstacles.0.height", -0.2),
     "m.yaml: obstacles[sofa].height: must be > 0 (got -0.2)"),
    ("no_overfly not a flag", _edit("obstacles.0.no_overfly", "yes"),
     "m.yaml: obstacles[sofa].no_overfly: must be true or false (got 'yes')"),
    ("obstacle partly outside", _edit("obstacles.0.center", [0.5, 4.2]),
     "m.yaml: obstacles[sofa]: lies partly outside the room: its footprint spans x -0.3 to 1.3 m, y 3.8 to 4.6 m; "
     "the room is 6 x 5 m (got [0.5, 4.2])"),
    ("obstacle wholly outside", _edit("obstacles.1.center", [9.0, 2.5]),
     "m.yaml: obstacles[lamp]: lies wholly outside the room (got [9.0, 2.5])"),
    ("obstacle through the ceiling", _edit("obstacles.1.height", 2.77),
     "m.yaml: obstacles[lamp]: goes through the ceiling: its top is at 2.77 m, the ceiling at 2.5 m (base + "
     "height) (got 2.77)"),
    ("obstacle below the floor", _edit("obstacles.1.base", -0.1),
     "m.yaml: obstacles[lamp].base: is below the floor (got -0.1)"),
    ("door does not fit its segment", _edit("walls.0.doors.1.at", 3.2),
     "m.yaml: walls[hall wall].doors[1]: does not fit its wall segment: a 0.8 m door centred at 3.2 m needs "
     "2.8 to 3.6 m, segment 1 spans 3 to 6 m (got {'at': 3.2, 'width': 0.8})"),
    ("door off the wall", _edit("walls.0.doors.1.at", 6.5),
     "m.yaml: walls[hall wall].doors[1].at: is not on the wall: the wall is 6 m long (got 6.5)"),
    ("door higher than its wall", _edit("walls.0.doors.0.height", 2.6),
     "m.yaml: walls[hall wall].doors[0].height: is higher than its wall (2.5 m) (got 2.6)"),
    ("doors overlap", _edit("walls.0.doors.1", {"at": 1.9, "width": 0.5}),
     "m.yaml: walls[hall wall].doors: the doors at 1.5 m and 1.9 m overlap"),
    ("wall through the ceiling", _edit("walls.0.height", 3.0),
     "m.yaml: walls[hall wall].height: goes through the ceiling: its top is at 3 m, the ceiling at 2.5 m (got 3.0)"),
    ("wall point outside", _edit("walls.0.points", [[3.0, 0.0], [3.0, 3.0], [7.0, 3.0]]),
     "m.yaml: walls[hall wall].points[2]: lies outside the room 6 x 5 m (got [7.0, 3.0])"),
    ("wall repeats a point", _edit("walls.0.points", [[3.0, 0.0], [3.0, 0.0], [3.0, 3.0], [6.0, 3.0]]),
     "m.yaml: walls[hall wall].points[1]: repeats points[0]; a segment needs two different points (got [3.0, 0.0])"),
    ("zone kind", _edit("zones.1.kind", "forbidden"),
     "m.yaml: zones[cables].kind: unknown kind; expected one of keep_out, slow (got 'forbidden')"),
    ("slow zone without speed", _edit("zones.0", {"name": "z", "kind": "slow", "polygon": [[1, 1], [2, 1], [2, 2]]}),
     "m.yaml: zones[z].speed_m_s: is required for a slow zone"),
    ("zone polygon crosses itself", _edit("zones.1.polygon", [[4.0, 0.3], [5.5, 1.0], [5.5, 0.3], [4.0, 1.0]]),
     "m.yaml: zones[cables].polygon: edges 0 and 2 cross; the polygon must be simple"),
    ("zone top under its base", _edit("zones.1.top", -1.0),
     "m.yaml: zones[cables].top: must be above base (0 m) (got -1.0)"),
    ("zone outside the room", _edit("zones.1.polygon", [[4.0, 0.3], [6.5, 0.3], [5.5, 1.0]]),
     "m.yaml: zones[cables].polygon[1]: lies outside the room 6 x 5 m (got [6.5, 0.3])"),
    ("place yaw not a number", _edit("places.desk.yaw_deg", "north"),
     "m.yaml: places.desk.yaw_deg: must be a number, not str (got 'north')"),
    ("place mapping without position", _edit("places.desk", {"yaw_deg": 90}),
     "m.yaml: places.desk.position: is required"),
    ("place in a keep-out zone", _edit("places.desk.position", [5.0, 0.5, 0.5]),
     "m.yaml: places.desk: lies inside keep-out zone cables grown by 0.35 m (distance -0.200 m) (got [5.0, 0.5, 0.5])"),
    ("place over the no-overfly sofa", _edit("places.desk.position", [1.5, 4.2, 1.5]),
     "m.yaml: places.desk: lies inside the no-overfly column of sofa inflated by 0.35 m (distance -0.400 m) "
     "(got [1.5, 4.2, 1.5])"),
    ("duplicate name", _edit("obstacles.1.name", "sofa"),
     "m.yaml: obstacles[1].name: is already the name of obstacles[0] (got 'sofa')"),
    # the document and its collections
    ("key not a string", {**FLAT, 3: "three"}, "m.yaml: <top>: keys must be strings (got 3)"),
    ("obstacle key not a string", flat(obstacles=[{**FLAT["obstacles"][0], 1: 2}, FLAT["obstacles"][1]]),
     "m.yaml: obstacles[sofa]: keys must be strings (got 1)"),
    ("obstacle entry not a mapping", _edit("obstacles.1", "lamp"),
     "m.yaml: obstacles[1]: must be a mapping, not str (got 'lamp')"),
    ("obstacle name not text", _edit("obstacles.1.name", 3),
     "m.yaml: obstacles[1].name: must be a string, not int (got 3)"),
    ("obstacle yaw not a number", _edit("obstacles.0.yaw_deg", "east"),
     "m.yaml: obstacles[sofa].yaw_deg: must be a number, not str (got 'east')"),
    ("obstacle centre with three numbers", _edit("obstacles.0.center", [1.5, 4.2, 0.0]),
     "m.yaml: obstacles[sofa].center: must be a list of 2 numbers (got [1.5, 4.2, 0.0])"),
    ("walls not a list", _edit("walls", {"points": [[3.0, 0.0], [3.0, 3.0]]}),
     "m.yaml: walls: must be a list (got {'points': [[3.0, 0.0], [3.0, 3.0]]})"),
    ("zones not a list", _edit("zones", "none"), "m.yaml: zones: must be a list (got 'none')"),
    ("zone entry not a mapping", _edit("zones.1", "cables"),
     "m.yaml: zones[1]: must be a mapping, not str (got 'cables')"),
    ("description not text", flat(description=5), "m.yaml: description: must be a string, not int (got 5)"),
    ("unknown room key", _edit("room.colour", "red"), "m.yaml: room.colour: unknown key; expected one of size"),
    # walls and doors
    ("wall base below the floor", _edit("walls.0.base", -0.1),
     "m.yaml: walls[hall wall].base: is below the floor (got -0.1)"),
    ("wall with one point", _edit("walls.0.points", [[3.0, 0.0]]),
     "m.yaml: walls[hall wall].points: must be a list of at least 2 [x, y] points (got [[3.0, 0.0]])"),
    ("wall point not a pair", _edit("walls.0.points", [[3.0, 0.0], [3.0], [6.0, 3.0]]),
     "m.yaml: walls[hall wall].points[1]: must be a list of 2 numbers (got [3.0])"),
    ("wall thickness zero", _edit("walls.0.thickness", 0), "m.yaml: walls[hall wall].thickness: must be > 0 (got 0)"),
    ("doors not a list", _edit("walls.0.doors", {"at": 1.5, "width": 0.9}),
     "m.yaml: walls[hall wall].doors: must be a list of {at, width, height} (got {'at': 1.5, 'width': 0.9})"),
    ("door not a mapping", _edit("walls.0.doors.1", 4.5),
     "m.yaml: walls[hall wall].doors[1]: must be a mapping, not float (got 4.5)"),
    ("door without width", _edit("walls.0.doors.1", {"at": 4.5}),
     "m.yaml: walls[hall wall].doors[1].width: is required"),
    ("door unknown key", _edit("walls.0.doors.1.colour", "red"),
     "m.yaml: walls[hall wall].doors[1].colour: unknown key; expected one of at, height, width"),
    # zones
    ("zone base below the floor", _edit("zones.1.base", -0.2),
     "m.yaml: zones[cables].base: is below the floor (got -0.2)"),
    ("zone top above the ceiling", _edit("zones.1.top", 3.0),
     "m.yaml: zones[cables].top: is above the ceiling (2.5 m) (got 3.0)"),
    ("keep-out zone with a speed", _edit("zones.1.speed_m_s", 0.3),
     "m.yaml: zones[cables].speed_m_s: only a slow zone has a speed (got 0.3)"),
    ("slow zone speed zero", _edit("zones.0.speed_m_s", 0),
     "m.yaml: zones[by the sofa].speed_m_s: must be > 0 (got 0)"),
    ("slow zone speed negative", _edit("zones.0.speed_m_s", -0.3),
     "m.yaml: zones[by the sofa].speed_m_s: must be > 0 (got -0.3)"),
    ("zone polygon on a line", _edit("zones.1.polygon", [[4.0, 0.3], [5.0, 0.3], [5.5, 0.3]]),
     "m.yaml: zones[cables].polygon: encloses no area (got [[4.0, 0.3], [5.0, 0.3], [5.5, 0.3]])"),
    ("zone polygon with two points", _edit("zones.1.polygon", [[4.0, 0.3], [5.5, 0.3]]),
     "m.yaml: zones[cables].polygon: must be a list of at least 3 [x, y] points (got [[4.0, 0.3], [5.5, 0.3]])"),
    ("zone polygon not a list", _edit("zones.1.polygon", "square"),
     "m.yaml: zones[cables].polygon: must be a list of at least 3 [x, y] points (got 'square')"),
    ("zone without kind", _edit("zones.1", {"name": "cables", "polygon": [[4.0, 0.3], [5.5, 0.3], [5.5, 1.0]]}),
     "m.yaml: zones[cables].kind: is required"),
    # places, start and goal
    ("places not a mapping", _edit("places", [[0.8, 0.8, 1.0]]),
     "m.yaml: places: must be a mapping of name: [x, y, z] or name: {position: [x, y, z], yaw_deg: A} "
     "(got [[0.8, 0.8, 1.0]])"),
    ("empty place name", flat(places={**FLAT["places"], "": [1.0, 1.0, 1.0]}),
     "m.yaml: places: place names must be non-empty strings (got '')"),
    ("place name not a string", flat(places={**FLAT["places"], 7: [1.0, 1.0, 1.0]}),
     "m.yaml: places: place names must be non-empty strings (got 7)"),
    ("place unknown key", _edit("places.desk.colour", "red"),
     "m.yaml: places.desk.colour: unknown key; expected one of position, yaw_deg"),
    ("place by the lamp", _edit("places.desk.position", [0.5, 2.5, 1.0]),
     "m.yaml: places.desk: lies inside lamp inflated by 0.35 m (distance -0.200 m) (got [0.5, 2.5, 1.0])"),
    ("place under the ceiling", _edit("places.desk.position", [5.0, 4.0, 2.4]),
     "m.yaml: places.desk: is closer than 0.35 m to a wall or the ceiling, or lower than 0.20 m (got [5.0, 4.0, 2.4])"),
    ("goal outside the room", flat(goal=[5.0, 6.0, 1.0]),
     "m.yaml: goal: lies outside the room [6.0, 5.0, 2.5] (got [5.0, 6.0, 1.0])"),
    # reach: what the route search from the dock finds (mission map check, after the file itself is valid)
    ("a wall without a door", {"room": {"size": [6.0, 3.0, 2.5]},
                               "places": {"dock": [1.0, 1.5, 1.0], "far": [5.0, 1.5, 1.0]},
                               "walls": [{"name": "partition", "points": [[3.0, 0.0], [3.0, 3.0]]}]},
     "m.yaml: places.far: cannot be reached from the dock: no opening at all leads there, not even one 0.10 m wide "
     "(got [5.0, 1.5, 1.0])"),
    ("places but no dock", {"room": {"size": [6.0, 3.0, 2.5]}, "places": {"desk": [1.0, 1.5, 1.0]}},
     "m.yaml: places.dock: is needed to check that the places can be reached (or give the map a start)"),
]


@pytest.mark.parametrize("label,data,expected", RULES, ids=[r[0] for r in RULES])
def test_every_rule_gives_its_exact_line(label, data, expected):
    assert _problems(data) == [expected]


def test_without_a_dock_the_reach_table_and_the_dock_say_so_in_one_line():
    m = parse_map({"room": {"size": [6.0, 3.0, 2.5]}, "places": {"desk": [1.0, 1.5, 1.0]}}, "m.yaml")
    expected = "m.yaml: places.dock: the map has neither places.dock nor start"
    with pytest.raises(MapError) as info:
        reach_table(m, iterations=1)
    assert str(info.value) == expected
    with pytest.raises(MapError) as info:
        _ = m.dock
    assert str(info.value) == expected


def test_an_unknown_place_names_the_known_ones():
    with pytest.raises(MapError) as info:
        parse_map(FLAT, "m.yaml").resolve("sofa")
    assert str(info.value) == "m.yaml: places: no place named 'sofa' and not X,Y,Z; places are desk, dock"


def test_numbers_print_as_plain_numbers():
    data = _edit("obstacles.1.radius", np.float64(-0.85))
    assert _problems(data) == ["m.yaml: obstacles[lamp].radius: must be > 0 (got -0.85)"]
    err = MapError("m.yaml", "x", "bad", (np.float64(0.85), np.int64(2)))
    assert str(err) == "m.yaml: x: bad (got [0.85, 2])"


def test_every_problem_is_reported_and_the_single_error_api_still_works():
    data = copy.deepcopy(FLAT)
    data["obstacles"][0]["height"] = 0  # 1
    data["obstacles"][1]["center"] = [5.9, 2.5]  # 2: partly outside
    data["walls"][0]["doors"][1]["at"] = 3.2  # 3: does not fit
    data["zones"][0]["speed_m_s"] = -1  # 4
    data["places"]["desk"] = [5.0, 9.0, 1.0]  # 5: outside the room
    with pytest.raises(MapErrors) as info:
        parse_map(data, "m.yaml")
    err = info.value
    assert isinstance(err, MapError) and len(err.problems) == 5
    keys = [p.key for p in err.problems]
    # fields first (in file order), then what lies where, then the places
    assert keys == ["obstacles[sofa].height", "walls[hall wall].doors[1]", "zones[by the sofa].speed_m_s",
                    "obstacles[lamp]", "places.desk"]
    assert str(err).splitlines() == [p.line for p in err.problems]
    assert (err.file, err.key) == ("m.yaml", "obstacles[sofa].height")  # the first problem's, for old callers


def test_imported_maps_keep_their_origin_note():
    m = parse_map(flat(imported_from={"format": "nav2", "offset_m": [1.0, 2.0], "yaw_deg": 0.0}), "m.yaml")
    assert m.imported_from == {"format": "nav2", "offset_m": [1.0, 2.0], "yaw_deg": 0.0}
    assert _problems(flat(imported_from="nav2")) == ["m.yaml: imported_from: must be a mapping (got 'nav2')"]


def test_world_files_and_map_updates_still_see_the_first_problem(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(_edit("obstacles.0.height", -0.2)))
    with pytest.raises(MapError, match=r"obstacles\[sofa\]\.height: must be > 0"):
        load_map(path)
