"""Stand-ins for the bridge tests: a control Handler that records what it is given, a swappable map."""

from __future__ import annotations

import textwrap
from typing import Any

import yaml

from companion.clock import MonotonicClock
from companion.commands import MissionCommand, Reply
from companion.flightlog import EventLog
from companion.status import MissionStatus
from mission.roommap import RoomMap, parse_map

ROOM = textwrap.dedent("""
    name: small
    room: {size: [6.0, 4.0, 2.5]}
    places: {dock: [1.0, 2.0, 1.0], shelf: [4.5, 2.0, 1.0], near: [2.5, 2.0, 1.0]}
""")


def room(extra_places: dict[str, list[float]] | None = None, drop: tuple[str, ...] = ()) -> RoomMap:
    raw = yaml.safe_load(ROOM)
    raw["places"] = {k: v for k, v in {**raw["places"], **(extra_places or {})}.items() if k not in drop}
    return parse_map(raw, source="test room")


class StandInHandler:
    """The control Handler protocol with a settable status and a record of what was submitted."""

    def __init__(self) -> None:
        self.events = EventLog(MonotonicClock())
        self.submitted: list[MissionCommand] = []
        self.now = MissionStatus()
        self.reply = Reply.accepted()

    def status(self) -> MissionStatus:
        return self.now

    def plan_view(self) -> dict[str, Any]:
        return {"ok": True, "planned_path": [], "track": []}

    def submit(self, cmd: MissionCommand) -> Reply:
        self.submitted.append(cmd)
        return self.reply


class MapBox:
    """The map the bridge reads on every tick (the test swaps it: a place taught, the map reloaded)."""

    def __init__(self, room_map: RoomMap) -> None:
        self.room_map = room_map

    def __call__(self) -> RoomMap:
        return self.room_map
