"""A disarmed vehicle resting on the floor is a fixed point of the integration: the fast path that skips
integrating it must leave exactly what the full 1 kHz integration leaves (state, battery, clock), and must
not be taken while anything could move the vehicle."""

from __future__ import annotations

import numpy as np
import pytest

from mission.roommap import parse_map
from sitl_sim.physics.vehicle import QuadrotorVehicle
from sitl_sim.types import Disturbances

ROOM = parse_map({"room": {"size": [6.0, 5.0, 2.5]}})


def rested(fast: bool) -> QuadrotorVehicle:
    v = QuadrotorVehicle(room_map=ROOM, start_position_m=(2.0, 2.0, 0.0))
    v.rest_fast_path = fast
    return v


def test_the_fast_path_leaves_what_the_integration_leaves():
    slow, fast = rested(False), rested(True)
    for _ in range(300):  # 3 s in 10 ms frames
        a, b = slow.step(0.01), fast.step(0.01)
    assert b.position_m == pytest.approx(a.position_m, abs=1e-9)
    assert b.velocity_m_s == pytest.approx(a.velocity_m_s, abs=1e-9)
    assert b.time_s == pytest.approx(a.time_s, abs=1e-12)
    assert fast.battery.voltage_v == pytest.approx(slow.battery.voltage_v, rel=1e-12)
    assert fast.battery.energy_used_j == pytest.approx(slow.battery.energy_used_j, rel=1e-9)
    assert fast.battery.energy_used_j > 0.0  # the avionics drew from the pack all along


def test_wind_or_arming_leaves_the_fast_path():
    windy = rested(True)
    windy.disturbances = Disturbances(wind_m_s=np.array([3.0, 0.0, 0.0]))
    assert not windy._at_rest((3.0, 0.0, 0.0))
    armed = rested(True)
    armed.arm()
    assert not armed._at_rest((0.0, 0.0, 0.0))
    fresh = rested(True)
    assert not fresh._at_rest((0.0, 0.0, 0.0))  # not before one full step has looked for contacts
    fresh.step(0.01)
    assert fresh._at_rest((0.0, 0.0, 0.0))
