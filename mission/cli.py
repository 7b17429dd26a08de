"""``mission``: plan, benchmark and plot paths (design section 6 (docs/design.md) command-line contract).

Exit status: 0 a feasible path, 1 no feasible path (the JSON is still written), 2 bad input.
Errors are one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import NoReturn

import numpy as np

from .argtypes import number_type
from .errors import MapError, MissionError
from .optim.names import ALGORITHMS
from .safety import PROFILES, SafetyProfile

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


_positive_int = number_type(int, 1, strict=False)
_non_negative_int = number_type(int, 0, strict=False)
_positive_float = number_type(float, 0.0, strict=True)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mission", description="Plan collision-free indoor paths with WCA-HS.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    plan = sub.add_parser("plan", help="plan one path and print/write its JSON")
    plan.add_argument("map", help="room map YAML file")
    plan.add_argument("--start", help="X,Y,Z or a place name (default: the map's start, else its dock)")
    plan.add_argument("--goal", help="X,Y,Z or a place name (default: the map's goal)")
    plan.add_argument("--algorithm", default="wca-hs", choices=ALGORITHMS)
    plan.add_argument("--seed", type=_non_negative_int, default=0)
    plan.add_argument("--population", type=_positive_int, default=50)
    plan.add_argument("--iterations", type=_positive_int, default=None,
                      help="main-phase iterations (default: the algorithm's seed budget, WCA 1000)")
    plan.add_argument("--hs-iterations", type=_positive_int, default=100)
    plan.add_argument("--waypoints", type=_positive_int, default=None,
                      help="K intermediate waypoints (default: chosen from the map, at least 5)")
    plan.add_argument("--profile", default="normal", choices=sorted(PROFILES))
    plan.add_argument("--v-max", type=_positive_float, default=None,
                      help="speed limit in m/s for timing (default 1.0; the seed's cap is 27.78)")
    plan.add_argument("--a-max", type=_positive_float, default=None, help="acceleration limit, m/s^2")
    plan.add_argument("--tilt-max-deg", type=_positive_float, default=None)
    plan.add_argument("--no-route-seed", action="store_true",
                      help="do not seed the harmony memory from a free-space route (the seed paper's setup)")
    plan.add_argument("--json", dest="json_out", metavar="FILE|-", help="write the plan JSON here")
    plan.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")

    bench = sub.add_parser("bench", help="the seed's Table 4: several runs of several algorithms")
    bench.add_argument("map")
    bench.add_argument("--runs", type=_positive_int, default=20)
    bench.add_argument("--algorithms", default=",".join(ALGORITHMS),
                       help=f"comma-separated subset of {','.join(ALGORITHMS)}")
    bench.add_argument("--start")
    bench.add_argument("--goal")
    bench.add_argument("--population", type=_positive_int, default=50)
    bench.add_argument("--iterations", type=_positive_int, default=None)
    bench.add_argument("--hs-iterations", type=_positive_int, default=100)
    bench.add_argument("--waypoints", type=_positive_int, default=None)
    bench.add_argument("--no-route-seed", action="store_true")
    bench.add_argument("--seed", type=_non_negative_int, default=0, help="first seed; run i uses seed + i")
    bench.add_argument("--json", dest="json_out", metavar="FILE")
    bench.add_argument("--markdown", metavar="FILE", help="also write the table as markdown")

    plot = sub.add_parser("plot", help="3D and top views, convergence and velocity plots of a plan JSON")
    plot.add_argument("plan_json", metavar="PLAN.json")
    plot.add_argument("--out", default="plots", help="output folder (default: plots/)")
    plot.add_argument("--map", dest="map_path",
                      help="map file (default: the plan's map_path, else <map>.yaml beside the plan or in "
                      "config/rooms)")

    from .map_cli import add_map_group

    add_map_group(sub, _Parser)
    return parser


def _profile(args: argparse.Namespace) -> SafetyProfile:
    from dataclasses import replace

    profile = PROFILES[getattr(args, "profile", "normal")]
    changes = {}
    if getattr(args, "v_max", None) is not None:
        changes["v_max_m_s"] = args.v_max
    if getattr(args, "a_max", None) is not None:
        changes["a_max_m_s2"] = args.a_max
    if getattr(args, "tilt_max_deg", None) is not None:
        if args.tilt_max_deg >= 90:
            raise MissionError(f"--tilt-max-deg: must be < 90 (got {args.tilt_max_deg})")
        changes["tilt_max_deg"] = args.tilt_max_deg
    return replace(profile, **changes) if changes else profile


def _endpoints(room_map, args):  # type: ignore[no-untyped-def]
    from .errors import PlanningInputError

    if args.start:
        start = room_map.resolve(args.start)
    elif room_map.start is not None:
        start = room_map.start
    elif "dock" in room_map.places:
        start = room_map.places["dock"]
    else:
        raise PlanningInputError(f"{room_map.source}: the map has no start; give --start")
    if args.goal:
        goal = room_map.resolve(args.goal)
    elif room_map.goal is not None:
        goal = room_map.goal
    else:
        raise PlanningInputError(f"{room_map.source}: the map has no goal; give --goal")
    return start, goal


def _cmd_plan(args: argparse.Namespace) -> int:
    from .planner import PlannerConfig, plan_path
    from .progress import progress_reporter
    from .roommap import load_map

    profile = _profile(args)
    room_map = load_map(args.map, profile)
    start, goal = _endpoints(room_map, args)
    config = PlannerConfig(algorithm=args.algorithm, population=args.population, iterations=args.iterations,
                           hs_iterations=args.hs_iterations, waypoints=args.waypoints, profile=profile,
                           seed=args.seed, seed_route=not args.no_route_seed)
    total = _planned_iterations(config)
    quiet = args.quiet or args.json_out == "-"
    with progress_reporter(f"{args.algorithm} on {room_map.name}", total, enabled=not quiet) as report:
        result = plan_path(room_map, start, goal, config, np.random.default_rng(args.seed), progress=report)
    payload = result.to_json_dict()
    payload["map_path"] = str(Path(args.map).resolve())  # so that `mission plot` finds the map again
    if args.json_out == "-":
        json.dump(payload, sys.stdout)
        sys.stdout.write("\n")
    elif args.json_out:
        _write_json(Path(args.json_out), payload)
    if not quiet:
        verdict = "feasible" if result.feasible else f"NOT feasible ({result.reason})"
        print(f"{room_map.name}: {verdict}; length {result.length_m:.3f} m, K={len(result.waypoints)}, "
              f"clearance margin {result.min_margin_m:.3f} m, {result.evaluations} evaluations in "
              f"{result.elapsed_s:.2f} s, flight {result.duration_s:.1f} s, energy {result.energy_j:.0f} J",
              file=sys.stderr)
    return EXIT_OK if result.feasible else EXIT_INFEASIBLE


def _planned_iterations(config) -> int:  # type: ignore[no-untyped-def]
    from .optim.registry import default_iterations

    iters = config.iterations or default_iterations(config.algorithm, config.population, config.hs_iterations)
    return iters + (config.hs_iterations if config.algorithm == "wca-hs" else 0)


def _write_json(path: Path, payload: object) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(payload) + "\n")
    except OSError as exc:
        raise MissionError(f"{path}: cannot write: {exc.strerror}") from None


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_markdown, run_table
    from .roommap import load_map

    room_map = load_map(args.map)
    start, goal = _endpoints(room_map, args)
    names = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    unknown = [a for a in names if a not in ALGORITHMS]
    if unknown or not names:
        raise MissionError(f"--algorithms: unknown {','.join(unknown) or '(empty)'}; known: {','.join(ALGORITHMS)}")
    table = run_table(room_map, start, goal, names, runs=args.runs, first_seed=args.seed,
                      population=args.population, iterations=args.iterations, hs_iterations=args.hs_iterations,
                      waypoints=args.waypoints, seed_route=not args.no_route_seed,
                      show_progress=sys.stderr.isatty())
    text = format_markdown(table)
    print(text)
    if args.json_out:
        _write_json(Path(args.json_out), table)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot_plan

    written = plot_plan(Path(args.plan_json), Path(args.out), Path(args.map_path) if args.map_path else None)
    for path in written:
        print(path)
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        from .map_cli import run as _cmd_map

        handler = {"plan": _cmd_plan, "bench": _cmd_bench, "plot": _cmd_plot, "map": _cmd_map}[args.command]
        return handler(args)
    except MapError as exc:  # one line per problem
        for problem in exc.problems:
            print(f"mission: error: {problem.line}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MissionError as exc:
        print(f"mission: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
