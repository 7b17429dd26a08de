"""Import speed of `mission map import nav2` and the planner's time on the imported map vs the hand-written one.

The grid: tests/helpers/scenes.py's generated 20 x 15 m flat (outer and inner walls 0.1 m thick with
doorways, four pieces of furniture, an unseen strip) rasterised at 0.05 m (400 x 300 cells), written as a
map_saver PGM + YAML. Timed: the whole import in-process (``mission.cli.main``: read the YAML and image,
map_server's pixel rule, merge, validate, write), median of ``--runs`` after one warm-up, and one cold
``python -m mission map import`` subprocess (interpreter start and imports included). Then the planner
(WCA-HS, the product defaults unless told) plans the same start/goal pairs with the same seeds on the
imported map and on the hand-written equivalent (the true boxes at full height, as the grid has no
heights); CPU time per plan, compared as the ratio of medians within this one run.

Usage: .venv/bin/python bench/map_import.py [--runs 5] [--seeds 3] [--json bench/results/map-import.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mission.cli import main as mission_main  # noqa: E402
from mission.planner import PlannerConfig, plan_path  # noqa: E402
from mission.roommap import load_map  # noqa: E402
from tests.helpers.scenes import apartment_truth, rasterise, write_grid  # noqa: E402

RES = 0.05
PAIRS = (((2.0, 5.0, 1.0), (11.0, 4.0, 1.2)), ((2.0, 5.0, 1.0), (17.0, 12.0, 1.2)),
         ((5.0, 12.0, 1.0), (16.0, 4.0, 1.0)))


def hand_written(path: Path) -> Path:
    boxes = [{"shape": "box", "center": [round((b.x0 + b.x1) / 2, 4), round((b.y0 + b.y1) / 2, 4)],
              "size": [round(b.x1 - b.x0, 4), round(b.y1 - b.y0, 4)], "height": 2.5}
             for b in apartment_truth()]
    boxes.append({"shape": "box", "center": [19.9, 7.5], "size": [0.2, 15.0], "height": 2.5})  # the unseen strip
    path.write_text(yaml.safe_dump({"name": "hand", "room": {"size": [20.0, 15.0, 2.5]}, "obstacles": boxes},
                                   default_flow_style=None, sort_keys=False))
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--iterations", type=int, default=None, help="planner iterations (default: the product's)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="map-import-"))
    unknown = np.zeros((300, 400), dtype=bool)
    unknown[:, 396:] = True
    grid = write_grid(tmp / "grid", rasterise(apartment_truth(), 20.0, 15.0, RES), RES, (-3.0, 2.0, 0.3),
                      unknown=unknown)
    out = tmp / "imported.yaml"
    argv = ["map", "import", "nav2", str(grid), "--out", str(out)]
    assert mission_main(argv) == 0  # warm-up (Pillow, scipy imports)
    walls = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        assert mission_main(argv) == 0
        walls.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "mission", *argv], check=True, cwd=ROOT, capture_output=True)
    cold_s = time.perf_counter() - t0
    imported, hand = load_map(out), load_map(hand_written(tmp / "hand.yaml"))
    cfg = PlannerConfig(iterations=args.iterations)
    times: dict[str, list[float]] = {"imported": [], "hand": []}
    feasible: dict[str, int] = {"imported": 0, "hand": 0}
    plan_path(hand, *PAIRS[0], cfg, np.random.default_rng(0))  # compile the kernels outside the timing
    for seed in range(args.seeds):
        for start, goal in PAIRS:
            for name, room in (("imported", imported), ("hand", hand)):
                t0 = time.process_time()
                r = plan_path(room, start, goal, cfg, np.random.default_rng(seed))
                times[name].append(time.process_time() - t0)
                feasible[name] += int(r.feasible)
    result = {
        "grid_cells": 400 * 300, "resolution_m": RES, "prisms_imported": len(imported.obstacles),
        "prisms_hand": len(hand.obstacles),
        "import_wall_s_median": statistics.median(walls), "import_wall_s_max": max(walls),
        "import_cold_subprocess_s": cold_s,
        "plan_cpu_s_median": {k: statistics.median(v) for k, v in times.items()},
        "plan_ratio_imported_over_hand": statistics.median(times["imported"]) / statistics.median(times["hand"]),
        "feasible": feasible, "plans_each": len(times["hand"]),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
