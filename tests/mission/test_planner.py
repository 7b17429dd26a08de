"""Planning every shipped map: feasible, and the plan passes an independent dense check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from mission.geometry import obstacle_sdf
from mission.planner import PlannerConfig, plan_path
from mission.roommap import RoomMap, load_map, parse_map
from mission.safety import LOW_LIGHT, NORMAL, SafetyProfile

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"


def independent_check(m: RoomMap, start, waypoints, goal, profile: SafetyProfile) -> float:
    """Smallest clearance margin along the spline, recomputed with scipy and one obstacle at a time."""
    knots = np.concatenate([np.asarray(start)[None], waypoints, np.asarray(goal)[None]])
    t = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))])
    spline = CubicSpline(t, knots, bc_type="natural")
    pts = spline(np.linspace(0, t[-1], int(np.ceil(t[-1] / 0.004)) + 1))
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 0.01
    size = np.asarray(m.size_m)
    worst = min(float(np.min(pts[:, :2])), float(np.min(size[:2] - pts[:, :2]))) - profile.clearance_m
    worst = min(worst, float(np.min(size[2] - pts[:, 2])) - profile.clearance_m,
                float(np.min(pts[:, 2])) - profile.floor_m)
    for o in m.obstacles:
        worst = min(worst, float(np.min(obstacle_sdf(pts, o))) - profile.clearance_m)
    return worst


CASES = [("paper-35", "start", "goal"), ("paper-50", "start", "goal"), ("apartment", "dock", "kitchen"),
         ("apartment", "dock", "armchair"), ("apartment", "dock", "bedside"), ("apartment", "kitchen", "bedside")]


@pytest.mark.parametrize("name,start,goal", CASES)
def test_every_shipped_map_plans_feasibly_and_passes_the_independent_check(name, start, goal):
    m = load_map(ROOMS / f"{name}.yaml")
    s, g = m.resolve(start), m.resolve(goal)
    result = plan_path(m, s, g, PlannerConfig(seed=11))
    assert result.feasible, result.reason
    assert independent_check(m, s, result.waypoints, g, NORMAL) >= 0.0
    assert np.allclose(result.path[0], s) and np.allclose(result.path[-1], g)
    assert np.max(np.linalg.norm(np.diff(result.path, axis=0), axis=1)) <= 0.05 + 1e-9
    straight = float(np.linalg.norm(np.subtract(g, s)))
    assert straight <= result.length_m <= 1.6 * straight + 2.0
    assert result.trajectory is not None and result.energy_j > 0
    assert len(result.history) == 1100


def test_same_seed_same_plan_and_other_seed_other_plan():
    m = load_map(ROOMS / "paper-35.yaml")
    config = PlannerConfig(iterations=150, hs_iterations=30, seed=5)
    a = plan_path(m, m.start, m.goal, config, np.random.default_rng(5))
    b = plan_path(m, m.start, m.goal, config, np.random.default_rng(5))
    c = plan_path(m, m.start, m.goal, config, np.random.default_rng(6))
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert a.history == b.history
    assert not np.array_equal(a.waypoints, c.waypoints)


def test_apartment_doors_are_threaded_every_run_even_with_a_small_budget():
    m = load_map(ROOMS / "apartment.yaml")
    for seed in range(4):
        r = plan_path(m, m.dock, m.resolve("kitchen"),
                      PlannerConfig(iterations=60, hs_iterations=20, seed=seed), np.random.default_rng(seed))
        assert r.feasible
        assert independent_check(m, m.dock, r.waypoints, m.resolve("kitchen"), NORMAL) >= 0.0


def test_five_unseeded_waypoints_do_not_get_through_the_doors():
    """The seed paper's setup (K=5, random initial population) fails where walls and doors are:
    the reason route seeding exists. With this budget it fails for 6 of seeds 0-7 on the apartment (seeds 1
    and 2 get through), so the claim is about a typical seed, here seed 0."""
    m = load_map(ROOMS / "apartment.yaml")
    r = plan_path(m, m.dock, m.resolve("kitchen"),
                  PlannerConfig(iterations=200, hs_iterations=50, waypoints=5, seed_route=False, seed=0))
    assert not r.feasible


def test_low_light_profile_keeps_the_larger_margin():
    m = load_map(ROOMS / "apartment.yaml", LOW_LIGHT)
    r = plan_path(m, m.dock, m.resolve("armchair"), PlannerConfig(profile=LOW_LIGHT, iterations=200, seed=2))
    assert r.feasible
    assert independent_check(m, m.dock, r.waypoints, m.resolve("armchair"), LOW_LIGHT) >= 0.0
    assert r.trajectory is not None
    assert float(np.max(r.trajectory.speed_m_s)) <= LOW_LIGHT.v_max_m_s + 1e-9


def test_no_path_means_feasible_false_and_no_claimed_path():
    walled = parse_map({
        "room": {"size": [6.0, 4.0, 2.5]},
        "obstacles": [{"shape": "box", "center": [3.0, 2.0], "size": [0.2, 4.0], "height": 2.5}],
    })
    r = plan_path(walled, (1.0, 2.0, 1.0), (5.0, 2.0, 1.0), PlannerConfig(iterations=50, hs_iterations=10))
    assert not r.feasible
    assert r.trajectory is None and "no feasible path" in r.reason
