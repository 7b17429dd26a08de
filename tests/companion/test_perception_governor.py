"""The speed governor: closed-form allowed speed and the free distance along the path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.perception import SensingConfig, allowed_speed_m_s, stopping_distance_m
from companion.perception.governor import Keepout, free_distance_along

CFG = SensingConfig(stop_margin_m=0.2, sensor_delay_s=0.2, control_delay_s=0.2, brake_accel_m_s2=1.0)


@pytest.mark.parametrize("d, age, expected", [
    (0.0, 0.0, 0.0),  # zero distance
    (-1.0, 0.0, 0.0),
    (0.2, 0.0, 0.0),  # only the stop margin
    (0.2 + 0.4 + 0.5, 0.0, 1.0),  # margin + v T + v^2 / 2a with v = 1, T = 0.4, a = 1
    (0.2 + 0.8 + 2.0, 0.0, 2.0),  # v = 2
    (0.2 + 0.5 + 0.5, 0.1, 1.0),  # stale by 0.1 s: T = 0.5
    (math.inf, 0.0, math.inf),  # beyond max range: nothing ahead
    (math.nan, 0.0, 0.0),  # undefined: stop
])
def test_allowed_speed_table(d, age, expected):
    assert allowed_speed_m_s(d, CFG, age) == pytest.approx(expected)


@pytest.mark.parametrize("d", [0.25, 0.7, 1.3, 3.0, 7.9])
@pytest.mark.parametrize("cfg", [CFG, SensingConfig(stop_margin_m=0.0, sensor_delay_s=0.0, control_delay_s=0.05,
                                                    brake_accel_m_s2=2.5)])
def test_allowed_speed_exactly_uses_the_free_distance(d, cfg):
    v = allowed_speed_m_s(d, cfg)
    assert stopping_distance_m(v, cfg) == pytest.approx(d)
    assert stopping_distance_m(v * 1.01, cfg) > d  # any faster could not stop in time


def test_allowed_speed_grows_with_distance_and_falls_with_delay():
    ds = np.linspace(0.0, 8.0, 50)
    v = [allowed_speed_m_s(d, CFG) for d in ds]
    assert all(b >= a for a, b in zip(v, v[1:], strict=False))
    slow = SensingConfig(sensor_delay_s=0.5, control_delay_s=0.5)
    assert allowed_speed_m_s(3.0, slow) < allowed_speed_m_s(3.0, CFG)


STRAIGHT = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 1.0]])


@pytest.mark.parametrize("keepouts, expected", [
    ([], math.inf),
    ([Keepout((3.0, 0.0), (3.0, 0.0), 0.5, 7)], 2.5),  # a disc on the path
    ([Keepout((3.0, 1.0), (3.0, 1.0), 0.5, 7)], math.inf),  # beside the path
    ([Keepout((3.0, 1.0), (3.0, 1.0), 0.5, 7), Keepout((6.0, 0.2), (6.0, 0.2), 0.5, 8)], 6.0 - math.sqrt(0.21)),
    ([Keepout((4.0, -3.0), (4.0, 3.0), 0.6, 9)], 3.4),  # a capsule across the path
    ([Keepout((-1.0, 0.0), (-1.0, 0.0), 0.5, 7)], math.inf),  # behind the vehicle
    ([Keepout((20.0, 0.0), (20.0, 0.0), 0.5, 7)], math.inf),  # past the end of the path
])
def test_free_distance_table(keepouts, expected):
    free = free_distance_along(STRAIGHT, keepouts)
    assert free.distance_m == pytest.approx(expected, abs=0.051)  # path resampled every 5 cm
    if math.isfinite(expected):
        assert free.track_id == min(keepouts, key=lambda k: abs(k.a_xy_m[0] - expected)).track_id


def test_free_distance_lookahead_limit():
    assert free_distance_along(STRAIGHT, [Keepout((9.0, 0.0), (9.0, 0.0), 0.5, 1)], max_m=8.0).distance_m == math.inf


def test_inside_a_keepout_moving_out_is_free_moving_deeper_is_not():
    inside = [Keepout((0.3, 0.0), (0.3, 0.0), 0.6, 1)]
    away = np.array([[0.0, 0.0, 1.0], [-5.0, 0.0, 1.0]])
    assert free_distance_along(away, inside).distance_m == math.inf
    assert free_distance_along(STRAIGHT, inside).distance_m == pytest.approx(0.0, abs=0.051)


@given(st.floats(0.0, 20.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(0.2, 5.0), st.floats(0.0, 1.0))
def test_allowed_speed_is_the_largest_safe_speed(d, margin, delay, accel, age):
    cfg = SensingConfig(stop_margin_m=margin, sensor_delay_s=delay / 2, control_delay_s=delay / 2,
                        brake_accel_m_s2=accel)
    v = allowed_speed_m_s(d, cfg, age)
    assert v >= 0.0
    if d <= margin:
        assert v == 0.0
    else:
        assert stopping_distance_m(v, cfg, age) == pytest.approx(d, rel=1e-9, abs=1e-9)


def test_regression_a_subnormal_data_age_gives_no_negative_speed():
    """Found by hypothesis in a clean run (17 Dec): a data age of 2.2e-311 s squared underflows to 0 while the
    age itself does not, and the speed came out at -8.9e-311 m/s."""
    cfg = SensingConfig(stop_margin_m=0.0, sensor_delay_s=0.0, control_delay_s=0.0, brake_accel_m_s2=4.0)
    assert allowed_speed_m_s(5e-324, cfg, 2.225073858507e-311) == 0.0
