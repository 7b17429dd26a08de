"""The Perception pipeline: message routing, clocks, dropped scans, the down range, and a react tick."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.perception import Perception, Reaction, SenseReason, SensingConfig
from mission.roommap import parse_map
from tests.companion.perception_raymodel import (
    MAV,
    Circle,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)

ROOM = parse_map({"room": {"size": [10.0, 6.0, 2.5]}, "obstacles": [
    {"shape": "box", "center": [5.0, 1.0], "size": [1.0, 1.0], "height": 0.7}]})
CAMERA = Sensor()


def poses(p: Perception, t0: float, t1: float, position=(1.0, 3.0, 1.2), yaw=0.0, offset_s=0.0):
    """Pose messages stamped on the FC clock every 1/30 s, arriving ``offset_s`` later on the companion clock."""
    for t in np.arange(t0, t1 + 1e-9, 1.0 / 30.0):
        p.on_message(local_position_msg(t, *position), t + offset_s)
        p.on_message(attitude_msg(t, yaw), t + offset_s)


def scan(t: float, circles=(), position=(1.0, 3.0, 1.2), yaw=0.0):
    return obstacle_distance_msg(scan_cm(position[0], position[1], yaw, CAMERA, (10.0, 6.0), list(circles)), CAMERA, t)


def test_scan_on_the_fc_clock_is_mapped_onto_the_companion_clock():
    p = Perception(ROOM, SensingConfig())
    poses(p, 10.0, 11.0, offset_s=500.0)  # the companion's clock runs 500 s ahead of the FC's boot clock
    result = p.on_message(scan(10.5, [Circle(4.0, 3.0, 0.25)]), 500.0 + 10.55)
    assert result is not None and result.time_s == pytest.approx(510.5)
    assert p.last_scan_s == pytest.approx(510.55)
    assert len(result.tracks) == 1 and result.tracks[0].position_xy_m == pytest.approx((4.0, 3.0), abs=0.1)


def test_arrival_clock_for_a_sensor_with_its_own_clock():
    p = Perception(ROOM, SensingConfig(sensor_delay_s=0.1), scan_clock="arrival")
    poses(p, 10.0, 11.0)
    msg = obstacle_distance_msg(scan_cm(1.0, 3.0, 0.0, CAMERA, (10.0, 6.0), []), CAMERA, 1.7e9)  # a unix stamp
    result = p.on_message(msg, 10.9)
    assert result is not None and result.time_s == pytest.approx(10.8)


def test_a_scan_without_a_pose_is_dropped_and_counted():
    p = Perception(ROOM, SensingConfig())
    assert p.on_message(scan(3.0), 3.0) is None
    assert p.dropped_scans == 1 and p.last_scan_s is None


def test_an_undecodable_scan_is_dropped():
    p = Perception(ROOM, SensingConfig())
    poses(p, 0.0, 1.0)
    bad = mavlink.MAVLink_obstacle_distance_message(500_000, 0, [100] * 72, 0, 20, 800, 1.2, -43.5,
                                                    mavlink.MAV_FRAME_BODY_NED)
    assert p.on_message(MAV.decode(bytearray(bad.pack(MAV))), 0.6) is None
    assert p.dropped_scans == 1


def test_walls_and_the_mapped_box_are_explained_a_person_is_not():
    p = Perception(ROOM, SensingConfig())
    poses(p, 0.0, 1.0, position=(2.0, 1.0, 0.6), yaw=0.0)  # low, facing the low box and the east wall
    result = p.on_message(scan(0.9, [Circle(3.5, 2.2, 0.25)], position=(2.0, 1.0, 0.6)), 0.9)
    assert len(result.explained_m) > 10 and len(result.unexplained_m) > 0
    assert all(math.hypot(x - 3.5, y - 2.2) < 0.3 for x, y, _ in result.unexplained_m)


def distance_down(cm: int, t: float):
    msg = mavlink.MAVLink_distance_sensor_message(int(t * 1000), 10, 400, cm, 0, 0, 25, 0)
    return MAV.decode(bytearray(msg.pack(MAV)))


@pytest.mark.parametrize("position, cm, unexplained", [
    ((2.0, 3.0, 1.2), 120, False),  # the floor
    ((5.0, 1.0, 1.2), 50, False),  # the mapped box's top
    ((2.0, 3.0, 1.2), 45, True),  # something 0.75 m tall the map does not have
])
def test_down_range(position, cm, unexplained):
    p = Perception(ROOM, SensingConfig())
    poses(p, 0.0, 1.0, position=position)
    p.on_message(distance_down(cm, 0.9), 0.9)
    assert p.height_above_ground_m == pytest.approx(cm / 100)
    assert p.below_unexplained is unexplained


def test_react_tick_keeps_state_between_calls():
    p = Perception(ROOM, SensingConfig())
    poses(p, 0.0, 2.0)
    for t in np.arange(0.0, 2.0, 1 / 15):
        p.on_message(scan(t, [Circle(2.2, 3.0, 0.25)]), t)
    path = np.array([[1.0, 3.0, 1.2], [9.0, 3.0, 1.2]])
    d = p.react(2.0, (1.0, 3.0, 1.2), (0.0, 0.0, 0.0), path, 1.0)
    assert (d.action, d.reason) == (Reaction.HOLD, SenseReason.PERSON_AHEAD)
    assert d.detail.startswith("waiting: someone")
    assert p.state.holding and p.state.blocked_since_s == 2.0
    assert p.nearest_unexplained_m((1.0, 3.0, 1.2)) == pytest.approx(0.95, abs=0.05)
