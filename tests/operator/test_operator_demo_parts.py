"""Pieces of the demo's orchestration: free instances, the supervisor, SITL start/stop."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys

import pytest
from operator_fake_daemon import APARTMENT

from companion import demo


class Count:
    def __init__(self, n: int = 0):
        self.count = n


def python_child(code: str, wait_ready: bool = False) -> demo.Child:
    """A Python child; with ``wait_ready`` returns once it printed its first line (handlers set)."""
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE if wait_ready else None)
    if wait_ready:
        assert proc.stdout is not None and proc.stdout.readline().strip() == b"up"
    return demo.Child("child", proc, group=False)


def test_free_instance_skips_busy_ports():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 14580 + 78))
        assert not demo.port_free(14580 + 78)
        assert demo.free_instance(range(78, 80)) == 79
        with pytest.raises(demo.DemoError, match="no free SITL instance in 78..78"):
            demo.free_instance(range(78, 79))


def test_demo_config_merges_sections(tmp_path):
    import yaml

    out = demo.demo_config(demo.DEFAULT_CONFIG, demo.SHORT_OVERRIDES, tmp_path / "c.yaml")
    data = yaml.safe_load(out.read_text())
    assert data["planner"]["iterations"] == 150 and data["mission"]["hover_s"] == 1.0
    assert data["planner"]["algorithm"] == "wca-hs"  # the rest is kept
    from companion.config import load_config

    assert load_config(out).mission.hover_s == 1.0  # and the daemon accepts it


def test_supervise_returns_the_exit_status():
    assert demo.supervise(python_child("raise SystemExit(3)"), Count(), timeout_s=30) == 3


def test_first_interrupt_is_forwarded_so_the_companion_can_land():
    child = python_child("import signal, time\n"
                         "signal.signal(signal.SIGINT, lambda *a: (_ for _ in ()).throw(SystemExit(7)))\n"
                         "print('up', flush=True)\n"
                         "while True: time.sleep(0.05)\n", wait_ready=True)
    try:
        assert demo.supervise(child, Count(1), timeout_s=30) == 7
    finally:
        child.stop()


def test_a_child_that_ignores_interrupts_is_killed_after_the_grace():
    child = python_child("import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
                         "signal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('up', flush=True)\n"
                         "while True: time.sleep(0.05)\n", wait_ready=True)
    try:
        code = demo.supervise(child, Count(1), timeout_s=30, land_grace_s=0.5, term_grace_s=0.5)
        assert code == -signal.SIGKILL and not child.alive()
    finally:
        child.stop()


def test_sitl_that_cannot_start_is_one_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("room: {size: [1, 2]}\n")
    with pytest.raises(demo.DemoError, match="the SITL exited with status"):
        demo.start_sitl(bad, 77, tmp_path / "sitl.log", deadline_s=30)


@pytest.mark.sitl
def test_sitl_starts_on_its_instance_and_stops_with_its_group(tmp_path):
    sitl = demo.start_sitl(APARTMENT, 77, tmp_path / "sitl.log", deadline_s=30)
    try:
        assert sitl.alive() and not demo.port_free(14580 + 77)
    finally:
        sitl.stop()
    assert not sitl.alive()
    with pytest.raises(ProcessLookupError):
        os.killpg(sitl.proc.pid, 0)


@pytest.mark.parametrize("value, message", [("0", "must be a positive number: '0'"),
                                            ("-2", "must be a positive number: '-2'"),
                                            ("inf", "must be a positive number: 'inf'"),
                                            ("fast", "not a number: 'fast'")])
def test_a_bad_speedup_is_one_line_and_exit_2(value: str, message: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "companion.demo", "--speedup", value], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == f"python -m companion.demo: error: argument --speedup: {message}"
    assert "Traceback" not in proc.stderr
