"""The control socket (Unix stream, JSON lines) with a stand-in handler, and the executor's command rules."""

from __future__ import annotations

import json
import os
import socket
import stat

import pytest

from companion.clock import MonotonicClock
from companion.commands import Goto, MissionCommand, Reply
from companion.control import ControlError, ControlServer, request
from companion.flightlog import EventLog
from companion.status import MissionStatus


class Handler:
    def __init__(self) -> None:
        self.events = EventLog(MonotonicClock())
        self.submitted: list[MissionCommand] = []

    def status(self) -> MissionStatus:
        return MissionStatus(state="outbound", target="armchair")

    def plan_view(self) -> dict:  # type: ignore[type-arg]
        return {"ok": True, "map_path": "m.yaml", "planned_path": [[0, 0, 1]], "track": []}

    def submit(self, cmd: MissionCommand) -> Reply:
        self.submitted.append(cmd)
        if cmd == Goto("garage"):
            return Reply.refused("unknown place 'garage'")
        return Reply.accepted()


@pytest.fixture
def server(tmp_path):  # type: ignore[no-untyped-def]
    h = Handler()
    s = ControlServer(tmp_path / "run" / "control.sock", h)
    s.start()
    yield s, h
    s.close()


def test_mode_0660_and_requests(server):  # type: ignore[no-untyped-def]
    s, h = server
    assert stat.S_IMODE(os.stat(s.path).st_mode) == 0o660
    reply = request(s.path, {"cmd": "status"})
    assert reply["ok"] and MissionStatus.from_dict(reply["status"]).state == "outbound"
    assert request(s.path, {"cmd": "plan"})["planned_path"] == [[0, 0, 1]]
    assert request(s.path, {"cmd": "goto", "place": "armchair"}) == {"ok": True}
    assert request(s.path, {"cmd": "goto", "place": "garage"}) == {"ok": False, "error": "unknown place 'garage'"}
    assert h.submitted == [Goto("armchair"), Goto("garage")]


def test_bad_requests_get_one_line_errors(server):  # type: ignore[no-untyped-def]
    s, _ = server
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
        c.settimeout(5)
        c.connect(s.path)
        c.sendall(b"not json\n[1]\n{\"cmd\": \"status\"}\n")
        f = c.makefile("r")
        first, second, third = (json.loads(f.readline()) for _ in range(3))
    assert first["ok"] is False and "not JSON" in first["error"] and "\n" not in first["error"]
    assert second == {"ok": False, "error": 'a request is an object with a "cmd" string'}
    assert third["ok"] is True


def test_subscribe_streams_status_and_log_events(server):  # type: ignore[no-untyped-def]
    s, h = server
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
        c.settimeout(5)
        c.connect(s.path)
        c.sendall(b'{"cmd": "subscribe"}\n')
        f = c.makefile("r")
        assert json.loads(f.readline()) == {"ok": True}
        assert json.loads(f.readline())["event"] == "status"
        h.events.emit("failsafe", "tracking_error: 1.2 m -> replan", reason="tracking_error")
        seen = [json.loads(f.readline()) for _ in range(6)]
    logs = [e for e in seen if e["event"] == "log"]
    assert logs and logs[0]["kind"] == "failsafe" and logs[0]["reason"] == "tracking_error"
    assert {"time_s", "wall_time", "message"} <= set(logs[0])


def test_stale_socket_is_replaced_but_a_live_one_is_not(tmp_path):  # type: ignore[no-untyped-def]
    path = tmp_path / "c.sock"
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(path))
    stale.close()  # file left behind by a dead daemon
    first = ControlServer(path, Handler())
    first.start()
    try:
        with pytest.raises(ControlError, match="another daemon"):
            ControlServer(path, Handler()).start()
    finally:
        first.close()
    assert not path.exists()


def test_a_socket_path_too_long_for_a_unix_socket_is_one_clear_line(tmp_path):  # type: ignore[no-untyped-def]
    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    path = deep / "control.sock"
    with pytest.raises(ControlError) as err:
        ControlServer(path, Handler()).start()
    text = str(err.value)
    assert "\n" not in text and "bytes, a Unix socket's may have 107" in text and "control.socket" in text, text
    assert not path.exists()
