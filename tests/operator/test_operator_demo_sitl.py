"""The demo end to end in short mode (SITL + daemon), and the report on the flight it recorded."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from operator_fake_daemon import ROOT

from companion import console, demo, report

pytestmark = pytest.mark.sitl
# The demo's own --speedup: the SITL 4x faster than real time, the companion on its clock. What these check
# (the console, signals, landing, cleanup) does not depend on the wall clock; four times faster still leaves
# the console a few seconds of wall time per leg to be drawn and keyed.
SPEEDUP = ("--speedup", "4")


def run_demo(tmp_path: Path, instance: int, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "companion.demo", "--short", "--no-console",
                             "--instance", str(instance), "--logs", str(tmp_path / "logs"), *SPEEDUP, *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def kill_sitl_of(instance: int) -> None:
    """Last resort for a demo that had to be killed: its SITL runs in a session of its own."""
    for entry in Path("/proc").iterdir():
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"sitl_sim" in argv and b"--instance" in argv and argv[argv.index(b"--instance") + 1] == b"%d" % instance:
            try:
                os.killpg(int(entry.name), signal.SIGKILL)
            except (ProcessLookupError, PermissionError, ValueError):
                pass


def stop_demo(proc: subprocess.Popen, instance: int) -> None:  # type: ignore[type-arg]
    """A failed test still stops what the demo started: SIGTERM lets the demo land and stop its SITL
    (it grants the companion 60 s to land, then 5 s); SIGKILL if that fails, and a SITL left behind is killed."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(90)
        except subprocess.TimeoutExpired:
            pass
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    kill_sitl_of(instance)  # a demo that died (or was killed) may have left it


def finish(proc: subprocess.Popen[str], timeout_s: float, instance: int) -> str:
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        stop_demo(proc, instance)
        out, _ = proc.communicate()
        raise AssertionError(f"demo did not finish within {timeout_s:g} s:\n{out[-3000:]}") from None
    finally:
        stop_demo(proc, instance)
    return out


def test_short_demo_flies_reports_and_cleans_up(tmp_path):
    instance = 72
    out = finish(run_demo(tmp_path, instance), 240, instance)
    assert "demo: result completed (exit 0)" in out, out[-3000:]
    flights = [p for p in (tmp_path / "logs").iterdir() if p.is_dir()]
    assert len(flights) == 1
    flight = flights[0]
    assert f"demo: logs in {flight}" in out and f"plots in {flight / 'plots'}" in out
    assert sorted(p.name for p in (flight / "plots").iterdir()) == sorted(report.PLOTS)
    assert all(demo.port_free(p) for p in demo.ports(instance)), "SITL left running"

    # the report on this recorded SITL flight
    record = report.load_flight(flight)
    summary = json.loads((flight / "summary.json").read_text())
    assert summary["result"] == "completed" and record.warnings == []
    assert len(record.position_m) > 50 and len(record.setpoint_m) > 50
    goal = np.array([float(c) for c in demo.SHORT_TARGET.split(",")])
    dock = np.array(record.plans["outbound"][0])
    closest_to_goal = np.linalg.norm(record.position_m.values - goal, axis=1).min()
    assert closest_to_goal < 0.35  # it got there
    assert np.linalg.norm(record.position_m.values[-1, :2] - dock[:2]) < 0.5  # and back on the dock
    err = report.flight_tracking_error(record)
    assert len(err) > 50 and err.values.max() < 0.5
    assert err.values.max() == pytest.approx(summary["max_tracking_error_m"], abs=0.15)
    horizontal = report.path_length_m(record.position_m.values[:, :2])  # takeoff and landing are vertical
    assert horizontal == pytest.approx(summary["flown_length_m"], rel=0.15)


def wait_airborne(sock: str, proc: subprocess.Popen, deadline: float) -> None:  # type: ignore[type-arg]
    """Until the daemon's mission state is a flight leg (the vehicle is in the air)."""

    def airborne() -> bool:
        try:
            status = console.request(sock, {"cmd": "status"}, timeout_s=2.0)["status"]
        except (console.ControlError, KeyError):
            return False
        return status["state"] in ("outbound", "hover", "return")

    while not airborne():
        assert time.monotonic() < deadline and proc.poll() is None, "never got airborne"
        time.sleep(0.2)


def assert_stopped_landed_and_clean(tmp_path: Path, out: str | None, returncode: int | None, instance: int) -> None:
    """The interrupted demo said so (when its output can still be read), did not claim completion, landed
    the vehicle, and left no SITL."""
    if out is not None:
        assert "demo: stopping" in out, out[-3000:]
        assert "demo: result completed" not in out
    assert returncode not in (None, 0)
    assert all(demo.port_free(p) for p in demo.ports(instance)), "SITL left running"
    flights = [p for p in (tmp_path / "logs").iterdir() if p.is_dir()]
    assert len(flights) == 1
    summary = json.loads((flights[0] / "summary.json").read_text())
    assert summary["result"] != "completed"
    landed = summary.get("landed_position_m")
    assert landed is not None, f"the interrupted flight did not land: {summary}"
    assert landed[2] < 0.2


@pytest.mark.parametrize(("how", "instance"), [("ctrl-c", 73), ("kill", 75)])
def test_ctrl_c_or_kill_lands_stops_the_flight_and_the_sitl(tmp_path, how, instance):
    proc = run_demo(tmp_path, instance, "--to", "armchair")
    try:
        assert proc.stdout is not None
        deadline = time.monotonic() + 60
        seen = ""
        while "demo: control socket" not in seen and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
        match = re.search(r"demo: control socket (\S+)", seen)
        assert match, seen
        wait_airborne(match.group(1), proc, time.monotonic() + 180)
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does to the terminal's foreground group
        else:
            proc.send_signal(signal.SIGTERM)  # `kill PID` of the demo alone
        out = seen + finish(proc, 120, instance)
    finally:
        stop_demo(proc, instance)
    assert_stopped_landed_and_clean(tmp_path, out, proc.returncode, instance)


class Terminal:
    """A 100 x 30 pseudo-terminal running one command in its own session; output kept as plain text."""

    def __init__(self, cmd: list[str], instance: int):
        self.instance = instance
        import fcntl
        import pty
        import struct
        import termios

        self.master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))
        self.proc = subprocess.Popen(cmd, stdin=slave, stdout=slave, stderr=slave, cwd=ROOT,
                                     env={**os.environ, "TERM": "xterm-256color"}, start_new_session=True)
        os.close(slave)
        self.raw = bytearray()

    @property
    def text(self) -> str:
        return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", self.raw.decode(errors="replace"))

    def pump(self, until, timeout_s: float, what: str) -> None:
        """Read output until ``until()`` holds or the process ends; fail after ``timeout_s``."""
        import select

        deadline = time.monotonic() + timeout_s
        while not until():
            assert time.monotonic() < deadline, f"timed out waiting for {what}:\n{self.text[-3000:]}"
            ready, _, _ = select.select([self.master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(self.master, 65536)
                except OSError:  # EIO: the child side closed
                    chunk = b""
                if not chunk:
                    assert until(), f"the program ended before {what}:\n{self.text[-3000:]}"
                    return
                self.raw.extend(chunk)
            elif self.proc.poll() is not None and not until():
                raise AssertionError(f"the program ended before {what}:\n{self.text[-3000:]}")

    def type(self, keys: bytes) -> None:
        os.write(self.master, keys)

    def close(self) -> None:
        stop_demo(self.proc, self.instance)
        os.close(self.master)


def demo_cmd(tmp_path: Path, instance: int, *extra: str) -> list[str]:
    return [sys.executable, "-m", "companion.demo", "--instance", str(instance), "--logs", str(tmp_path / "logs"),
            *SPEEDUP, *extra]


def test_demo_on_a_terminal_flies_with_the_live_console(tmp_path):
    """`make demo` as a user sees it: a 100 x 30 pseudo-terminal, the console drawn from live data."""
    term = Terminal(demo_cmd(tmp_path, 74, "--short"), 74)
    try:
        term.pump(lambda: "demo: result" in term.text, 240, "the end of the demo")
        assert term.proc.wait(timeout=30) == 0, term.text[-3000:]
    finally:
        term.close()
    text = term.text
    assert "Traceback" not in text
    for needle in ("OUTBOUND", "RETURN", "OFFBOARD", "ARMED", "h hold", "console detached",
                   "demo: result completed (exit 0)"):
        assert needle in text, needle
    assert text.count("LINK") > 10  # many frames were drawn
    assert all(demo.port_free(p) for p in demo.ports(74)), "SITL left running"


def test_console_keys_hold_then_confirmed_land_on_the_live_daemon(tmp_path):
    term = Terminal(demo_cmd(tmp_path, 76, "--to", "armchair"), 76)
    try:
        term.pump(lambda: re.search(r"demo: control socket (\S+)", term.text) is not None, 60, "the socket")
        sock = re.search(r"demo: control socket (\S+)", term.text).group(1)  # type: ignore[union-attr]

        def state() -> str:
            try:
                return str(console.request(sock, {"cmd": "status"}, timeout_s=2.0)["status"]["state"])
            except (console.ControlError, KeyError):
                return ""

        term.pump(lambda: state() == "outbound", 90, "the outbound leg")
        term.type(b"h")
        term.pump(lambda: state() == "holding", 30, "holding after h")
        term.type(b"l")
        term.pump(lambda: "LAND here now?" in term.text, 30, "the land prompt")
        assert state() == "holding"  # nothing happens before y
        term.type(b"y")
        term.pump(lambda: "demo: result" in term.text, 120, "the end of the demo")
        term.proc.wait(timeout=30)
    finally:
        term.close()
    assert "land: accepted" in term.text and "Traceback" not in term.text
    assert all(demo.port_free(p) for p in demo.ports(76)), "SITL left running"
    flights = [p for p in (tmp_path / "logs").iterdir() if p.is_dir()]
    summary = json.loads((flights[0] / "summary.json").read_text())
    assert summary["result"] != "completed"
    landed = summary.get("landed_position_m")
    assert landed is not None and landed[2] < 0.2


def test_closing_the_terminal_lands_stops_the_flight_and_the_sitl(tmp_path):
    """Regression: closing the terminal during `make demo` once left the SITL holding instance 0's ports."""
    instance = 71
    term = Terminal(demo_cmd(tmp_path, instance, "--to", "armchair", "--no-console"), instance)
    try:
        term.pump(lambda: re.search(r"demo: control socket (\S+)", term.text) is not None, 60, "the socket")
        sock = re.search(r"demo: control socket (\S+)", term.text).group(1)  # type: ignore[union-attr]
        wait_airborne(sock, term.proc, time.monotonic() + 180)
        os.close(term.master)  # the terminal window goes away: writes now fail with EIO
        term.master = os.open(os.devnull, os.O_RDONLY)  # so close() has something to close
        os.killpg(term.proc.pid, signal.SIGHUP)  # what the kernel sends the terminal's foreground group
        returncode = term.proc.wait(timeout=120)
    finally:
        term.close()
    assert_stopped_landed_and_clean(tmp_path, None, returncode, instance)
