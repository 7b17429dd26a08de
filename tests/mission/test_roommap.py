"""Room map format: the shipped maps load, and every validation rule gives one clear line and exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mission.errors import MapError
from mission.geometry import Box, Cylinder
from mission.roommap import load_map, parse_map, read_yaml_file

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"
GOOD = {
    "name": "t",
    "room": {"size": [6.0, 5.0, 2.5]},
    "start": [1.0, 1.0, 1.0],
    "goal": [5.0, 4.0, 1.0],
    "places": {"dock": [1.0, 1.0, 1.0], "chair": [3.0, 4.0, 1.2]},
    "obstacles": [
        {"shape": "cylinder", "center": [3.0, 2.0], "radius": 0.3, "height": 1.5},
        {"shape": "box", "center": [4.5, 1.5], "size": [0.8, 0.4], "height": 0.7, "yaw_deg": 30, "base": 0.1},
    ],
}


def _with(path: str, value):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    keys = path.split(".")
    node = data
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last = keys[-1]
    if value is _DELETE:
        del node[last]
    elif isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


_DELETE = object()


@pytest.mark.parametrize("name", ["apartment", "paper-35", "paper-50"])
def test_shipped_maps_load(name):
    m = load_map(ROOMS / f"{name}.yaml")
    assert m.name == name
    assert len(m.obstacles) in (14, 35, 50)
    assert m.dock in m.places.values() or m.dock == m.start


def test_good_map_parses_into_frozen_values():
    m = parse_map(GOOD, "good.yaml")
    assert isinstance(m.obstacles[0], Cylinder) and isinstance(m.obstacles[1], Box)
    assert m.obstacles[1].base_m == pytest.approx(0.1) and m.obstacles[1].top_m == pytest.approx(0.8)
    assert m.resolve("chair") == (3.0, 4.0, 1.2)
    assert m.resolve("2.5,1,1") == (2.5, 1.0, 1.0)
    with pytest.raises(AttributeError):
        m.name = "other"  # type: ignore[misc]
    with pytest.raises(TypeError):
        m.places["x"] = (0, 0, 0)  # type: ignore[index]


BROKEN = [
    ("unknown top key", _with("colour", "red"),
     "colour: unknown key; expected one of description, goal, imported_from, name, obstacles, places, room, start, "
     "walls, zones"),
    ("unknown obstacle key", _with("obstacles.0.colour", "red"),
     "obstacles[0].colour: unknown key; expected one of base, center, height, name, no_overfly, radius, shape"),
    ("missing room", _with("room", _DELETE), "room: is required"),
    ("room not a mapping", _with("room", [1, 2, 3]), "room: must be a mapping, not list (got [1, 2, 3])"),
    ("size wrong length", _with("room.size", [1, 2]), "room.size: must be a list of 3 numbers (got [1, 2])"),
    ("size string", _with("room.size", [6, "five", 2.5]), "room.size[1]: must be a number, not str (got 'five')"),
    ("size bool", _with("room.size", [6, True, 2.5]), "room.size[1]: must be a number, not bool (got True)"),
    ("size zero", _with("room.size", [6, 0, 2.5]), "room.size[1]: must be > 0 (got 0.0)"),
    ("size nan", _with("room.size", [6, float("nan"), 2.5]), "room.size[1]: must be finite (got nan)"),
    ("size inf", _with("room.size", [float("inf"), 5, 2.5]), "room.size[0]: must be finite (got inf)"),
    ("negative radius", _with("obstacles.0.radius", -0.2), "obstacles[0].radius: must be > 0 (got -0.2)"),
    ("zero height", _with("obstacles.1.height", 0), "obstacles[1].height: must be > 0 (got 0)"),
    ("box size", _with("obstacles.1.size", [0.8, -1]), "obstacles[1].size[1]: must be > 0 (got -1.0)"),
    ("unknown shape", _with("obstacles.0.shape", "sphere"),
     "obstacles[0].shape: unknown shape; expected cylinder or box (got 'sphere')"),
    ("missing shape", {**GOOD, "obstacles": [{"center": [1, 1], "radius": 1, "height": 1}]},
     "obstacles[0].shape: is required (cylinder or box)"),
    ("obstacle outside", _with("obstacles.0.center", [30.0, 2.0]),
     "obstacles[0]: lies wholly outside the room (got [30.0, 2.0])"),
    ("obstacles not list", _with("obstacles", {"a": 1}), "obstacles: must be a list (got {'a': 1})"),
    ("place outside", _with("places.chair", [3.0, 9.0, 1.0]),
     "places.chair: lies outside the room [6.0, 5.0, 2.5] (got [3.0, 9.0, 1.0])"),
    ("start outside", _with("start", [-1.0, 1.0, 1.0]),
     "start: lies outside the room [6.0, 5.0, 2.5] (got [-1.0, 1.0, 1.0])"),
    ("goal in obstacle", _with("goal", [3.0, 2.2, 1.0]),
     "goal: lies inside obstacles[0] inflated by 0.35 m (distance -0.100 m) (got [3.0, 2.2, 1.0])"),
    ("place too near wall", _with("places.chair", [3.0, 4.9, 1.0]),
     "places.chair: is closer than 0.35 m to a wall or the ceiling, or lower than 0.20 m (got [3.0, 4.9, 1.0])"),
    ("place wrong type", _with("places.chair", "armchair"),
     "places.chair: must be a list of 3 numbers (got 'armchair')"),
    ("name not text", _with("name", 12), "name: must be a string, not int (got 12)"),
    ("top not mapping", [1, 2, 3], "<top>: must be a mapping, not list (got [1, 2, 3])"),
]


@pytest.mark.parametrize("label,data,expected", BROKEN, ids=[b[0] for b in BROKEN])
def test_every_rule_names_file_key_and_value(label, data, expected):
    with pytest.raises(MapError) as info:
        parse_map(data, "rooms/broken.yaml")
    assert str(info.value) == f"rooms/broken.yaml: {expected}"


@pytest.mark.parametrize("content,expected", [
    (b"room: {size: [1, 2\n", "YAML syntax error at line 2, column 1: expected ',' or ']', but got '<stream end>'"),
    (b"a: b: c\n", "YAML syntax error at line 1, column 5: mapping values are not allowed here"),
    (b"\x00\x01\x02binary\xff", "is a binary file, not YAML text"),
    (b"room: {size: [1, 2, 3]}\n\xff\xfe", "is not UTF-8 text (byte 24)"),
    (b"", "is empty"),
    (b"# only a comment\n", "is empty"),
    # a control character: PyYAML's reader refuses it before any mark is known
    (b"room: {size: [6, 5, 2.5]}\x07\n",
     "YAML error: unacceptable character #x0007: special characters are not allowed"),
    (b"room: {size: [.nan, 2, 3]}\n", "room.size[0]: must be finite (got nan)"),
])
def test_broken_files(tmp_path, content, expected):
    path = tmp_path / "m.yaml"
    path.write_bytes(content)
    with pytest.raises(MapError) as info:
        load_map(path)
    assert str(info.value) == f"{path}: {expected}"


def test_missing_file_directory_and_oversized_file(tmp_path):
    with pytest.raises(MapError) as info:
        load_map(tmp_path / "nope.yaml")
    assert str(info.value) == f"{tmp_path / 'nope.yaml'}: no such file"
    with pytest.raises(MapError) as info:
        load_map(tmp_path)
    assert str(info.value) == f"{tmp_path}: is a directory, not a map file"
    beside = tmp_path / "plain.txt"
    beside.write_text("not a folder")
    with pytest.raises(MapError) as info:  # any other OSError (here ENOTDIR; as root, permissions never fail)
        load_map(beside / "m.yaml")
    assert str(info.value) == f"{beside / 'm.yaml'}: cannot read: Not a directory"
    path = tmp_path / "big.yaml"
    path.write_text("room: {size: [6, 5, 2.5]}\n")  # 26 bytes
    with pytest.raises(MapError) as info:
        read_yaml_file(path, "map", max_bytes=25)
    assert str(info.value) == f"{path}: is 26 bytes; a map is at most 25"


def test_cli_bad_map_exits_2_with_one_line_and_no_traceback(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_with("obstacles.0.radius", -0.2)))
    proc = subprocess.run([sys.executable, "-m", "mission", "plan", str(path)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"mission: error: {path}: obstacles[0].radius: must be > 0 (got -0.2)"]
    assert "Traceback" not in proc.stderr
