"""`mission map import nav2`: map_server's pixel rule, the frame, the merge, heights, and the imported room
against the generated ground truth (tests/helpers/scenes.py)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from mission.cli import main
from mission.geometry import ObstacleArrays
from mission.imports.merge import cover_mask, merge_cells
from mission.imports.nav2 import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    blocked_cells,
    occupancy_grid,
    read_image_channels,
    read_nav2_yaml,
)
from mission.planner import PlannerConfig, plan_path
from mission.roommap import load_map
from tests.helpers.scenes import TrueBox, apartment_truth, rasterise, write_grid
from tests.mission.import_checks import draw_top

RES = 0.05


def _yaml(folder: Path, image: str, mode: str = "trinary", negate: int | str = 0, occ: float = 0.65,
          free: float = 0.25, origin: str = "[0.0, 0.0, 0.0]") -> Path:
    p = folder / "m.yaml"
    p.write_text(f"image: {image}\nmode: {mode}\nresolution: {RES}\norigin: {origin}\nnegate: {negate}\n"
                 f"occupied_thresh: {occ}\nfree_thresh: {free}\n")
    return p


def _cells(folder: Path, pixels: np.ndarray, pil_mode: str, **kw: object) -> np.ndarray:
    name = "img.png"
    Image.fromarray(pixels, mode=pil_mode).save(folder / name)
    m = read_nav2_yaml(_yaml(folder, name, **kw))  # type: ignore[arg-type]
    return occupancy_grid(m, *read_image_channels(m))


def test_trinary_thresholds_are_strict_and_negate_flips(tmp_path: Path) -> None:
    # occ = 1 - p/255: p=0 -> 1.0, 254 -> 0.0039, 205 -> 0.196, 89 -> 0.651, 90 -> 0.647
    row = np.array([[0, 254, 205, 89, 90, 191]], dtype=np.uint8)  # 191 -> occ 0.25098: not < 0.25
    cells = _cells(tmp_path, row, "L")
    assert cells.tolist() == [[OCCUPIED, FREE, FREE, OCCUPIED, UNKNOWN, UNKNOWN]]
    negated = _cells(tmp_path, row, "L", negate=1)  # occ = p/255
    assert negated.tolist() == [[FREE, OCCUPIED, OCCUPIED, UNKNOWN, UNKNOWN, OCCUPIED]]
    assert _cells(tmp_path, row, "L", negate="true").tolist() == negated.tolist()


def test_trinary_averages_alpha_in_and_scale_makes_transparent_unknown(tmp_path: Path) -> None:
    # an opaque black pixel and a half-transparent black one (alpha 127): trinary shade = (0+0+0+127)/4/255
    rgba = np.array([[[0, 0, 0, 255], [0, 0, 0, 127], [254, 254, 254, 255]]], dtype=np.uint8)
    tri = _cells(tmp_path, rgba, "RGBA")
    # occ of the first = 1 - 0.25 = 0.75 > 0.65; of the second = 1 - 127/1020 = 0.875 -> occupied too
    assert tri.tolist() == [[OCCUPIED, OCCUPIED, FREE]]
    scale = _cells(tmp_path, rgba, "RGBA", mode="scale")
    assert scale.tolist() == [[OCCUPIED, UNKNOWN, FREE]]


def test_scale_interpolates_between_thresholds_and_raw_reads_values(tmp_path: Path) -> None:
    grey = np.array([[128, 0, 255]], dtype=np.uint8)  # occ(128) = 0.498
    scale = _cells(tmp_path, grey, "L", mode="scale")
    expected = round((1 - 128 / 255 - 0.25) / (0.65 - 0.25) * 100)
    assert scale.tolist() == [[expected, OCCUPIED, FREE]]
    raw = _cells(tmp_path, np.array([[0, 37, 100, 101, 255]], dtype=np.uint8), "L", mode="raw")
    assert raw.tolist() == [[0, 37, 100, UNKNOWN, UNKNOWN]]


def test_raw_mode_blocks_every_cell_not_below_free_thresh(tmp_path: Path) -> None:
    """Raw values are percent occupancy: with free_thresh 0.25 a cell of 24 is free, 25 and more are not, and
    a value over 100 is unknown (occupied for the drone); trinary cells are free only when free."""
    pixels = np.array([[0, 24, 25, 37, 100, 255]], dtype=np.uint8)
    Image.fromarray(pixels, mode="L").save(tmp_path / "img.png")
    m = read_nav2_yaml(_yaml(tmp_path, "img.png", mode="raw", free=0.25))
    cells = occupancy_grid(m, *read_image_channels(m))
    assert cells.tolist() == [[0, 24, 25, 37, 100, UNKNOWN]]
    assert blocked_cells(m, cells).tolist() == [[False, False, True, True, True, True]]
    lower = read_nav2_yaml(_yaml(tmp_path, "img.png", mode="raw", free=0.1))
    assert blocked_cells(lower, cells).tolist() == [[False, True, True, True, True, True]]
    trinary = read_nav2_yaml(_yaml(tmp_path, "img.png"))
    tri_cells = np.array([[FREE, OCCUPIED, UNKNOWN]], dtype=np.int8)
    assert blocked_cells(trinary, tri_cells).tolist() == [[False, True, True]]
    # end to end: cells 2 to 5 (x 0.10 to 0.30 m) become one prism
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(_yaml(tmp_path, "img.png", mode="raw")), "--out", str(out)]) == 0
    (ob,) = load_map(out).obstacles
    assert ob.center_xy_m == pytest.approx((0.2, 0.025)) and ob.size_xy_m == pytest.approx((0.2, 0.05))


@pytest.mark.parametrize("maxval", [65535, 1000])
def test_a_16_bit_pgm_reads_its_shades_on_its_maxval(tmp_path: Path, maxval: int) -> None:
    # shades 0, 0.3, 0.5, 0.8, 1 of maxval: occ 1, 0.7 (> 0.65), 0.5 (between), 0.2 (< 0.25), 0
    shades = [0.0, 0.3, 0.5, 0.8, 1.0]
    values = np.array([[round(s * maxval) for s in shades]], dtype=">u2")
    (tmp_path / "img.pgm").write_bytes(b"P5\n5 1\n%d\n" % maxval + values.tobytes())
    m = read_nav2_yaml(_yaml(tmp_path, "img.pgm"))
    rgb, alpha = read_image_channels(m)
    assert alpha is None and rgb[0, :, 0] == pytest.approx(shades, abs=1e-4)
    assert occupancy_grid(m, rgb, alpha).tolist() == [[OCCUPIED, OCCUPIED, UNKNOWN, FREE, FREE]]


def test_an_import_leaves_the_places_for_teaching(tmp_path: Path) -> None:
    Image.fromarray(np.full((20, 20), 254, dtype=np.uint8), mode="L").save(tmp_path / "img.pgm")
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(_yaml(tmp_path, "img.pgm")), "--out", str(out)]) == 0
    text = out.read_text()
    assert "\nplaces: {}  # teach them: companion teach NAME (docs/map-import.md)\n" in text
    assert yaml.safe_load(text)["places"] == {} and load_map(out).places == {}
    docked = tmp_path / "docked.yaml"
    assert main(["map", "import", "nav2", str(tmp_path / "m.yaml"), "--out", str(docked), "--dock", "0.5,0.5,1"]) == 0
    assert "\nplaces:\n  dock: [0.5, 0.5, 1.0]\nimported_from: " in docked.read_text()
    assert load_map(docked).places == {"dock": (0.5, 0.5, 1.0)}


def test_the_top_image_row_is_the_last_grid_row(tmp_path: Path) -> None:
    pixels = np.full((4, 6), 254, dtype=np.uint8)
    pixels[0, 0] = 0  # image top-left
    Image.fromarray(pixels, mode="L").save(tmp_path / "img.pgm")
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(_yaml(tmp_path, "img.pgm")), "--out", str(out)]) == 0
    room = load_map(out)
    assert room.size_m == pytest.approx((6 * RES, 4 * RES, 2.5))
    (ob,) = room.obstacles
    assert ob.center_xy_m == pytest.approx((0.5 * RES, 3.5 * RES))  # top-left pixel -> the highest y row


def test_merge_covers_exactly_the_cells_with_few_rectangles() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        mask = rng.random((37, 53)) < 0.4
        rects = merge_cells(mask)
        assert np.array_equal(cover_mask(mask.shape, rects), mask)
        assert sum(r.cells for r in rects) == int(mask.sum())  # disjoint
    walls = rasterise(apartment_truth(), 20.0, 15.0, RES)
    rects = merge_cells(walls)
    assert np.array_equal(cover_mask(walls.shape, rects), walls)
    assert len(rects) <= 20, len(rects)  # 15 true boxes (walls overlap at corners)
    thin = [r for r in rects if min(r.rows, r.cols) <= 2]
    assert len(thin) >= 9  # 0.1 m walls stay 2 cells thick, not merged into slabs


def _inside_points(boxes: list[TrueBox], rng: np.random.Generator, n: int = 400) -> np.ndarray:
    pts = [rng.uniform((b.x0, b.y0, b.base), (b.x1, b.y1, b.top), size=(n, 3)) for b in boxes]
    return np.concatenate(pts)


@pytest.fixture
def apartment(tmp_path: Path) -> tuple[Path, list[TrueBox]]:
    truth = apartment_truth()
    unknown = np.zeros((300, 400), dtype=bool)
    unknown[:, 396:] = True  # a strip the robot never saw, beside the east wall (inside it: 19.8 .. 20 m)
    yaml_path = write_grid(tmp_path / "grid", rasterise(truth, 20.0, 15.0, RES), RES, (-3.0, 2.0, math.radians(30)),
                           unknown=unknown)
    out = tmp_path / "apartment.yaml"
    assert main(["map", "import", "nav2", str(yaml_path), "--out", str(out), "--dock", "2,5,1"]) == 0
    return out, truth


def test_imported_apartment_covers_the_truth_and_keeps_free_space_free(apartment) -> None:  # type: ignore[no-untyped-def]
    out, truth = apartment
    room = load_map(out)
    text = out.read_text()
    assert text.startswith("# Imported by `mission map import nav2")
    data = yaml.safe_load(text)
    assert data["imported_from"] == {"format": "nav2", "offset_m": [-3.0, 2.0], "yaw_deg": pytest.approx(30.0)}
    assert room.places["dock"] == (2.0, 5.0, 1.0)
    rng = np.random.default_rng(0)
    # every true obstacle is covered: no point of a true prism further than one cell from an imported one
    inside_truth = _inside_points(truth, rng)
    assert float(room.obstacle_distance(inside_truth).max()) <= RES
    # free space stays free: every imported prism lies within half a cell diagonal of the footprint of a
    # true prism (a cell is occupied only when its centre is inside one) or of the unknown strip; a grid has
    # no heights, so the comparison is with the true footprints at full height
    unknown_strip = TrueBox(19.8, 0.0, 20.0, 15.0, 0.0, 2.5)
    full = [TrueBox(b.x0, b.y0, b.x1, b.y1, 0.0, 2.5) for b in [*truth, unknown_strip]]
    truth_arrays = ObstacleArrays.from_obstacles([b.box() for b in full])
    imported = [TrueBox(o.center_xy_m[0] - o.size_xy_m[0] / 2, o.center_xy_m[1] - o.size_xy_m[1] / 2,  # type: ignore[union-attr]
                        o.center_xy_m[0] + o.size_xy_m[0] / 2, o.center_xy_m[1] + o.size_xy_m[1] / 2,  # type: ignore[union-attr]
                        o.base_m, o.top_m) for o in room.obstacles]
    inside_imported = _inside_points(imported, rng, 200)
    assert float(truth_arrays.sdf(inside_imported).min(axis=-1).max()) <= RES * math.sqrt(0.5) + 1e-9
    assert len(room.obstacles) <= 25
    unknown = np.zeros((300, 400), dtype=bool)
    unknown[:, 396:] = True
    blocked = int((rasterise(truth, 20.0, 15.0, RES) | unknown).sum())  # no free cell is covered
    area = sum(o.size_xy_m[0] * o.size_xy_m[1] for o in room.obstacles)  # type: ignore[union-attr]
    assert area == pytest.approx(blocked * RES * RES)  # disjoint prisms over exactly the blocked cells
    assert f"{blocked} occupied or unknown cells of 120000 became {len(room.obstacles)} prisms" in text


def test_imported_apartment_plans_through_a_doorway_and_draws(apartment, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out, _ = apartment
    room = load_map(out)
    cfg = PlannerConfig(population=20, iterations=150, hs_iterations=30)
    result = plan_path(room, (2.0, 5.0, 1.0), (11.0, 4.0, 1.2), cfg, np.random.default_rng(1))
    assert result.feasible, result.reason
    path = np.asarray(result.path)
    crossing = path[np.argmin(np.abs(path[:, 0] - 8.05))]
    assert 3.0 < crossing[1] < 3.9  # through the door in the wall at x = 8
    pixels = draw_top(room, tmp_path / "top.png", path)
    assert (pixels < 200).mean() > 0.01  # walls, furniture and the path drawn, not a blank figure


def test_heights_by_region_and_by_component_in_the_map_frame(tmp_path: Path) -> None:
    truth = [TrueBox(1.0, 1.0, 2.0, 1.5, 0, 2.5), TrueBox(3.0, 3.0, 3.6, 3.4, 0, 2.5)]
    yaw = math.radians(90.0)
    origin = (5.0, -1.0, yaw)
    yaml_path = write_grid(tmp_path, rasterise(truth, 5.0, 4.0, RES), RES, origin)

    def to_map(x: float, y: float) -> list[float]:  # map = origin + R(yaw) room
        return [origin[0] + math.cos(yaw) * x - math.sin(yaw) * y, origin[1] + math.sin(yaw) * x + math.cos(yaw) * y]

    heights = tmp_path / "heights.yaml"
    heights.write_text(yaml.safe_dump({"ceiling_m": 2.4, "rules": [
        {"name": "table", "region": [to_map(0.9, 0.9), to_map(2.1, 1.6)], "height_m": 0.75},
        {"name": "lamp", "at": to_map(3.3, 3.2), "base_m": 1.6, "height_m": 0.8}]}))
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(yaml_path), "--out", str(out), "--heights", str(heights)]) == 0
    room = load_map(out)
    assert room.size_m[2] == 2.4
    by_name = {yaml.safe_load(out.read_text())["obstacles"][i]["name"]: o for i, o in enumerate(room.obstacles)}
    assert set(by_name) == {"table", "lamp"}
    assert (by_name["table"].base_m, by_name["table"].top_m) == (0.0, 0.75)
    assert by_name["table"].center_xy_m == pytest.approx((1.5, 1.25))
    assert (by_name["lamp"].base_m, by_name["lamp"].top_m) == pytest.approx((1.6, 2.4))
    assert room.is_free(np.array([[3.3, 3.2, 0.8]]))[0]  # under the lamp


@pytest.mark.parametrize(("body", "message"), [
    ("mode: trinary\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
     "image: is required (map_server needs image, resolution, origin, free_thresh, occupied_thresh, "
     "negate)"),
    ("image: img.pgm\nmode: fuzzy\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\n"
     "free_thresh: 0.25\n", "mode: must be trinary, scale or raw (got 'fuzzy')"),
    ("image: img.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
     "resolution: must be > 0 (got -1)"),
    ("image: img.pgm\nresolution: 0.05\norigin: [0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
     "origin: must be a list of 3 numbers (got [0, 0])"),
    ("image: img.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.2\nfree_thresh: 0.25\n",
     "free_thresh: must satisfy 0 <= free_thresh < occupied_thresh <= 1 (occupied_thresh 0.2) (got 0.25)"),
    ("image: none.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
     "image: {d}/none.pgm: no such file"),
    ("image: m.yaml\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
     "image: {d}/m.yaml: not an image Pillow can read (PGM, PNG, ...)"),
])
def test_bad_map_yaml_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str,
                                              message: str) -> None:
    Image.fromarray(np.full((4, 4), 254, dtype=np.uint8), mode="L").save(tmp_path / "img.pgm")
    (tmp_path / "m.yaml").write_text(body)
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(tmp_path / "m.yaml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"mission: error: {tmp_path}/m.yaml: {message.format(d=tmp_path)}\n"
    assert not out.exists()


def test_a_dock_inside_a_wall_is_refused_and_nothing_written(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    yaml_path = write_grid(tmp_path, rasterise(apartment_truth(furniture=False), 20.0, 15.0, RES), RES)
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "nav2", str(yaml_path), "--out", str(out), "--dock", "8.05,5,1"]) == 2
    err = capsys.readouterr().err
    # the wall at x = 8 m (8.0 to 8.1 m) is the sixth prism of the merge
    assert err == (f"mission: error: {out}: places.dock: lies inside occupied 6 inflated by 0.35 m "
                   "(distance -0.050 m) (got [8.05, 5.0, 1.0])\n")
    assert not out.exists()
