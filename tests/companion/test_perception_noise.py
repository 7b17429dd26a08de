"""A noisy depth camera and furniture a few centimetres off the map: the map's tolerance widens with the
measured residuals, single stray returns never become obstacles (confirmation), and a person standing
near a wall or beside the furniture is still seen."""

from __future__ import annotations

import numpy as np
import pytest

from companion.perception import Perception, SensingConfig
from companion.perception.placement import MapExplainer, ResidualNoise
from mission.roommap import parse_map
from tests.companion.perception_raymodel import (
    Circle,
    Rect,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)

ROOM_XY = (10.0, 6.0)
SOFA = {"name": "sofa", "shape": "box", "center": [5.0, 1.0], "size": [2.0, 0.9], "height": 0.8}
ROOM = parse_map({"room": {"size": [10.0, 6.0, 2.5]}, "obstacles": [SOFA]})
TRUE_SOFA = Rect(5.05, 1.05, 2.0, 0.9)  # the real sofa, 5 cm off the map in x and y
RATE_HZ = 15.0
CAMERA = Sensor()
LOW_LIGHT_NOISE_M = 0.054  # the SITL's 2 cm plus a 5 cm `sensor:noisy` fault, added in quadrature


def fly_past(p: Perception, rng: np.random.Generator, seconds: float, circles=(), t0: float = 1.0,
             noise_m: float = LOW_LIGHT_NOISE_M) -> set[int]:
    """Fly east along y = 3 m at 0.5 m/s, nose east; returns the ids of every confirmed track seen."""
    confirmed: set[int] = set()
    for k in range(int(seconds * RATE_HZ)):
        t = t0 + k / RATE_HZ
        x, y = 1.0 + 0.5 * (t - t0), 3.0
        p.on_message(local_position_msg(t, x, y, 1.0), t)
        p.on_message(attitude_msg(t, 0.0), t)
        cm = scan_cm(x, y, 0.0, CAMERA, ROOM_XY, list(circles), rng, noise_m, rects=(TRUE_SOFA,))
        p.on_message(obstacle_distance_msg(cm, CAMERA, t), t)
        confirmed |= {tr.track_id for tr in p.confirmed_tracks}
    return confirmed


def test_noisy_camera_past_furniture_off_the_map_raises_no_obstacle():
    p = Perception(ROOM, SensingConfig())
    confirmed = fly_past(p, np.random.default_rng(7), seconds=12.0)
    assert confirmed == set()
    assert 0.15 < p.explainer.tolerance_m <= 0.3  # widened by what it measured, within the cap


def test_with_a_fixed_tolerance_and_no_confirmation_the_same_flight_sees_phantoms():
    """The scenario above is not easy: without the two defences the stray returns become obstacles."""
    p = Perception(ROOM, SensingConfig(noise_sigmas=0.0, confirm_scans=1))
    confirmed = fly_past(p, np.random.default_rng(7), seconds=12.0)
    assert len(confirmed) >= 3
    assert p.explainer.tolerance_m == pytest.approx(0.15)


def test_a_person_beside_the_furniture_is_seen_while_the_noise_is_high():
    p = Perception(ROOM, SensingConfig())
    rng = np.random.default_rng(11)
    fly_past(p, rng, seconds=4.0)  # the tolerance has learned the noise
    widened = p.explainer.tolerance_m
    assert widened > 0.15
    person = Circle(6.6, 2.2, 0.25)  # 0.5 m north of the sofa, ahead of the vehicle
    fly_past(p, rng, seconds=0.5, circles=[person], t0=5.0)
    near = [tr for tr in p.confirmed_tracks if np.hypot(tr.position_xy_m[0] - 6.6, tr.position_xy_m[1] - 2.2) < 0.3]
    assert len(near) == 1, p.tracks


def test_a_person_standing_near_a_wall_does_not_widen_the_tolerance():
    p = Perception(ROOM, SensingConfig())
    person = Circle(7.0, 5.55, 0.25)  # 0.2 m off the north wall
    for k in range(int(6 * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        p.on_message(local_position_msg(t, 4.0, 3.0, 1.0), t)
        p.on_message(attitude_msg(t, 0.5), t)  # looking north-east, at the person and the wall
        cm = scan_cm(4.0, 3.0, 0.5, CAMERA, ROOM_XY, [person], None, 0.0, rects=(TRUE_SOFA,))
        p.on_message(obstacle_distance_msg(cm, CAMERA, t), t)
    assert p.explainer.tolerance_m == pytest.approx(0.15)
    assert any(np.hypot(tr.position_xy_m[0] - 7.0, tr.position_xy_m[1] - 5.55) < 0.3 for tr in p.confirmed_tracks)


def test_a_track_is_confirmed_after_three_scans_in_a_row_and_not_before():
    p = Perception(ROOM, SensingConfig(confirm_scans=3))
    chair = Circle(6.0, 3.0, 0.25)
    counts = []
    for k in range(4):
        t = 1.0 + k / RATE_HZ
        p.on_message(local_position_msg(t, 2.0, 3.0, 1.0), t)
        p.on_message(attitude_msg(t, 0.0), t)
        cm = scan_cm(2.0, 3.0, 0.0, CAMERA, ROOM_XY, [chair], rects=(TRUE_SOFA,))
        p.on_message(obstacle_distance_msg(cm, CAMERA, t), t)
        counts.append(len(p.confirmed_tracks))
    assert counts == [0, 0, 1, 1]


def test_residual_noise_estimates_the_spread_and_keeps_the_floor_until_it_has_enough():
    noise = ResidualNoise(window=1000)
    assert noise.tolerance_m(0.15, 0.3, 3.0) == 0.15
    noise.update(np.random.default_rng(0).normal(0.0, 0.06, 1000))
    assert noise.tolerance_m(0.15, 0.3, 3.0) == pytest.approx(0.18, abs=0.02)
    assert noise.tolerance_m(0.15, 0.15, 3.0) == 0.15  # the cap


def test_the_explainer_learns_only_when_asked():
    ex = MapExplainer(ROOM, 0.15, 0.5, 0.3, 4.0)
    far = np.column_stack([np.full(500, 0.05), np.linspace(0.5, 5.5, 500), np.full(500, 1.0)])
    ex.explained(far)
    assert ex.noise._n == 0
    ex.explained(far, learn=True)
    assert ex.noise._n == 500


def test_the_confirmation_delay_is_measured_from_the_scan_rate():
    p = Perception(ROOM, SensingConfig(confirm_scans=3))
    assert p.confirm_delay_s == 0.0
    fly_past(p, np.random.default_rng(3), seconds=2.0)  # 15 Hz
    assert p.confirm_delay_s == pytest.approx(2.0 / RATE_HZ, rel=0.05)
