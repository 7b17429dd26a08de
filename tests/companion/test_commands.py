"""Typed operator commands: parsing every request of the control protocol, and every error."""

from __future__ import annotations

import pytest

from companion.clock import MonotonicClock
from companion.commands import (
    Abort,
    Goto,
    Hold,
    Land,
    MapUpdate,
    PlanQuery,
    Reply,
    RequestError,
    StatusQuery,
    Subscribe,
    command_name,
    parse_line,
    parse_request,
)
from companion.control import dispatch
from companion.flightlog import EventLog
from companion.status import MissionStatus


@pytest.mark.parametrize(("obj", "typed"), [
    ({"cmd": "status"}, StatusQuery()),
    ({"cmd": "plan"}, PlanQuery()),
    ({"cmd": "subscribe"}, Subscribe()),
    ({"cmd": "goto", "place": "armchair"}, Goto("armchair")),
    ({"cmd": "goto", "place": "2.5,1,1.2"}, Goto("2.5,1,1.2")),
    ({"cmd": "hold"}, Hold()),
    ({"cmd": "land", "extra": 1}, Land()),  # unknown keys are ignored
    ({"cmd": "abort"}, Abort()),
    ({"cmd": "map_update", "obstacles": [{"shape": "cylinder"}]}, MapUpdate(({"shape": "cylinder"},))),
])
def test_every_request_parses_to_its_typed_value(obj, typed):  # type: ignore[no-untyped-def]
    assert parse_request(obj) == typed
    assert command_name(typed).value == obj["cmd"]


@pytest.mark.parametrize(("obj", "error"), [
    ([1], 'a request is an object with a "cmd" string'),
    ({"place": "x"}, 'a request is an object with a "cmd" string'),
    ({"cmd": 3}, 'a request is an object with a "cmd" string'),
    ({"cmd": "fly"}, "unknown command 'fly'"),
    ({"cmd": "goto"}, "goto needs a place name or X,Y,Z"),
    ({"cmd": "goto", "place": ""}, "goto needs a place name or X,Y,Z"),
    ({"cmd": "goto", "place": 3}, "goto needs a place name or X,Y,Z"),
    ({"cmd": "map_update"}, "map_update needs a list of obstacles"),
    ({"cmd": "map_update", "obstacles": {"shape": "box"}}, "map_update needs a list of obstacles"),
])
def test_bad_requests_are_one_line_errors(obj, error):  # type: ignore[no-untyped-def]
    with pytest.raises(RequestError) as info:
        parse_request(obj)
    assert str(info.value) == error


def test_lines_that_are_not_json():
    with pytest.raises(RequestError, match="^not JSON: Expecting value$"):
        parse_line(b"not json")
    with pytest.raises(RequestError, match="^not JSON: "):
        parse_line(b"\xff\xfe")
    assert parse_line(b'{"cmd": "hold"}\n') == Hold()


def test_reply_wire_form_is_one_line():
    assert Reply.accepted().to_dict() == {"ok": True}
    assert Reply.refused("no such place\nsecond line").to_dict() == {"ok": False, "error": "no such place"}


class Recorder:
    def __init__(self) -> None:
        self.events = EventLog(MonotonicClock())
        self.got: list[object] = []

    def status(self) -> MissionStatus:
        return MissionStatus(state="hover")

    def plan_view(self) -> dict[str, object]:
        return {"ok": True, "planned_path": [], "track": [], "map_path": ""}

    def submit(self, cmd):  # type: ignore[no-untyped-def]
        self.got.append(cmd)
        if isinstance(cmd, Goto):
            raise RuntimeError("boom")
        return Reply.accepted()


def test_dispatch_hands_typed_values_to_the_handler_and_never_raises():
    h = Recorder()
    assert dispatch(h, b'{"cmd": "status"}') == ({"ok": True, "status": MissionStatus(state="hover").to_dict()},
                                                 False)
    assert dispatch(h, b'{"cmd": "subscribe"}') == ({"ok": True}, True)
    assert dispatch(h, b'{"cmd": "abort"}') == ({"ok": True}, False)
    assert dispatch(h, b'{"cmd": "goto", "place": "x"}') == ({"ok": False, "error": "goto: internal error: boom"},
                                                            False)
    assert dispatch(h, b'{"cmd": "nope"}') == ({"ok": False, "error": "unknown command 'nope'"}, False)
    assert h.got == [Abort(), Goto("x")]
