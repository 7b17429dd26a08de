"""``companion teach NAME`` and ``companion frame check``: clients of the running daemon's control socket.

::

  companion teach NAME [--z-m Z] [--replace] [--socket PATH]
  companion frame check [--landmark NAME] [--dock-yaw-deg A] [--tolerance-m 0.10] [--z-tolerance-m 0.10]
                        [--yaw-tolerance-deg 5] [--socket PATH]

Exit status: 0 taught / within tolerance, 1 the map is off by more than a tolerance, 2 refused or bad
input (one line on stderr: why).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import NoReturn

from companion.console_client import ControlError, default_socket_path, request

EXIT_OK, EXIT_OFF, EXIT_REFUSED = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_REFUSED, f"{self.prog}: error: {message}\n")


def _finite(minimum: float | None = None):  # type: ignore[no-untyped-def]
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(value) or (minimum is not None and value <= minimum):
            raise argparse.ArgumentTypeError(f"must be a finite number{'' if minimum is None else f' > {minimum:g}'}: "
                                             f"{text!r}")
        return value

    return parse


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="companion", description="teach places and check the room frame (daemon clients)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    teach = sub.add_parser("teach", help="store where the drone is now as a place of the map")
    teach.add_argument("name", help="place name: lower-case letters, digits, - and _")
    teach.add_argument("--z-m", type=_finite(), help="store this height instead of the measured one (the drone "
                       "stands on a table or the floor: give the hover height)")
    teach.add_argument("--replace", action="store_true", help="move an existing place")
    teach.add_argument("--socket", help=f"control socket (default: $COMPANION_SOCKET or {default_socket_path()})")
    frame = sub.add_parser("frame", help="room frame tools")
    fsub = frame.add_subparsers(dest="frame_command", required=True, parser_class=_Parser)
    check = fsub.add_parser("check", help="how far the reported position is from the map's dock or a landmark")
    check.add_argument("--landmark", metavar="NAME", help="the drone stands at this place (not on the dock)")
    check.add_argument("--dock-yaw-deg", type=_finite(), help="its heading on the dock, room frame CCW from east")
    check.add_argument("--tolerance-m", type=_finite(0.0), default=0.10, help="horizontal (default 0.10)")
    check.add_argument("--z-tolerance-m", type=_finite(0.0), default=0.10, help="vertical (default 0.10)")
    check.add_argument("--yaw-tolerance-deg", type=_finite(0.0), default=5.0, help="yaw (default 5)")
    check.add_argument("--socket", help=f"control socket (default: $COMPANION_SOCKET or {default_socket_path()})")
    return p


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    path = args.socket or default_socket_path()
    if args.command == "teach":
        message = {"cmd": "teach", "name": args.name, "z_m": args.z_m, "replace": args.replace}
        what = f"companion teach {args.name}"
    else:
        message = {"cmd": "frame_check", "landmark": args.landmark, "dock_yaw_deg": args.dock_yaw_deg}
        what = "companion frame check"
    try:
        reply = request(path, message, timeout_s=10.0)
    except ControlError as exc:
        print(f"{what}: {exc}", file=sys.stderr)
        return EXIT_REFUSED
    if not reply.get("ok"):
        print(f"{what}: refused: {reply.get('error', 'no reason given')}", file=sys.stderr)
        return EXIT_REFUSED
    if args.command == "teach":
        p = reply["position_m"]
        print(f"{what}: stored [{p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}] ({reply['frame']}) in {reply['map_path']} "
              f"(previous file kept as {reply['backup']})")
        return EXIT_OK
    return _report(reply, args)


def _report(reply: dict, args: argparse.Namespace) -> int:  # type: ignore[type-arg]
    ex, ey, ez = reply["error_m"]
    horizontal, vertical, yaw = reply["horizontal_m"], reply["vertical_m"], reply.get("yaw_error_deg")
    off = []
    if horizontal > args.tolerance_m:
        off.append(f"horizontal {horizontal:.3f} m > {args.tolerance_m:g}")
    if vertical is not None and vertical > args.z_tolerance_m:
        off.append(f"vertical {vertical:.3f} m > {args.z_tolerance_m:g}")
    if yaw is not None and abs(yaw) > args.yaw_tolerance_deg:
        off.append(f"yaw {yaw:+.1f} deg > {args.yaw_tolerance_deg:g}")
    rep = ", ".join(f"{c:.3f}" for c in reply["reported_m"])
    exp = ", ".join(f"{c:.3f}" for c in reply["expected_m"])
    yaw_text = "yaw unknown" if yaw is None else f"yaw {yaw:+.1f} deg ({reply['yaw_source']})"
    line = (f"companion frame check: {reply['reference']} ({reply['frame']}): reported [{rep}], map [{exp}]; off by "
            f"x {ex:+.3f}, y {ey:+.3f}, z {ez:+.3f} m ({horizontal:.3f} m horizontally), {yaw_text}")
    if reply["frame"] != "pinned" and reply["reference"] == "dock":
        line += "; the dock now defines the frame: check a second place with --landmark NAME"
    if off:
        print(f"{line}: OFF ({'; '.join(off)})")
        return EXIT_OFF
    print(f"{line}: ok")
    return EXIT_OK
