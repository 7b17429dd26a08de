"""Pose history, placement of returns with a moving and rotating vehicle, and the map's explanation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.perception import MapExplainer, PoseHistory, decode_obstacle_distance, place_scan
from companion.perception.pose import Pose
from mission.frames import FrameAlignment
from mission.roommap import parse_map
from tests.companion.perception_raymodel import (
    LIDAR_360,
    Circle,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)


def test_history_interpolates_position_and_yaw_across_the_wrap():
    h = PoseHistory(max_extrapolation_s=0.2)
    h.add_position(0.0, (0.0, 0.0, 1.0))
    h.add_position(1.0, (1.0, 2.0, 1.0))
    h.add_yaw(0.0, math.radians(170.0))
    h.add_yaw(1.0, math.radians(-170.0))
    pose = h.at(0.25)
    assert pose.position_m == pytest.approx((0.25, 0.5, 1.0))
    assert math.degrees(pose.yaw_rad) == pytest.approx(175.0)  # 20 deg through 180 in 1 s
    assert abs(math.degrees(h.at(0.5).yaw_rad)) == pytest.approx(180.0)  # through 180, not through 0


@pytest.mark.parametrize("t, known", [(-0.1, False), (0.0, True), (1.1, True), (1.21, False)])
def test_history_coverage(t, known):
    h = PoseHistory(max_extrapolation_s=0.2)
    for ti in (0.0, 1.0):
        h.add_position(ti, (ti, 0.0, 1.0))
        h.add_yaw(ti, 0.0)
    assert (h.at(t) is not None) == known
    if t == 1.1:
        assert h.at(t).position_m[0] == pytest.approx(1.1)  # extrapolated with the last velocity


def test_history_from_mavlink_messages_through_an_alignment():
    align = FrameAlignment(origin_m=(1.0, 2.0, 0.0), yaw_deg=90.0)
    h = PoseHistory()
    lp = mavlink.MAVLink_local_position_ned_message(0, 1.0, 0.0, -1.0, 0, 0, 0)  # 1 m north of the FC origin
    att = mavlink.MAVLink_attitude_message(0, 0.0, 0.0, 0.0, 0, 0, 0)  # nose to the FC's north
    h.add_local_position_ned(lp, align, 5.0)
    h.add_attitude(att, align, 5.0)
    pose = h.at(5.0)
    # the FC's north is the room's -x (rotated 90 deg counter-clockwise): 1 m north is room (0, 2)
    assert pose.position_m == pytest.approx((0.0, 2.0, 1.0))
    assert pose.yaw_rad == pytest.approx(math.pi)


ROOM_XY = (10.0, 6.0)
POST = Circle(6.0, 3.5, 0.3)


def truth(t):
    """A vehicle flying east at 1 m/s while turning at 90 deg/s."""
    return (1.0 + t, 2.5, 1.2), math.radians(-40.0 + 90.0 * t)


@pytest.mark.parametrize("latency_s", [0.0, 0.15])
def test_returns_land_on_the_surface_with_a_moving_rotating_vehicle(latency_s):
    """Scans arrive late; placing them with the pose at their timestamp puts every return on the post."""
    history = PoseHistory()
    sensor = Sensor()
    worst, worst_latest = 0.0, 0.0
    for k in range(40):
        t = k / 30.0
        (x, y, z), yaw = truth(t)
        history.add_local_position_ned(local_position_msg(t, x, y, z), FrameAlignment(), t)
        history.add_attitude(attitude_msg(t, yaw), FrameAlignment(), t)
        ts = t - latency_s  # the scan that arrives now was taken latency_s ago
        if ts < 0 or k % 2:
            continue
        (sx, sy, _), syaw = truth(ts)
        msg = obstacle_distance_msg(scan_cm(sx, sy, syaw, sensor, ROOM_XY, [POST]), sensor, ts)
        scan = decode_obstacle_distance(msg)
        pose = history.at(scan.time_s)
        placed = place_scan(scan, pose)
        latest = place_scan(scan, history.at(t))
        for pl, name in ((placed, "stamp"), (latest, "latest")):
            pts = pl.points_m
            on_post = np.abs(np.hypot(pts[:, 0] - POST.x, pts[:, 1] - POST.y) - POST.r)
            walls = np.min(np.stack([pts[:, 0], ROOM_XY[0] - pts[:, 0], pts[:, 1], ROOM_XY[1] - pts[:, 1]]), axis=0)
            err = float(np.max(np.minimum(on_post, np.abs(walls)))) if len(pts) else 0.0
            if name == "stamp":
                worst = max(worst, err)
            else:
                worst_latest = max(worst_latest, err)
    assert worst < 0.03  # cm rounding and pose interpolation of a smooth motion
    if latency_s > 0:
        assert worst_latest > 0.2  # the newest pose instead would misplace returns badly


def test_north_aligned_scan_matches_the_body_frame_scan():
    pose = Pose(0.0, (3.0, 3.0, 1.0), math.radians(30.0))
    cm = scan_cm(3.0, 3.0, pose.yaw_rad, LIDAR_360, ROOM_XY, [POST])
    body = place_scan(decode_obstacle_distance(obstacle_distance_msg(cm, LIDAR_360, 0.0)), pose)
    # the same ranges expressed from north: north is room +y, the nose is 60 deg clockwise from north
    north_msg = obstacle_distance_msg(cm, LIDAR_360, 0.0, frame=mavlink.MAV_FRAME_GLOBAL, offset_deg=60.0)
    north = place_scan(decode_obstacle_distance(north_msg), pose, north_room_rad=math.pi / 2)
    assert np.allclose(body.points_m, north.points_m, atol=0.01)


def test_sensor_forward_offset():
    pose = Pose(0.0, (3.0, 3.0, 1.0), math.pi / 2)
    cm = [65535] * 72
    cm[36] = 100  # straight ahead of the nose (bearing -43.5 + 36 * 87/72 ~ 0)
    placed = place_scan(decode_obstacle_distance(obstacle_distance_msg(cm, Sensor(), 0.0)), pose,
                        sensor_forward_m=0.1)
    assert placed.origin_m == pytest.approx((3.0, 3.1, 1.0))
    assert placed.points_m[0] == pytest.approx((3.0, 4.1, 1.0), abs=1e-6)  # bin 36 looks along the nose


ROOM = parse_map({"room": {"size": [10.0, 6.0, 2.5]}, "obstacles": [
    {"shape": "cylinder", "center": [6.0, 3.5], "radius": 0.3, "height": 2.0},
    {"shape": "box", "center": [3.0, 1.0], "size": [1.0, 0.6], "height": 0.5, "yaw_deg": 30},
]})


@pytest.mark.parametrize("point, explained", [
    ((0.05, 3.0, 1.2), True),  # on the west wall
    ((5.0, 5.9, 1.2), True),  # on the north wall
    ((11.0, 3.0, 1.2), True),  # outside the room (through a door)
    ((5.72, 3.5, 1.2), True),  # on the mapped post (within 0.15 m)
    ((5.5, 3.5, 1.2), False),  # 0.2 m in front of it: something else
    ((4.0, 4.0, 1.2), False),  # in the open: unexplained
    ((3.45, 1.0, 0.7), True),  # the low box's side, scan plane just above it (within the band)
    ((3.45, 1.0, 1.2), False),  # 0.7 m above the low box: it cannot be what the scan hit
])
def test_explained_returns(point, explained):
    ex = MapExplainer(ROOM, tolerance_m=0.15, vertical_band_m=0.5)
    assert bool(ex.explained(np.array([point]))[0]) is explained


def test_vertical_explained():
    ex = MapExplainer(ROOM, tolerance_m=0.15)
    assert ex.vertical_explained((4.0, 4.0, 0.05))  # the floor
    assert ex.vertical_explained((6.0, 3.5, 2.02))  # the post's top
    assert not ex.vertical_explained((4.0, 4.0, 0.6))  # a table the map does not have
