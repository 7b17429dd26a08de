"""Arm and take off: with offboard setpoints (PX4, the climb streamed as a line) or the autopilot's own
takeoff (ArduPilot GUIDED), then wait until the takeoff is done as the autopilot reports it
(:func:`companion.tracking.judge_takeoff`)."""

from __future__ import annotations

import logging
import math
from dataclasses import replace

import numpy as np

from companion import failsafe as fs
from companion import heap
from companion.failsafe_supervisor import Phase
from companion.flight_context import TICK_S, Flight, MissionAbort
from companion.mission_state import MissionState
from companion.setpoints import HoldSource, LineTrajectory, TrajectorySource
from companion.step_flight import follow
from companion.telemetry import Snapshot
from companion.tracking import TakeoffSample, TakeoffState, TakeoffTolerances, TakeoffVerdict, judge_takeoff

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


def arm_and_takeoff(f: Flight) -> None:
    parts, cfg = f.parts, f.parts.cfg
    act, streamer = parts.actions, parts.streamer
    f.armed_by_us = True
    snap = f.snapshot()
    assert snap.position_m is not None
    ground = snap.position_m
    if cfg.setpoints.yaw_deg is not None:
        f.yaw_rad = math.radians(cfg.setpoints.yaw_deg)
    elif snap.yaw_room_rad is not None and math.isfinite(snap.yaw_room_rad):
        f.yaw_rad = snap.yaw_room_rad
    takeoff_to = (ground[0], ground[1], f.dock_m[2])
    frozen = heap.freeze_for_flight()  # no full collection of the whole heap in flight (companion/heap.py)
    log.debug("heap: %d objects frozen for the flight", frozen)
    f.set_state(MissionState.ARMING, "arming")
    if act.takeoff_with_setpoints:
        streamer.start(HoldSource(ground, f.yaw_rad))
        f.emit("command", f"streaming setpoints at {cfg.setpoints.rate_hz:g} Hz (seeded with the current position)")
        start = f.now()
        while f.now() - start < cfg.setpoints.pre_stream_s:
            f.sleep(0.05)
        act.prepare_arm(cfg.mission.arm_deadline_s)
        act.arm(cfg.mission.arm_deadline_s)
        f.emit("command", "armed")
        f.in_flight = True
        act.start_control(10.0)
        f.emit("command", f"mode {act.control_mode}")
        f.set_state(MissionState.TAKEOFF, f"taking off to {takeoff_to[2]:.2f} m")
        climb = LineTrajectory(ground, takeoff_to, cfg.mission.takeoff_speed_m_s, parts.maps.profile.a_max_m_s2)
        source = TrajectorySource(climb, f.now(), f.yaw_rad)
        follow(f, source, takeoff_to, phase=Phase.TAKEOFF, radius_m=None)
        settle_takeoff(f, takeoff_to)
        return
    act.prepare_arm(cfg.mission.arm_deadline_s)
    act.arm(cfg.mission.arm_deadline_s)
    f.emit("command", "armed")
    f.in_flight = True
    f.set_state(MissionState.TAKEOFF, f"taking off to {takeoff_to[2]:.2f} m")
    act.takeoff(takeoff_to[2] - ground[2], cfg.mission.takeoff_deadline_s)
    f.emit("command", f"NAV_TAKEOFF to {takeoff_to[2] - ground[2]:.2f} m")
    deadline = f.now() + cfg.mission.takeoff_deadline_s
    while True:
        snap = f.tick(Phase.TAKEOFF)
        if snap.position_m is not None and snap.position_m[2] >= takeoff_to[2] - 0.15:
            break
        if f.now() >= deadline:
            raise MissionAbort(None, fs.Action.LAND, "takeoff did not reach the dock height in time")
        f.sleep(TICK_S)
    here = f.snapshot().position_m or takeoff_to
    streamer.start(HoldSource((here[0], here[1], takeoff_to[2]), f.yaw_rad))
    follow(f, HoldSource(takeoff_to, f.yaw_rad), takeoff_to, phase=Phase.TAKEOFF, radius_m=0.2)


def settle_takeoff(f: Flight, goal: Vec3) -> None:
    """After the climb: wait until the takeoff is done as judged by :func:`companion.tracking.judge_takeoff`
    (in air, the estimate on the autopilot's own POSITION_TARGET_LOCAL_NED, or on ``goal`` when it sends
    none, and settled) within ``mission.settle_deadline_s``; else abort and land. An autopilot that never
    sent a target is judged as before: within 0.2 m of ``goal``."""
    tol = replace(TakeoffTolerances(), deadline_s=f.parts.cfg.mission.settle_deadline_s)
    state = TakeoffState(started_s=f.now())
    while True:
        snap = f.tick(Phase.TAKEOFF)
        if snap.position_m is not None:
            if snap.target_position_m is None:  # no target ever: the old radius check
                if np.linalg.norm(np.subtract(snap.position_m, goal)) <= 0.2:
                    return
            else:
                state = judge_takeoff(state, takeoff_sample(snap, goal, f.now()), tol)
                if state.verdict is TakeoffVerdict.DONE:
                    ref = state.reference_m or goal
                    f.emit("state", f"takeoff done: {snap.position_m[2]:.2f} m, autopilot target "
                           f"{ref[2]:.2f} m", position_m=list(snap.position_m), target_m=list(ref))
                    return
        if f.now() - state.started_s >= tol.deadline_s:
            got = "no position" if snap.position_m is None else f"estimate {_fmt(snap.position_m)}"
            ref = state.reference_m or goal
            raise MissionAbort(fs.Reason.TRACKING_ERROR, fs.Action.LAND,
                               f"takeoff: goal not reached ({got}, reference {_fmt(ref)}, {snap.landed_state})")
        f.sleep(TICK_S)


def takeoff_sample(snap: Snapshot, goal: Vec3, now_s: float) -> TakeoffSample:
    """The judge's view of one snapshot: landed state UNKNOWN (no EXTENDED_SYS_STATE) counts as in air."""
    assert snap.position_m is not None
    return TakeoffSample(time_s=now_s, in_air=snap.in_air or snap.landed_state == "UNKNOWN",
                         position_m=snap.position_m, velocity_m_s=snap.velocity_m_s or (0.0, 0.0, 0.0),
                         goal_m=goal, target_m=snap.target_position_m,
                         target_age_s=snap.age_s("POSITION_TARGET_LOCAL_NED"))


def _fmt(p: Vec3) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in p) + ")"
