"""Shared pieces for the perception tests: small rooms and a scan built through the real decoder."""

from __future__ import annotations

import pytest

from companion.perception import decode_obstacle_distance, place_scan
from companion.perception.pose import Pose
from mission.roommap import parse_map
from tests.companion.perception_raymodel import Circle, Sensor, obstacle_distance_msg, scan_cm

OPEN = {"name": "open", "room": {"size": [10.0, 6.0, 2.5]}, "places": {"dock": [1.0, 3.0, 1.0]}}


@pytest.fixture
def open_room():
    return parse_map(OPEN)


CAMERA = Sensor()


def placed_scan(position, yaw_rad, time_s, room_xy=(10.0, 6.0), circles=(), sensor=CAMERA):
    """What a sensor at ``position`` looking along ``yaw_rad`` sees, decoded and placed (no latency)."""
    cm = scan_cm(position[0], position[1], yaw_rad, sensor, room_xy, list(circles))
    scan = decode_obstacle_distance(obstacle_distance_msg(cm, sensor, time_s))
    return place_scan(scan, Pose(time_s, tuple(position), yaw_rad))


__all__ = ["Circle", "placed_scan"]
