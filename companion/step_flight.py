"""Mission steps in the air: arm and take off, the legs (with replans and operator retargets), the hover.

The short loop all of them run is :func:`follow`: stream a setpoint source and tick the monitor until the
source is done and the vehicle is at the goal.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from companion import failsafe as fs
from companion.failsafe_supervisor import Phase
from companion.flight_context import (
    TICK_S,
    Blocked,
    Flight,
    MissionAbort,
    Replan,
    Retarget,
    Retreat,
    ReturnHome,
    SenseReplan,
)
from companion.governed import GovernedSource
from companion.interfaces import Plan
from companion.mission_state import Leg, MissionState
from companion.perception import Reaction
from companion.planning import PlanningError, escape_start
from companion.setpoints import HoldSource, LineTrajectory, Source, TrajectorySource
from companion.status import FailsafeStatus
from companion.step_sensing import act_on_decision
from mission.errors import MapError
from mission.roommap import RoomMap

Vec3 = tuple[float, float, float]
SETTLE_BEFORE_REPLAN_S = 2.0  # hold at most this long (until there and slower than 0.15 m/s) before replanning
SETTLE_RADIUS_M = 0.05  # ... within this of the hold point
RETREAT_MOVE_S = 2.0  # a retreat of retreat_distance_m (1 m) is flown in about this long
ESCAPE_SPEED_M_S = 0.2  # out of an obstacle's buffer before a replan


def follow(f: Flight, source: Source, goal: Vec3, *, phase: Phase, radius_m: float | None,
           duration_s: float | None = None, retreating_to: tuple[float, float] | None = None) -> None:
    """Stream ``source`` until it is done and the vehicle is within ``radius_m`` of ``goal``
    (acting on the sensing decision of every tick, :func:`companion.step_sensing.act_on_decision`)."""
    f.source = source
    f.parts.streamer.set_source(source)
    start = f.now()
    settle_deadline: float | None = None
    while True:
        snap = f.tick(phase)
        act_on_decision(f, source, phase, retreating_to)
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
        f.wait_tick()  # the next tick, or the next obstacle scan if sooner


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
        except Blocked as bl:
            if bl.land_at_m is not None:
                land_at(f, bl.land_at_m, bl.detail)
            f.emit("state", f"blocked: returning to the dock ({bl.detail})")
            f.sensing_abort = bl.detail
            if f.parts.sensing is not None:
                f.parts.sensing.reset_reaction()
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
        except Blocked as bl:
            land_at(f, bl.land_at_m or f.position(), bl.detail)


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
        source = leg_source(f, plan)
        try:
            follow(f, source, goal, phase=Phase.LEG, radius_m=cfg.mission.arrival_radius_m)
            f.emit("state", f"{leg.value} leg done", leg=leg.value)
            return
        except Retreat as rt:
            back_away(f, rt)
            plan = plan_from_here(f, goal, fs.Reason.PATH_BLOCKED, "after backing away")
        except SenseReplan as sr:
            replans += 1
            f.recorder.replans += 1
            if replans > cfg.safety.max_replans:
                raise MissionAbort(fs.Reason.PATH_BLOCKED, fs.Action.LAND,
                                   f"{sr.detail}; {replans - 1} replans did not help") from None
            plan = sense_replan(f, goal, sr) or plan_from_here(f, goal, fs.Reason.PATH_BLOCKED,
                                                               "no way around the sensed obstacle: waiting")
        except Replan as rp:
            replans += 1
            f.recorder.replans += 1
            if replans > cfg.safety.max_replans:
                detail = f"{rp.detail}; {replans - 1} replans did not help"
                raise MissionAbort(rp.reason, fs.Action.LAND, detail) from None
            plan = plan_from_here(f, goal, rp.reason, rp.detail)


def plan_from_here(f: Flight, goal: Vec3, reason: fs.Reason, detail: str) -> Plan:
    """Hold where we are, let the vehicle settle briefly, plan from the current position (a failure lands)."""
    plan = try_plan_from_here(f, goal, reason, detail)
    assert plan is not None
    return plan


def try_plan_from_here(f: Flight, goal: Vec3, reason: fs.Reason, detail: str, *, room_map: RoomMap | None = None,
                       fail_ok: bool = False) -> Plan | None:
    """:func:`plan_from_here` on ``room_map`` (default: the current map); with ``fail_ok`` a failure
    returns None instead of landing."""
    parts = f.parts
    hold = f.position()
    parts.streamer.set_source(HoldSource(hold, f.yaw_rad))
    f.set_state(MissionState.HOLDING, f"holding to replan ({detail})")
    f.set_failsafe(FailsafeStatus(reason=reason.value, action="replan", detail=detail))
    while True:
        settle_at(f, hold)
        start = escape_to_free(f, hold)
        t0 = f.now()
        compute_s: list[tuple[float, float]] = []
        try:
            plan, moved_to = run_planner(f, room_map or parts.maps.room_map, start, goal, compute_s)
        except PlanningError as exc:
            failure: PlanningError | None = exc
            plan, moved_to = None, None
        else:
            failure = None
        if moved_to is None:
            break
        hold = moved_to
    if failure is not None:
        f.emit("plan", f"replanning failed: {failure}", feasible=False)
        if fail_ok:
            f.set_failsafe(FailsafeStatus())
            return None
        raise MissionAbort(fs.Reason.PLANNER_FAILURE, fs.Action.LAND, str(failure)) from None
    assert plan is not None
    elapsed = f.now() - t0
    f.recorder.replanned(elapsed)
    f.plan_versions[id(plan)] = parts.maps.version
    f.emit("plan", f"replanned from {tuple(round(c, 2) for c in start)} in {elapsed:.2f} s: {plan.length_m:.2f} m",
           replan_s=elapsed, compute_wall_s=compute_s[-1][0], compute_cpu_s=compute_s[-1][1], reason=reason.value,
           length_m=plan.length_m)
    f.write_plan("replan", plan)
    f.set_failsafe(FailsafeStatus())
    return plan


def settle_at(f: Flight, hold: Vec3) -> None:
    """Hold at ``hold`` until the vehicle is there and slow (:data:`SETTLE_RADIUS_M`, 0.15 m/s), at most
    :data:`SETTLE_BEFORE_REPLAN_S`. Slow alone is not settled: a vehicle stopping from 1 m/s overshoots its hold
    point and is slowest at the far end of the overshoot, 0.15-0.2 m past it. Planned from there, it was back at
    the hold point when the new leg began, 0.2 m off the new path: near a door frame the prediction (path plus
    deviation) dipped into the clearance margin again, and three replans in a row each started from the far end
    of an overshoot: 8 of 57 crossings landed with predicted_breach, 7 of them that way; with this, 2 of 79
    (bench/crossings.py, seed 2, 17 Dec)."""
    settle_until = f.now() + SETTLE_BEFORE_REPLAN_S
    while f.now() < settle_until:
        snap = f.tick(Phase.HOLD)
        v = snap.velocity_m_s or (0.0, 0.0, 0.0)
        p = snap.position_m or hold
        if float(np.linalg.norm(v)) < 0.15 and math.dist(p, hold) <= SETTLE_RADIUS_M:
            return
        f.sleep(TICK_S)


def run_planner(f: Flight, room_map: RoomMap, start: Vec3, goal: Vec3,
                compute_s: list[tuple[float, float]] | None = None) -> tuple[Plan | None, Vec3 | None]:
    """Plan from ``start``; with sensing on, in a worker thread while the mission thread keeps ticking and
    backs away from a person who comes at the vehicle (then the plan is stale: it returns no plan and where
    the vehicle now holds). Raises PlanningError. The planner's own compute, (wall seconds, CPU seconds of the thread
    that ran it), is appended to ``compute_s``: the 1 s replanning target is a fact of the computer,
    whatever clock the flight runs on."""
    parts = f.parts

    def call() -> Plan:
        wall0, cpu0 = time.perf_counter(), time.thread_time()
        try:
            return parts.planner(room_map, start, goal, parts.cfg.planner, parts.maps.profile, replan=True)
        finally:
            if compute_s is not None:
                compute_s.append((time.perf_counter() - wall0, time.thread_time() - cpu0))

    if parts.sensing is None:
        return call(), None
    box: list[Plan | Exception] = []

    def work() -> None:
        try:
            box.append(call())
        except Exception as exc:  # handed to the mission thread below
            box.append(exc)

    worker = threading.Thread(target=work, name="replan", daemon=True)
    worker.start()
    moved_to: Vec3 | None = None
    while worker.is_alive():
        # sense only: no failsafe checks while planning (as before; the planner thread also slows the link
        # reader, and a position that looked 1.2 s old once landed a healthy vehicle)
        d = f.sense(f.snapshot(), Phase.HOLD)
        if d is not None and d.action is Reaction.RETREAT and d.setpoint_m is not None:
            moved_to = back_away(f, Retreat(d.setpoint_m, d.detail))
        worker.join(TICK_S)
    result = box[0]
    if moved_to is not None:
        return None, moved_to
    if isinstance(result, Exception):
        raise result
    return result, None


def escape_to_free(f: Flight, here: Vec3) -> Vec3:
    """Where a replan may start: ``here`` when the planner accepts it; else (the estimate drifted a few
    centimetres into an obstacle's buffer) fly the short escape segment of
    :func:`companion.planning.escape_start` at a walk and start from its end; abort and land when there
    is none (the vehicle is within its radius of something)."""
    parts = f.parts
    try:
        free = escape_start(parts.maps.room_map, here, parts.maps.profile)
    except PlanningError as exc:
        f.emit("plan", f"replanning failed: {exc}", feasible=False)
        raise MissionAbort(fs.Reason.PLANNER_FAILURE, fs.Action.LAND, str(exc)) from None
    if free == here:
        return here
    dist = float(np.linalg.norm(np.subtract(free, here)))
    f.emit("plan", f"start {tuple(round(c, 2) for c in here)} is inside the clearance buffer: escaping "
           f"{dist:.2f} m to {tuple(round(c, 2) for c in free)}", escape_m=dist)
    line = LineTrajectory(here, free, ESCAPE_SPEED_M_S, parts.maps.profile.a_max_m_s2)
    follow(f, TrajectorySource(line, f.now(), f.yaw_rad), free, phase=Phase.HOLD, radius_m=None)
    return free


def hover(f: Flight, place: str, goal: Vec3) -> None:
    f.set_state(MissionState.HOVER, f"hovering at {place}")
    f.emit("state", f"arrived at {place}", position_m=list(f.position()),
           error_m=float(np.linalg.norm(np.subtract(f.position(), goal))))
    f.recorder.arrived = True
    end_s = f.now() + f.parts.cfg.mission.hover_s
    spot = goal
    place_yaw = f.parts.maps.room_map.place_yaw_rad(place)  # the map's heading for this place, if it has one
    yaw = f.yaw_rad if place_yaw is None else place_yaw
    while f.now() < end_s:
        try:
            follow(f, HoldSource(spot, yaw), spot, phase=Phase.HOVER, radius_m=None, duration_s=end_s - f.now())
        except Retreat as rt:
            spot = back_away(f, rt)
        except Blocked as bl:
            if bl.land_at_m is not None:
                land_at(f, bl.land_at_m, bl.detail)
            f.emit("state", f"blocked while hovering: returning ({bl.detail})")
            return


# ---------------------------------------------------------------------- sensing reactions


def leg_source(f: Flight, plan: Plan) -> TrajectorySource:
    """The leg's setpoint source: governed by the sensing decisions when sensing is on."""
    cfg = f.parts.cfg
    if f.parts.sensing is None:
        return TrajectorySource(plan.trajectory, f.now(), f.yaw_rad, cfg.setpoints.yaw)
    return GovernedSource(plan.trajectory, f.now(), f.yaw_rad, cfg.setpoints.yaw,
                          accel_m_s2=cfg.sensing.perception.brake_accel_m_s2)


def back_away(f: Flight, rt: Retreat) -> Vec3:
    """Step the setpoint to the retreat point at the current height (the flight controller flies there at its
    own speed and acceleration limits: the quickest way out of a person's way), then hold until the retreat
    is over; a new retreat (a setpoint elsewhere) re-targets. Returns where it holds."""
    resume_s = f.parts.cfg.sensing.perception.resume_clear_s
    while True:
        here = f.position()
        target = (rt.setpoint_m[0], rt.setpoint_m[1], here[2])
        f.set_state(MissionState.HOLDING, f"backing away ({rt.detail})")
        try:
            follow(f, HoldSource(target, f.yaw_rad), target, phase=Phase.HOLD, radius_m=None,
                   duration_s=RETREAT_MOVE_S, retreating_to=target[:2])
            follow(f, HoldSource(target, f.yaw_rad), target, phase=Phase.HOLD, radius_m=None,
                   duration_s=resume_s, retreating_to=target[:2])
            return target
        except Retreat as again:
            rt = again


def land_at(f: Flight, spot_m: Vec3, detail: str) -> None:
    """Blocked with no way back: fly to above ``spot_m`` at the current height, then land there."""
    here = f.position()
    target = (spot_m[0], spot_m[1], here[2])
    f.sensing_paused = True
    profile = f.parts.maps.profile
    line = LineTrajectory(here, target, min(0.5, profile.v_max_m_s), profile.a_max_m_s2)
    f.set_state(MissionState.HOLDING, f"blocked: flying to a landing spot ({detail})")
    follow(f, TrajectorySource(line, f.now(), f.yaw_rad), target, phase=Phase.HOLD, radius_m=None)
    raise MissionAbort(None, fs.Action.LAND, detail)


def sense_replan(f: Flight, goal: Vec3, sr: SenseReplan) -> Plan | None:
    """Plan around sensed obstacles on a candidate map; commit it as a map update only when a path exists,
    else keep the plan (the governor holds, and a blocked timeout returns or lands)."""
    maps = f.parts.maps
    try:
        candidate = maps.candidate(sr.obstacles)
    except MapError as exc:  # e.g. the obstacle covers a place of the map: not a map we can fly on
        f.emit("sensing", f"no way around: waiting ({sr.detail}; {exc})")
        return None
    plan = try_plan_from_here(f, goal, fs.Reason.PATH_BLOCKED, sr.detail, room_map=candidate, fail_ok=True)
    if plan is None:
        f.emit("sensing", f"no way around: waiting ({sr.detail})")
        return None
    try:
        maps.apply_sensed(sr.obstacles)
    except MapError as exc:
        f.emit("sensing", f"map update from sensing refused: {exc}")
        return plan
    f.plan_versions[id(plan)] = maps.version
    f.emit("command", f"map updated from sensing: {len(sr.obstacles)} obstacle(s)", obstacles=sr.obstacles)
    return plan
