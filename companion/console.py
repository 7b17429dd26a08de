"""The live mission console: a client of the daemon's control socket that draws with rich.

``companion console [--socket PATH]`` attaches to a running daemon; ``companion fly --console`` calls
:func:`run_attached` with its own socket. The picture is :func:`companion.console_view.render` (pure);
this module is the thin shell around it: the JSON-lines socket client, a reader thread that follows the
daemon's event stream (and reconnects when the daemon goes away), the keyboard, and ``rich.live.Live``.

Keys: ``h`` hold, ``l`` land (asks y/n), ``a`` abort (asks y/n), ``q`` quits the console (never the
flight).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

from mission.errors import MapError
from mission.roommap import load_map

from .console_client import ControlError, command, default_socket_path, request, subscribe
from .console_follower import Follower, _points
from .console_keys import CONFIRM, KeyResult, _Keys, handle_key, prompt_for
from .console_view import Connection, render, status_line
from .status import MissionStatus

__all__ = ["CONFIRM", "ControlError", "Follower", "KeyResult", "command", "default_socket_path", "frame",
           "handle_key", "main", "prompt_for", "request", "run_attached", "subscribe"]

log = logging.getLogger(__name__)

REFRESH_S = 0.2
STALE_AFTER_S = 2.0


class _ToEvents(logging.Handler):
    def __init__(self, follower: Follower):
        super().__init__(logging.WARNING)
        self.follower = follower

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.follower.note(f"{record.levelname.lower()} {record.name}: {record.getMessage()}")
        except Exception:  # a logging handler must never raise
            self.handleError(record)


@contextlib.contextmanager
def _logs_into(follower: Follower) -> Iterator[None]:
    """While the console owns the terminal, log records go to its events panel instead of stderr."""
    root = logging.getLogger()
    terminal = (sys.stderr, sys.__stderr__, sys.stdout, sys.__stdout__)
    moved = [h for h in root.handlers if type(h) is logging.StreamHandler and h.stream in terminal]
    capture = _ToEvents(follower)
    for h in moved:
        root.removeHandler(h)
    root.addHandler(capture)
    try:
        yield
    finally:
        root.removeHandler(capture)
        for h in moved:
            root.addHandler(h)


def frame(follower: Follower, width: int, height: int, pending: str | None, notice: str) -> Any:
    view, age = follower.snapshot()
    conn = Connection(attached=view.attached, socket_path=follower.socket_path, data_age_s=age,
                      error=view.error)
    return render(view.status, view.room_map, view.planned_path, view.track, width, height,
                  connection=conn, prompt=prompt_for(pending), notice=notice, events=tuple(view.events))


def run_attached(socket_path: str, stop_event: threading.Event) -> None:
    """Show the live console for the daemon at ``socket_path`` until ``q`` or ``stop_event`` is set.

    Never raises for a missing or vanished daemon: it shows that, and keeps retrying.
    """
    from rich.console import Console
    from rich.live import Live

    console = Console()
    quit_event = threading.Event()
    follower_stop = threading.Event()
    follower = Follower(socket_path, follower_stop).start()
    if not console.is_terminal:
        try:
            _plain(follower, stop_event)
        finally:
            follower_stop.set()
            follower.join()
        return
    pending: str | None = None
    notice = ""
    try:
        with _logs_into(follower), _Keys() as keys, Live(console=console, screen=True, auto_refresh=False,
                                   redirect_stdout=False, redirect_stderr=False) as live:
            while not stop_event.is_set() and not quit_event.is_set():
                width, height = console.size
                live.update(frame(follower, width, height, pending, notice), refresh=True)
                key = keys.read(REFRESH_S)
                if key is None:
                    continue
                result = handle_key(pending, key)
                pending, notice = result.pending, result.notice or notice
                if result.send:
                    notice = command(socket_path, result.send)
                if result.quit:
                    quit_event.set()
    finally:
        follower_stop.set()
        follower.join()
    view, _ = follower.snapshot()
    console.print(f"console detached; mission state {view.status.state}"
                  + ("" if view.attached else f" ({view.error})"))


def _plain(follower: Follower, stop_event: threading.Event, every_s: float = 5.0) -> None:
    """Without a terminal: one line per state change (and every ``every_s``), no keys, no drawing."""
    last_state, last_print = "", -math.inf
    while not stop_event.wait(REFRESH_S):
        view, _ = follower.snapshot()
        if view.received_at is None:
            continue
        now = time.monotonic()
        if view.status.state != last_state or now - last_print >= every_s:
            print(status_line(view.status), flush=True)
            last_state, last_print = view.status.state, now


def main(argv: list[str] | None = None) -> int:
    """``companion console [--socket PATH] [--once | --goto PLACE | --send hold|land|abort]``."""
    parser = argparse.ArgumentParser(prog="companion console",
                                     description="Live mission console attached to a running daemon.")
    parser.add_argument("--socket", default=None,
                        help=f"control socket (default: $COMPANION_SOCKET or {default_socket_path()})")
    parser.add_argument("--once", action="store_true",
                        help="print one frame (100 x 30) and exit: 0 if the daemon answered, 2 if not")
    parser.add_argument("--goto", metavar="PLACE", help="send one goto request (e.g. armchair) and exit")
    parser.add_argument("--send", choices=("hold", "land", "abort"), help="send one command and exit")
    args = parser.parse_args(argv)
    path = args.socket or default_socket_path()
    if args.goto or args.send:
        return _one_command(path, "goto" if args.goto else args.send,
                            {"place": args.goto} if args.goto else {})
    if args.once:
        return _once(path)
    stop = threading.Event()
    try:
        run_attached(path, stop)
    except KeyboardInterrupt:
        stop.set()
    return 0


def _one_command(path: str, cmd: str, extra: dict[str, Any]) -> int:
    """Exit 0 accepted, 1 refused, 2 daemon unreachable; one line either way."""
    try:
        reply = request(path, {"cmd": cmd, **extra})
    except ControlError as exc:
        print(f"companion console: {exc}", file=sys.stderr)
        return 2
    if reply.get("ok"):
        print(f"{cmd}: accepted")
        return 0
    print(f"{cmd}: refused: {reply.get('error', 'no reason given')}", file=sys.stderr)
    return 1


def _once(path: str) -> int:
    from rich.console import Console

    console = Console(width=100, height=30)
    try:
        reply = request(path, {"cmd": "status"})
        plan = request(path, {"cmd": "plan"})
    except ControlError as exc:
        print(f"companion console: {exc}", file=sys.stderr)
        return 2
    status = MissionStatus.from_dict(reply.get("status") or {})
    map_path = str(plan.get("map_path") or status.map_path or "")
    room_map = None
    if map_path:
        with contextlib.suppress(MapError):
            room_map = load_map(map_path)
    console.print(render(status, room_map, _points(plan.get("planned_path")), _points(plan.get("track")),
                         100, 30))
    return 0


if __name__ == "__main__":
    sys.exit(main())
