"""`companion run`: the daemon connects, serves the control socket and flies `goto` requests."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

from companion.control import request
from tests.companion.e2e import wait_until
from tests.helpers.sitl import REPO_ROOT, start_sitl

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(200)]


def test_daemon_flies_goto_and_streams_events(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(REPO_ROOT / "config" / "rooms" / "apartment.yaml",
                       config={"mission": {"hover_s": 1.0}, "planner": {"iterations": 300}}).start_sitl()
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    out = open(f.tmp / "daemon.out", "wb")  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-m", "companion", "run", "--config", str(f.config_path), "--map",
                             f.map_path], cwd=REPO_ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)
    out.close()
    sock = str(f.tmp / "control.sock")
    try:
        wait_until(lambda: os.path.exists(sock), 30, "the control socket")
        status = request(sock, {"cmd": "status"})["status"]
        assert status["state"] == "idle" and status["link"]["connected"] and status["link"]["dialect"] == "px4"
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
        wait_until(lambda: request(sock, {"cmd": "status"})["status"]["state"] == "idle", 10, "idle again")
        logs = list((f.tmp / "logs").iterdir())
        assert len(logs) == 1 and (logs[0] / "summary.json").exists()
        assert json.loads((logs[0] / "summary.json").read_text())["result"] == "completed"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        rc = proc.wait(15)
    assert rc == 0, (f.tmp / "daemon.out").read_text()
    assert not os.path.exists(sock)


def test_daemon_rides_out_a_flight_controller_reboot_and_flies_again(flight_factory):  # type: ignore[no-untyped-def]
    # The autopilot power-cycles while the daemon is idle: its heartbeats stop, it comes back as a new process
    # on a new UDP source port with fresh state. The daemon must notice, refuse missions meanwhile, take the
    # new autopilot as its peer, re-request its streams and fly the next mission normally.
    f = flight_factory(REPO_ROOT / "config" / "rooms" / "apartment.yaml",
                       config={"mission": {"hover_s": 1.0}, "planner": {"iterations": 300}}).start_sitl()
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
    out_path = f.tmp / "daemon.out"
    out = open(out_path, "wb")  # noqa: SIM115
    proc = subprocess.Popen([sys.executable, "-m", "companion", "run", "--config", str(f.config_path), "--map",
                             f.map_path], cwd=REPO_ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)
    out.close()
    sock = str(f.tmp / "control.sock")

    def link() -> dict:  # type: ignore[type-arg]
        return request(sock, {"cmd": "status"})["status"]["link"]  # type: ignore[no-any-return]

    events: list[dict] = []  # type: ignore[type-arg]

    def collect() -> None:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
            c.connect(sock)
            c.sendall(b'{"cmd": "subscribe"}\n')
            for line in c.makefile("r"):
                events.append(json.loads(line))

    try:
        wait_until(lambda: os.path.exists(sock), 30, "the control socket")
        wait_until(lambda: link()["connected"], 20, "the first connection")
        threading.Thread(target=collect, daemon=True).start()
        assert f.sitl is not None
        f.sitl.stop()  # power off
        wait_until(lambda: not link()["connected"], 10, "the daemon to notice the lost heartbeat")
        refused = request(sock, {"cmd": "goto", "place": "armchair"})
        assert refused["ok"] is False and "no autopilot heartbeat" in refused["error"], refused
        assert request(sock, {"cmd": "status"})["status"]["state"] == "idle"
        f.sitl = start_sitl(f.tmp / "after-reboot", f.instance, map_path=f.map_path)  # power on
        wait_until(lambda: link()["connected"], 20, "the daemon to take the rebooted autopilot")
        wait_until(lambda: any("heartbeat back" in e.get("message", "") for e in events), 10,
                   "the streams re-requested")
        assert request(sock, {"cmd": "goto", "place": "armchair"}) == {"ok": True}
        wait_until(lambda: request(sock, {"cmd": "status"})["status"]["state"] not in ("idle",), 30, "the mission")
        wait_until(lambda: request(sock, {"cmd": "status"})["status"]["state"] == "idle", 120, "the mission's end")
        runs = sorted((f.tmp / "logs").iterdir())
        assert json.loads((runs[-1] / "summary.json").read_text())["result"] == "completed"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        rc = proc.wait(15)
    assert rc == 0, out_path.read_text()
