"""Energy over real MAVLink: the companion's EnergyMeter on a flown mission agrees with the SITL's pack,
and a long hover on a part-charged pack reaches the battery failsafes without any fault.

Instances 10 and 60 (their peer ports 14550/14560 and 14600/14610 are no other test's listeners).
Telemetry is recorded with a pymavlink message hook (every message, whatever the client waits for);
time is the SITL's simulated ``time_boot_ms``, so the speedup does not matter.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from companion.energy_meter import EnergyMeter
from companion.telemetry import LANDED_STATES, Snapshot
from mission.frames import FrameAlignment
from mission.vehicle import default_vehicle
from tests.helpers.mavclient import UdpClient, near, take_off

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
NAN = math.nan
LOITER, LAND = 50593792, 100925440
OFFBOARD = 393216
BATTERY_STATUS_ID = 147


class Recorder:
    """Builds companion Snapshots (room frame, simulated time) from every message the client receives."""

    def __init__(self, client: UdpClient) -> None:
        self.snapshots: list[Snapshot] = []
        self._armed = False
        self._landed = "UNKNOWN"
        self._energy_j: float | None = None
        self._volts: float | None = None
        self._amps: float | None = None
        self._frames = FrameAlignment()
        self._client = client
        client.conn.message_hooks.append(self._hook)

    def _hook(self, _conn: Any, m: Any) -> None:
        kind = m.get_type()
        if m.get_srcSystem() != self._client.sysid:  # the vehicle (system id N+1 for instance N)
            return
        if kind == "HEARTBEAT" and m.get_srcComponent() == 1:
            self._armed = bool(m.base_mode & 128)
        elif kind == "EXTENDED_SYS_STATE":
            self._landed = LANDED_STATES.get(m.landed_state, "UNKNOWN")
        elif kind == "BATTERY_STATUS" and m.energy_consumed >= 0:
            self._energy_j = m.energy_consumed * 100.0
            self._amps = m.current_battery / 100.0
            self._volts = m.voltages[0] / 1000.0
        elif kind == "LOCAL_POSITION_NED":
            pos = self._frames.local_ned_to_room([m.x, m.y, m.z])
            vel = self._frames.ned_vector_to_room([m.vx, m.vy, m.vz])
            self.snapshots.append(Snapshot(
                time_s=m.time_boot_ms / 1000.0, armed=self._armed, landed_state=self._landed,
                position_m=(float(pos[0]), float(pos[1]), float(pos[2])),
                velocity_m_s=(float(vel[0]), float(vel[1]), float(vel[2])),
                battery_v=self._volts, battery_current_a=self._amps, battery_energy_used_j=self._energy_j))


def test_energy_meter_on_a_flown_mission_agrees_with_the_sitl_battery(sitl: Callable[..., Any]) -> None:
    h = sitl(17, "--speedup", "4", map_path=ROOM)
    c = UdpClient(h.api_port)
    rec = Recorder(c)
    try:
        assert c.command(511, BATTERY_STATUS_ID, 100_000) == 0  # BATTERY_STATUS at 10 Hz
        assert c.param_set("COM_OF_LOSS_T", 3.0).param_value == 3.0  # margin for a loaded test machine
        c.wait("BATTERY_STATUS", timeout_s=10)
        take_off(c)
        here = c.wait("LOCAL_POSITION_NED")
        c.set_target(here.x, here.y, here.z)
        c.start_stream()
        c.until_accepted(176, 1, 6, 0)
        c.wait("HEARTBEAT", lambda m: m.custom_mode == OFFBOARD, 10, "OFFBOARD")
        for n, e, d in ((5.0, 2.0, -1.0), (5.0, 5.0, -1.5), (2.0, 2.0, -1.0)):
            c.set_target(n, e, d)
            there = c.wait("LOCAL_POSITION_NED", lambda m, n=n, e=e, d=d: near(m, n, e, d, 0.15)
                           and abs(m.vx) + abs(m.vy) < 0.1, 30, f"({n}, {e}, {d})")
            t_ms = there.time_boot_ms + 6000  # hover 6 s of simulated time at every waypoint
            c.wait("LOCAL_POSITION_NED", lambda m, t_ms=t_ms: m.time_boot_ms >= t_ms, 30, "6 s of hover")
        assert c.command(21) == 0  # NAV_LAND
        c.stop_stream()
        c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 40, "landed and disarmed")
        c.wait("BATTERY_STATUS")
        c.wait("LOCAL_POSITION_NED")
    finally:
        c.close()
    snaps = rec.snapshots
    assert any(s.in_air for s in snaps) and not snaps[-1].armed
    meter = EnergyMeter(default_vehicle())
    for s in snaps:
        meter.update(s)
    measured = meter.battery_energy_used_j
    print(f"{len(snaps)} snapshots over {meter.duration_s:.1f} s: model {meter.energy_j:.0f} J, "
          f"battery {measured} J")
    assert meter.duration_s > 30.0
    assert measured is not None and measured > 1500.0  # tens of seconds at about 60 W (hJ resolution)
    assert meter.energy_j == pytest.approx(measured, rel=0.15)
    # the integral of reported volts x amps tells the same story as energy_consumed
    vi = EnergyMeter(default_vehicle())
    for s in snaps:
        vi.update(Snapshot(time_s=s.time_s, battery_v=s.battery_v, battery_current_a=s.battery_current_a))
    assert vi.battery_energy_used_j == pytest.approx(measured, rel=0.1)


def test_a_long_hover_on_a_part_charged_pack_reaches_low_then_critical_and_lands(sitl: Callable[..., Any]) -> None:
    """No fault: 17 % at start, BAT_LOW_THR 15 % warns, BAT_CRIT_THR 7 % lands (COM_LOW_BAT_ACT 2)."""
    h = sitl(60, "--speedup", "4", "--battery", "0.17", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        assert c.command(511, BATTERY_STATUS_ID, 200_000) == 0
        take_off(c)
        low = c.wait("STATUSTEXT", lambda m: "Low battery" in m.text, 60, "low-battery warning")
        assert low.severity == 4  # MAV_SEVERITY_WARNING
        c.wait("STATUSTEXT", lambda m: "Critical battery" in m.text, 120, "critical-battery failsafe")
        c.wait("HEARTBEAT", lambda m: m.custom_mode == LAND, 10, "failsafe AUTO.LAND")
        c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 60, "landed and disarmed")
        status = c.wait("BATTERY_STATUS")
        assert status.battery_remaining <= 7 and status.charge_state >= 3  # CRITICAL
        final = c.wait("LOCAL_POSITION_NED")
        assert final.z == pytest.approx(0.0, abs=0.05)
        assert h.alive()
    finally:
        c.close()
