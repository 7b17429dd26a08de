"""`mission map import ply`: a generated scan (walls, a sofa, a table on legs, a hanging lamp, noise, stray
points, a tilted or y-up scanner) imported and compared with the boxes it was made from."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.cli import main
from mission.imports.ply import PlyOptions, import_cloud
from mission.planner import PlannerConfig, plan_path
from mission.roommap import load_map
from tests.helpers.scenes import TrueBox, apartment_truth, scan_cloud, write_ply
from tests.mission.import_checks import draw_top, overcovered_m, uncovered_m

SIZE = (8.0, 6.0, 2.5)
CELL = 0.10
TABLE = [TrueBox(3.0, 3.0, 4.2, 3.8, 0.72, 0.76),
         *(TrueBox(x, y, x + 0.06, y + 0.06, 0.0, 0.72) for x in (3.0, 4.14) for y in (3.0, 3.74))]
LAMP = TrueBox(6.0, 4.0, 6.4, 4.4, 1.8, 2.5)
SOFA = TrueBox(1.0, 1.0, 2.0, 1.6, 0.0, 0.9)
TRUTH = [*apartment_truth(*SIZE[:2], SIZE[2], furniture=False)[:4], SOFA, *TABLE, LAMP]


def _rot_x(points: np.ndarray, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return points @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]]).T


def _scan(rng_seed: int = 0) -> np.ndarray:
    return scan_cloud(TRUTH, SIZE, np.random.default_rng(rng_seed), density_per_m2=1000.0)


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("ply")
    scan = write_ply(folder / "scan.ply", _scan())
    out = folder / "room.yaml"
    assert main(["map", "import", "ply", str(scan), "--out", str(out), "--dock", "1.5,4.5,1.0"]) == 0
    return out


def test_the_imported_scan_covers_every_true_prism_and_little_else(imported: Path) -> None:
    room = load_map(imported)
    assert room.size_m[0] == pytest.approx(SIZE[0], abs=CELL + 1e-9)
    assert room.size_m[1] == pytest.approx(SIZE[1], abs=CELL + 1e-9)
    assert room.size_m[2] == pytest.approx(SIZE[2], abs=0.01)
    rng = np.random.default_rng(1)
    assert uncovered_m(room, TRUTH, rng) <= CELL  # no true prism uncovered by more than one column
    # over-coverage bound: a column's diagonal sideways, one z step up or down, plus 3 sigma of noise
    bound = max(CELL * math.sqrt(2.0), 0.10) + 3 * 0.005
    assert overcovered_m(room, TRUTH, rng) <= bound
    assert len(room.obstacles) <= 80
    assert imported.read_text().startswith("# Imported by `mission map import ply")
    assert yaml.safe_load(imported.read_text())["imported_from"]["format"] == "ply"


def test_under_the_table_and_the_lamp_and_amid_the_strays_stays_free(imported: Path) -> None:
    room = load_map(imported)
    under_table = np.array([[3.6, 3.4, 0.35]])  # 0.37 m below the top, 0.5 m from the legs
    under_lamp = np.array([[6.2, 4.2, 1.0]])
    open_floor = np.array([[5.0, 2.0, 1.2]])
    assert room.obstacle_distance(under_table)[0] >= 0.25
    assert room.obstacle_distance(under_lamp)[0] >= 0.65
    assert room.obstacle_distance(open_floor)[0] >= 0.9  # 200 stray points were scattered through the room
    above_table = np.array([[3.6, 3.4, 1.3]])
    assert room.obstacle_distance(above_table)[0] >= 0.45  # the table can be flown over


def test_the_imported_scan_plans_and_draws(imported: Path, tmp_path: Path) -> None:
    room = load_map(imported)
    cfg = PlannerConfig(population=20, iterations=150, hs_iterations=30)
    result = plan_path(room, room.dock, (6.5, 1.5, 1.2), cfg, np.random.default_rng(2))
    assert result.feasible, result.reason
    pixels = draw_top(room, tmp_path / "top.png", np.asarray(result.path))
    assert (pixels < 200).mean() > 0.02  # walls, furniture and the path are drawn, not a blank figure


@pytest.mark.parametrize(("up", "tilt_deg"), [("z", 3.0), ("y", 0.0)])
def test_tilted_and_y_up_scans_are_levelled(up: str, tilt_deg: float) -> None:
    points = _rot_x(_scan(3), tilt_deg)
    if up == "y":  # a y-up scanner: its (x, y, z) = our (y, z, x) after reorient's inverse
        points = np.stack([points[:, 1], points[:, 2], points[:, 0]], axis=-1)
    r = import_cloud(points, PlyOptions(up=up))
    assert r.floor_tilt_deg == pytest.approx(tilt_deg, abs=0.3)
    assert r.size_m[2] == pytest.approx(SIZE[2], abs=0.03)
    assert r.outliers >= 100  # most of the 200 strays


@pytest.mark.parametrize(("content", "needle"), [
    (b"not a ply at all\n", "not a readable PLY file"),
    (b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n",
     "has no vertex element"),
    (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n0 0\n1 1\n",
     "has no z property"),
    (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
     b"0 0 0\n1 1 1\n", "a room needs at least 100"),
])
def test_bad_scans_are_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes,
                                           needle: str) -> None:
    scan = tmp_path / "bad.ply"
    scan.write_bytes(content)
    out = tmp_path / "room.yaml"
    assert main(["map", "import", "ply", str(scan), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_an_ascii_ply_reads_like_a_binary_one(tmp_path: Path) -> None:
    points = _scan(4)[::7]
    a = import_cloud(points.astype(np.float32).astype(float), PlyOptions())
    from mission.imports.ply import read_ply_points

    back = read_ply_points(write_ply(tmp_path / "a.ply", points, binary=False))
    assert back.shape == points.shape
    b = import_cloud(back, PlyOptions())
    assert [p.to_yaml() for p in a.prisms] == [p.to_yaml() for p in b.prisms]


def test_the_ply_import_writes_its_dock_as_the_only_place_and_leaves_the_rest_for_teaching(imported: Path) -> None:
    text = imported.read_text()
    assert "\nplaces:\n  dock: [1.5, 4.5, 1.0]\nimported_from: " in text
    assert load_map(imported).places == {"dock": (1.5, 4.5, 1.0)}
