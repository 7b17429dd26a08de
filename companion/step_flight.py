"""Mission steps in the air: arm and take off, the legs (with replans and operator retargets), the hover.

The short loop all of them run is :func:`follow`: stream a setpoint source and tick the monitor until the
source is done and the vehicle is at the goal.
"""

from __future__ import annotations

import math

import numpy as np

from companion import failsafe as fs
from companion.failsafe_supervisor import Phase
from companion.flight_context import TICK_S, Flight, MissionAbort, Replan, Retarget, ReturnHome
from companion.interfaces import Plan
from companion.mission_state import Leg, MissionState
from companion.planning import PlanningError
from companion.setpoints import HoldSource, LineTrajectory, Source, TrajectorySource
from companion.status import FailsafeStatus

Vec3 = tuple[float, float, float]
SETTLE_BEFORE_REPLAN_S = 1.5  # hold at most this long (until slower than 0.15 m/s) before replanning


def follow(f: Flight, source: Source, goal: Vec3, *, phase: Phase, radius_m: float | None,
           duration_s: float | None = None) -> None:
    """Stream ``source`` until it is done and the vehicle is within ``radius_m`` of ``goal``."""
    f.source = source
    f.parts.streamer.set_source(source)
    start = f.now()
    settle_deadline: float | None = None
    while True:
        snap = f.tick(phase)
        now = f.now()
        if isinstance(source, TrajectorySource):
            f.parts.board.update(progress=source.progress(now))
            done = source.finished(now)
        else:
            done = duration_s is None or now - start >= duration_s
        if done:
            if radius_m is None:
                return
            if snap.position_m is not None and np.linalg.norm(np.subtract(snap.position_m, goal)) <= radius_m:
                return
            settle_deadline = settle_deadline or now + f.parts.cfg.mission.settle_deadline_s
            if now >= settle_deadline:
                if phase is Phase.LEG:
                    raise Replan(fs.Reason.TRACKING_ERROR, "did not reach the goal after the trajectory")
                raise MissionAbort(fs.Reason.TRACKING_ERROR, fs.Action.LAND, f"{phase.value}: goal not reached")
        f.sleep(TICK_S)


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
        follow(f, TrajectorySource(climb, f.now(), f.yaw_rad), takeoff_to, phase=Phase.TAKEOFF, radius_m=0.2)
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


def fly_legs(f: Flight) -> None:
    """Outbound (retargets allowed), hover at the place, return to the dock."""
    cfg = f.parts.cfg
    target, target_goal = f.place, f.goal_m
    outbound, back = f.plans["outbound"], f.plans["return"]
    assert outbound is not None and back is not None
    while True:
        try:
            fly_leg(f, Leg.OUTBOUND, outbound, target_goal)
            hover(f, target, target_goal)
            break
        except Retarget as rt:
            target, target_goal = rt.place, rt.goal_m
            f.parts.board.update(target=target)
            outbound = plan_from_here(f, target_goal, fs.Reason.PATH_BLOCKED, "new target")
        except ReturnHome:
            f.emit("state", "operator abort: returning to the dock")
            f.operator_abort = True
            break
    here = f.position()
    if (f.parts.maps.version != f.plan_versions.get(id(back), 0) or target_goal != f.goal_m
            or np.linalg.norm(np.subtract(here, back.path[0])) > cfg.mission.arrival_radius_m):
        back = plan_from_here(f, f.dock_m, fs.Reason.PATH_BLOCKED, "return from here")
    while True:
        try:
            fly_leg(f, Leg.RETURN, back, f.dock_m)
            return
        except Retarget:
            f.emit("command", "goto ignored on the way back: land first")
            back = plan_from_here(f, f.dock_m, fs.Reason.PATH_BLOCKED, "return")
        except ReturnHome:
            back = plan_from_here(f, f.dock_m, fs.Reason.PATH_BLOCKED, "return")


def fly_leg(f: Flight, leg: Leg, plan: Plan, goal: Vec3) -> None:
    cfg = f.parts.cfg
    f.parts.board.update(leg=leg)
    replans = 0
    while True:
        f.parts.board.update(progress=0.0)
        f.set_state(MissionState(leg.value), f"{leg.value} leg: {plan.length_m:.2f} m")
        f.planned_path = np.asarray(plan.path)
        f.plan_versions.setdefault(id(plan), f.parts.maps.version)
        f.current_plan = plan
        f.checked_map_version = f.parts.maps.version
        source = TrajectorySource(plan.trajectory, f.now(), f.yaw_rad, cfg.setpoints.yaw)
        try:
            follow(f, source, goal, phase=Phase.LEG, radius_m=cfg.mission.arrival_radius_m)
            f.emit("state", f"{leg.value} leg done", leg=leg.value)
            return
        except Replan as rp:
            replans += 1
            f.recorder.replans += 1
            if replans > cfg.safety.max_replans:
                detail = f"{rp.detail}; {replans - 1} replans did not help"
                raise MissionAbort(rp.reason, fs.Action.LAND, detail) from None
            plan = plan_from_here(f, goal, rp.reason, rp.detail)


def plan_from_here(f: Flight, goal: Vec3, reason: fs.Reason, detail: str) -> Plan:
    """Hold where we are, let the vehicle settle briefly, plan from the current position."""
    parts = f.parts
    here = f.position()
    parts.streamer.set_source(HoldSource(here, f.yaw_rad))
    f.set_state(MissionState.HOLDING, f"holding to replan ({detail})")
    f.set_failsafe(FailsafeStatus(reason=reason.value, action="replan", detail=detail))
    settle_until = f.now() + SETTLE_BEFORE_REPLAN_S
    while f.now() < settle_until:
        snap = f.tick(Phase.HOLD)
        v = snap.velocity_m_s or (0.0, 0.0, 0.0)
        if float(np.linalg.norm(v)) < 0.15:
            break
        f.sleep(TICK_S)
    start = f.position()
    t0 = f.now()
    try:
        plan = parts.planner(parts.maps.room_map, start, goal, parts.cfg.planner, parts.maps.profile, replan=True)
    except PlanningError as exc:
        f.emit("plan", f"replanning failed: {exc}", feasible=False)
        raise MissionAbort(fs.Reason.PLANNER_FAILURE, fs.Action.LAND, str(exc)) from None
    elapsed = f.now() - t0
    f.recorder.replanned(elapsed)
    f.plan_versions[id(plan)] = parts.maps.version
    f.emit("plan", f"replanned from {tuple(round(c, 2) for c in start)} in {elapsed:.2f} s: {plan.length_m:.2f} m",
           replan_s=elapsed, reason=reason.value, length_m=plan.length_m)
    f.write_plan("replan", plan)
    f.set_failsafe(FailsafeStatus())
    return plan


def hover(f: Flight, place: str, goal: Vec3) -> None:
    f.set_state(MissionState.HOVER, f"hovering at {place}")
    f.emit("state", f"arrived at {place}", position_m=list(f.position()),
           error_m=float(np.linalg.norm(np.subtract(f.position(), goal))))
    f.recorder.arrived = True
    place_yaw = f.parts.maps.room_map.place_yaw_rad(place)  # the map's heading for this place, if it has one
    follow(f, HoldSource(goal, f.yaw_rad if place_yaw is None else place_yaw), goal, phase=Phase.HOVER,
           radius_m=None, duration_s=f.parts.cfg.mission.hover_s)
