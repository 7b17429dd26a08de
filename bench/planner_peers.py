"""Our optimisers against mealpy 3.x peers on OUR cost, in the same process, at equal evaluation budgets.

Objective: ``mission.cost.PathCost`` (K waypoints, NORMAL profile, default weights, the broad-phase
ClearanceField). Ours get it vectorised (a population per call); mealpy evaluates one solution per call,
so it gets a wrapper that evaluates a single vector (``cost(x[None])[0]``).

Equal budgets: each mealpy peer gets exactly the evaluation count of the matching algorithm of ours
(``mission.optim.registry.default_budget_evaluations``; mealpy's WCA gets WCA-HS's 54,050). mealpy's own
termination is only checked once per epoch (and FFA makes up to pop^2 evaluations per epoch), so the wrapper
stops the run by raising at evaluation budget + 1 and the best solution among the first ``budget`` evaluations
is taken. The wall time of a run is that of ``optimizer.minimize`` / ``model.solve`` only (the cost object and
the broad phase are built once per map, outside the timed region, for both; our compiled kernels and optimiser
steps are loaded from numba's cache by an untimed 2-iteration run first, as a long-running process would have).

Initial conditions: for each seed one initial population of 50 is drawn and given to both sides (ours as
``initial=``, mealpy as ``starting_solutions=``). ``--init uniform``: uniform in the bounds (the seed's
setup); ``--init route``: as ``mission.planner.plan_path`` does it, 20 % of the population from the
free-space route (``choose_seed`` with K fixed) plus N(0, 5 cm) jitter, the rest uniform.

A run counts as feasible only if its best waypoints give a spline that passes the dense check
(``mission.verify.verify_path``, points <= 1 cm apart, exact distances); lengths are those of the verified
spline. No fallback to the route seed is applied to either side (plan_path would do that for ours).

Usage (from the repository root):
    .venv/bin/python bench/planner_peers.py --map paper-35 --seeds 0-4 --init uniform \
        --json bench/results/peers-paper-35-uniform.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.broadphase import ClearanceField  # noqa: E402
from mission.cost import CostWeights, PathCost  # noqa: E402
from mission.optim.registry import default_budget_evaluations, make_optimizer  # noqa: E402
from mission.planner import choose_seed  # noqa: E402
from mission.roommap import load_map  # noqa: E402
from mission.safety import NORMAL  # noqa: E402
from mission.verify import dense_spline_points, verify_path  # noqa: E402

# ours -> (mealpy module, class); our budget of the matching algorithm is the peer's budget
PEERS = {
    "wca": ("WCA", "OriginalWCA"),
    "hs": ("HS", "OriginalHS"),
    "ga": ("GA", "BaseGA"),
    "de": ("DE", "OriginalDE"),
    "aco": ("ACOR", "OriginalACOR"),
    "abc": ("ABC", "OriginalABC"),
    "fa": ("FFA", "OriginalFFA"),
    "cs": ("CSA", "OriginalCSA"),
}
OURS = ["wca-hs", "wca", "hs", "ga", "de", "aco", "abc", "fa", "cs"]


class BudgetReached(Exception):
    pass


class SingleVector:
    """PathCost for one vector at a time, counting evaluations and keeping the best within the budget."""

    def __init__(self, cost: PathCost, budget: int):
        self.cost, self.budget = cost, budget
        self.evaluations = 0
        self.best_cost, self.best_x = np.inf, None

    def __call__(self, x) -> float:
        if self.evaluations >= self.budget:
            raise BudgetReached
        self.evaluations += 1
        c = float(self.cost(np.asarray(x, float).reshape(1, -1))[0])
        if c < self.best_cost:
            self.best_cost, self.best_x = c, np.array(x, float)
        return c


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def verified(room_map, start, goal, x, k):
    check = verify_path(room_map, dense_spline_points(start, np.asarray(x).reshape(k, 3), goal), NORMAL)
    return bool(check.ok), float(check.length_m), float(check.min_margin_m)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--map", default="paper-35")
    ap.add_argument("--start")
    ap.add_argument("--goal")
    ap.add_argument("--waypoints", type=int, default=5)
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--population", type=int, default=50)
    ap.add_argument("--init", choices=["uniform", "route"], default="uniform")
    ap.add_argument("--ours", default=",".join(OURS))
    ap.add_argument("--peers", default=",".join(PEERS))
    ap.add_argument("--json")
    a = ap.parse_args()

    from mealpy import ABC, ACOR, CSA, DE, FFA, GA, HS, WCA, FloatVar  # noqa: F401

    modules = {"WCA": WCA, "HS": HS, "GA": GA, "DE": DE, "ACOR": ACOR, "ABC": ABC, "FFA": FFA, "CSA": CSA}
    root = Path(__file__).resolve().parents[1]
    room_map = load_map(root / "config" / "rooms" / f"{a.map}.yaml")
    start = np.asarray(room_map.places[a.start] if a.start else (room_map.start or room_map.dock), float)
    goal = np.asarray(room_map.places[a.goal] if a.goal else room_map.goal, float)
    k, pop = a.waypoints, a.population
    weights = CostWeights()
    field_ = ClearanceField.build(room_map, NORMAL)
    cost = PathCost(room_map, start, goal, k, NORMAL, weights, field_)
    bounds = cost.bounds
    seed_wp = None
    if a.init == "route":
        _, seed_wp, _ = choose_seed(room_map, start, goal, NORMAL, field_, weights, k)
        if seed_wp is None:
            print("no route seed found for K =", k, file=sys.stderr)
            return 1
    cost(bounds.uniform(np.random.default_rng(0), pop))  # compile / warm the kernel outside the timing
    for name in a.ours.split(","):  # and load each optimiser's compiled steps (numba's cache) once, untimed
        make_optimizer(name, population=pop, iterations=2, hs_iterations=2).minimize(
            cost, bounds, np.random.default_rng(0))
    runs: list[dict] = []
    for seed in parse_seeds(a.seeds):
        rng = np.random.default_rng(seed)
        init = bounds.uniform(rng, pop)
        if seed_wp is not None:
            n_seeded = max(1, int(round(0.2 * pop)))
            base = seed_wp.reshape(1, -1)
            init[:n_seeded] = bounds.clip(np.concatenate([base, base + rng.normal(0.0, 0.05, (n_seeded - 1,
                                                                                              base.shape[1]))]))
        for name in a.ours.split(","):
            opt = make_optimizer(name, population=pop)
            t0 = time.perf_counter()
            res = opt.minimize(cost, bounds, np.random.default_rng(10_000 + seed), initial=init.copy())
            dt = time.perf_counter() - t0
            ok, length, margin = verified(room_map, start, goal, res.best_x, k)
            runs.append({"side": "ours", "algorithm": name, "seed": seed, "time_s": dt,
                         "evaluations": res.evaluations, "best_cost": res.best_cost, "feasible": ok,
                         "length_m": length, "min_margin_m": margin})
            print(json.dumps(runs[-1]), flush=True)
        for ours_name in a.peers.split(","):
            mod, cls = PEERS[ours_name]
            budget = default_budget_evaluations("wca-hs" if ours_name == "wca" else ours_name, population=pop)
            f = SingleVector(cost, budget)
            problem = {"obj_func": f, "bounds": FloatVar(lb=bounds.lower.tolist(), ub=bounds.upper.tolist()),
                       "minmax": "min", "log_to": None}
            model = getattr(modules[mod], cls)(epoch=100_000, pop_size=pop)
            t0 = time.perf_counter()
            try:
                model.solve(problem, starting_solutions=[row.copy() for row in init], seed=seed)
            except BudgetReached:
                pass
            dt = time.perf_counter() - t0
            ok, length, margin = verified(room_map, start, goal, f.best_x, k)
            runs.append({"side": "mealpy", "algorithm": f"{mod}.{cls}", "matches": ours_name, "seed": seed,
                         "time_s": dt, "evaluations": f.evaluations, "best_cost": f.best_cost, "feasible": ok,
                         "length_m": length, "min_margin_m": margin})
            print(json.dumps(runs[-1]), flush=True)

    summary = []
    keys = sorted({(r["side"], r["algorithm"]) for r in runs}, key=lambda t: (t[0] != "ours", t[1]))
    for side, alg in keys:
        rs = [r for r in runs if r["side"] == side and r["algorithm"] == alg]
        feas = [r["length_m"] for r in rs if r["feasible"]]
        times = [r["time_s"] for r in rs]
        summary.append({"side": side, "algorithm": alg, "runs": len(rs),
                        "feasible_pct": 100.0 * len(feas) / len(rs),
                        "median_length_m": statistics.median(feas) if feas else None,
                        "best_length_m": min(feas) if feas else None,
                        "median_time_s": statistics.median(times), "min_time_s": min(times),
                        "max_time_s": max(times), "evaluations": int(statistics.median(r["evaluations"]
                                                                                       for r in rs)),
                        "us_per_evaluation": 1e6 * statistics.median(times) / statistics.median(
                            r["evaluations"] for r in rs)})
    out = {"map": a.map, "start": start.tolist(), "goal": goal.tolist(), "waypoints": k, "population": pop,
           "init": a.init, "seeds": parse_seeds(a.seeds), "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                                                     time.gmtime()),
           "machine": {"nproc": os.cpu_count(), "load_avg": os.getloadavg(), "python": platform.python_version(),
                       "cpu_affinity": sorted(os.sched_getaffinity(0))},
           "summary": summary, "runs": runs}
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    for s in summary:
        print(f"{s['side']:7s} {s['algorithm']:20s} feas {s['feasible_pct']:5.1f}%  median "
              f"{s['median_length_m'] if s['median_length_m'] is None else round(s['median_length_m'], 3)}"
              f"  time {s['median_time_s']:.3f} s  evals {s['evaluations']}  {s['us_per_evaluation']:.1f} us/eval")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
