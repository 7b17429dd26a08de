"""Operator commands as typed values, parsed once at the control edge.

The Unix control socket (:mod:`companion.control`) turns each JSON line into a :data:`Request` with
:func:`parse_request`; a web page or an MQTT bridge can call the same function on the same JSON objects
and hand the result to the same handler. Nothing past this module sees a raw dict. Replies are
:class:`Reply` values; :meth:`Reply.to_dict` is the wire form. The protocol is documented in
docs/control-protocol.md.
"""

from __future__ import annotations

import enum
import json
import threading
from dataclasses import dataclass, field
from typing import Any


class CommandName(enum.StrEnum):
    STATUS = "status"
    PLAN = "plan"
    SUBSCRIBE = "subscribe"
    GOTO = "goto"
    HOLD = "hold"
    LAND = "land"
    ABORT = "abort"
    MAP_UPDATE = "map_update"
    TEACH = "teach"
    FRAME_CHECK = "frame_check"


@dataclass(frozen=True)
class StatusQuery:
    """``{"cmd": "status"}``: one MissionStatus."""


@dataclass(frozen=True)
class PlanQuery:
    """``{"cmd": "plan"}``: the planned path and the flown track."""


@dataclass(frozen=True)
class Subscribe:
    """``{"cmd": "subscribe"}``: a status event at about 5 Hz and every log record, until the client closes."""


@dataclass(frozen=True)
class Goto:
    """``{"cmd": "goto", "place": "armchair"}``: fly there (idle) or retarget (outbound)."""

    place: str  # a place name of the map, or "X,Y,Z" in room metres
    source: str | None = field(default=None, compare=False)  # who asked (set by the command gate), for the log
    # set by the command gate once its own record of this command is written: the daemon opens the flight's
    # log only after it, so that record is always in the idle log and never in the flight's
    logged: threading.Event | None = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Hold:
    """``{"cmd": "hold"}``: stop where it is and wait for goto, land or abort."""


@dataclass(frozen=True)
class Land:
    """``{"cmd": "land"}``: land where it is."""


@dataclass(frozen=True)
class Abort:
    """``{"cmd": "abort"}``: fly back to the dock and land."""


@dataclass(frozen=True)
class MapUpdate:
    """``{"cmd": "map_update", "obstacles": [...]}``: add obstacles (or replace the one at ``index``)."""

    obstacles: tuple[Any, ...]  # mappings as in the map file; checked when the map is rebuilt


@dataclass(frozen=True)
class Teach:
    """``{"cmd": "teach", "name": "bedside", "z_m": 1.0, "replace": false}``: store where the drone is now
    (room frame; ``z_m`` instead of its height when given) as place ``name`` in the map file."""

    name: str
    z_m: float | None = None
    replace: bool = False


@dataclass(frozen=True)
class FrameCheck:
    """``{"cmd": "frame_check", "landmark": null, "dock_yaw_deg": null}``: how far the reported position is
    from the map's dock (or from place ``landmark``, where the drone has been put)."""

    landmark: str | None = None
    dock_yaw_deg: float | None = None  # the heading it sits on the dock at, room frame (CCW from east)


Query = StatusQuery | PlanQuery | Subscribe
GroundCommand = Teach | FrameCheck  # answered at once by the daemon, never queued for the mission
MissionCommand = Goto | Hold | Land | Abort | MapUpdate | GroundCommand
Request = Query | MissionCommand


class RequestError(Exception):
    """A request that cannot be parsed; ``str`` is the one-line error sent back."""


@dataclass(frozen=True)
class Reply:
    """The answer to a mission command: ``{"ok": true}`` or ``{"ok": false, "error": "..."}``."""

    ok: bool
    error: str = ""
    data: dict[str, Any] = field(default_factory=dict)  # an answer's values (teach, frame_check)

    @staticmethod
    def accepted(data: dict[str, Any] | None = None) -> Reply:
        return Reply(True, data=dict(data or {}))

    @staticmethod
    def refused(error: str) -> Reply:
        return Reply(False, error.splitlines()[0] if error else "refused")

    def to_dict(self) -> dict[str, Any]:
        return {"ok": True, **self.data} if self.ok else {"ok": False, "error": self.error}


def parse_request(obj: object) -> Request:
    """A JSON object (already decoded) -> a typed request; raises :class:`RequestError` (one line)."""
    if not isinstance(obj, dict) or not isinstance(obj.get("cmd"), str):
        raise RequestError('a request is an object with a "cmd" string')
    name = obj["cmd"]
    try:
        kind = CommandName(name)
    except ValueError:
        raise RequestError(f"unknown command {name!r}") from None
    if kind is CommandName.STATUS:
        return StatusQuery()
    if kind is CommandName.PLAN:
        return PlanQuery()
    if kind is CommandName.SUBSCRIBE:
        return Subscribe()
    if kind is CommandName.GOTO:
        place = obj.get("place")
        if not isinstance(place, str) or not place:
            raise RequestError("goto needs a place name or X,Y,Z")
        return Goto(place)
    if kind is CommandName.HOLD:
        return Hold()
    if kind is CommandName.LAND:
        return Land()
    if kind is CommandName.ABORT:
        return Abort()
    if kind is CommandName.TEACH:
        return _teach(obj)
    if kind is CommandName.FRAME_CHECK:
        return _frame_check(obj)
    obstacles = obj.get("obstacles")
    if not isinstance(obstacles, list):
        raise RequestError("map_update needs a list of obstacles")
    return MapUpdate(tuple(obstacles))


def _optional_number(obj: dict[str, Any], key: str, cmd: str) -> float | None:
    value = obj.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or value != value or abs(value) == float("inf"):
        raise RequestError(f"{cmd}: {key} must be a finite number (got {value!r})")
    return float(value)


def _teach(obj: dict[str, Any]) -> Teach:
    name = obj.get("name")
    if not isinstance(name, str) or not name:
        raise RequestError("teach needs a place name")
    replace = obj.get("replace", False)
    if not isinstance(replace, bool):
        raise RequestError(f"teach: replace must be true or false (got {replace!r})")
    return Teach(name, _optional_number(obj, "z_m", "teach"), replace)


def _frame_check(obj: dict[str, Any]) -> FrameCheck:
    landmark = obj.get("landmark")
    if landmark is not None and (not isinstance(landmark, str) or not landmark):
        raise RequestError("frame_check: landmark must be a place name")
    return FrameCheck(landmark, _optional_number(obj, "dock_yaw_deg", "frame_check"))


def parse_line(line: bytes) -> Request:
    """One JSON line of the control protocol -> a typed request; raises :class:`RequestError`."""
    try:
        obj = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise RequestError(f"not JSON: {exc.msg if isinstance(exc, json.JSONDecodeError) else exc}") from None
    return parse_request(obj)


def command_name(cmd: Request) -> CommandName:
    """The wire name of a typed request."""
    return _NAMES[type(cmd)]


_NAMES: dict[type, CommandName] = {
    StatusQuery: CommandName.STATUS, PlanQuery: CommandName.PLAN, Subscribe: CommandName.SUBSCRIBE,
    Goto: CommandName.GOTO, Hold: CommandName.HOLD, Land: CommandName.LAND, Abort: CommandName.ABORT,
    MapUpdate: CommandName.MAP_UPDATE, Teach: CommandName.TEACH, FrameCheck: CommandName.FRAME_CHECK,
}
