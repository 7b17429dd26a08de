"""Cost of one PathCost evaluation on paper-35 (K=5): a single vector per call (what mealpy's wrapper pays)
versus a population of 50 per call (what our optimisers pay), and the plain-numpy reference of the same cost,
on near-optimal paths (a short WCA-HS run's
best + N(0, 5 cm) jitter); then, on the very calls of one full-budget WCA-HS run (recorded, then replayed),
full evaluation against bounded evaluation (``PathCost.bounded``: the candidates WCA's streams, HS's new
harmonies are compared with one known cost; rows certainly above it are given up), and how many are given up.

Usage: .venv/bin/python bench/planner_evalcost.py [--cpu N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.broadphase import ClearanceField  # noqa: E402
from mission.cost import CostWeights, PathCost  # noqa: E402
from mission.optim.registry import make_optimizer  # noqa: E402
from mission.roommap import load_map  # noqa: E402
from mission.safety import NORMAL  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--cpu", type=int)
ap.add_argument("--map", default="paper-35")
a = ap.parse_args()
if a.cpu is not None:
    os.sched_setaffinity(0, {a.cpu})
m = load_map(Path(__file__).resolve().parents[1] / "config" / "rooms" / f"{a.map}.yaml")
s, g = np.array(m.start), np.array(m.goal)
field_ = ClearanceField.build(m, NORMAL)
cost = PathCost(m, s, g, 5, NORMAL, CostWeights(), field_)
rng = np.random.default_rng(0)
wp = make_optimizer("wca-hs", iterations=300).minimize(cost, cost.bounds, rng).best_x  # a near-optimal path
X = cost.bounds.clip(wp.reshape(1, -1) + rng.normal(0, 0.05, (50, 15)))
cost(X)
for label, fn, n in (("population of 50 per call", lambda: cost(X), 400),
                     ("one vector per call", lambda: [cost(x.reshape(1, -1)) for x in X], 400),
                     ("numpy reference (PathCost.terms_numpy), population of 50", lambda: cost.terms_numpy(X), 10)):
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n // 5):
            fn()
        best = min(best, (time.perf_counter() - t0) / (n // 5) / 50)
    print(f"{a.map}: {label}: {best * 1e6:.1f} us per evaluation (best of 5 repeats)")


class Recorder:
    """The cost, recording every call (population and, for bounded calls, the limits)."""

    def __init__(self, inner: PathCost):
        self.inner, self.calls = inner, []

    def __call__(self, x):
        self.calls.append((np.array(x), None))
        return self.inner(x)

    def bounded(self, x, limit):
        self.calls.append((np.array(x), np.array(limit, dtype=float)))
        return self.inner.bounded(x, limit)


rec = Recorder(cost)
make_optimizer("wca-hs").minimize(rec, cost.bounds, np.random.default_rng(10_000),
                                  initial=cost.bounds.uniform(np.random.default_rng(0), 50))
rows = sum(len(x) for x, _ in rec.calls)
bounded_rows = sum(len(x) for x, lim in rec.calls if lim is not None)
given_up = sum(int(cost.abandoned(x, lim).sum()) for x, lim in rec.calls if lim is not None)
print(f"{a.map}: one WCA-HS run, seed budget: {len(rec.calls)} calls, {rows} evaluations, {bounded_rows} of them "
      f"bounded, {given_up} given up ({100.0 * given_up / bounded_rows:.1f} % of the bounded)")
for label, fn in (("full", lambda x, lim: cost(x)),
                  ("bounded", lambda x, lim: cost(x) if lim is None else cost.bounded(x, lim))):
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for x, lim in rec.calls:
            fn(x, lim)
        best = min(best, time.perf_counter() - t0)
    print(f"{a.map}: replaying that run's calls, {label} evaluation: {best:.4f} s, {best / rows * 1e6:.2f} us per "
          f"evaluation (best of 3)")
