"""The length polish (mission.polish): shorter, still verified at 1 cm, never worse than what it was given."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission.broadphase import ClearanceField
from mission.cost import CostWeights
from mission.planner import PlannerConfig, plan_path
from mission.polish import PolishConfig, polish_path
from mission.roommap import parse_map
from mission.safety import NORMAL
from mission.verify import dense_spline_points, verify_path

ONE_PILLAR = parse_map({"name": "one", "room": {"size": [10.0, 4.0, 3.0]}, "start": [1.0, 2.0, 1.0],
                        "goal": [9.0, 2.0, 1.0],
                        "obstacles": [{"shape": "cylinder", "center": [5.0, 2.0], "radius": 0.3, "height": 3.0}]})
START, GOAL = np.array([1.0, 2.0, 1.0]), np.array([9.0, 2.0, 1.0])
# a wide detour north of the pillar: verified, but far from the shortest way around it
DETOUR = np.array([[2.5, 2.9, 1.0], [4.0, 3.3, 1.0], [5.0, 3.4, 1.0], [6.0, 3.3, 1.0], [7.5, 2.9, 1.0]])
SHORTEST_M = 2 * math.sqrt(4.0 ** 2 - 0.65 ** 2) + 0.65 * (math.pi - 2 * math.acos(0.65 / 4.0))


def _polish(waypoints: np.ndarray, config: PolishConfig | None = None):  # type: ignore[no-untyped-def]
    config = config or PolishConfig()
    check = verify_path(ONE_PILLAR, dense_spline_points(START, waypoints, GOAL), NORMAL)
    assert check.ok
    field_ = ClearanceField.build(ONE_PILLAR, NORMAL)
    return check, polish_path(ONE_PILLAR, START, GOAL, waypoints, NORMAL, field_, CostWeights(), check, config)


def test_a_wide_detour_is_pulled_in_to_near_the_shortest_way_around() -> None:
    before, polished = _polish(DETOUR)
    assert before.length_m > 1.04 * SHORTEST_M
    assert polished.rounds >= 1
    assert polished.check.ok and polished.check.min_margin_m >= PolishConfig().keep_margin_m
    assert polished.check.length_m < before.length_m
    assert polished.check.length_m <= 1.02 * SHORTEST_M
    again = verify_path(ONE_PILLAR, dense_spline_points(START, polished.waypoints_m, GOAL), NORMAL)
    assert again.ok and again.length_m == pytest.approx(polished.check.length_m)


def test_a_screen_that_lets_violations_through_cannot_make_an_unsafe_path() -> None:
    # the screen accepts moves to within 0 cm of the clearance, the final check wants 8 cm to spare: the
    # rounds that went too close are undone, down to the input if need be
    loose = PolishConfig(screen_margin_m=0.0, keep_margin_m=0.08)
    before, polished = _polish(DETOUR, loose)
    assert polished.check.ok and polished.check.min_margin_m >= loose.keep_margin_m
    assert polished.check.length_m <= before.length_m


def test_a_straight_path_comes_back_unchanged() -> None:
    room = parse_map({"name": "empty", "room": {"size": [10.0, 4.0, 3.0]}, "start": [1.0, 2.0, 1.0],
                      "goal": [9.0, 2.0, 1.0], "obstacles": []})
    wp = np.linspace(START, GOAL, 7)[1:-1]
    check = verify_path(room, dense_spline_points(START, wp, GOAL), NORMAL)
    polished = polish_path(room, START, GOAL, wp, NORMAL, ClearanceField.build(room, NORMAL), CostWeights(), check)
    assert polished.rounds == 0
    assert np.array_equal(polished.waypoints_m, wp)


def test_plan_path_flies_the_polished_path_and_says_so() -> None:
    config = PlannerConfig(seed=3, iterations=60, hs_iterations=20)
    on = plan_path(ONE_PILLAR, START, GOAL, config, np.random.default_rng(3))
    off = plan_path(ONE_PILLAR, START, GOAL, PlannerConfig(seed=3, iterations=60, hs_iterations=20, polish=False),
                    np.random.default_rng(3))
    assert on.feasible and off.feasible
    assert off.polish_rounds == 0 and off.unpolished_length_m == pytest.approx(off.length_m)
    assert on.unpolished_length_m == pytest.approx(off.length_m)
    assert on.length_m <= off.length_m
    assert on.to_json_dict()["polish_rounds"] == on.polish_rounds
    flown = verify_path(ONE_PILLAR, dense_spline_points(START, on.waypoints, GOAL), NORMAL)
    assert flown.ok and flown.length_m == pytest.approx(on.length_m, abs=1e-6)
