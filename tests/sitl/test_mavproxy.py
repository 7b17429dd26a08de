"""MAVProxy as a ground station on the GCS link (its own --gcs-port) sees mode, armed state and position."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from tests.helpers.mavclient import UdpClient

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
INSTANCE = 4
FORWARD_PORT = 14999 - INSTANCE  # MAVProxy forwards what it receives here (--out)


def mavproxy_cmd() -> list[str]:
    script = Path(sys.executable).with_name("mavproxy.py")
    if script.exists():
        return [sys.executable, str(script)]
    found = shutil.which("mavproxy.py")
    if found is None:
        pytest.fail("mavproxy.py not installed (it is a dev dependency)")
    return [found]


def wait_text(path: Path, needle: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = path.read_text(errors="replace") if path.exists() else ""
        if needle in text:
            return text
        time.sleep(0.1)
    raise AssertionError(f"MAVProxy never printed {needle!r}; output:\n{path.read_text(errors='replace')}")


def test_mavproxy_ground_station_sees_mode_armed_and_position(sitl: Callable[..., Any], tmp_path: Path) -> None:
    h = sitl(INSTANCE, "--speedup", "2", map_path=ROOM)
    out_path = tmp_path / "mavproxy.out"
    state = tmp_path / "mavproxy"
    state.mkdir()
    forward = mavutil.mavlink_connection(f"udpin:127.0.0.1:{FORWARD_PORT}")
    with open(out_path, "wb") as out:
        proxy = subprocess.Popen(
            [*mavproxy_cmd(), f"--master=udpin:127.0.0.1:{h.gcs_port}", "--daemon", "--non-interactive",
             f"--state-basedir={state}", f"--out=udpout:127.0.0.1:{FORWARD_PORT}"],
            stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, cwd=tmp_path,
            start_new_session=True)
    api = UdpClient(h.api_port)
    try:
        wait_text(out_path, f"Detected vehicle {h.system_id}:1", 30)  # system id N+1
        wait_text(out_path, "Mode LOITER", 20)  # PX4 AUTO.LOITER as MAVProxy names it
        api.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & 0x10000000, 30, "armable")
        assert api.command(400, 1) == 0
        assert api.command(22, 0, 0, 0, float("nan"), float("nan"), float("nan"), 1.0) == 0
        wait_text(out_path, "ARMED", 20)
        # what MAVProxy received and forwarded: armed heartbeat and the climbing position
        hb = None
        deadline = time.monotonic() + 30
        lp = None
        while time.monotonic() < deadline and (hb is None or lp is None):
            m = forward.recv_match(type=["HEARTBEAT", "LOCAL_POSITION_NED"], blocking=True, timeout=0.5)
            if m is None:
                continue
            if m.get_type() == "HEARTBEAT" and m.get_srcSystem() == h.system_id and m.base_mode & 128:
                hb = m
            if m.get_type() == "LOCAL_POSITION_NED" and m.z < -0.8:
                lp = m
        assert hb is not None, "MAVProxy did not forward an armed HEARTBEAT"
        assert lp is not None and abs(lp.x - 2.0) < 0.2 and abs(lp.y - 2.0) < 0.2
        assert api.command(21) == 0
        wait_text(out_path, "LAND>", 20)  # the prompt names the mode; its "Mode LAND" line is not always printed
        wait_text(out_path, "DISARMED", 40)
        tlog = state / "mav.tlog"
        assert tlog.exists() and tlog.stat().st_size > 0
    finally:
        api.close()
        forward.close()
        if proxy.poll() is None:
            os.killpg(proxy.pid, signal.SIGTERM)
            try:
                proxy.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(proxy.pid, signal.SIGKILL)
                proxy.wait(5)
