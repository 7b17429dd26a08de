"""Table-driven tests of every reaction rule."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from companion.failsafe import Action
from companion.perception import (
    ACTIONS,
    ObstacleKind,
    Reaction,
    ReactionState,
    SenseReason,
    SensingConfig,
    Situation,
    Track,
    as_map_update,
    decide,
)
from mission.roommap import parse_map
from mission.safety import NORMAL
from tests.companion.perception_helpers import OPEN, placed_scan

CFG = SensingConfig()
T = 100.0
X0 = (1.0, 3.0, 1.0)
EAST = np.array([[1.0, 3.0, 1.0], [9.0, 3.0, 1.0]])  # the path ahead: along +x
WEST = np.array([[1.0, 3.0, 1.0], [0.5, 3.0, 1.0]])


def track(x, y, vx=0.0, vy=0.0, kind=ObstacleKind.PERSON_SIZED, r=0.25, hits=10, static_for=0.5, tid=1):
    return Track(tid, (x, y), (vx, vy), r, 2 * r, T - 5.0, T, T, hits, seen_moving=kind is ObstacleKind.PERSON,
                 kind=kind, static_since_s=T - static_for)


def situation(tracks=(), path=EAST, scan_age=0.0, last=0.0, position=X0, velocity=(0.0, 0.0, 0.0), now=T, **kw):
    scan = placed_scan(position, 0.0, now - scan_age) if scan_age is not None else None
    return Situation(now, position, velocity, path, 1.0, tuple(tracks), scan,
                     None if last is None else now - last, **kw)


ROOM = parse_map(OPEN)

CASES = [
    # (name, situation, state, action, reason, detail fragment)
    ("clear", situation(), ReactionState(), Reaction.GO, SenseReason.CLEAR, "clear"),
    ("never a scan", situation(last=None), ReactionState(), Reaction.FAILSAFE, SenseReason.SENSOR_TIMEOUT,
     "never received"),
    ("sensor silent", situation(last=2.5), ReactionState(), Reaction.FAILSAFE, SenseReason.SENSOR_TIMEOUT,
     "none for 2.5 s"),
    ("on the ground: no failsafe", situation(last=None, in_flight=False), ReactionState(), Reaction.GO,
     SenseReason.CLEAR, "clear"),
    ("someone 2 m ahead: slow", situation([track(3.0, 3.0)]), ReactionState(), Reaction.SLOW,
     SenseReason.PERSON_AHEAD, "someone 0.9 m ahead"),
    ("someone 1 m ahead: hold", situation([track(2.0, 3.0)]), ReactionState(), Reaction.HOLD,
     SenseReason.PERSON_AHEAD, "waiting: someone"),
    ("person stopped 1 m ahead: hold", situation([track(2.0, 3.0, kind=ObstacleKind.PERSON)]), ReactionState(),
     Reaction.HOLD, SenseReason.PERSON_AHEAD, "waiting: person"),
    ("person beside the path", situation([track(3.0, 4.2)]), ReactionState(), Reaction.GO, SenseReason.CLEAR,
     "clear"),
    ("object 1.5 m ahead: slow", situation([track(2.5, 3.0, kind=ObstacleKind.OBJECT, r=0.5)]),
     ReactionState(), Reaction.SLOW, SenseReason.OBSTACLE_AHEAD, "slowing to 0.7 m/s: obstacle"),
    ("person walking across 2 m ahead", situation([track(3.0, 1.0, vy=1.2, kind=ObstacleKind.PERSON)]),
     ReactionState(), Reaction.SLOW, SenseReason.PERSON_AHEAD, ": person 0.9 m ahead"),
    ("person walking away from the path", situation([track(4.0, 1.0, vy=-1.2, kind=ObstacleKind.PERSON)]),
     ReactionState(), Reaction.GO, SenseReason.CLEAR, "clear"),
    ("person walking up to the drone", situation([track(2.35, 3.0, vx=-1.0, kind=ObstacleKind.PERSON)], path=None),
     ReactionState(), Reaction.RETREAT, SenseReason.PERSON_APPROACHING, "backing away: person 1.1 m away"),
    ("never-moved track whose jitter points at the drone: no retreat",
     situation([track(2.35, 3.0, vx=-0.4)], path=None), ReactionState(), Reaction.GO, SenseReason.CLEAR, "clear"),
    ("someone not yet seen moving who came 0.5 m nearer: back away",
     situation([replace(track(2.0, 3.0, vx=-0.6), origin_xy_m=(2.5, 3.0))], path=None), ReactionState(),
     Reaction.RETREAT, SenseReason.PERSON_APPROACHING, "backing away: person"),
    ("hovering, nobody near", situation(path=None), ReactionState(), Reaction.GO, SenseReason.CLEAR, "clear"),
    ("held, clear but not long enough", situation(), ReactionState(holding=True, blocked_since_s=T - 3),
     Reaction.HOLD, SenseReason.CLEAR, "waiting: clear for 0.0 s of 1.0 s"),
    ("held, clear long enough: go on", situation(),
     ReactionState(holding=True, clear_since_s=T - 1.5, blocked_since_s=T - 3), Reaction.GO, SenseReason.CLEAR,
     "clear"),
    ("held, the way opens a little: still waiting", situation([track(3.3, 3.0)]),
     ReactionState(holding=True, clear_since_s=T - 5, blocked_since_s=T - 6), Reaction.HOLD,
     SenseReason.PERSON_AHEAD, "waiting: someone 1."),
    ("blocked too long: dock", situation([track(2.0, 3.0)]), ReactionState(holding=True, blocked_since_s=T - 31),
     Reaction.RETURN_TO_DOCK, SenseReason.BLOCKED, "blocked for 31 s: returning to the dock"),
    ("blocked, no way back: land", situation([track(2.0, 3.0)], return_feasible=False),
     ReactionState(holding=True, blocked_since_s=T - 31), Reaction.LAND, SenseReason.BLOCKED, "landing at"),
    ("static object confirmed on the path: replan",
     situation([track(3.0, 3.0, kind=ObstacleKind.OBJECT, r=0.5, static_for=3.0)]), ReactionState(),
     Reaction.REPLAN, SenseReason.STATIC_OBSTACLE, "replanning: unmapped obstacle 1.2 m ahead (1.0 m wide)"),
    ("static object already replanned around: governed",
     situation([track(2.5, 3.0, kind=ObstacleKind.OBJECT, r=0.5, static_for=3.0)]),
     ReactionState(replanned_ids=frozenset({1})),
     Reaction.SLOW, SenseReason.OBSTACLE_AHEAD, "obstacle 0."),
    ("new object on the path: not yet replanned", situation([track(2.5, 3.0, kind=ObstacleKind.OBJECT, r=0.5,
                                                                   static_for=0.5)]), ReactionState(),
     Reaction.SLOW, SenseReason.OBSTACLE_AHEAD, "obstacle"),
    ("flying backwards out of view: creep", situation(path=WEST), ReactionState(), Reaction.CREEP,
     SenseReason.NO_DATA_AHEAD, "creeping at 0.2 m/s"),
    ("stale scan: creep", situation(scan_age=0.8), ReactionState(), Reaction.CREEP, SenseReason.NO_DATA_AHEAD,
     "creeping"),
]


@pytest.mark.parametrize("name, sit, state, action, reason, detail", CASES, ids=[c[0] for c in CASES])
def test_rules(name, sit, state, action, reason, detail):
    decision, _ = decide(state, sit, CFG, NORMAL, ROOM)
    assert (decision.action, decision.reason) == (action, reason), decision.detail
    assert detail in decision.detail


def test_governed_speed_value_for_a_person_ahead():
    decision, _ = decide(ReactionState(), situation([track(3.0, 3.0)]), CFG, NORMAL, ROOM)
    # free distance 2.0 - 0.3 (person radius at least) - 0.35 - 0.5 = 0.85 m: v = sqrt(0.4^2 + 2 (d - 0.2)) - 0.4
    assert decision.free_distance_m == pytest.approx(0.85, abs=0.051)
    assert decision.speed_m_s == pytest.approx(math.sqrt(0.16 + 2 * (decision.free_distance_m - 0.2)) - 0.4)
    assert decision.nearest_person_m == pytest.approx(1.7)


def test_hold_then_resume_with_hysteresis():
    person = track(2.0, 3.0)
    d1, s1 = decide(ReactionState(), situation([person]), CFG, NORMAL, ROOM)
    assert d1.action is Reaction.HOLD and s1.holding and s1.blocked_since_s == T
    d2, s2 = decide(s1, situation([]), CFG, NORMAL, ROOM)  # gone: clear since now
    assert d2.action is Reaction.HOLD and s2.clear_since_s == T
    d3, s3 = decide(s2, situation([], now=T + 1.01), CFG, NORMAL, ROOM)
    assert d3.action is Reaction.GO and not s3.holding and s3.blocked_since_s is None


def test_retreat_setpoint_is_away_from_the_person_and_free():
    person = track(2.2, 3.0, vx=-1.0, kind=ObstacleKind.PERSON)
    decision, state = decide(ReactionState(), situation([person], path=None), CFG, NORMAL, ROOM)
    target = np.asarray(decision.setpoint_m)
    step = target[:2] - np.asarray(X0[:2])
    assert np.linalg.norm(step) == pytest.approx(CFG.retreat_distance_m)
    assert step @ (np.array([2.2, 3.0]) - np.asarray(X0[:2])) <= 0.0  # never toward the person
    assert ROOM.clearance_margin(target) >= 0.0
    assert state.blocked_since_s == T


def test_walking_person_retreat_goes_off_their_line():
    person = track(3.0, 3.0, vx=-1.2, kind=ObstacleKind.PERSON)  # walking straight at the drone along y = 3
    decision, _ = decide(ReactionState(), situation([person], path=None), CFG, NORMAL, ROOM)
    assert decision.action is Reaction.RETREAT
    assert abs(decision.setpoint_m[1] - 3.0) >= 0.5  # sideways, off the line y = 3


def test_a_walker_coming_straight_at_the_drone_is_sidestepped_to_one_side_only():
    """Measured in SITL (apartment-crossing-fast, 1.4 m/s): someone walked straight at the drone along a line it
    straddled. Their tracked position jittered 0.1 m either side of the line, so each tick took the other side
    for "off their line": ten retreats in 1.3 s alternated east and west, the vehicle stood still at
    0.1-0.3 m/s and they walked into it. Once a side is taken, the retreats keep to it."""
    state, sides = ReactionState(), []
    rng = np.random.default_rng(7)
    for k in range(12):  # 12 ticks of 0.1 s: the walker 2.2 m -> 0.7 m south of the drone at (1.0, 3.0)
        now = T + 0.1 * k
        jitter = float(rng.choice([-0.08, 0.08]))
        person = replace(track(1.0 + jitter, 0.8 + 0.125 * k, vy=1.25, kind=ObstacleKind.PERSON),
                         last_seen_s=now, updated_s=now)
        decision, state = decide(state, situation([person], path=None, now=now, last=0.0), CFG, NORMAL, ROOM)
        assert decision.action is Reaction.RETREAT, decision
        sides.append(np.sign(decision.setpoint_m[0] - 1.0))
    assert len(set(sides)) == 1, sides
    assert abs(decision.setpoint_m[0] - 1.0) >= 0.5  # and off their line x = 1


def test_someone_walking_in_the_way_is_crawled_past_and_watched():
    """A walker whose swept keep-out crosses the path ahead, off the nose: a crawl (0.15 m/s) with the nose on
    them, where the governor alone would fly on at 0.3-0.9 m/s with the nose on the path and lose them (bench
    /crossings.py: one came from 67 degrees off the nose, unseen, and was seen again 0.17 m away). Someone
    standing on the path: only the last of the approach (the governor at 0.5 m/s or less)."""
    from companion.perception.watching import WATCH_CRAWL_M_S

    walker = track(3.4, 4.4, vx=-0.3, vy=-1.1, kind=ObstacleKind.PERSON)  # 2.4 m ahead and 1.4 m to the left
    crawl, _ = decide(ReactionState(), situation([walker]), CFG, NORMAL, ROOM)
    assert (crawl.action, crawl.reason) == (Reaction.SLOW, SenseReason.PERSON_AHEAD), crawl
    assert crawl.speed_m_s == pytest.approx(WATCH_CRAWL_M_S)
    assert crawl.look_at_xy_m is not None
    # the nose turns toward them at once, as far as keeps the way ahead inside the 87 deg camera's view
    assert crawl.look_off_travel_max_rad == pytest.approx(math.radians(87.0 / 2 - 10.0), abs=1e-6)
    governed, _ = decide(ReactionState(), situation([walker]), replace(CFG, watch_range_m=0.0), NORMAL, ROOM)
    assert governed.action in (Reaction.SLOW, Reaction.GO) and governed.speed_m_s > 0.3  # what it did before
    assert governed.look_at_xy_m is None
    beside = track(3.4, 4.4)  # standing there: their keep-out is clear of the path
    stood, _ = decide(ReactionState(), situation([beside]), CFG, NORMAL, ROOM)
    assert stood.speed_m_s > 0.3 and stood.look_at_xy_m is None
    # someone standing on the path: the governor's approach, then the last of it at a crawl, watching them
    far, _ = decide(ReactionState(), situation([track(3.0, 3.0)]), CFG, NORMAL, ROOM)
    assert far.speed_m_s > 0.5 and far.look_at_xy_m is None
    near, _ = decide(ReactionState(), situation([track(2.6, 3.0)]), CFG, NORMAL, ROOM)
    assert near.action is Reaction.SLOW and near.speed_m_s == pytest.approx(WATCH_CRAWL_M_S)
    assert near.look_at_xy_m == pytest.approx((2.6, 3.0))


def test_cornered():
    corner = (0.4, 0.4, 1.0)
    person = track(1.2, 1.2, vx=-0.8, vy=-0.8, kind=ObstacleKind.PERSON)
    decision, _ = decide(ReactionState(), situation([person], path=None, position=corner), CFG, NORMAL, ROOM)
    assert (decision.action, decision.reason) == (Reaction.HOLD, SenseReason.CORNERED)


def test_replan_primitives_in_map_update_form():
    obj = track(3.0, 3.0, kind=ObstacleKind.OBJECT, r=0.5, static_for=3.0)
    chair = track(6.0, 4.0, kind=ObstacleKind.PERSON_SIZED, r=0.25, static_for=3.0, tid=2)
    decision, state = decide(ReactionState(), situation([obj, chair]), CFG, NORMAL, ROOM)
    assert decision.action is Reaction.REPLAN and state.replanned_ids == {1, 2}
    update = as_map_update(decision.obstacles)
    assert update[0] == {"shape": "cylinder", "center": [3.0, 3.0], "radius": 0.6, "height": 2.5, "base": 0.0}
    assert update[1]["radius"] == pytest.approx(0.3 + 0.1 + 0.5)  # person-sized: at least 0.3, + person clearance
    new_map = parse_map({**OPEN, "obstacles": update})  # the map accepts them as they are
    assert new_map.clearance_margin(np.array([3.0, 3.0, 1.0])) < 0.0


def test_land_spot_is_free_and_near():
    decision, _ = decide(ReactionState(holding=True, blocked_since_s=T - 40), situation([track(2.0, 3.0)]),
                         replace(CFG, blocked_action="land"), NORMAL, ROOM)
    assert decision.action is Reaction.LAND
    spot = np.asarray(decision.setpoint_m)
    assert spot[2] == 0.0 and np.hypot(*(spot[:2] - np.asarray(X0[:2]))) <= 3.0
    assert ROOM.clearance_margin(np.array([spot[0], spot[1], 1.0])) >= 0.0
    assert np.hypot(spot[0] - 2.0, spot[1] - 3.0) >= 0.25 + 0.35 + 0.5


def test_sensor_timeout_action_is_land():
    assert ACTIONS[SenseReason.SENSOR_TIMEOUT] is Action.LAND


def test_backing_away_from_a_walking_person_never_ends_over_the_dining_table():
    """Measured in the crossing scenario: straight off the person's line lies over the dining table (a
    no-overfly piece, 0.5 m below); the retreat turns to a point a plan may start from."""
    from companion.perception.escape import retreat_setpoint
    from tests.helpers.sitl import REPO_ROOT

    apartment = parse_map(__import__("yaml").safe_load((REPO_ROOT / "config/rooms/apartment.yaml").read_text()))
    here = (3.69, 4.27, 1.25)
    target = retreat_setpoint(apartment, here, (3.9, 5.3), (0.0, -1.0), NORMAL, 1.0)
    assert target is not None
    assert apartment.planning_margin(np.array([target]), NORMAL)[0] >= 0.0
    assert np.dot(np.subtract(target[:2], here[:2]), np.subtract((3.9, 5.3), here[:2])) <= 0.0  # not toward them


def test_backing_away_while_still_moving_keeps_the_overshoot_clear_of_the_door_jamb():
    """Measured in the crossing scenario (ArduPilot): backing away at 0.77 m/s south, 0.4 m from the bedroom
    door, to a point through the door. From a standstill that move is clear; the moving vehicle carried on
    0.3 m, flew parallel to the move and touched the jamb. Moving, the retreat must pick a move whose braking
    and shifted line keep the clearances."""
    from companion.perception.escape import braking_point, retreat_setpoint
    from tests.helpers.sitl import REPO_ROOT

    apartment = parse_map(__import__("yaml").safe_load((REPO_ROOT / "config/rooms/apartment.yaml").read_text()))
    here, velocity = (5.3985, 1.7919, 1.0), (0.14, -0.76, 0.0)
    person, walking = (3.9, 2.0), (0.0, -0.9)
    at_rest = retreat_setpoint(apartment, here, person, walking, NORMAL, 1.0)
    assert at_rest == pytest.approx((5.83, 2.04, 1.0), abs=0.01)
    moving = retreat_setpoint(apartment, here, person, walking, NORMAL, 1.0, velocity_m_s=velocity)
    assert moving is not None and moving != at_rest
    stop = braking_point(np.asarray(here), velocity, 1.0)

    def shifted_line(end):  # noqa: ANN001, ANN202
        return np.linspace(stop, np.asarray(end) + (stop - np.asarray(here)), 200)

    assert np.min(apartment.clearance_margin(shifted_line(moving), NORMAL)) >= 0.0
    assert np.min(apartment.clearance_margin(shifted_line(at_rest), NORMAL)) < 0.0  # the jamb


def test_backing_away_from_a_walker_goes_off_their_line_not_ahead_of_them():
    """Measured in the crossing scenario (ArduPilot): hovering at (4.8, 3.0) by the living-room wall, someone
    walking south along x = 3.9 m. A full metre east is blocked by the wall; the first free candidate was a
    metre south-east, ahead of the walker, and four such retreats ended in the corner 0.27 m from them. Three
    quarters of a metre straight east is free and as far from their path as anything."""
    from companion.perception.escape import retreat_setpoint
    from tests.helpers.sitl import REPO_ROOT

    apartment = parse_map(__import__("yaml").safe_load((REPO_ROOT / "config/rooms/apartment.yaml").read_text()))
    target = retreat_setpoint(apartment, (4.8, 2.99, 1.0), (3.9, 5.2), (0.0, -1.0), NORMAL, 1.0)
    assert target is not None
    assert target[1] == pytest.approx(2.99, abs=0.05)  # not south, ahead of them
    assert target[0] - 3.9 >= 1.5  # off their line


def test_the_confirmation_wait_counts_as_reaction_delay():
    """An obstacle counts only after confirm_scans scans in a row: at 10 Hz that is 0.2 s in which the
    vehicle flies on, so the governor must allow less speed for the same free distance."""
    sit = situation([track(3.0, 3.0)])
    prompt, _ = decide(ReactionState(), sit, CFG, NORMAL, ROOM)
    waiting, _ = decide(ReactionState(), replace(sit, confirm_delay_s=0.2), CFG, NORMAL, ROOM)
    assert prompt.action is Reaction.SLOW and waiting.action in (Reaction.SLOW, Reaction.HOLD)
    assert waiting.speed_m_s < prompt.speed_m_s - 0.05


def test_holding_or_backing_away_for_someone_turns_the_nose_to_them():
    """A forward camera keeps the person it waits for in view (bench/crossings.py: a person standing 100 deg
    off the nose, unseen, walked into the held vehicle); travelling, the nose stays on the path."""
    standing = track(2.0, 3.6)  # on the path's keep-out, off the nose (east) by 61 deg
    held, _ = decide(ReactionState(), situation([standing]), CFG, NORMAL, ROOM)
    assert held.action is Reaction.HOLD
    assert held.look_at_xy_m == pytest.approx((2.0, 3.6))
    walker = track(2.2, 3.0, vx=-1.0, kind=ObstacleKind.PERSON)
    backing, _ = decide(ReactionState(), situation([walker], path=None), CFG, NORMAL, ROOM)
    assert backing.action is Reaction.RETREAT
    assert backing.look_at_xy_m == pytest.approx(walker.predicted_xy(T, CFG.coast_s))
    slowed, _ = decide(ReactionState(), situation([track(3.0, 3.0)]), CFG, NORMAL, ROOM)
    assert slowed.action is Reaction.SLOW and slowed.look_at_xy_m is None
    # the crawl up to a hold watches them (it stopped 60 deg from someone who then walked at it unseen)
    crawl = next(d for d in (decide(ReactionState(), situation([track(x, 3.6)]), CFG, NORMAL, ROOM)[0]
                             for x in np.arange(3.0, 1.9, -0.02)) if d.action is Reaction.SLOW and d.speed_m_s <= 0.15)
    assert crawl.reason is SenseReason.PERSON_AHEAD and crawl.look_at_xy_m is not None
    far, _ = decide(ReactionState(), situation([track(2.0, 3.6)], path=None), CFG, NORMAL, ROOM)
    assert far.action is Reaction.GO and far.look_at_xy_m is None  # hovering: the place's own heading
    off, _ = decide(ReactionState(), situation([standing]), replace(CFG, watch_range_m=0.0), NORMAL, ROOM)
    assert off.action is Reaction.HOLD and off.look_at_xy_m is None
    beyond, _ = decide(ReactionState(), situation([standing]), replace(CFG, watch_range_m=0.3), NORMAL, ROOM)
    assert beyond.look_at_xy_m is None  # 0.86 m from its surface: farther than 0.3 m


def test_the_nose_may_leave_the_way_ahead_by_half_the_field_of_view_less_a_margin():
    from companion.perception.watching import LOOK_TRAVEL_MARGIN_RAD, look_off_travel_max_rad
    from tests.companion.perception_raymodel import LIDAR_360

    camera = placed_scan(X0, 0.3, T)
    assert camera.half_fov_rad == pytest.approx(math.radians(87.0 / 2), abs=1e-6)
    assert look_off_travel_max_rad(camera) == pytest.approx(math.radians(87.0 / 2) - LOOK_TRAVEL_MARGIN_RAD)
    lidar = placed_scan(X0, 2.0, T, sensor=LIDAR_360)
    assert lidar.half_fov_rad == pytest.approx(math.pi)
    assert look_off_travel_max_rad(lidar) == pytest.approx(math.pi)  # it sees all around: any turn
    assert look_off_travel_max_rad(None) == 0.0  # no scan yet: the nose stays on the way


def test_someone_standing_beside_the_way_out_of_the_cameras_view_is_passed_slowly_and_watched():
    """Rule 6b. Measured (bench/crossings.py, crossing 47 of seed 2): the vehicle flew on at 1 m/s past someone
    standing 1.1-1.5 m away, 58 deg off the way ahead and out of the 87 deg camera's view, who then walked into
    it. Now it passes at 0.5 m/s with the nose turned toward them, so it sees them set off; a 360 deg lidar
    sees them anyway, someone in view or behind the vehicle or farther away changes nothing."""
    from companion.perception.watching import PASS_BESIDE_M_S, WATCH_CRAWL_M_S
    from tests.companion.perception_raymodel import LIDAR_360

    here, way = (4.0, 3.0, 1.0), np.array([[4.0, 3.0, 1.0], [9.0, 3.0, 1.0]])

    def standing(off_deg, gap_m):  # a standing person-like track gap_m from the vehicle (surface), off_deg off +x
        r = gap_m + CFG.person_radius_m
        return track(here[0] + r * math.cos(math.radians(off_deg)), here[1] + r * math.sin(math.radians(off_deg)))

    def decision(person, scan=None):
        sit = situation([person], path=way, position=here)
        if scan is not None:
            sit = replace(sit, scan=scan)
        return decide(ReactionState(), sit, CFG, NORMAL, ROOM)[0]

    beside = standing(60.0, 1.5)
    passing = decision(beside)
    assert (passing.action, passing.reason) == (Reaction.SLOW, SenseReason.PERSON_AHEAD), passing
    assert passing.speed_m_s == pytest.approx(PASS_BESIDE_M_S)
    assert "watching them" in passing.detail and "beside the way" in passing.detail
    assert passing.look_at_xy_m == pytest.approx(beside.position_xy_m)
    assert passing.look_off_travel_max_rad == pytest.approx(math.radians(87.0 / 2 - 10.0), abs=1e-6)
    assert decision(standing(-60.0, 1.5)).speed_m_s == pytest.approx(PASS_BESIDE_M_S)  # the other side too
    # 95 deg off the way ahead the nose, turned 33.5 deg, does not bring them into the camera's 43.5 deg: crawl,
    # where the streamer turns it right at them (crossing 5 of the next run: 84-91 deg off, passed at 0.5 m/s);
    # nor 70 deg off, which would put them 36.5 deg off the nose, at the edge (crossing 5 with the walks timed
    # from the takeoff: 71-78 deg off, passed at 0.5 m/s, their track lost at the edge)
    for off_deg in (95.0, 70.0, -70.0):
        further = standing(off_deg, 1.5)
        crawl = decision(further)
        assert (crawl.action, crawl.speed_m_s) == (Reaction.SLOW, pytest.approx(WATCH_CRAWL_M_S)), (off_deg, crawl)
        assert crawl.detail.startswith("crawling, watching them") and crawl.look_at_xy_m == pytest.approx(
            further.position_xy_m)
    for name, other in (("360 deg lidar", decision(beside, placed_scan(here, 0.0, T, sensor=LIDAR_360))),
                        ("in the camera's view", decision(standing(35.0, 1.9))),
                        ("behind the vehicle", decision(standing(150.0, 1.5))),
                        ("3 m away", decision(standing(70.0, 3.0)))):
        assert (other.action, other.speed_m_s, other.look_at_xy_m) == (Reaction.GO, 1.0, None), name
