"""The seed's Table 4 on our cost: several runs of several optimisers, with wall times.

Shell code (it reads the clock). Lengths are of the verified path; infeasible runs count in the feasible
percentage and are left out of the length statistics (they have no length a user could fly). "feasible %"
counts every verified plan, whatever was flown; "optimiser feasible %" only the runs whose optimiser's own
best passed the dense check (the rest flew a fallback: a verified seed or a route-smoothed spline).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

from .planner import PlannerConfig, plan_path
from .roommap import Point, RoomMap


def run_table(room_map: RoomMap, start: Point, goal: Point, algorithms: list[str], *, runs: int = 20,
              first_seed: int = 0, population: int = 50, iterations: int | None = None,
              hs_iterations: int = 100, waypoints: int | None = None, seed_route: bool = True,
              show_progress: bool = False) -> dict[str, Any]:
    rows = []
    progress = None
    if show_progress:
        from rich.console import Console
        from rich.progress import Progress

        progress = Progress(console=Console(stderr=True), transient=True)
        progress.start()
        task = progress.add_task("bench", total=runs * len(algorithms))
    try:
        for name in algorithms:
            lengths, times, evals, feasible, own = [], [], [], 0, 0
            flown: dict[str, int] = {}
            for i in range(runs):
                seed = first_seed + i
                config = PlannerConfig(algorithm=name, population=population, iterations=iterations,
                                       hs_iterations=hs_iterations, waypoints=waypoints, seed=seed,
                                       seed_route=seed_route)
                t0 = time.perf_counter()
                result = plan_path(room_map, start, goal, config, np.random.default_rng(seed))
                times.append(time.perf_counter() - t0)
                evals.append(result.evaluations)
                own += result.optimiser_feasible
                flown[result.candidate] = flown.get(result.candidate, 0) + 1
                if result.feasible:
                    feasible += 1
                    lengths.append(result.length_m)
                if progress is not None:
                    progress.update(task, advance=1, description=f"{name} run {i + 1}/{runs}")
            rows.append({
                "algorithm": name,
                "runs": runs,
                "feasible_pct": 100.0 * feasible / runs,
                "optimiser_feasible_pct": 100.0 * own / runs,
                "candidates": flown,
                "best_m": min(lengths) if lengths else None,
                "mean_m": statistics.fmean(lengths) if lengths else None,
                "median_m": statistics.median(lengths) if lengths else None,
                "std_m": statistics.pstdev(lengths) if len(lengths) > 1 else 0.0 if lengths else None,
                "worst_m": max(lengths) if lengths else None,
                "time_mean_s": statistics.fmean(times),
                "time_median_s": statistics.median(times),
                "evaluations": int(statistics.median(evals)),
                "lengths_m": lengths,
            })
    finally:
        if progress is not None:
            progress.stop()
    return {"map": room_map.name, "start": list(start), "goal": list(goal), "runs": runs,
            "population": population, "hs_iterations": hs_iterations, "iterations": iterations,
            "waypoints": waypoints, "seed_route": seed_route, "rows": rows}


def format_markdown(table: dict[str, Any]) -> str:
    def f(v: float | None, digits: int = 3) -> str:
        return "-" if v is None else f"{v:.{digits}f}"

    lines = [f"map `{table['map']}`, {table['runs']} runs each, population {table['population']}, "
             f"route seeding {'on' if table['seed_route'] else 'off'}",
             "",
             "| algorithm | best [m] | mean [m] | median [m] | std [m] | worst [m] | feasible % "
             "| optimiser feasible % | time/run [s] | evaluations |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table["rows"]:
        lines.append(f"| {r['algorithm']} | {f(r['best_m'])} | {f(r['mean_m'])} | {f(r['median_m'])} | "
                     f"{f(r['std_m'])} | {f(r['worst_m'])} | {r['feasible_pct']:.0f} | "
                     f"{r.get('optimiser_feasible_pct', r['feasible_pct']):.0f} | {r['time_mean_s']:.2f} | "
                     f"{r['evaluations']} |")
    return "\n".join(lines)
