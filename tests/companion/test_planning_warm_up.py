"""The daemon warms the planner's compiled kernels at start-up; a warm-up never fails the daemon."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion import planning
from companion.config import PlannerSettings
from mission.roommap import load_map, parse_map
from mission.safety import NORMAL

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"


def test_warm_up_plans_dock_to_a_place_with_a_tiny_budget():
    took = planning.warm_up(load_map(ROOMS / "apartment.yaml"), PlannerSettings(), NORMAL)
    assert took is not None and took > 0.0


def test_warm_up_of_a_map_with_nowhere_to_go_does_nothing():
    lonely = parse_map({"name": "lonely", "room": {"size": [4.0, 4.0, 2.5]}, "places": {"dock": [1.0, 1.0, 1.0]}},
                       "lonely.yaml")
    assert planning.warm_up(lonely, PlannerSettings(), NORMAL) is None


def test_a_failing_warm_up_is_swallowed(monkeypatch: pytest.MonkeyPatch):
    def refuse(*_args: object, **_kwargs: object) -> None:
        raise planning.PlanningError("no feasible path")

    monkeypatch.setattr(planning, "plan_leg", refuse)
    assert planning.warm_up(load_map(ROOMS / "apartment.yaml"), PlannerSettings(), NORMAL) is None


def test_the_default_planner_is_given_the_configured_vehicle_model():
    from dataclasses import replace

    from mission.vehicle import default_vehicle

    model = default_vehicle()
    heavier = replace(model, airframe=replace(model.airframe, mass_kg=model.airframe.mass_kg * 1.5))
    apartment = load_map(ROOMS / "apartment.yaml")
    dock, armchair = apartment.dock, apartment.resolve("armchair")
    planned = planning.with_vehicle(planning.plan_leg, heavier)
    light = planning.plan_leg(apartment, dock, armchair, PlannerSettings(), NORMAL)
    heavy = planned(apartment, dock, armchair, PlannerSettings(), NORMAL)
    assert heavy.energy_j > light.energy_j * 1.2  # the same path with 1.5 times the mass


def test_another_planner_is_left_as_it_is():
    def mine(*_args: object, **_kwargs: object) -> None:
        return None

    from mission.vehicle import default_vehicle

    assert planning.with_vehicle(mine, default_vehicle()) is mine
