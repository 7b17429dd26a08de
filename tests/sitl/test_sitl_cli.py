"""The ``sitl-sim`` command line: bad input exits 2 with one line, readiness, clean shutdown."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from tests.helpers.sitl import PX4_GCS_PORT, REPO_ROOT, SitlStartError, start_sitl

pytestmark = pytest.mark.sitl
MAP = str(REPO_ROOT / "config" / "rooms" / "apartment.yaml")


def run_cli(*args: str, timeout_s: float = 30) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "sitl_sim", *args], capture_output=True, text=True,
                          timeout=timeout_s, cwd=REPO_ROOT)


def _bad_map(tmp_path: Path) -> str:
    p = tmp_path / "bad.yaml"
    p.write_text("room: {size: [4, 4, -2]}\n")
    return str(p)


def _open_key(tmp_path: Path) -> str:
    p = tmp_path / "key"
    p.write_text("00" * 32 + "\n")
    os.chmod(p, 0o644)
    return str(p)


@pytest.mark.parametrize(("make_args", "needle"), [
    (lambda t: [], "--map"),
    (lambda t: ["--map", MAP, "--speedup", "0"], "--speedup"),
    (lambda t: ["--map", MAP, "--speedup", "fast"], "--speedup"),
    (lambda t: ["--map", MAP, "--instance", "-1"], "--instance"),
    (lambda t: ["--map", MAP, "--dialect", "inav"], "--dialect"),
    (lambda t: ["--map", MAP, "--sysid", "0"], "--sysid"),
    (lambda t: ["--map", MAP, "--sysid", "256"], "--sysid"),
    (lambda t: ["--map", MAP, "--gcs-port", "70000"], "--gcs-port"),
    (lambda t: ["--map", MAP, "--instance", "300"], "give --sysid"),
    (lambda t: ["--map", MAP, "--bogus"], "--bogus"),
    (lambda t: ["--map", str(t / "missing.yaml")], "no such file"),
    (lambda t: ["--map", _bad_map(t)], "room.size[2]"),
    (lambda t: ["--map", MAP, "--fault", "flood:3"], "--fault"),
    (lambda t: ["--map", MAP, "--fault", "cut:5"], "cut needs"),
    (lambda t: ["--map", MAP, "--signing-key", str(t / "nokey")], "no such signing key"),
    (lambda t: ["--map", MAP, "--signing-key", _open_key(t)], "group/others"),
])
def test_bad_input_exits_2_with_one_line(tmp_path: Path, make_args: Callable[[Path], list[str]],
                                         needle: str) -> None:
    r = run_cli(*make_args(tmp_path))  # all of these fail before any port is bound
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""


def test_help_documents_the_fault_grammar() -> None:
    r = run_cli("--help")
    assert r.returncode == 0
    for token in ("loss:PCT", "latency:MS", "cut:D@T", "gust:VX,VY,VZ@T+D", "sag:V", "noise:STD", "maperr:DX,DY",
                  "motor:I", "--signing-key", "--instance", "--speedup", "--dialect"):
        assert token in r.stdout, token


def test_ready_line_ports_replies_to_the_writer_and_clean_sigterm(tmp_path: Path,
                                                                   sitl: Callable[..., Any]) -> None:
    h = sitl(7, "--speedup", "2")  # the helper adds --gcs-port 24557
    assert "API udp 127.0.0.1:14587 -> 14547" in h.log_text()
    assert "GCS udp 127.0.0.1:18577 -> 24557, system 8 " in h.log_text()
    # A client on an arbitrary port writes to the API link; the SITL answers there.
    client = mavutil.mavlink_connection("udpout:127.0.0.1:14587", source_system=255, source_component=190)
    try:
        client.mav.heartbeat_send(6, 8, 0, 0, 0)
        client.mav.command_long_send(8, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        got = None
        deadline = time.monotonic() + 10
        while got is None and time.monotonic() < deadline:
            got = client.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=0.5)
            if got is None:
                client.mav.command_long_send(8, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        assert got is not None and got.get_srcSystem() == 8 and got.get_srcComponent() == 1  # N+1
        # garbage from another socket: dropped, counted (NAMED_VALUE_INT RX_DROP), and the link still works
        junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for data in (b"\x00" * 40, b"\xfd\x09\x00\x00", bytes(range(256)), b"\xfe" * 300):
                junk.sendto(data, ("127.0.0.1", 14587))
        finally:
            junk.close()
        counter = client.recv_match(type="NAMED_VALUE_INT", blocking=True, timeout=10,
                                    condition="NAMED_VALUE_INT.value >= 3")
        assert counter is not None and counter.name == "RX_DROP"
        client.mav.command_long_send(8, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        assert client.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=10) is not None
    finally:
        client.close()
    os.killpg(h.proc.pid, signal.SIGTERM)
    assert h.proc.wait(10) == 0
    assert "Traceback" not in h.log_text()


def test_busy_port_is_one_line_and_two_instances_run_side_by_side(tmp_path: Path,
                                                                   sitl: Callable[..., Any]) -> None:
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 14580 + 8))
    try:
        with pytest.raises(SitlStartError, match="cannot bind"):
            start_sitl(tmp_path / "busy", 8, ready_timeout_s=20)
    finally:
        blocker.close()
    a = sitl(8)
    b = sitl(11)
    assert a.alive() and b.alive()


def test_px4_default_ground_station_port_14550_and_sysid_option(tmp_path: Path, sitl: Callable[..., Any]) -> None:
    """Without --gcs-port the GCS link goes to 14550 as PX4's; --sysid replaces N+1. Other SITLs may send
    to 14550 too (the operator demo keeps PX4's default), so the listener picks ours by system id."""
    listener = mavutil.mavlink_connection(f"udpin:127.0.0.1:{PX4_GCS_PORT}", source_system=254,
                                          source_component=190)
    try:
        h = sitl(14, "--sysid", "42", gcs_port=PX4_GCS_PORT)
        assert "GCS udp 127.0.0.1:18584 -> 14550, system 42 " in h.log_text()
        deadline = time.monotonic() + 15
        seen = None
        while seen is None and time.monotonic() < deadline:
            m = listener.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5)
            if m is not None and m.get_srcSystem() == 42:
                seen = m
        assert seen is not None and seen.get_srcComponent() == 1 and seen.autopilot == 12
    finally:
        listener.close()
