"""POSITION_TARGET_LOCAL_NED from the SITL as PX4 streams it: the setpoint its controller tracks, while armed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl_sim import telemetry as tm
from sitl_sim.types import Setpoint
from tests.sitl.test_commander import Harness


def decode(msg: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
    """Through real bytes, as a client receives it."""
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out = mavlink.MAVLink(None).parse_buffer(msg.pack(sender))
    assert out and len(out) == 1
    return out[0]


def test_room_frame_target_is_sent_in_local_ned_with_nan_for_uncontrolled_fields() -> None:
    sp = Setpoint(position_m=(1.0, 2.0, 1.5), velocity_m_s=(0.5, -0.25, 0.1), yaw_rad=0.0)
    m = decode(tm.position_target_local_ned(12.5, sp))
    assert m.time_boot_ms == 12500 and m.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
    assert (m.x, m.y, m.z) == pytest.approx((2.0, 1.0, -1.5))  # ENU east/north/up -> NED
    assert (m.vx, m.vy, m.vz) == pytest.approx((-0.25, 0.5, -0.1))
    assert m.yaw == pytest.approx(math.pi / 2)  # room east -> NED yaw 90 deg
    assert all(math.isnan(v) for v in (m.afx, m.afy, m.afz, m.yaw_rate))
    assert m.type_mask == 0x1C0 | 0x800  # acceleration and yaw rate ignored, position, velocity, yaw not


def test_streamed_at_px4_rates_only_while_armed() -> None:
    assert tm.ONBOARD_RATES_HZ[tm.POSITION_TARGET_LOCAL_NED] == 10.0
    assert tm.NORMAL_RATES_HZ[tm.POSITION_TARGET_LOCAL_NED] == 1.5
    h = Harness()
    h.run(1.2)
    assert h.c.status(h.now).target is None
    assert tm.build(tm.POSITION_TARGET_LOCAL_NED, h.now, h.vehicle.state, h.c.status(h.now)) is None
    h.take_off(1.0)  # NAV_TAKEOFF, then AUTO.LOITER holds the takeoff point
    held = h.c.status(h.now).target
    assert held is not None and held.position_m is not None
    assert np.asarray(held.position_m) == pytest.approx((2.0, 2.0, 1.0), abs=0.05)
    msg = tm.build(tm.POSITION_TARGET_LOCAL_NED, h.now, h.vehicle.state, h.c.status(h.now))
    assert msg is not None and msg.z == pytest.approx(-1.0, abs=0.05)


def test_offboard_target_is_the_accepted_setpoint() -> None:
    h = Harness()
    h.take_off(1.0)
    h.enter_offboard()
    h.run(0.5, stream=(2.5, 2.0, -1.2))  # north 2.5, east 2.0, up 1.2
    t = h.c.status(h.now).target
    assert t is not None and t.position_m is not None
    assert np.asarray(t.position_m) == pytest.approx((2.0, 2.5, 1.2))
    assert h.command(400, 0, 21196) == 0  # force disarm
    h.run(0.1)
    assert h.c.status(h.now).target is None
