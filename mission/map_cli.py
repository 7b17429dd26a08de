"""``mission map ...``: check, draw and reach (docs/maps.md). Other subcommands register themselves here.

Each subcommand is added by a small ``register_*`` function that takes the ``map`` group's subparsers
and sets ``handler`` on its parser; :func:`add_map_group` calls every function in :data:`REGISTER`, so a
new subcommand (``mission map import ...``) is one function appended to that list. A handler returns the
exit status: 0 fine, 1 something cannot be flown (reach), 2 a problem with the input (every problem on
its own line on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path

from .errors import MapError, MissionError
from .imports.cli import add_import_parser
from .safety import PROFILES

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT = 0, 1, 2
Register = Callable[[argparse._SubParsersAction], None]  # type: ignore[type-arg]


def _profile_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--profile", default="normal", choices=sorted(PROFILES),
                        help="safety profile whose clearance the checks use (default normal)")


def register_check(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("check", help="every problem of a map, one line each (exit 2 if any)")
    p.add_argument("map", help="room map YAML file")
    _profile_option(p)
    p.add_argument("--no-reach", action="store_true", help="skip the route search to every place")
    p.set_defaults(handler=_cmd_check)


def register_draw(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("draw", help="top and side views of a map as a PNG")
    p.add_argument("map", help="room map YAML file")
    p.add_argument("--out", required=True, metavar="PNG", help="the image to write")
    p.add_argument("--height", type=float, default=None, metavar="Z",
                   help="flight height (m) of the top view's no-go shading (default: the dock's height)")
    _profile_option(p)
    p.set_defaults(handler=_cmd_draw)


def register_reach(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("reach", help="plan dock -> every place: length, time, feasibility")
    p.add_argument("map", help="room map YAML file")
    _profile_option(p)
    p.add_argument("--iterations", type=int, default=200, help="WCA iterations per leg (default 200)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", dest="json_out", metavar="FILE|-", help="also write the table as JSON")
    p.set_defaults(handler=_cmd_reach)


REGISTER: list[Register] = [register_check, register_draw, register_reach, add_import_parser]


def add_map_group(sub: argparse._SubParsersAction, parser_class: type) -> None:  # type: ignore[type-arg]
    """Add ``mission map`` and every registered subcommand to the top-level subparsers ``sub``."""
    group = sub.add_parser("map", help="check, draw and measure room maps")
    inner = group.add_subparsers(dest="map_command", required=True, parser_class=parser_class)
    for register in REGISTER:
        register(inner)


def run(args: argparse.Namespace) -> int:
    return int(args.handler(args))


def _cmd_check(args: argparse.Namespace) -> int:
    from .reach import unreachable_places
    from .roommap import load_map

    profile = PROFILES[args.profile]
    try:
        room_map = load_map(args.map, profile)
    except MapError as exc:
        for problem in exc.problems:
            print(problem.line, file=sys.stderr)
        return EXIT_BAD_INPUT
    problems = [] if args.no_reach else unreachable_places(room_map, profile)
    for problem in problems:
        print(problem.line, file=sys.stderr)
    if problems:
        return EXIT_BAD_INPUT
    doors = sum(len(w.doors) for w in room_map.walls)
    print(f"{args.map}: ok: {len(room_map.obstacles)} obstacle boxes and cylinders ({len(room_map.walls)} walls "
          f"with {doors} doors), {len(room_map.no_overfly)} no-overfly, {len(room_map.zones)} zones, "
          f"{len(room_map.places)} places" + ("" if args.no_reach else ", every place reachable from the dock"))
    return EXIT_OK


def _cmd_draw(args: argparse.Namespace) -> int:
    from .mapdraw import draw_map
    from .roommap import load_map

    profile = PROFILES[args.profile]
    room_map = load_map(args.map, profile)
    out = Path(args.out)
    draw_map(room_map, out, profile, args.height)
    print(out)
    return EXIT_OK


def _cmd_reach(args: argparse.Namespace) -> int:
    from .reach import reach_table
    from .roommap import load_map

    if args.iterations < 1:
        raise MissionError(f"--iterations: must be >= 1 (got {args.iterations})")
    profile = PROFILES[args.profile]
    room_map = load_map(args.map, profile)
    rows = reach_table(room_map, profile, iterations=args.iterations, seed=args.seed)
    width = max([len("place"), *(len(r.place) for r in rows)])
    print(f"{'place':<{width}}  {'length m':>8}  {'time s':>6}  feasible")
    for r in rows:
        verdict = "yes" + (" (slower where tight)" if r.margin_traded else "") if r.feasible else f"NO: {r.reason}"
        length = f"{r.length_m:8.2f}" if r.feasible else f"{'-':>8}"
        duration = f"{r.duration_s:6.1f}" if r.feasible else f"{'-':>6}"
        print(f"{r.place:<{width}}  {length}  {duration}  {verdict}")
    payload = {"map": room_map.name, "profile": profile.name, "legs": [r.to_json_dict() for r in rows]}
    if args.json_out == "-":
        json.dump(payload, sys.stdout)
        sys.stdout.write("\n")
    elif args.json_out:
        try:
            Path(args.json_out).write_text(json.dumps(payload) + "\n")
        except OSError as exc:
            raise MissionError(f"{args.json_out}: cannot write: {exc.strerror}") from None
    return EXIT_OK if all(r.feasible for r in rows) else EXIT_INFEASIBLE
