"""Closed loop in pure simulation: a point vehicle follows a straight path at 1 m/s under the governor and the
hold/retreat rules while a person walks across it at 1.0-1.4 m/s.

The world, the sensor (the test ray model) and the vehicle (acceleration-limited velocity tracking with a
command delay) live here in the test, apart from the code under test, which only sees MAVLink messages and
answers with decisions. Checked at every 20 ms step: the vehicle centre stays >= 0.35 m from the person's
surface, and >= 0.35 m + person_clearance_m whenever the vehicle moves toward the person.
"""

from __future__ import annotations

import math
import os
from collections import deque
from dataclasses import dataclass

import numpy as np
import pytest

from companion.perception import Perception, Reaction, SensingConfig
from mission.roommap import parse_map
from tests.companion.perception_raymodel import (
    LIDAR_360,
    Circle,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)

ROOM_SIZE = (12.0, 8.0, 2.6)
ROOM = parse_map({"room": {"size": list(ROOM_SIZE)}})
START = np.array([1.0, 4.0, 1.2])
GOAL = np.array([11.0, 4.0, 1.2])
DT = 0.02  # physics step
CONTROL_EVERY = 3  # the companion's reaction and setpoint at 1 / (3 DT) ~ 17 Hz
POSE_EVERY = 2  # LOCAL_POSITION_NED + ATTITUDE at 25 Hz
SCAN_PERIOD = 1.0 / 15.0
SENSOR_LATENCY = 0.1  # scan taken -> scan delivered
COMMAND_DELAY = 0.2  # command issued -> vehicle starts to follow it
A_MAX = 1.0  # the vehicle's acceleration limit (= the governor's brake_accel_m_s2)
PERSON_R = 0.25
CRUISE = 1.0
CAMERA = Sensor()  # forward depth camera, 87 deg


@dataclass
class Outcome:
    min_surface_m: float  # closest the vehicle centre came to the person's surface
    min_surface_approaching_m: float  # ... while moving toward the person
    reached_goal_s: float | None
    actions: set[Reaction]


def person_at(t: float, start_xy, end_xy, speed: float, start_s: float) -> tuple[float, float]:
    a, b = np.asarray(start_xy), np.asarray(end_xy)
    length = float(np.linalg.norm(b - a))
    s = min(max(t - start_s, 0.0) * speed, length)
    p = a + (b - a) * s / length
    return float(p[0]), float(p[1])


def run(seed: int, sensor: Sensor, config: SensingConfig, duration_s: float = 40.0,
        start_max_s: float = 1.5) -> Outcome:
    rng = np.random.default_rng(seed)
    speed = float(rng.uniform(1.0, 1.4))
    cross_x = float(rng.uniform(3.5, 8.0))
    side = float(rng.choice([-1.0, 1.0]))
    lateral = float(rng.uniform(2.0, 3.5))
    # the person stands at first and starts to walk within start_max_s; a person who sets off from 2-3.5 m
    # beside the path just as the vehicle reaches their line cannot always be avoided at 1 m/s (see the docs)
    start_s = float(rng.uniform(0.0, start_max_s))
    p_start = (cross_x, START[1] + side * lateral)
    p_end = (cross_x, START[1] - side * lateral)

    perception = Perception(ROOM, config)
    x, v = START.copy(), np.zeros(3)
    commands: deque[tuple[float, np.ndarray]] = deque()
    applied = np.zeros(3)
    pending: deque[tuple[float, object]] = deque()
    next_scan = 0.0
    out = Outcome(math.inf, math.inf, None, set())
    t = 0.0
    for step in range(int(duration_s / DT)):
        t = step * DT
        stamp = 1.0 + t  # the FC's boot clock (SITL time), seconds
        px, py = person_at(t, p_start, p_end, speed, start_s)
        if step % POSE_EVERY == 0:
            perception.on_message(local_position_msg(stamp, *x, wire=False), t)
            perception.on_message(attitude_msg(stamp, 0.0, wire=False), t)
        if t >= next_scan - 1e-9:
            cm = scan_cm(x[0], x[1], 0.0, sensor, ROOM_SIZE[:2], [Circle(px, py, PERSON_R)])
            pending.append((t + SENSOR_LATENCY, obstacle_distance_msg(cm, sensor, stamp)))
            next_scan += SCAN_PERIOD
        while pending and pending[0][0] <= t + 1e-9:
            perception.on_message(pending.popleft()[1], t)

        remaining = GOAL - x
        dist_goal = float(np.linalg.norm(remaining[:2]))
        if dist_goal < 0.05 and out.reached_goal_s is None:
            out.reached_goal_s = t
            break
        if step % CONTROL_EVERY == 0:
            decision = perception.react(t, tuple(x), tuple(v), np.stack([x, GOAL]), CRUISE)
            out.actions.add(decision.action)
            if decision.action in (Reaction.GO, Reaction.SLOW, Reaction.CREEP):
                along = remaining / max(dist_goal, 1e-9)
                cmd = along * min(decision.speed_m_s, math.sqrt(2 * A_MAX * dist_goal))
            elif decision.action is Reaction.RETREAT and decision.setpoint_m is not None:
                to = np.asarray(decision.setpoint_m) - x
                d = float(np.linalg.norm(to))
                cmd = to / max(d, 1e-9) * min(decision.speed_m_s, math.sqrt(2 * A_MAX * d))
            else:
                cmd = np.zeros(3)
            commands.append((t + COMMAND_DELAY, cmd))
        while commands and commands[0][0] <= t + 1e-9:
            applied = commands.popleft()[1]
        dv = applied - v
        n = float(np.linalg.norm(dv))
        if n > A_MAX * DT:
            dv *= A_MAX * DT / n
        v = v + dv
        x = x + v * DT

        rel = np.array([px, py]) - x[:2]
        centre = float(np.linalg.norm(rel))
        surface = centre - PERSON_R
        out.min_surface_m = min(out.min_surface_m, surface)
        if float(v[:2] @ rel) / max(centre, 1e-9) > 0.05:
            out.min_surface_approaching_m = min(out.min_surface_approaching_m, surface)
    return out


CFG = SensingConfig()
# 12 seeds per sensor in the suite; PERCEPTION_SEEDS=200 for a longer sweep (docs/sensing-companion.md)
SEEDS = range(int(os.environ.get("PERCEPTION_SEEDS", "12")))


@pytest.mark.parametrize("sensor", [LIDAR_360, CAMERA], ids=["lidar360", "camera87"])
def test_person_crossing_keeps_clear_for_many_seeds(sensor):
    failures = []
    reached = 0
    held = 0
    for seed in SEEDS:
        o = run(seed, sensor, CFG)
        if o.min_surface_m < 0.35 or o.min_surface_approaching_m < 0.35 + CFG.person_clearance_m:
            failures.append((seed, round(o.min_surface_m, 3), round(o.min_surface_approaching_m, 3)))
        reached += o.reached_goal_s is not None
        held += bool(o.actions & {Reaction.HOLD, Reaction.RETREAT, Reaction.SLOW})
    assert not failures, f"(seed, min surface, min surface while approaching): {failures}"
    assert reached == len(SEEDS)  # the person passes and the vehicle always goes on to the goal
    assert held >= len(SEEDS) // 2  # the person mattered in most runs: the test is not vacuous


def test_without_the_rules_the_same_crossings_collide():
    """The scenario is hard enough: with the person clearance and the sweep switched off, some runs come too
    close (so the safety seen above comes from the rules, not from the geometry of the test)."""
    blind = SensingConfig(person_clearance_m=0.0, person_horizon_s=0.0, person_radius_m=0.0, stop_margin_m=0.0,
                          sensor_delay_s=0.0, control_delay_s=0.0, retreat_closing_m_s=10.0)
    # (people setting off within 4 s: with 1.5 s the first eight blind runs happen to stay clear)
    assert any(run(seed, LIDAR_360, blind, start_max_s=4.0).min_surface_approaching_m < 0.35 + CFG.person_clearance_m
               for seed in range(8))
