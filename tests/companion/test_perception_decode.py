"""Decoding real pymavlink OBSTACLE_DISTANCE / DISTANCE_SENSOR message objects into typed scans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.perception import BinState, DecodeError, ScanFrame, decode_distance_sensor, decode_obstacle_distance
from companion.perception.decode import VerticalDirection

MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=158)


def obstacle_distance(distances, *, increment=0, increment_f=1.2, offset=-43.5, frame=12, lo=20, hi=800,
                      time_usec=2_500_000, component=158):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=component)
    full = list(distances) + [65535] * (72 - len(distances))
    msg = mavlink.MAVLink_obstacle_distance_message(time_usec, 0, full, increment, lo, hi, increment_f, offset, frame)
    return mav.decode(bytearray(msg.pack(mav)))


@pytest.mark.parametrize("cm, state, range_m", [
    (0, BinState.RETURN, 0.0),  # touching
    (801, BinState.NOTHING, None),  # max + 1: nothing up to max
    (65535, BinState.UNKNOWN, None),
    (10, BinState.INVALID, None),  # below min
    (900, BinState.INVALID, None),  # above max (not max + 1)
    (20, BinState.RETURN, 0.2),  # exactly min
    (800, BinState.RETURN, 8.0),  # exactly max
    (437, BinState.RETURN, 4.37),
])
def test_bin_values(cm, state, range_m):
    scan = decode_obstacle_distance(obstacle_distance([cm]))
    assert scan.states[0] == state
    if range_m is None:
        assert math.isnan(scan.ranges_m[0])
    else:
        assert scan.ranges_m[0] == pytest.approx(range_m)


def test_bearings_increment_f_wins_and_offset_is_clockwise():
    scan = decode_obstacle_distance(obstacle_distance([100] * 72, increment=5, increment_f=1.2, offset=-43.5))
    assert len(scan.bearings_rad) == 72
    assert scan.bearings_rad[0] == pytest.approx(math.radians(-43.5))
    assert scan.bearings_rad[71] == pytest.approx(math.radians(-43.5 + 71 * 1.2), abs=1e-6)
    assert scan.half_width_rad == pytest.approx(math.radians(0.6), abs=1e-7)


def test_integer_increment_when_increment_f_is_zero_and_bins_past_a_full_turn_unused():
    scan = decode_obstacle_distance(obstacle_distance([100] * 72, increment=10, increment_f=0.0, offset=0.0))
    assert len(scan.bearings_rad) == 36  # 36 x 10 deg is a full turn
    assert scan.bearings_rad[9] == pytest.approx(math.radians(90.0))


@pytest.mark.parametrize("frame, expected", [
    (mavlink.MAV_FRAME_BODY_FRD, ScanFrame.BODY),
    (mavlink.MAV_FRAME_GLOBAL, ScanFrame.NORTH),
    (mavlink.MAV_FRAME_LOCAL_NED, ScanFrame.NORTH),
])
def test_frames(frame, expected):
    assert decode_obstacle_distance(obstacle_distance([100], frame=frame)).frame is expected


@pytest.mark.parametrize("kwargs, text", [
    ({"frame": mavlink.MAV_FRAME_BODY_NED}, "frame: unsupported 8"),
    ({"lo": 500, "hi": 100}, "min_distance/max_distance"),
    ({"hi": 0, "lo": 0}, "min_distance/max_distance"),
    ({"increment": 0, "increment_f": 0.0}, "increment/increment_f: must be > 0"),
])
def test_unusable_messages_are_one_line_errors(kwargs, text):
    with pytest.raises(DecodeError) as err:
        decode_obstacle_distance(obstacle_distance([100], **kwargs))
    assert text in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("component", [158, 1, 197])
def test_any_source_component_and_the_message_time(component):
    scan = decode_obstacle_distance(obstacle_distance([100], component=component, time_usec=2_500_000))
    assert scan.source == (1, component)
    assert scan.time_s == pytest.approx(2.5)
    assert decode_obstacle_distance(obstacle_distance([100]), time_s=7.0).time_s == 7.0


def test_observed_mask_counts_returns_and_free_space_only():
    scan = decode_obstacle_distance(obstacle_distance([100, 801, 65535, 5]))
    assert scan.observed[:4].tolist() == [True, True, False, False]
    assert scan.n_returns == 1


def distance_sensor(cm, orientation, lo=10, hi=400, fov=0.0):
    msg = mavlink.MAVLink_distance_sensor_message(1500, lo, hi, cm, 0, 0, orientation, 0, fov, 0.0)
    return MAV.decode(bytearray(msg.pack(MAV)))


@pytest.mark.parametrize("cm, orientation, direction, range_m", [
    (95, 25, VerticalDirection.DOWN, 0.95),
    (150, 24, VerticalDirection.UP, 1.5),
    (5, 25, VerticalDirection.DOWN, None),  # below min: no reading
    (401, 25, VerticalDirection.DOWN, None),
    (200, 2, VerticalDirection.HORIZONTAL, 2.0),
])
def test_distance_sensor(cm, orientation, direction, range_m):
    r = decode_distance_sensor(distance_sensor(cm, orientation))
    assert r.direction is direction
    assert r.range_m == (None if range_m is None else pytest.approx(range_m))
    assert r.time_s == pytest.approx(1.5)


def test_horizontal_distance_sensor_becomes_a_one_bin_scan():
    scan = decode_distance_sensor(distance_sensor(200, 2, fov=0.5)).to_scan()
    assert scan.frame is ScanFrame.BODY and scan.bearings_rad[0] == pytest.approx(math.pi / 2)
    assert scan.half_width_rad == pytest.approx(0.25)
    assert np.allclose(scan.ranges_m, [2.0])


def test_distance_sensor_bad_orientation():
    with pytest.raises(DecodeError, match="orientation: unsupported 30"):
        decode_distance_sensor(distance_sensor(100, 30))
