"""No-overfly furniture, slow zones and the night rule, on the shipped apartment and in pure tests."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.geometry import obstacle_sdf
from mission.planner import PlannerConfig, plan_path
from mission.reach import reach_table, unreachable_places
from mission.roommap import load_map, parse_map
from mission.safety import LOW_LIGHT, NORMAL, SafetyProfile
from mission.trajectory import time_path
from mission.verify import verify_path

ROOMS = Path(__file__).resolve().parents[2] / "config" / "rooms"
APARTMENT = load_map(ROOMS / "apartment.yaml")


def over_no_overfly_m(room_map, points, clearance_m):  # type: ignore[no-untyped-def]
    """How deep points (N, 3) reach into the no-overfly volumes: each piece's footprint grown by the clearance,
    from its base (less the clearance) up to the ceiling. Horizontal distance to a piece is the distance to it
    at a height inside its slab."""
    worst = -np.inf
    for i in room_map.no_overfly:
        o = room_map.obstacles[i]
        level = points.copy()
        level[:, 2] = 0.5 * (o.base_m + o.top_m)
        horizontal = obstacle_sdf(level, o)
        above_base = points[:, 2] >= o.base_m - clearance_m
        depth = np.where(above_base, clearance_m - horizontal, -np.inf)
        worst = max(worst, float(depth.max()))
    return worst


@pytest.mark.parametrize("place", ["armchair", "bedside", "fridge", "kitchen"])
def test_the_apartment_plans_dock_to_every_place_and_back_never_over_a_seat_or_the_bed(place):
    m = APARTMENT
    for start, goal in ((m.dock, m.places[place]), (m.places[place], m.dock)):
        r = plan_path(m, start, goal, PlannerConfig(iterations=150, seed=3))
        assert r.feasible, r.reason
        dense = np.asarray(r.trajectory.position_m)
        assert verify_path(m, dense).ok
        assert over_no_overfly_m(m, dense, NORMAL.clearance_m) <= 1e-9


def test_the_straight_line_over_the_sofa_is_refused_but_allowed_when_it_may_be_flown_over():
    """Dock to the armchair straight over the sofa: 0.4 m above its top keeps the 0.35 m clearance, so only
    the no-overfly rule refuses it."""
    m = APARTMENT
    start, goal = np.array([1.0, 7.0, 1.2]), np.array([3.9, 7.0, 1.2])
    line = np.linspace(start, goal, 400)
    assert not verify_path(m, line).ok
    assert "sofa" in verify_path(m, line).describe()
    overflyable = dataclasses.replace(m, no_overfly=())
    assert verify_path(overflyable, line).ok
    # what a plan may use excludes the column; what the companion watches in flight is contact only
    over = np.array([[2.5, 6.8, 1.2]])
    assert m.planning_margin(over)[0] < -0.35 and m.clearance_margin(over)[0] == pytest.approx(0.4 - 0.35)


def test_slow_zone_caps_the_timed_speed_pure():
    """Timing alone: a 6 m straight line at 1 m/s with a 0.3 m/s cap between x = 2 and 3 m."""
    pts = np.linspace([0.0, 0.0, 1.0], [6.0, 0.0, 1.0], 601)

    def cap(p):  # type: ignore[no-untyped-def]
        return np.where((p[:, 0] >= 2.0) & (p[:, 0] <= 3.0), 0.3, np.inf)

    fast = time_path(pts, 1.0, 1.0, 25.0)
    slow = time_path(pts, 1.0, 1.0, 25.0, speed_limit=cap)
    inside = (slow.position_m[:, 0] >= 2.0) & (slow.position_m[:, 0] <= 3.0)
    assert inside.sum() > 90
    assert slow.speed_m_s[inside].max() <= 0.3 + 1e-12
    assert fast.speed_m_s[inside].max() == pytest.approx(1.0)
    # it brakes before the zone (a_max 1 m/s^2: from 1 to 0.3 m/s takes 0.455 m) and only then
    assert slow.speed_m_s[(slow.position_m[:, 0] < 1.5)].max() == pytest.approx(1.0)
    assert slow.duration_s > fast.duration_s + 1.0 / 0.3 - 1.0 - 0.01
    assert slow.speed_cap_at(slow.time_s[np.flatnonzero(inside)[10]]) == 0.3
    assert np.isinf(fast.speed_cap_at(1.0))


def test_a_cap_lead_reaches_the_zone_speed_that_far_before_the_zone_and_no_earlier():
    """The flight controller trails a commanded deceleration: with cap_lead_m 0.3 the line is at 0.3 m/s from
    x = 1.7 m on (0.3 m before the zone), braking only before that, and back to speed once past x = 3 m."""
    pts = np.linspace([0.0, 0.0, 1.0], [6.0, 0.0, 1.0], 601)

    def cap(p):  # type: ignore[no-untyped-def]
        return np.where((p[:, 0] >= 2.0) & (p[:, 0] <= 3.0), 0.3, np.inf)

    led = time_path(pts, 1.0, 1.0, 25.0, speed_limit=cap, cap_lead_m=0.3)
    x, v = led.position_m[:, 0], led.speed_m_s
    assert v[(x >= 1.7) & (x <= 3.0)].max() <= 0.3 + 1e-12
    assert v[(x > 1.6) & (x < 1.68)].max() > 0.3  # still braking just before the lead
    assert v[x < 1.2].max() == pytest.approx(1.0)
    assert v[(x > 3.0) & (x < 3.05)].min() == pytest.approx(0.3, abs=0.05)  # no lead at the exit
    assert np.isinf(led.speed_cap_m_s[x < 1.69]).all() and (led.speed_cap_m_s[(x >= 1.71) & (x <= 3.0)] == 0.3).all()


def test_the_bed_zone_slows_the_approach_to_the_bedside():
    m = APARTMENT
    r = plan_path(m, m.dock, m.places["bedside"], PlannerConfig(iterations=150, seed=3))
    assert r.feasible
    traj = r.trajectory
    [zone] = [z for z in m.slow_zones if z.label == "by the bed"]
    inside = zone.contains(traj.position_m)
    assert inside.sum() > 20  # the last 0.3 m at least
    assert traj.speed_m_s[inside].max() <= zone.speed_m_s + 1e-9
    assert traj.speed_m_s[~inside].max() > 0.9  # elsewhere (past the sofa's 0.5 m/s zone) at the normal speed


def test_speed_for_clearance_falls_from_the_full_to_the_tight_clearance():
    p = LOW_LIGHT  # clearance 0.25 + 0.25 = 0.50 m at 0.5 m/s; tight 0.25 + 0.10 = 0.35 m at 0.2 m/s
    assert (p.clearance_m, p.tight_clearance_m) == pytest.approx((0.5, 0.35))
    v = p.speed_for_clearance([0.2, 0.3499, 0.35, 0.40, 0.425, 0.5, 0.9])
    assert v == pytest.approx([0.0, 0.0, 0.2, 0.3, 0.35, 0.5, 0.5])
    assert NORMAL.speed_for_clearance([0.3, 0.35, 1.0]) == pytest.approx([0.0, 1.0, 1.0])
    assert not NORMAL.trades_margin and LOW_LIGHT.trades_margin
    assert LOW_LIGHT.tight() == SafetyProfile(name="low-light", buffer_m=0.10, v_max_m_s=0.5, a_max_m_s2=0.6)


def _apartment_with_doors(width_m: float):  # type: ignore[no-untyped-def]
    data = yaml.safe_load((ROOMS / "apartment.yaml").read_text())
    data = copy.deepcopy(data)
    for wall in data["walls"]:
        for door in wall["doors"]:
            door["width"] = width_m
    return parse_map(data, f"apartment-{width_m}.yaml", LOW_LIGHT)


def test_night_reaches_the_bedside_behind_a_0_8_m_door_by_slowing_down_there():
    m = _apartment_with_doors(0.8)
    r = plan_path(m, m.dock, m.places["bedside"], PlannerConfig(profile=LOW_LIGHT, iterations=150, seed=3))
    assert r.feasible and r.margin_traded, r.reason
    assert r.profile is LOW_LIGHT
    traj = r.trajectory
    d = m.surface_distance(traj.position_m)
    assert d.min() >= 0.35 - 1e-9 and d.min() < 0.40  # through the door, 5 cm or less from the jambs' margin
    # the rule, point by point: 0.2 m/s at 0.35 m, 0.5 m/s from 0.50 m, linear between
    allowed = np.minimum(0.5, 0.2 + 0.3 * np.clip((d - 0.35) / 0.15, 0.0, 1.0))
    assert np.all(traj.speed_m_s <= allowed + 1e-9)
    in_door = np.abs(traj.position_m[:, 0] - 6.0) < 0.06
    assert in_door.any() and traj.speed_m_s[in_door].max() <= 0.3 + 1e-9
    # the margins the companion watches in flight count from the 0.35 m it may come close to, slowly
    assert m.clearance_margin(traj.position_m, LOW_LIGHT).min() >= -1e-9
    # without the trade there is no way through: the full 0.5 m clearance needs a 1.0 m door
    strict = dataclasses.replace(LOW_LIGHT, tight_buffer_m=None)
    blocked = plan_path(m, m.dock, m.places["bedside"], PlannerConfig(profile=strict, iterations=30, seed=3))
    assert not blocked.feasible


def test_night_keeps_its_full_margin_where_the_doors_are_wide_enough():
    m = _apartment_with_doors(1.2)
    r = plan_path(m, m.dock, m.places["bedside"], PlannerConfig(profile=LOW_LIGHT, iterations=150, seed=3))
    assert r.feasible and not r.margin_traded
    assert r.min_margin_m >= 0.0 and float(np.max(r.trajectory.speed_m_s)) <= 0.5 + 1e-9


@pytest.mark.parametrize("door_m", [0.9, 0.8])
def test_night_reaches_every_place_of_the_apartment_from_the_dock(door_m):
    """What `mission map check --profile low-light` and `mission map reach --profile low-light` report: no
    place unreachable, and every leg from the dock planned, slower where the doors are tight (0.9 m, the
    shipped apartment, and 0.8 m doors both need less than the full 1.0 m)."""
    m = _apartment_with_doors(door_m)
    assert unreachable_places(m, LOW_LIGHT) == []
    legs = reach_table(m, LOW_LIGHT, iterations=150, seed=3)
    assert [leg.place for leg in legs] == ["armchair", "bedside", "fridge", "kitchen"]
    assert [(leg.place, leg.feasible, leg.reason) for leg in legs] == [(leg.place, True, "") for leg in legs]
    # the armchair is in the living room with the dock; every other place is behind a tight door
    assert [(leg.place, leg.margin_traded) for leg in legs] == [("armchair", False), ("bedside", True),
                                                                 ("fridge", True), ("kitchen", True)]


BEDROOM_DOOR_Y_M = 2.0  # in the living-room wall, x = 6 m
KITCHEN_DOOR_X_M = 9.0  # in the kitchen wall, y = 5 m


@pytest.mark.parametrize(("place", "doors"), [("bedside", ["bedroom"]), ("fridge", ["bedroom", "kitchen"]),
                                               ("kitchen", ["bedroom", "kitchen"])])
def test_night_plans_a_verified_slow_path_to_each_place_behind_0_8_m_doors(place, doors):
    m = _apartment_with_doors(0.8)
    r = plan_path(m, m.dock, m.places[place], PlannerConfig(profile=LOW_LIGHT, iterations=150, seed=3))
    assert r.feasible and r.margin_traded, r.reason
    traj = r.trajectory
    pos = np.asarray(traj.position_m)
    assert np.linalg.norm(pos[-1] - np.asarray(m.places[place])) < 1e-6
    # geometry: every point keeps the tight clearance (0.35 m) from everything, no-overfly columns included
    check = verify_path(m, pos, LOW_LIGHT.tight())
    assert check.ok, check.describe()
    d = m.surface_distance(pos)
    assert d.min() >= LOW_LIGHT.tight_clearance_m - 1e-9
    # speed: never faster than the clearance allows (0.2 m/s at 0.35 m, rising to 0.5 m/s at 0.50 m) ...
    assert np.all(traj.speed_m_s <= LOW_LIGHT.speed_for_clearance(d) + 1e-9)
    # ... where it is tight: closer than the full clearance for a stretch, 0.4 m or less from the jambs
    assert (d < LOW_LIGHT.clearance_m).sum() > 10 and d.min() <= 0.4
    # through each door on the way, 0.4 m from either jamb at best: 0.3 m/s at most
    in_door = {"bedroom": (np.abs(pos[:, 0] - 6.0) < 0.06) & (np.abs(pos[:, 1] - BEDROOM_DOOR_Y_M) < 0.4),
               "kitchen": (np.abs(pos[:, 1] - 5.0) < 0.06) & (np.abs(pos[:, 0] - KITCHEN_DOOR_X_M) < 0.4)}
    door_speed = float(LOW_LIGHT.speed_for_clearance(0.4))
    assert door_speed == pytest.approx(0.3)
    for door in doors:
        assert in_door[door].any(), door
        assert traj.speed_m_s[in_door[door]].max() <= door_speed + 1e-9, door
    assert over_no_overfly_m(m, pos, LOW_LIGHT.tight_clearance_m) <= 1e-9
