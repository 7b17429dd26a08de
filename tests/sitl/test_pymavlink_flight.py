"""Scripted pymavlink flights over UDP: PX4 arm/takeoff/offboard (mask 2496)/land, offboard loss
failsafe, and ArduPilot GUIDED takeoff with GUID_TIMEOUT."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.helpers.mavclient import UdpClient, near, take_off

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
NAN = math.nan
OFFBOARD, LOITER, LAND = 393216, 50593792, 100925440


def start_offboard(c: UdpClient) -> Any:
    here = c.wait("LOCAL_POSITION_NED")
    c.set_target(here.x, here.y, here.z)  # the first setpoint is the current position
    c.start_stream()
    c.until_accepted(176, 1, 6, 0)  # accepted once a setpoint younger than COM_OF_LOSS_T arrived
    c.wait("HEARTBEAT", lambda m: m.custom_mode == OFFBOARD, 10, "OFFBOARD")
    return here


def test_px4_scripted_flight(sitl: Callable[..., Any]) -> None:
    h = sitl(12, "--speedup", "4", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        assert c.param_set("COM_OF_LOSS_T", 3.0).param_value == 3.0  # margin for a loaded test machine
        take_off(c)
        start_offboard(c)
        for n, e, d, vn, ve in ((3.0, 2.0, -1.0, 0.3, 0.0), (3.0, 3.0, -1.3, 0.0, 0.3), (2.0, 2.0, -1.0, 0, 0)):
            c.set_target(n, e, d, vn, ve)
            c.wait("LOCAL_POSITION_NED", lambda m, n=n, e=e, d=d: near(m, n, e, d, 0.3), 15, f"({n}, {e}, {d})")
        c.set_target(2.0, 2.0, -1.0)
        c.wait("LOCAL_POSITION_NED", lambda m: near(m, 2.0, 2.0, -1.0, 0.1) and abs(m.vx) + abs(m.vy) < 0.1, 15)
        assert c.command(21) == 0  # NAV_LAND
        c.stop_stream()
        c.wait("HEARTBEAT", lambda m: m.custom_mode == LAND, 10, "AUTO.LAND")
        c.wait("EXTENDED_SYS_STATE", lambda m: m.landed_state == 1, 30, "on ground")
        c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 20, "disarmed after COM_DISARM_LAND")
        final = c.wait("LOCAL_POSITION_NED")
        assert math.hypot(final.x - 2.0, final.y - 2.0) < 0.3 and final.z == pytest.approx(0.0, abs=0.05)
        assert h.alive()
    finally:
        c.close()


def test_px4_offboard_loss_triggers_com_obl_rc_act_land(sitl: Callable[..., Any]) -> None:
    h = sitl(13, "--speedup", "4", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        assert c.param_set("COM_OBL_RC_ACT", 4, int32=True).param_type == 6  # Land
        assert c.param_set("COM_FAIL_ACT_T", 1.0).param_value == 1.0
        take_off(c)
        start_offboard(c)
        c.set_target(2.5, 2.5, -1.2)
        c.wait("LOCAL_POSITION_NED", lambda m: near(m, 2.5, 2.5, -1.2, 0.3), 15)
        c.stop_stream()  # the companion "hangs"
        c.wait("STATUSTEXT", lambda m: "no offboard" in m.text, 10, "offboard loss STATUSTEXT")
        c.wait("HEARTBEAT", lambda m: m.custom_mode == LAND and m.system_status == 5, 10, "failsafe Land")
        c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 30, "landed and disarmed")
        final = c.wait("LOCAL_POSITION_NED")
        assert math.hypot(final.x - 2.5, final.y - 2.5) < 0.3
    finally:
        c.close()


def test_ardupilot_guided_takeoff_and_guid_timeout(sitl: Callable[..., Any]) -> None:
    h = sitl(6, "--speedup", "4", "--dialect", "ardupilot", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        c.wait("HEARTBEAT", lambda m: m.autopilot == 3 and m.custom_mode == 0, 20, "ArduPilot STABILIZE")
        with c._lock:
            c.conn.mav.request_data_stream_send(c.sysid, 1, 0, 10, 1)  # all streams at 10 Hz
        c.wait("LOCAL_POSITION_NED", timeout_s=20, what="streams after REQUEST_DATA_STREAM")
        assert c.command(176, 1, 4, 0) == 0  # GUIDED
        c.wait("HEARTBEAT", lambda m: m.custom_mode == 4, 10, "GUIDED")
        assert c.command(400, 1) == 0
        assert c.command(22, 0, 0, 0, 0, 0, 0, 1.0) == 0
        c.wait("LOCAL_POSITION_NED", lambda m: m.z < -0.9, 30, "GUIDED takeoff to 1 m")
        # velocity-only target (3527), sent once: followed, then stopped after GUID_TIMEOUT (3 s)
        with c._lock:
            c.conn.mav.set_position_target_local_ned_send(0, c.sysid, 1, 1, 3527, 0, 0, 0, 0.4, 0, 0, 0, 0, 0, 0, 0)
        moving = c.wait("LOCAL_POSITION_NED", lambda m: m.vx > 0.3, 10, "moving north")
        c.wait("STATUSTEXT", lambda m: "timed out" in m.text, 15, "GUID_TIMEOUT")
        c.wait("LOCAL_POSITION_NED", lambda m: math.hypot(m.vx, m.vy) < 0.05, 15, "stopped")
        stopped = c.wait("LOCAL_POSITION_NED")
        assert stopped.x > moving.x
        assert c.command(176, 1, 9, 0) == 0  # LAND
        c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 30, "disarmed after LAND")
    finally:
        c.close()
