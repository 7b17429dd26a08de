"""The cost: compiled kernel equals the numpy reference; every feasible path costs less than every
infeasible one; the broad phase equals the exact clearance where it matters."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.broadphase import ClearanceField
from mission.cost import PathCost
from mission.roommap import load_map

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"
MAPS = {name: load_map(ROOMS / f"{name}.yaml") for name in ("apartment", "paper-35", "paper-50")}


@pytest.mark.parametrize("name", sorted(MAPS))
def test_kernel_equals_numpy_reference(name):
    m = MAPS[name]
    cost = PathCost(m, m.dock, m.goal, 5)
    rng = np.random.default_rng(7)
    x = cost.bounds.uniform(rng, 30)
    fast, ref = cost.terms(x), cost.terms_numpy(x)
    for key in ("length", "violation", "dynamic", "min_margin"):
        np.testing.assert_allclose(fast[key], ref[key], rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(fast["violated"], ref["violated"])


@pytest.mark.parametrize("name", sorted(MAPS))
def test_broad_phase_margin_equals_exact_margin_below_the_influence_radius(name):
    m = MAPS[name]
    f = ClearanceField.build(m)
    rng = np.random.default_rng(1)
    pts = rng.random((20000, 3)) * np.asarray(m.size_m)
    fast, exact = f.margin(pts), m.planning_margin(pts)
    near = exact < f.influence_m - f.clearance_m
    np.testing.assert_allclose(fast[near], exact[near], atol=1e-12)
    assert np.all(fast[~near] >= f.influence_m - f.clearance_m - 1e-12)


def paths_around_the_straight_line(seed: int, spread: float) -> tuple[PathCost, np.ndarray, np.random.Generator]:
    """paper-35's cost and 40 five-waypoint paths: the straight start-goal line plus N(0, spread) noise."""
    m = MAPS["paper-35"]
    cost = PathCost(m, m.start, m.goal, 5)
    rng = np.random.default_rng(seed)
    line = np.linspace(m.start, m.goal, 7)[1:-1].reshape(-1)
    return cost, cost.bounds.clip(line + rng.normal(0, spread, (40, 15))), rng


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), spread=st.floats(0.05, 3.0))
def test_any_feasible_path_costs_less_than_any_infeasible_one(seed, spread):
    cost, x, _ = paths_around_the_straight_line(seed, spread)
    c = cost(x)
    violated = cost.terms(x)["violated"]
    if violated.any() and (~violated).any():
        assert c[~violated].max() < c[violated].min()
    assert np.all(c[~violated] < cost.max_length_m) and np.all(c[violated] >= cost.max_length_m)


def test_cost_of_a_clear_path_is_close_to_its_length():
    m = MAPS["apartment"]
    start, goal = np.array([1.0, 5.5, 1.2]), np.array([3.5, 5.3, 1.2])  # between the sofa and the dining table
    wp = np.linspace(start, goal, 7)[1:-1]
    cost = PathCost(m, start, goal, 5)
    assert cost(wp.reshape(1, -1))[0] == pytest.approx(np.linalg.norm(goal - start), rel=1e-6)


def test_flying_over_a_no_overfly_sofa_is_a_cost_term():
    """0.4 m above the sofa (top 0.8 m) keeps the clearance from the sofa itself, but not from its
    no-overfly column: the same path costs its length on a copy of the map where the sofa may be flown over."""
    m = MAPS["apartment"]
    start, goal = np.array([1.0, 7.0, 1.2]), np.array([3.9, 7.0, 1.2])
    wp = np.linspace(start, goal, 7)[1:-1].reshape(1, -1)
    sofa = m.obstacle_names.index("sofa")
    assert sofa in m.no_overfly
    overflyable = dataclasses.replace(m, no_overfly=tuple(i for i in m.no_overfly if i != sofa))
    free = PathCost(overflyable, start, goal, 5)
    assert free(wp)[0] == pytest.approx(np.linalg.norm(goal - start), rel=1e-6)
    over = PathCost(m, start, goal, 5)
    assert not over.is_feasible_cost(float(over(wp)[0]))
    assert over.terms(wp)["violation"][0] > 0.0


def test_bounds_keep_waypoints_inside_the_inflated_room():
    m = MAPS["paper-35"]
    b = PathCost(m, m.start, m.goal, 5).bounds
    assert b.dim == 15
    assert np.all(b.lower.reshape(5, 3) == [0.35, 0.35, 0.2])
    assert np.allclose(b.upper.reshape(5, 3), [9.65, 9.65, 2.65])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), spread=st.floats(0.05, 3.0), slack=st.floats(-2.0, 2.0))
def test_bounded_cost_is_exact_up_to_the_limit_and_gives_up_only_above_it(seed, spread, slack):
    cost, x, rng = paths_around_the_straight_line(seed, spread)
    full = cost(x)
    limit = full + slack * rng.random(40)  # some limits above the cost, some below
    limit[::7] = full[::7]  # ties are "at most the limit": exact
    got = cost.bounded(x, limit)
    at_most = full <= limit
    np.testing.assert_array_equal(got[at_most], full[at_most])
    assert np.all((got[~at_most] == full[~at_most]) | np.isinf(got[~at_most]))
    np.testing.assert_array_equal(cost.abandoned(x, limit), np.isinf(got))


def test_bounded_cost_gives_up_on_paths_whose_chords_alone_are_too_long():
    m = MAPS["paper-35"]
    cost = PathCost(m, m.start, m.goal, 5)
    detour = np.tile([9.0, 0.5, 2.5, 0.5, 9.5, 0.5], 3)[:15].reshape(1, -1)
    assert cost.bounded(detour, [10.0])[0] == np.inf
    assert cost.bounded(detour, [np.inf])[0] == cost(detour)[0] > 10.0
