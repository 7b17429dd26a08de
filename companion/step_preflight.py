"""Mission steps before arming: preflight checks and plans, waiting until armable, frame alignment.

Everything here may refuse the mission (:class:`~companion.flight_context.PreflightError`, exit 2);
nothing here arms or moves the vehicle.
"""

from __future__ import annotations

import numpy as np

from companion import preflight
from companion.flight_context import Flight, PreflightError, Vec3, vec3
from companion.interfaces import Plan
from companion.mission_state import MissionState
from companion.planning import PlanningError
from mission.frames import FrameAlignment

LEGS = ("outbound", "return")
GROUND_S = 5.0  # armed on the dock before the climb: the pre-stream, the arm and the mode switch


def check_before_arming(f: Flight) -> None:
    """Telemetry fresh, both legs planned, battery enough for them, failsafe parameters sane."""
    cfg, parts = f.parts.cfg, f.parts
    room_map = parts.maps.room_map
    dock, start = f.dock_m, start_on_the_ground(f)
    f.set_state(MissionState.PREFLIGHT, f"mission to {f.place} {f.goal_m}")
    refused = parts.actions.request_streams()
    f.emit("link", "requested telemetry streams", refused=refused)
    # telemetry fresh (wait a little for the streams we just asked for)
    deadline = f.now() + max(5.0, 2 * cfg.safety.telemetry_timeout_s)
    checks: list[preflight.Check] = []
    while True:
        snap = f.snapshot()
        tel = preflight.Check("telemetry", snap.connected, "heartbeat" if snap.connected else "no heartbeat")
        if snap.connected and snap.age_s("HEARTBEAT") <= cfg.link.heartbeat_timeout_s:
            tel = preflight.Check("telemetry", True, f"heartbeat fresh (loss {snap.loss_pct:.1f} %)")
            if snap.battery_pct is not None or f.now() >= deadline:
                break
        if f.now() >= deadline:
            break
        f.sleep(0.1)
    checks.append(tel)
    plans: dict[str, Plan | None] = {}
    for leg, a, b in (("outbound", start, f.goal_m), ("return", f.goal_m, dock)):
        try:
            plan = parts.planner(room_map, a, b, cfg.planner, parts.maps.profile)
            plans[leg] = plan
            f.emit("plan", f"{leg} planned: {plan.length_m:.2f} m in {plan.elapsed_s:.2f} s", leg=leg,
                   length_m=plan.length_m, min_clearance_m=plan.min_clearance_m, energy_j=plan.energy_j)
            f.write_plan(leg, plan)
        except PlanningError as exc:
            plans[leg] = None
            f.emit("plan", f"{leg}: {exc}", leg=leg, feasible=False)
    checks.append(preflight.check_plans(plans))
    feasible = [p for p in plans.values() if p is not None]
    if len(feasible) == len(plans):
        outbound = plans["outbound"]
        assert outbound is not None
        f.planned_path = np.asarray(outbound.path)
        f.recorder.plan([p.length_m for p in feasible], [p.energy_j for p in feasible])
        budget = preflight.mission_budget(cfg.vehicle_model, [p.energy_j for p in feasible], cfg.mission.hover_s,
                                          dock[2], cfg.mission.takeoff_speed_m_s, cfg.mission.land_speed_m_s,
                                          ground_s=GROUND_S)
        checks.append(preflight.check_battery_budget(f.snapshot(), budget, cfg.vehicle_model))
    reports = parts.actions.read_failsafe_params()
    f.recorder.param_reports = reports
    checks.append(preflight.check_params(reports))
    for c in checks:
        f.emit("preflight", f"{c.name}: {'ok' if c.ok else 'FAIL'}: {c.detail}", check=c.name, ok=c.ok)
    failed = [c for c in checks if not c.ok]
    if failed:
        raise PreflightError("; ".join(f"{c.name}: {c.detail}" for c in failed))
    f.plans = plans


def wait_armable(f: Flight) -> None:
    cfg = f.parts.cfg
    f.set_state(MissionState.WAITING_ARMABLE, "waiting until armable")
    deadline = f.now() + cfg.mission.armable_deadline_s
    while True:
        snap = f.snapshot()
        check = preflight.check_armable(snap)
        fresh = preflight.check_telemetry(snap, cfg.safety.telemetry_timeout_s)
        if check.ok and fresh.ok:
            f.emit("preflight", "armable: ok", check="armable", ok=True)
            return
        if f.now() >= deadline:
            detail = check.detail if not check.ok else fresh.detail
            raise PreflightError(f"not armable within {cfg.mission.armable_deadline_s:g} s: {detail}")
        if f.parts.stop.is_set():
            raise PreflightError("stopped before arming")
        f.sleep(0.1)


DOCK_TOLERANCE_M = 0.05  # a vehicle this close to the dock (horizontally) starts from the dock itself


def start_on_the_ground(f: Flight) -> Vec3:
    """Where the outbound leg starts: the dock, or, in a kept frame, the spot the last flight landed on
    (within its arrival radius of the dock) at the dock's height; the planner checks it like any start."""
    kept = f.kept_alignment
    ned = f.snapshot().position_ned_m
    if kept is None or f.origin_m is not None or ned is None:
        return f.dock_m
    here = kept.local_ned_to_room(np.asarray(ned, dtype=float))
    off_m = float(np.hypot(here[0] - f.dock_m[0], here[1] - f.dock_m[1]))
    if off_m <= DOCK_TOLERANCE_M:
        return f.dock_m
    start = (float(here[0]), float(here[1]), f.dock_m[2])
    f.emit("state", f"on the ground {off_m:.2f} m from the dock, at ({start[0]:.2f}, {start[1]:.2f}): the "
           "outbound leg starts there", off_dock_m=off_m, start_m=list(start))
    return start


def align(f: Flight) -> None:
    """Fix the room frame: the pinned origin, the frame an earlier flight aligned (the flight controller's
    local origin has not moved since), or the flight controller's local origin seen from the dock."""
    snap = f.snapshot()
    yaw_deg = f.parts.cfg.frame.yaw_deg
    if f.origin_m is not None:
        alignment = FrameAlignment(vec3(f.origin_m), yaw_deg)
        how = "pinned"
    elif f.kept_alignment is not None:
        alignment = f.kept_alignment
        how = "kept from an earlier flight"
    else:
        assert snap.position_ned_m is not None
        dock_floor = (f.dock_m[0], f.dock_m[1], 0.0)
        alignment = FrameAlignment.from_dock(np.asarray(dock_floor), np.asarray(snap.position_ned_m), yaw_deg)
        how = "aligned at the dock"
    f.parts.telemetry.alignment = alignment
    f.alignment = alignment
    f.emit("state", f"frame {how}: origin {alignment.origin_m}, yaw {alignment.yaw_deg} deg",
           origin_m=list(alignment.origin_m), yaw_deg=alignment.yaw_deg)
