"""``mission map import nav2|ply``: the command-line shell of the importers (reads files, writes one map).

The written map is parsed with :func:`mission.roommap.parse_map` before it is written, so an import never
leaves a file ``load_map`` rejects. Exit status 0, or 2 with one line on stderr for bad input.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import yaml

from mission.roommap import parse_map

from ..argtypes import number_type
from .heights import DEFAULT_CEILING_M, default_heights, read_heights
from .output import Prism, room_text, write_atomic


def _angle(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return value


def _xyz(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected X,Y,Z in room metres: {text!r}")
    return values  # type: ignore[return-value]


def add_import_parser(map_subparsers: Any) -> None:
    """Register ``import nav2`` and ``import ply`` under the ``mission map`` subcommand group."""
    imp = map_subparsers.add_parser("import", help="make a room map from a nav2 grid or a PLY scan")
    kinds = imp.add_subparsers(dest="import_kind", required=True, parser_class=type(imp))
    nav2 = kinds.add_parser("nav2", help="from a ROS map_server / nav2 occupancy grid (map YAML + PGM/PNG)")
    nav2.add_argument("map_yaml", metavar="MAP.yaml")
    nav2.add_argument("--out", required=True, metavar="ROOM.yaml")
    nav2.add_argument("--heights", metavar="HEIGHTS.yaml", help="heights of furniture regions or components")
    nav2.add_argument("--ceiling-m", type=number_type(float, 0.0, True), default=None,
                      help=f"room height (default: the heights file's, else {DEFAULT_CEILING_M:g})")
    nav2.add_argument("--dock", type=_xyz, metavar="X,Y,Z", help="the dock place, room frame (default: none)")
    nav2.set_defaults(handler=_cmd_nav2)
    ply = kinds.add_parser("ply", help="from a point cloud of a phone or lidar scan (PLY)")
    ply.add_argument("scan", metavar="SCAN.ply")
    ply.add_argument("--out", required=True, metavar="ROOM.yaml")
    ply.add_argument("--cell-m", type=number_type(float, 0.0, True), default=0.10, help="column size (default 0.10)")
    ply.add_argument("--up", choices=("z", "-z", "y", "-y", "x", "-x"), default="z",
                     help="the scan's up axis (default z; phone scans are often y)")
    ply.add_argument("--yaw-deg", type=_angle, default=0.0, help="turn the scan about the vertical first")
    ply.add_argument("--min-points", type=number_type(int, 1, False), default=5,
                     help="points a column segment needs (default 5)")
    ply.add_argument("--gap-m", type=number_type(float, 0.0, True), default=0.30,
                     help="vertical gap that splits a column (default 0.30)")
    ply.add_argument("--z-step-m", type=number_type(float, 0.0, True), default=0.10,
                     help="bases rounded down and tops up to this step (default 0.10)")
    ply.add_argument("--ceiling-m", type=number_type(float, 0.0, True), default=None,
                     help="room height above the floor (default: found in the scan)")
    ply.add_argument("--dock", type=_xyz, metavar="X,Y,Z", help="the dock place, room frame (default: none)")
    ply.add_argument("--seed", type=number_type(int, 0, False), default=0, help="RANSAC seed")
    ply.set_defaults(handler=_cmd_ply)


def _finish(out: str, header: list[str], size_m: tuple[float, float, float], prisms: tuple[Prism, ...],
            dock: tuple[float, float, float] | None, imported_from: dict[str, Any]) -> None:
    places = {"dock": dock} if dock is not None else {}
    text = room_text(header, Path(out).stem, size_m, prisms, places, imported_from)
    parse_map(yaml.safe_load(text), out)  # the file we write must load: else one line, nothing written
    write_atomic(out, text)


def _cmd_nav2(args: argparse.Namespace) -> int:
    from .nav2 import load_nav2

    heights = read_heights(args.heights, args.ceiling_m) if args.heights else \
        default_heights(args.ceiling_m or DEFAULT_CEILING_M)
    m, result = load_nav2(args.map_yaml, heights)
    rows, cols = result.grid_shape
    summary = (f"{result.blocked_cells} occupied or unknown cells of {rows * cols} became {len(result.prisms)} "
               f"prisms")
    header = [f"Imported by `mission map import nav2 {args.map_yaml}` from {m.image_path.name}: {cols} x {rows} "
              f"cells at {m.resolution_m:g} m ({m.mode.value}, negate {int(m.negate)}, free < {m.free_thresh:g}, "
              f"occupied > {m.occupied_thresh:g}).",
              f"{summary}; heights: {args.heights or f'full height {heights.ceiling_m:g} m'}.",
              f"Room frame = R(-yaw) (map - origin): origin {list(result.offset_m)} m, yaw {result.yaw_deg:g} deg."]
    _finish(args.out, header, result.size_m, result.prisms, args.dock,
            {"format": "nav2", "offset_m": [float(v) for v in result.offset_m], "yaw_deg": float(result.yaw_deg)})
    print(f"mission map import nav2: {summary}; wrote {args.out}")
    return 0


def _cmd_ply(args: argparse.Namespace) -> int:
    from .ply import PlyOptions, load_ply

    opt = PlyOptions(cell_m=args.cell_m, up=args.up, yaw_deg=args.yaw_deg, min_points=args.min_points,
                     gap_m=args.gap_m, z_step_m=args.z_step_m, ceiling_m=args.ceiling_m, seed=args.seed)
    r = load_ply(args.scan, opt)
    summary = (f"{r.points} points ({r.outliers} outliers, {r.segments_dropped} sparse column segments dropped), "
               f"{r.columns} occupied {opt.cell_m:g} m columns became {len(r.prisms)} prisms")
    header = [f"Imported by `mission map import ply {args.scan}` (up {opt.up}, yaw {opt.yaw_deg:g} deg, "
              f"z step {opt.z_step_m:g} m, gap {opt.gap_m:g} m, min points {opt.min_points}).",
              f"{summary}; floor tilt {r.floor_tilt_deg:.2f} deg levelled, ceiling {r.size_m[2]:.2f} m.",
              f"Room frame = R(yaw) levelled scan + shift {[round(v, 4) for v in r.shift_m]} m."]
    _finish(args.out, header, r.size_m, r.prisms, args.dock,
            {"format": "ply", "offset_m": [round(-r.shift_m[0], 4), round(-r.shift_m[1], 4)],
             "yaw_deg": float(opt.yaw_deg)})
    print(f"mission map import ply: {summary}; wrote {args.out}")
    return 0

