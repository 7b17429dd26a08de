"""A web server around a stand-in executor (no SITL): what the HTTP and WebSocket tests talk to."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from companion.clock import MonotonicClock
from companion.command_gate import HOUSEHOLD_COMMANDS, GatedHandler, TokenBucket
from companion.commands import Goto, MissionCommand, Reply
from companion.flightlog import EventLog
from companion.status import MissionStatus
from companion.web.auth import TokenStore, write_new_token
from companion.web.server import WebServer
from mission.roommap import RoomMap, load_map
from tests.helpers.sitl import DEFAULT_MAP


class StandIn:
    """Records what reached it; its status is whatever the test sets."""

    def __init__(self) -> None:
        self.events = EventLog(MonotonicClock())
        self.submitted: list[MissionCommand] = []
        self.lock = threading.Lock()
        self.now = MissionStatus(state="idle", target=None)

    def status(self) -> MissionStatus:
        with self.lock:
            return self.now

    def set_status(self, **changes: Any) -> None:
        with self.lock:
            self.now = replace(self.now, **changes)

    def plan_view(self) -> dict[str, Any]:
        return {"ok": True, "map_path": "m.yaml", "planned_path": [[0.9, 7.5, 1.0], [4.0, 6.0, 1.0]], "track": []}

    def submit(self, cmd: MissionCommand) -> Reply:
        self.submitted.append(cmd)
        if isinstance(cmd, Goto) and cmd.place == "garage":
            return Reply.refused("unknown place 'garage'")
        return Reply.accepted()


@dataclass
class Served:
    server: WebServer
    inner: StandIn
    token_path: Path
    token: str
    room_map: RoomMap
    records: list[dict[str, Any]]

    @property
    def url(self) -> str:
        return self.server.url


@contextlib.contextmanager
def serve(tmp_path: Path, *, burst: int = 10, rate_per_s: float = 1.0) -> Iterator[Served]:
    inner = StandIn()
    records: list[dict[str, Any]] = []
    inner.events.subscribe(records.append)
    token_path = tmp_path / "state" / "web-token"
    token = write_new_token(token_path)
    gate = GatedHandler(inner, "web", TokenBucket(MonotonicClock(), rate_per_s=rate_per_s, burst=burst),
                        inner.events, allowed=HOUSEHOLD_COMMANDS)
    logs = tmp_path / "logs"
    logs.mkdir(exist_ok=True)
    served: list[Served] = []  # the page is served the map the test set last (``Served.room_map``)
    server = WebServer(gate, TokenStore(token_path), "127.0.0.1", 0, room_map=lambda: served[0].room_map,
                       logs_dir=logs)
    served.append(Served(server, inner, token_path, token, load_map(DEFAULT_MAP), records))
    server.start()
    try:
        yield served[0]
    finally:
        server.close()
