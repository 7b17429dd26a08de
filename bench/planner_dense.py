"""plan_path on the dense generated maps (bench/make_dense_maps.py) against the independent reference.

For every (kind, map seed) it runs ``plan_path`` with the product defaults (route seeding on, K from the
map, the seed budget) and planner seed = map seed, and records: verified feasible, whether the optimiser's
own best verified, what was flown (``candidate``), the corridor, K, the length and its ratio to the reference
length of bench/planner_reference.py (exact shortest safe path among the full-height cylinders, verified at
1 cm), and CPU/wall time. ``--corridors N`` sets PlannerConfig.corridors (1: only the grid's shortest route,
as before corridors were added).

Usage: .venv/bin/python bench/planner_dense.py --kinds hall,forest50,forest70,weave --seeds 0-9 --cpu 0 \\
           --json bench/results/dense.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_dense_maps import KINDS, dense_map  # noqa: E402
from planner_reference import reference_path  # noqa: E402

from mission.planner import PlannerConfig, plan_path  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--corridors", type=int, default=PlannerConfig().corridors)
    ap.add_argument("--cpu", type=int)
    ap.add_argument("--json")
    a = ap.parse_args()
    if a.cpu is not None:
        os.sched_setaffinity(0, {a.cpu})
    lo, _, hi = a.seeds.partition("-")
    seeds = range(int(lo), int(hi or lo) + 1)
    kinds = a.kinds.split(",")
    rows = []
    warm = dense_map(kinds[0], seeds[0])  # load numba's cached kernels outside the timed runs
    plan_path(warm, warm.start, warm.goal, PlannerConfig(iterations=2, hs_iterations=1))
    for kind in kinds:
        for seed in seeds:
            m = dense_map(kind, seed)
            ref = reference_path(m, m.start, m.goal)
            assert ref is not None  # the generator only keeps maps with a corridor
            c0, t0 = time.process_time(), time.perf_counter()
            r = plan_path(m, m.start, m.goal, PlannerConfig(seed=seed, corridors=a.corridors),
                          np.random.default_rng(seed))
            rows.append({"kind": kind, "seed": seed, "obstacles": len(m.obstacles), "feasible": r.feasible,
                         "optimiser_feasible": r.optimiser_feasible, "candidate": r.candidate,
                         "corridor": r.corridor, "corridors_tried": r.corridors_tried, "k": len(r.waypoints),
                         "length_m": r.length_m, "reference_m": ref.length_m,
                         "ratio": r.length_m / ref.length_m if r.feasible else None,
                         "cpu_s": time.process_time() - c0, "wall_s": time.perf_counter() - t0})
            print(json.dumps(rows[-1]), flush=True)
    summary = []
    for kind in [*kinds, "all"]:
        rs = [r for r in rows if kind in ("all", r["kind"])]
        ratios = [r["ratio"] for r in rs if r["feasible"]]
        summary.append({"kind": kind, "runs": len(rs),
                        "feasible_pct": 100.0 * sum(r["feasible"] for r in rs) / len(rs),
                        "optimiser_feasible_pct": 100.0 * sum(r["optimiser_feasible"] for r in rs) / len(rs),
                        "ratio_median": statistics.median(ratios) if ratios else None,
                        "ratio_max": max(ratios) if ratios else None,
                        "within_3pct_pct": 100.0 * sum(x <= 1.03 for x in ratios) / len(rs),
                        "cpu_median_s": statistics.median(r["cpu_s"] for r in rs),
                        "candidates": {c: sum(r["candidate"] == c for r in rs) for c in {r["candidate"] for r in rs}}})
        print(json.dumps(summary[-1]))
    if a.json:
        Path(a.json).write_text(json.dumps({"date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                                            "nproc": os.cpu_count(), "load_avg": os.getloadavg(),
                                            "corridors": a.corridors, "summary": summary, "runs": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
