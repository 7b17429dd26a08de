"""Spline, timing and energy: the math against independent references and the limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from mission.energy import VehicleModel, flight_energy_j
from mission.spline import SplineBatch, resample_polyline
from mission.trajectory import GRAVITY_M_S2, time_path
from mission.verify import dense_spline_points


def test_batched_spline_equals_scipy_natural_chord_length_spline():
    rng = np.random.default_rng(3)
    knots = rng.random((4, 7, 3)) * 5
    pos, vel, acc = SplineBatch.through(knots).sample_path(8)
    for j in range(4):
        t = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(knots[j], axis=0), axis=1))])
        ref = CubicSpline(t, knots[j], bc_type="natural")
        tt = np.concatenate([t[i] + np.arange(8) / 8 * (t[i + 1] - t[i]) for i in range(6)] + [[t[-1]]])
        np.testing.assert_allclose(pos[j], ref(tt), atol=1e-12)
        np.testing.assert_allclose(vel[j], ref(tt, 1), atol=1e-12)
        np.testing.assert_allclose(acc[j], ref(tt, 2), atol=1e-12)


def test_spline_passes_through_its_knots_and_dense_points_are_one_cm_apart():
    start, goal = np.array([0.5, 0.5, 1.0]), np.array([4.0, 3.0, 1.5])
    wp = np.array([[1.0, 2.0, 1.2], [3.0, 1.0, 1.0]])
    pts = dense_spline_points(start, wp, goal)
    assert np.allclose(pts[0], start) and np.allclose(pts[-1], goal)
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 0.01
    for w in wp:
        assert np.min(np.linalg.norm(pts - w, axis=1)) < 0.006


def test_resample_polyline_spacing():
    pts = resample_polyline(np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0.0]]), 0.05)
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 0.05 + 1e-12
    assert np.allclose(pts[-1], [1, 2, 0])


@pytest.mark.parametrize("v_max,a_max,tilt_deg", [(1.0, 1.0, 25.0), (0.5, 0.6, 25.0), (27.78, 30.0, 25.0),
                                                  (2.0, 5.0, 10.0)])
def test_timed_trajectory_respects_speed_acceleration_and_tilt(v_max, a_max, tilt_deg):
    t = np.linspace(0, 2 * math.pi, 400)
    path = np.stack([2 + 1.5 * np.cos(t), 2 + np.sin(2 * t), 1 + 0.3 * np.sin(t)], axis=1)
    traj = time_path(path, v_max, a_max, tilt_deg)
    ts = np.linspace(0, traj.duration_s, 3000)
    pos, vel, acc, yaw = traj.sample_many(ts)
    speed = np.linalg.norm(vel, axis=1)
    a_lim = min(a_max, GRAVITY_M_S2 * math.sin(math.radians(tilt_deg)))
    assert speed.max() <= v_max * 1.001
    assert np.linalg.norm(acc, axis=1).max() <= a_lim * 1.08
    assert traj.max_tilt_rad() <= math.radians(tilt_deg) * 1.05
    assert speed[0] == pytest.approx(0.0, abs=1e-9) and speed[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.isfinite(yaw))
    # velocity is the time derivative of position
    dt = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(pos, dt, axis=0)[5:-5], vel[5:-5], atol=0.02 * v_max + 0.01)


def test_straight_line_duration_matches_trapezoid_profile():
    path = np.array([[0.5, 0.5, 1.0], [8.5, 0.5, 1.0]])
    traj = time_path(path, 1.0, 0.5, 25.0)
    # accelerate 2 s over 1 m, cruise 6 m at 1 m/s, brake 2 s over 1 m
    assert traj.duration_s == pytest.approx(10.0, rel=0.01)


def test_energy_grows_with_distance_and_is_near_hover_power_times_duration():
    v = VehicleModel()
    short = time_path(np.array([[1, 1, 1.0], [3, 1, 1.0]]), 1.0, 1.0, 25)
    long = time_path(np.array([[1, 1, 1.0], [9, 1, 1.0]]), 1.0, 1.0, 25)
    e_short, e_long = flight_energy_j(short, v), flight_energy_j(long, v)
    assert e_long > e_short > 0
    assert e_long == pytest.approx(v.hover_power_w * long.duration_s, rel=0.05)


@pytest.mark.parametrize("length_m", [0.0, 1e-4, 0.005, 0.02, 0.04])
def test_regression_very_short_paths_time_without_shape_errors(length_m):
    """Replanning next to the dock gave paths of a few centimetres, and the curvature smoothing returned
    more rows than the path had ("operands could not be broadcast together with shapes (3,) (4,)")."""
    start = np.array([0.9, 7.5, 1.0])
    traj = time_path(np.array([start, start + [length_m, 0.0, 0.0]]), 1.0, 1.0, 25.0)
    assert traj.length_m == pytest.approx(length_m, abs=1e-9)
    pos, vel, _, _ = traj.sample_many(np.linspace(0.0, traj.duration_s, 7))
    assert np.allclose(pos[-1], start + [length_m, 0, 0]) and np.all(np.isfinite(vel))


def test_regression_planning_a_few_centimetres_from_the_dock():
    from pathlib import Path

    from mission.planner import PlannerConfig, plan_path
    from mission.roommap import load_map

    m = load_map(Path(__file__).resolve().parents[2] / "config" / "rooms" / "apartment.yaml")
    dock = np.array(m.dock)
    for offset in (0.0, 0.005, 0.02):
        r = plan_path(m, dock + [offset, 0, 0], dock, PlannerConfig(iterations=20, hs_iterations=5))
        assert r.feasible and r.length_m <= offset + 0.01
