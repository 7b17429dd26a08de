"""`companion run`: the daemon connects, serves the control socket and flies `goto` requests."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Iterator

import pytest

from companion.control import request
from tests.companion.e2e import Flight, wait_until
from tests.helpers.sitl import REPO_ROOT, start_sitl

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(200)]

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
DAEMON_CONFIG = {"mission": {"hover_s": 1.0}, "planner": {"iterations": 300}}


@contextlib.contextmanager
def running_daemon(f: Flight) -> Iterator[str]:
    """``companion run`` on the flight's config and map; yields its control socket path. On the way out it is
    stopped with SIGTERM and must exit 0 (its output is the assertion message)."""
    out_path = f.tmp / "daemon.out"
    out = open(out_path, "wb")  # noqa: SIM115 - the child keeps its own descriptor
    proc = subprocess.Popen(f.daemon_command(), cwd=REPO_ROOT, env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)),
                            stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    out.close()
    try:
        yield str(f.tmp / "control.sock")
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        rc = proc.wait(15)
    assert rc == 0, out_path.read_text()


def status(sock: str) -> dict:  # type: ignore[type-arg]
    return request(sock, {"cmd": "status"})["status"]  # type: ignore[no-any-return]


def collect_events(sock: str, into: list) -> None:  # type: ignore[type-arg]
    """Subscribe and append every record the daemon streams to ``into`` (run in a thread)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
        c.connect(sock)
        c.sendall(b'{"cmd": "subscribe"}\n')
        for line in c.makefile("r"):
            into.append(json.loads(line))


def test_daemon_flies_goto_and_streams_events(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, config=DAEMON_CONFIG).start_sitl()
    with running_daemon(f) as sock:
        wait_until(lambda: os.path.exists(sock), 30, "the control socket")
        idle = status(sock)
        assert idle["state"] == "idle" and idle["link"]["connected"] and idle["link"]["dialect"] == "px4"
        assert request(sock, {"cmd": "goto", "place": "garage"})["ok"] is False
        assert request(sock, {"cmd": "hold"})["ok"] is False  # nothing to hold while idle
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
            c.settimeout(10)
            c.connect(sock)
            c.sendall(b'{"cmd": "subscribe"}\n')
            lines = c.makefile("r")
            assert json.loads(lines.readline()) == {"ok": True}
            assert request(sock, {"cmd": "goto", "place": "armchair"}) == {"ok": True}
            states, kinds = set(), set()
            deadline = time.monotonic() + 120
            # "completed" is a state for an instant before the daemon is idle again, and a status snapshot
            # may fall on either side of it; the "state" log record of it always reaches the subscriber
            while "completed" not in states or "summary" not in kinds:
                assert time.monotonic() < deadline, f"no completion; states {states}"
                ev = json.loads(lines.readline())
                if ev["event"] == "status":
                    states.add(ev["status"]["state"])
                else:
                    kinds.add(ev["kind"])
                    if ev["kind"] == "state" and ev["message"].startswith("completed"):
                        states.add("completed")
        assert {"outbound", "hover", "return", "landing"} <= states
        assert {"state", "plan", "preflight", "command", "summary"} <= kinds
        plan = request(sock, {"cmd": "plan"})
        assert plan["ok"] and 0 < len(plan["planned_path"]) <= 500 and 0 < len(plan["track"]) <= 2000
        wait_until(lambda: status(sock)["state"] == "idle", 10, "idle again")
        logs = list((f.tmp / "logs").iterdir())
        assert len(logs) == 1 and (logs[0] / "summary.json").exists()
        assert json.loads((logs[0] / "summary.json").read_text())["result"] == "completed"
    assert not os.path.exists(sock)


def test_daemon_rides_out_a_flight_controller_reboot_and_flies_again(flight_factory):  # type: ignore[no-untyped-def]
    # The autopilot power-cycles while the daemon is idle: its heartbeats stop, it comes back as a new process
    # on a new UDP source port with fresh state. The daemon must notice, refuse missions meanwhile, take the
    # new autopilot as its peer, re-request its streams and fly the next mission normally.
    f = flight_factory(APARTMENT, config=DAEMON_CONFIG).start_sitl()
    with running_daemon(f) as sock:
        wait_until(lambda: os.path.exists(sock), 30, "the control socket")
        wait_until(lambda: status(sock)["link"]["connected"], 20, "the first connection")
        events: list[dict] = []  # type: ignore[type-arg]
        threading.Thread(target=collect_events, args=(sock, events), daemon=True).start()
        assert f.sitl is not None
        f.sitl.stop()  # power off
        wait_until(lambda: not status(sock)["link"]["connected"], 10, "the daemon to notice the lost heartbeat")
        refused = request(sock, {"cmd": "goto", "place": "armchair"})
        assert refused["ok"] is False and "no autopilot heartbeat" in refused["error"], refused
        assert status(sock)["state"] == "idle"
        # power on, at the same speed-up: the daemon's autopilot clock sees time_boot_ms start again near 0
        f.sitl = start_sitl(f.tmp / "after-reboot", f.instance, *f.sitl_args, map_path=f.map_path)
        wait_until(lambda: status(sock)["link"]["connected"], 20, "the daemon to take the rebooted autopilot")
        wait_until(lambda: any("heartbeat back" in e.get("message", "") for e in events), 10,
                   "the streams re-requested")
        assert request(sock, {"cmd": "goto", "place": "armchair"}) == {"ok": True}
        wait_until(lambda: status(sock)["state"] != "idle", 30, "the mission")
        wait_until(lambda: status(sock)["state"] == "idle", 120, "the mission's end")
        runs = sorted((f.tmp / "logs").iterdir())
        assert json.loads((runs[-1] / "summary.json").read_text())["result"] == "completed"
