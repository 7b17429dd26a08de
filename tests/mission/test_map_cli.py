"""`mission map check|draw|reach` (docs/maps.md): every problem one line, exit 2; the route search names what
blocks a place; the drawing is written; the reach table."""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from mission.mapdraw import draw_map, no_go_grid
from mission.reach import unreachable_places
from mission.roommap import parse_map

REPO = Path(__file__).resolve().parents[2]
APARTMENT = REPO / "config" / "rooms" / "apartment.yaml"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mission", *args], capture_output=True, text=True, timeout=600,
                          cwd=REPO)


def _apartment() -> dict:  # type: ignore[type-arg]
    return copy.deepcopy(yaml.safe_load(APARTMENT.read_text()))


def test_check_prints_five_lines_for_five_problems(tmp_path):
    data = _apartment()
    data["obstacles"][0]["height"] = -0.8  # sofa
    data["obstacles"][5]["center"] = [11.5, 2.0]  # bed: partly outside
    data["obstacles"][6]["height"] = 2.9  # wardrobe: through the ceiling
    data["walls"][0]["doors"][0]["at"] = 0.3  # the bedroom door does not fit
    data["places"]["armchair"] = [4.0, 6.0, 2.5]  # too near the ceiling
    path = tmp_path / "flat.yaml"
    path.write_text(yaml.safe_dump(data))
    proc = run("map", "check", str(path))
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    p = str(path)
    assert proc.stderr.splitlines() == [
        f"{p}: obstacles[sofa].height: must be > 0 (got -0.8)",
        f"{p}: walls[living-room wall].doors[0]: does not fit its wall segment: a 0.9 m door centred at 0.3 m "
        "needs -0.15 to 0.75 m, segment 0 spans 0 to 8 m (got {'at': 0.3, 'width': 0.9})",
        f"{p}: obstacles[bed]: lies partly outside the room: its footprint spans x 10.5 to 12.5 m, y 1.2 to 2.8 m; "
        "the room is 12 x 8 m (got [11.5, 2.0])",
        f"{p}: obstacles[wardrobe]: goes through the ceiling: its top is at 2.9 m, the ceiling at 2.6 m "
        "(base + height) (got 2.9)",
        f"{p}: places.armchair: is closer than 0.35 m to a wall or the ceiling, or lower than 0.20 m "
        "(got [4.0, 6.0, 2.5])",
    ]


def test_check_names_the_door_too_narrow_for_the_drone(tmp_path):
    data = _apartment()
    data["walls"][0]["doors"][0]["width"] = 0.6
    path = tmp_path / "narrow.yaml"
    path.write_text(yaml.safe_dump(data))
    proc = run("map", "check", str(path))
    assert proc.returncode == 2
    need = ("cannot be reached from the dock: the door in living-room wall at 2 m is 0.6 m wide; the drone needs "
            "0.78 m (0.35 m clearance each side and 0.04 m to spare)")
    assert proc.stderr.splitlines() == [
        f"{path}: places.bedside: {need} (got [8.3, 2.0, 1.0])",
        f"{path}: places.fridge: {need} (got [7.0, 6.6, 1.2])",
        f"{path}: places.kitchen: {need} (got [11.0, 6.5, 1.2])",
    ]


def test_the_route_search_names_the_obstacle_in_the_way():
    """A chest leaves 0.30 m between itself and the south wall: the widest way passes about half of that
    from each, and the drone needs 0.35 m."""
    m = parse_map({"room": {"size": [6.0, 2.0, 2.5]}, "places": {"dock": [0.8, 1.0, 1.0], "far": [5.2, 1.0, 1.0]},
                   "obstacles": [{"name": "chest", "shape": "box", "center": [3.0, 1.15], "size": [0.4, 1.7],
                                  "height": 2.5}]}, "b.yaml")
    [problem] = unreachable_places(m)
    assert problem.key == "places.far"
    assert re.fullmatch(r"cannot be reached from the dock: the widest way there passes 0\.1[3-5] m from chest and "
                        r"the south wall at \(2\.[6-9]\d, 0\.1\d, \d\.\d\d\); the drone needs 0\.35 m clearance",
                        problem.message), problem.message


def test_check_of_the_shipped_apartment_is_clean():
    proc = run("map", "check", str(APARTMENT))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == (f"{APARTMENT}: ok: 14 obstacle boxes and cylinders (2 walls with 2 doors), "
                                   "3 no-overfly, 2 zones, 5 places, every place reachable from the dock")


def test_draw_writes_a_png(tmp_path):
    out = tmp_path / "views" / "apartment.png"
    proc = run("map", "draw", str(APARTMENT), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"{out}\n"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    with Image.open(out) as png:  # 12 x 8 x 2.6 m: figsize (10.8, 11.04) in at 110 dpi
        assert png.size == (1188, 1214)


def _cell(grid: tuple, x: float, y: float) -> bool:  # type: ignore[type-arg]
    """The no-go grid's value in the cell holding (x, y)."""
    xs, ys, blocked = grid
    return bool(blocked[int(np.argmin(np.abs(ys - y))), int(np.argmin(np.abs(xs - x)))])


def test_the_no_go_shading_is_the_clearance_from_everything_with_no_overfly_columns():
    m = parse_map(yaml.safe_load(APARTMENT.read_text()))
    at_dock = no_go_grid(m, 1.0)
    xs, ys, blocked = at_dock
    assert blocked.shape == (320, 480)  # 2.5 cm cells
    assert (xs[0], ys[0], xs[-1], ys[-1]) == pytest.approx((0.0125, 0.0125, 11.9875, 7.9875), abs=1e-12)
    assert _cell(at_dock, 0.85, 1.0)  # 0.15 m east of the bookshelf (x 0.1 to 0.7 m)
    assert not _cell(at_dock, 3.0, 2.0)  # open floor of the living room
    assert _cell(at_dock, 6.0, 1.0) and not _cell(at_dock, 6.0, 2.0)  # the living-room wall, and its 0.9 m door
    assert _cell(at_dock, 0.2, 4.0) and not _cell(at_dock, 0.4, 4.0)  # 0.2 and 0.4 m from the west wall
    assert no_go_grid(m, 2.4)[2].all() and no_go_grid(m, 0.1)[2].all()  # 0.2 m under the ceiling, under 0.2 m
    high = no_go_grid(m, 1.5)  # 0.75 m above both tables' tops
    assert _cell(high, 2.5, 4.0)  # over the dining table: no-overfly, its column reaches the ceiling
    assert not _cell(high, 9.0, 6.4)  # over the kitchen table, which may be flown over


def test_the_drawing_has_a_top_and_a_side_view_naming_everything(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    m = parse_map(yaml.safe_load(APARTMENT.read_text()))
    seen: list[object] = []
    close = plt.close

    def keep_and_close(fig=None):  # type: ignore[no-untyped-def]
        seen.append([(ax.get_title(), [t.get_text() for t in ax.texts], ax.images) for ax in fig.axes])
        close(fig)

    monkeypatch.setattr(plt, "close", keep_and_close)
    draw_map(m, tmp_path / "a.png")
    [((top_title, top_texts, images), (side_title, side_texts, _))] = seen  # type: ignore[misc]
    assert top_title == ("apartment: top view; shaded: where the drone's centre cannot be at z = 1.00 m (normal "
                         "profile, 0.35 m clearance)")
    assert side_title.startswith("side view, looking north")
    furniture = ["sofa", "dining table", "bookshelf", "floor lamp", "plant", "bed", "wardrobe", "fridge",
                 "kitchen counter", "kitchen table"]
    places = ["dock", "armchair", "bedside", "fridge", "kitchen"]
    assert [t for t in top_texts if t] == [
        "sofa (no overfly)", "dining table (no overfly)", *furniture[2:5], "bed (no overfly)", *furniture[6:],
        "door 0.9 m", "door 0.9 m", "by the sofa: slow 0.5 m/s", "by the bed: slow 0.3 m/s", *places]
    assert top_texts.count("") == 1  # the fridge place's heading arrow, its only place with a yaw
    assert side_texts == [*furniture, *places]
    # the shading drawn is the no-go grid at the dock's height
    [shading] = images
    _, _, blocked = no_go_grid(m, 1.0)
    assert np.array_equal(~np.isnan(np.asarray(shading.get_array(), dtype=float)), blocked)


def test_reach_table_and_json(tmp_path):
    out = tmp_path / "reach.json"
    proc = run("map", "reach", str(APARTMENT), "--iterations", "100", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    legs = json.loads(out.read_text())["legs"]
    assert [leg["place"] for leg in legs] == ["armchair", "bedside", "fridge", "kitchen"]
    assert all(leg["feasible"] for leg in legs)
    m = parse_map(yaml.safe_load(APARTMENT.read_text()))
    for leg in legs:
        straight = sum((a - b) ** 2 for a, b in zip(m.dock, m.places[leg["place"]], strict=True)) ** 0.5
        assert leg["length_m"] >= straight and leg["duration_s"] > leg["length_m"]  # under 1 m/s
    lines = proc.stdout.splitlines()
    assert lines[0].split() == ["place", "length", "m", "time", "s", "feasible"]
    for leg, line in zip(legs, lines[1:], strict=True):
        assert line.split() == [leg["place"], f"{leg['length_m']:.2f}", f"{leg['duration_s']:.1f}", "yes"]


def test_map_subcommand_bad_input_is_one_line(tmp_path):
    proc = run("map", "check", str(tmp_path / "missing.yaml"))
    assert proc.returncode == 2 and proc.stderr.strip() == f"{tmp_path / 'missing.yaml'}: no such file"
    proc = run("map", "frobnicate")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1


def test_companion_and_sitl_print_one_line_per_map_problem(tmp_path):
    bad = tmp_path / "room.yaml"
    bad.write_text("room: {size: [5, 5, 2.5]}\nplaces: {dock: [1, 1, 1]}\nobstacles:\n"
                   "  - {name: stool, shape: cylinder, center: [2, 2], radius: -0.3, height: 1}\n"
                   "  - {name: shelf, shape: box, center: [4, 4], size: [0.5, 0.5], height: 3}\n")
    expected = [f"{bad}: obstacles[stool].radius: must be > 0 (got -0.3)",
                f"{bad}: obstacles[shelf]: goes through the ceiling: its top is at 3 m, the ceiling at 2.5 m "
                "(base + height) (got 3.0)"]
    for cmd in (["-m", "companion", "fly", "--config", "config/companion.yaml", "--map", str(bad), "--to", "dock"],
                ["-m", "sitl_sim", "--map", str(bad)]):
        proc = subprocess.run([sys.executable, *cmd], capture_output=True, text=True, timeout=120, cwd=REPO)
        lines = proc.stderr.splitlines()
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        assert len(lines) == 2 and lines[0].endswith(expected[0]) and lines[1] == expected[1], proc.stderr
