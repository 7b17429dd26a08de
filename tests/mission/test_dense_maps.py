"""Dense generated maps (bench/make_dense_maps.py): plan_path finds a verified path wherever a corridor
exists, within 3 % of the independent reference (bench/planner_reference.py)."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from mission.planner import PlannerConfig, plan_path
from mission.roommap import parse_map
from mission.verify import dense_spline_points, verify_path

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _load(name: str):  # type: ignore[no-untyped-def]
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


reference = _load("planner_reference")
dense = _load("make_dense_maps")


def test_reference_matches_the_closed_form_around_one_pillar() -> None:
    m = parse_map({"name": "one", "room": {"size": [10.0, 4.0, 3.0]}, "start": [1.0, 2.0, 1.0],
                   "goal": [9.0, 2.0, 1.0],
                   "obstacles": [{"shape": "cylinder", "center": [5.0, 2.0], "radius": 0.3, "height": 3.0}]})
    ref = reference.reference_path(m, m.start, m.goal)
    r, d = 0.3 + 0.35 + 0.003, 4.0
    exact = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    assert ref.length_m == pytest.approx(exact, abs=2e-4)
    assert ref.verified_margin_m >= 0.0
    assert verify_path(m, ref.points_m).ok


def test_reference_reports_no_path_when_a_wall_of_pillars_closes_the_room() -> None:
    pillars = [{"shape": "cylinder", "center": [5.0, y], "radius": 0.3, "height": 3.0} for y in (0.5, 1.5, 2.5, 3.5)]
    m = parse_map({"name": "closed", "room": {"size": [10.0, 4.0, 3.0]}, "start": [1.0, 2.0, 1.0],
                   "goal": [9.0, 2.0, 1.0], "obstacles": pillars})
    assert reference.reference_path(m, m.start, m.goal) is None


def test_reference_refuses_maps_it_cannot_solve_exactly() -> None:
    m = parse_map({"name": "low", "room": {"size": [10.0, 4.0, 3.0]}, "start": [1.0, 2.0, 1.0],
                   "goal": [9.0, 2.0, 1.0],
                   "obstacles": [{"shape": "cylinder", "center": [5.0, 2.0], "radius": 0.3, "height": 1.0}]})
    with pytest.raises(ValueError, match="full-height"):
        reference.reference_path(m, m.start, m.goal)


def test_generator_is_seeded_and_keeps_its_counts() -> None:
    assert dense.dense_map_data("forest70", 1) == dense.dense_map_data("forest70", 1)
    assert dense.dense_map_data("forest70", 1) != dense.dense_map_data("forest70", 2)
    assert len(dense.dense_map("forest50", 0).obstacles) == 50
    assert len(dense.dense_map("hall", 0).obstacles) == 60


CASES = [("hall", 0), ("hall", 1), ("forest50", 0), ("forest50", 1), ("forest70", 0), ("forest70", 1), ("weave", 0),
         ("weave", 1)]


@pytest.mark.parametrize("kind,seed", CASES)
def test_plan_is_verified_and_within_3_percent_of_the_reference(kind: str, seed: int) -> None:
    m = dense.dense_map(kind, seed)
    ref = reference.reference_path(m, m.start, m.goal)
    result = plan_path(m, m.start, m.goal, PlannerConfig(seed=seed), np.random.default_rng(seed))
    assert result.feasible, result.reason
    flown = verify_path(m, dense_spline_points(np.asarray(m.start), result.waypoints, np.asarray(m.goal)))
    assert flown.ok and flown.length_m == pytest.approx(result.length_m)
    assert result.length_m <= 1.03 * ref.length_m, (result.candidate, result.length_m, ref.length_m)
    payload = result.to_json_dict()
    assert payload["candidate"] in ("optimiser", "route-seed", "route-smoothed")
    assert payload["corridor"] >= 0 and payload["corridors_tried"] >= 1

