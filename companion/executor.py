"""The mission executor: preflight -> armable -> align -> arm -> take off -> fly -> hover -> fly back -> land.

It owns the mission state and acts on failsafe reasons (``companion.failsafe``); it talks to the vehicle
only through the link, the telemetry store, the dialect adapter and the setpoint streamer. Operator
commands (``hold``, ``land``, ``abort``, ``goto``, ``map_update``) arrive through :meth:`Executor.submit`
from the control socket thread and are applied by the mission thread at its next tick.
"""

from __future__ import annotations

import copy
import logging
import math
import queue
import threading
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from companion import failsafe as fs
from companion import preflight
from companion.clock import Clock
from companion.config import Config
from companion.dialects.base import Dialect, DialectError
from companion.flightlog import EventLog, write_json
from companion.link import CommandError
from companion.planning import PlanningError, plan_leg
from companion.setpoints import HoldSource, LineTrajectory, Streamer, TrajectorySource
from companion.status import FailsafeStatus, LinkStatus, MissionStatus, VehicleStatus
from companion.telemetry import Snapshot, Telemetry
from mission.errors import MapError
from mission.frames import FrameAlignment
from mission.roommap import parse_map

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]
TICK_S = 0.1  # monitoring period: failsafes are checked at 10 Hz (setpoints stream on their own)

EXIT_COMPLETED, EXIT_ABORTED, EXIT_BAD_INPUT = 0, 1, 2


class PreflightError(Exception):
    """Refused before arming (nothing armed): exit 2."""


class MissionAbort(Exception):
    def __init__(self, reason: fs.Reason | None, action: fs.Action, detail: str):
        super().__init__(detail)
        self.reason = reason
        self.action = action
        self.detail = detail


class _Replan(Exception):
    def __init__(self, reason: fs.Reason, detail: str):
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


class _Retarget(Exception):
    def __init__(self, place: str, goal_m: Vec3):
        super().__init__(place)
        self.place = place
        self.goal_m = goal_m


class _ReturnHome(Exception):
    pass


@dataclass(frozen=True)
class Outcome:
    result: str  # completed | aborted | refused
    exit_code: int
    reason: str
    summary: dict[str, Any]


def _vec3(p: Any) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]))


class Executor:
    _in_flight: bool
    _expected_modes: set[str]
    _flown_m: float
    _max_err_m: float
    _min_clear_m: float
    _replans: int
    _replan_times_s: list[float]
    _failsafes: list[str]
    _last_failsafe: tuple[tuple[fs.Reason, str], float] | None
    _planned_length_m: float | None
    _planned_energy_j: float | None
    _arrived: bool
    _operator_abort: bool
    _landed_ok: bool
    _landed_position: Vec3 | None
    _param_reports: list[Any]
    _dock: Vec3

    def __init__(self, cfg: Config, link: Any, telemetry: Telemetry, dialect: Dialect, room_map: Any,
                 map_path: str, events: EventLog, clock: Clock, *, planner: Any = plan_leg,
                 stop: threading.Event | None = None, origin_m: Vec3 | None = None):
        self.cfg = cfg
        self.link = link
        self.telemetry = telemetry
        self.dialect = dialect
        self.room_map = room_map
        self.map_path = map_path
        self._map_raw: dict[str, Any] | None = None
        self.events = events
        self.clock = clock
        self.planner = planner
        self.stop = stop or threading.Event()
        self.origin_m = origin_m if origin_m is not None else cfg.frame.origin_m
        self.profile = cfg.safety.safety_profile
        self.streamer = Streamer(link, clock, lambda: self.telemetry.alignment, dialect.setpoint_type_mask,
                                 cfg.setpoints.rate_hz, realtime_priority=cfg.setpoints.realtime_priority)
        self._commands: queue.Queue[dict[str, Any]] = queue.Queue()
        self._lock = threading.Lock()
        self.state = "idle"
        self.target: str | None = None
        self.leg = ""
        self.progress = 0.0
        self.message = ""
        self.failsafe_status = FailsafeStatus()
        self.planned_path: np.ndarray | None = None
        self.track: deque[Vec3] = deque(maxlen=2000)
        # when a mission loop last read telemetry: the service watchdog is fed only while this advances
        self.last_tick_s = clock.now()
        self._source: Any = None
        self._goal_m: Vec3 | None = None
        self._yaw_rad = 0.0
        self._t0 = clock.now()
        self._map_version = 0
        self._checked_map_version = 0
        self._plan_versions: dict[int, int] = {}
        self._stats_reset()

    # ------------------------------------------------------------------ public (control thread)

    def submit(self, cmd: dict[str, Any]) -> dict[str, Any]:
        """Validate an operator command and queue it; returns the control-socket reply."""
        name = cmd.get("cmd")
        flying = self.state not in ("idle", "completed", "aborted", "failed", "refused")
        if name == "goto":
            place = cmd.get("place")
            if not isinstance(place, str) or not place:
                return {"ok": False, "error": "goto needs a place name or X,Y,Z"}
            try:
                self.room_map.resolve(place)
            except Exception as exc:  # MapError / PlanningInputError: the message says what is wrong
                return {"ok": False, "error": str(exc).splitlines()[0]}
            link = self.link.stats()
            if not flying and not link.connected:  # an autopilot rebooting, a cable off: nothing to fly with
                age = "" if link.heartbeat_age_s is None else f" for {link.heartbeat_age_s:.1f} s"
                return {"ok": False, "error": f"goto {place}: no autopilot heartbeat{age} on {self.link.url}"}
        elif name in ("hold", "land", "abort"):
            if not flying:
                return {"ok": False, "error": f"{name}: no mission in progress"}
        elif name == "map_update":
            obstacles = cmd.get("obstacles")
            if not isinstance(obstacles, list):
                return {"ok": False, "error": "map_update needs a list of obstacles"}
            try:
                new_map, raw = self._updated_map(obstacles)
            except MapError as exc:
                return {"ok": False, "error": str(exc)}
            with self._lock:
                self.room_map, self._map_raw = new_map, raw
                self._map_version += 1
            self.events.emit("command", f"map updated: {len(obstacles)} obstacle(s)", obstacles=obstacles)
            return {"ok": True}
        else:
            return {"ok": False, "error": f"unknown command {name!r}"}
        self._commands.put(dict(cmd))
        self.events.emit("command", f"operator {name}" + (f" {cmd.get('place')}" if name == "goto" else ""))
        return {"ok": True}

    def next_goto(self, timeout_s: float) -> str | None:
        """Daemon idle loop: wait for a ``goto`` (other commands are meaningless while idle)."""
        try:
            cmd = self._commands.get(timeout=timeout_s)
        except queue.Empty:
            return None
        return cmd.get("place") if cmd.get("cmd") == "goto" else None

    def status(self) -> MissionStatus:
        snap = self._snapshot()
        st = self.link.stats()
        sp = self.streamer.last_setpoint if self.streamer.running else None
        sstats = self.streamer.stats()
        err = None
        if sp is not None and snap.position_m is not None:
            err = float(np.linalg.norm(np.subtract(snap.position_m, sp.position_m)))
        clearance = None
        if snap.position_m is not None:
            clearance = float(self.room_map.clearance_margin(np.asarray([snap.position_m]), self.profile)[0])
        att = snap.attitude_rad
        return MissionStatus(
            time_s=self.clock.now() - self._t0, state=self.state, target=self.target, progress=self.progress,
            leg=self.leg, map_name=self.room_map.name, map_path=self.map_path,
            link=LinkStatus(connected=st.connected, url=self.link.url, dialect=self.dialect.name,
                            loss_pct=st.loss_pct, latency_ms=None if st.latency_s is None else st.latency_s * 1e3,
                            signing=st.signing, heartbeat_age_s=st.heartbeat_age_s),
            vehicle=VehicleStatus(
                mode=snap.mode, armed=snap.armed, landed_state=snap.landed_state, battery_pct=snap.battery_pct,
                battery_v=snap.battery_v, position_m=snap.position_m, velocity_m_s=snap.velocity_m_s,
                attitude_deg=None if att is None or snap.yaw_room_rad is None else (
                    math.degrees(att[0]), math.degrees(att[1]), math.degrees(snap.yaw_room_rad)),
                telemetry_age_s=snap.age_s("LOCAL_POSITION_NED") if snap.position_m is not None else None),
            setpoint_age_s=None if sstats.last_sent_s is None or not self.streamer.running
            else self.clock.now() - sstats.last_sent_s,
            setpoint_position_m=None if sp is None else sp.position_m,
            tracking_error_m=err, clearance_m=clearance, failsafe=self.failsafe_status, message=self.message,
        )

    def plan_view(self) -> dict[str, Any]:
        path = self.planned_path
        pts: list[list[float]] = []
        if path is not None and len(path):
            step = max(1, int(math.ceil(len(path) / 500)))
            sub = path[::step]
            if len(path) and not np.array_equal(sub[-1], path[-1]) and len(sub) < 500:
                sub = np.vstack([sub, path[-1:]])
            pts = sub[:500].tolist()
        return {"ok": True, "map_path": self.map_path, "planned_path": pts, "track": [list(p) for p in self.track]}

    # ------------------------------------------------------------------ the mission

    def fly(self, place_spec: str, log_dir: Path | None = None) -> Outcome:
        """Fly one mission to ``place_spec`` and back; never raises for vehicle-side problems."""
        self._stats_reset()
        self._log_dir = log_dir
        self.failsafe_status = FailsafeStatus()
        self.target = place_spec
        self._mission_t0 = self.clock.now()
        armed_by_us = False
        reason_text = ""
        try:
            goal = _vec3(self.room_map.resolve(place_spec))
            self._set_state("preflight", f"mission to {place_spec} {goal}")
            plans = self._preflight(goal)  # type: ignore[arg-type]
            self._wait_armable()
            self._align()
            armed_by_us = True
            self._arm_and_takeoff()
            self._mission_legs(place_spec, goal, plans)  # type: ignore[arg-type]
            self._land_at_dock()
            if self._operator_abort:
                return self._finish("aborted", EXIT_ABORTED, "operator abort: returned to the dock and landed")
            if not self._arrived:
                return self._finish("aborted", EXIT_ABORTED, "never reached the place")
            return self._finish("completed", EXIT_COMPLETED, "completed")
        except PreflightError as exc:
            reason_text = str(exc)
            self.events.emit("error", f"refused: {reason_text}")
            self.streamer.stop()
            return self._finish("refused", EXIT_BAD_INPUT, reason_text)
        except (PlanningError, MapError) as exc:
            self.events.emit("error", f"refused: {exc}")
            self.streamer.stop()
            return self._finish("refused", EXIT_BAD_INPUT, str(exc))
        except MissionAbort as exc:
            self._handle_abort(exc)
            return self._finish("aborted", EXIT_ABORTED, exc.reason.value if exc.reason else exc.detail)
        except DialectError as exc:
            if not armed_by_us or not self._snapshot().armed:
                self.events.emit("error", f"refused: {exc}")
                self.streamer.stop()
                return self._finish("refused", EXIT_BAD_INPUT if not armed_by_us else EXIT_ABORTED, str(exc))
            self._handle_abort(MissionAbort(None, fs.Action.LAND, str(exc)))
            return self._finish("aborted", EXIT_ABORTED, str(exc))
        except Exception as exc:  # a bug: never leave the vehicle flying on its last setpoint
            log.exception("mission failed")
            self.events.emit("error", f"internal error: {type(exc).__name__}: {exc}")
            if self._snapshot().armed:
                self._handle_abort(MissionAbort(None, fs.Action.LAND, f"internal error: {exc}"))
            self.streamer.stop()
            return self._finish("aborted", EXIT_ABORTED, f"internal error: {type(exc).__name__}: {exc}")

    # ------------------------------------------------------------------ phases

    def _preflight(self, goal: Vec3) -> dict[str, Any]:
        cfg = self.cfg
        dock = _vec3(self.room_map.dock)
        self._dock = dock
        refused = self.dialect.request_streams(self.link)
        self.events.emit("link", "requested telemetry streams", refused=refused)
        # telemetry fresh (wait a little for the streams we just asked for)
        deadline = self.clock.now() + max(5.0, 2 * cfg.safety.telemetry_timeout_s)
        checks: list[preflight.Check] = []
        while True:
            snap = self._snapshot()
            tel = preflight.Check("telemetry", snap.connected, "heartbeat" if snap.connected else "no heartbeat")
            if snap.connected and snap.age_s("HEARTBEAT") <= cfg.link.heartbeat_timeout_s:
                tel = preflight.Check("telemetry", True, f"heartbeat fresh (loss {snap.loss_pct:.1f} %)")
                if snap.battery_pct is not None or self.clock.now() >= deadline:
                    break
            if self.clock.now() >= deadline:
                break
            self._sleep(0.1)
        checks.append(tel)
        plans: dict[str, Any] = {}
        for leg, a, b in (("outbound", dock, goal), ("return", goal, dock)):
            try:
                plans[leg] = self.planner(self.room_map, a, b, cfg.planner, self.profile)
                self.events.emit("plan", f"{leg} planned: {plans[leg].length_m:.2f} m in "
                                 f"{plans[leg].elapsed_s:.2f} s", leg=leg, length_m=plans[leg].length_m,
                                 min_clearance_m=plans[leg].min_clearance_m, energy_j=plans[leg].energy_j)
                self._write_plan(leg, plans[leg])
            except PlanningError as exc:
                plans[leg] = None
                self.events.emit("plan", f"{leg}: {exc}", leg=leg, feasible=False)
        checks.append(preflight.check_plans(plans))
        if all(p is not None for p in plans.values()):
            self.planned_path = np.asarray(plans["outbound"].path)
            self._planned_length_m = sum(float(p.length_m) for p in plans.values())
            self._planned_energy_j = sum(float(p.energy_j) for p in plans.values())
            extra_s = 2 * dock[2] / min(cfg.mission.takeoff_speed_m_s, cfg.mission.land_speed_m_s) + 10.0
            needed = preflight.mission_energy_j([p.energy_j for p in plans.values()], cfg.mission.hover_s,
                                                extra_s, cfg.safety.hover_power_w)
            budget = preflight.BatteryBudget(cfg.safety.battery_capacity_wh, cfg.safety.hover_power_w,
                                             cfg.safety.battery_reserve_pct)
            checks.append(preflight.check_battery(self._snapshot(), needed, budget))
        reports = self.dialect.read_failsafe_params(self.link)
        self._param_reports = reports
        checks.append(preflight.check_params(reports))
        for c in checks:
            self.events.emit("preflight", f"{c.name}: {'ok' if c.ok else 'FAIL'}: {c.detail}", check=c.name,
                             ok=c.ok)
        failed = [c for c in checks if not c.ok]
        if failed:
            raise PreflightError("; ".join(f"{c.name}: {c.detail}" for c in failed))
        return plans

    def _wait_armable(self) -> None:
        self._set_state("waiting_armable", "waiting until armable")
        deadline = self.clock.now() + self.cfg.mission.armable_deadline_s
        while True:
            snap = self._snapshot()
            check = preflight.check_armable(snap)
            fresh = preflight.check_telemetry(snap, self.cfg.safety.telemetry_timeout_s)
            if check.ok and fresh.ok:
                self.events.emit("preflight", "armable: ok", check="armable", ok=True)
                return
            if self.clock.now() >= deadline:
                detail = check.detail if not check.ok else fresh.detail
                raise PreflightError(f"not armable within {self.cfg.mission.armable_deadline_s:g} s: {detail}")
            self._check_stop_preflight()
            self._sleep(0.1)

    def _align(self) -> None:
        snap = self._snapshot()
        yaw_deg = self.cfg.frame.yaw_deg
        if self.origin_m is not None:
            alignment = FrameAlignment(tuple(self.origin_m), yaw_deg)  # type: ignore[arg-type]
            how = "pinned"
        else:
            assert snap.position_ned_m is not None
            dock_floor = (self._dock[0], self._dock[1], 0.0)
            alignment = FrameAlignment.from_dock(np.asarray(dock_floor), np.asarray(snap.position_ned_m), yaw_deg)
            how = "aligned at the dock"
        self.telemetry.alignment = alignment
        self.alignment = alignment
        self.events.emit("state", f"frame {how}: origin {alignment.origin_m}, yaw {alignment.yaw_deg} deg",
                         origin_m=list(alignment.origin_m), yaw_deg=alignment.yaw_deg)

    def _arm_and_takeoff(self) -> None:
        cfg = self.cfg
        snap = self._snapshot()
        assert snap.position_m is not None
        ground = snap.position_m
        if cfg.setpoints.yaw_deg is not None:
            self._yaw_rad = math.radians(cfg.setpoints.yaw_deg)
        elif snap.yaw_room_rad is not None and math.isfinite(snap.yaw_room_rad):
            self._yaw_rad = snap.yaw_room_rad
        takeoff_to = (ground[0], ground[1], self._dock[2])
        d = self.dialect
        self._set_state("arming", "arming")
        if d.takeoff_with_setpoints:
            self.streamer.start(HoldSource(ground, self._yaw_rad))
            self.events.emit("command", f"streaming setpoints at {cfg.setpoints.rate_hz:g} Hz (seeded with the "
                             "current position)")
            start = self.clock.now()
            while self.clock.now() - start < cfg.setpoints.pre_stream_s:
                self._sleep(0.05)
            d.prepare_arm(self.link, self.telemetry, self.clock.now() + cfg.mission.arm_deadline_s, self.stop)
            d.arm(self.link, self.telemetry, self.clock.now() + cfg.mission.arm_deadline_s, self.stop)
            self.events.emit("command", "armed")
            self._in_flight = True
            d.set_mode(self.link, self.telemetry, d.control_mode, self.clock.now() + 10.0, self.stop)
            self.events.emit("command", f"mode {d.control_mode}")
            self._set_state("takeoff", f"taking off to {takeoff_to[2]:.2f} m")
            climb = LineTrajectory(ground, takeoff_to, cfg.mission.takeoff_speed_m_s, self.profile.a_max_m_s2)
            self._follow(TrajectorySource(climb, self.clock.now(), self._yaw_rad), takeoff_to, phase="takeoff",
                         radius_m=0.2)
        else:
            d.prepare_arm(self.link, self.telemetry, self.clock.now() + cfg.mission.arm_deadline_s, self.stop)
            d.arm(self.link, self.telemetry, self.clock.now() + cfg.mission.arm_deadline_s, self.stop)
            self.events.emit("command", "armed")
            self._in_flight = True
            self._set_state("takeoff", f"taking off to {takeoff_to[2]:.2f} m")
            d.takeoff(self.link, self.telemetry, takeoff_to[2] - ground[2],
                      self.clock.now() + cfg.mission.takeoff_deadline_s, self.stop)
            self.events.emit("command", f"NAV_TAKEOFF to {takeoff_to[2] - ground[2]:.2f} m")
            deadline = self.clock.now() + cfg.mission.takeoff_deadline_s
            while True:
                snap = self._tick_checks(phase="takeoff")
                if snap.position_m is not None and snap.position_m[2] >= takeoff_to[2] - 0.15:
                    break
                if self.clock.now() >= deadline:
                    raise MissionAbort(None, fs.Action.LAND, "takeoff did not reach the dock height in time")
                self._sleep(TICK_S)
            here = self._snapshot().position_m or takeoff_to
            self.streamer.start(HoldSource((here[0], here[1], takeoff_to[2]), self._yaw_rad))
            self._follow(HoldSource(takeoff_to, self._yaw_rad), takeoff_to, phase="takeoff", radius_m=0.2)

    def _mission_legs(self, place: str, goal: Vec3, plans: dict[str, Any]) -> None:
        target, target_goal = place, goal
        outbound = plans["outbound"]
        while True:
            try:
                self._fly_leg("outbound", outbound, target_goal)
                self._hover(target, target_goal)
                break
            except _Retarget as rt:
                target, target_goal = rt.place, rt.goal_m
                self.target = target
                outbound = self._plan_from_here(target_goal, fs.Reason.PATH_BLOCKED, "new target")
            except _ReturnHome:
                self.events.emit("state", "operator abort: returning to the dock")
                self._operator_abort = True
                break
        here = self._position()
        back = plans["return"]
        if (self._map_version != self._plan_map_version(back) or target_goal != goal
                or np.linalg.norm(np.subtract(here, back.path[0])) > self.cfg.mission.arrival_radius_m):
            back = self._plan_from_here(self._dock, fs.Reason.PATH_BLOCKED, "return from here")
        while True:
            try:
                self._fly_leg("return", back, self._dock)
                return
            except _Retarget:
                self.events.emit("command", "goto ignored on the way back: land first")
                back = self._plan_from_here(self._dock, fs.Reason.PATH_BLOCKED, "return")
            except _ReturnHome:
                back = self._plan_from_here(self._dock, fs.Reason.PATH_BLOCKED, "return")

    def _plan_map_version(self, plan: Any) -> int:
        return self._plan_versions.get(id(plan), 0)

    def _fly_leg(self, leg: str, plan: Any, goal: Vec3) -> None:
        self.leg = leg
        replans = 0
        while True:
            self.progress = 0.0
            self._set_state(leg, f"{leg} leg: {plan.length_m:.2f} m")
            self.planned_path = np.asarray(plan.path)
            self._plan_versions.setdefault(id(plan), self._map_version)
            self._current_plan = plan
            self._checked_map_version = self._map_version
            source = TrajectorySource(plan.trajectory, self.clock.now(), self._yaw_rad, self.cfg.setpoints.yaw)
            try:
                self._follow(source, goal, phase="leg", radius_m=self.cfg.mission.arrival_radius_m)
                self.events.emit("state", f"{leg} leg done", leg=leg)
                return
            except _Replan as rp:
                replans += 1
                self._replans += 1
                if replans > self.cfg.safety.max_replans:
                    detail = f"{rp.detail}; {replans - 1} replans did not help"
                    raise MissionAbort(rp.reason, fs.Action.LAND, detail) from None
                plan = self._plan_from_here(goal, rp.reason, rp.detail)

    def _plan_from_here(self, goal: Vec3, reason: fs.Reason, detail: str) -> Any:
        """Hold where we are, let the vehicle settle briefly, plan from the current position."""
        here = self._position()
        self.streamer.set_source(HoldSource(here, self._yaw_rad))
        self._set_state("holding", f"holding to replan ({detail})")
        self.failsafe_status = FailsafeStatus(reason=reason.value, action="replan", detail=detail)
        settle_until = self.clock.now() + 1.5
        while self.clock.now() < settle_until:
            snap = self._tick_checks(phase="hold")
            v = snap.velocity_m_s or (0.0, 0.0, 0.0)
            if float(np.linalg.norm(v)) < 0.15:
                break
            self._sleep(TICK_S)
        start = self._position()
        t0 = self.clock.now()
        try:
            plan = self.planner(self.room_map, start, goal, self.cfg.planner, self.profile, replan=True)
        except TypeError:
            plan = self.planner(self.room_map, start, goal, self.cfg.planner, self.profile)
        except PlanningError as exc:
            self.events.emit("plan", f"replanning failed: {exc}", feasible=False)
            raise MissionAbort(fs.Reason.PLANNER_FAILURE, fs.Action.LAND, str(exc)) from None
        elapsed = self.clock.now() - t0
        self._replan_times_s.append(elapsed)
        self._plan_versions[id(plan)] = self._map_version
        self.events.emit("plan", f"replanned from {tuple(round(c, 2) for c in start)} in {elapsed:.2f} s: "
                         f"{plan.length_m:.2f} m", replan_s=elapsed, reason=reason.value,
                         length_m=plan.length_m)
        self._write_plan("replan", plan)
        self.failsafe_status = FailsafeStatus()
        return plan

    def _hover(self, place: str, goal: Vec3) -> None:
        self._set_state("hover", f"hovering at {place}")
        self.events.emit("state", f"arrived at {place}", position_m=list(self._position()),
                         error_m=float(np.linalg.norm(np.subtract(self._position(), goal))))
        self._arrived = True
        self._follow(HoldSource(goal, self._yaw_rad), goal, phase="hover", radius_m=None,
                     duration_s=self.cfg.mission.hover_s)

    def _land_at_dock(self) -> None:
        self._set_state("landing", "landing at the dock")
        self._land(self.cfg.mission.land_deadline_s)
        self._landed_ok = True

    # ------------------------------------------------------------------ following and watching

    def _follow(self, source: Any, goal: Vec3, *, phase: str, radius_m: float | None,
                duration_s: float | None = None) -> None:
        """Stream ``source`` until it is done and the vehicle is within ``radius_m`` of ``goal``."""
        self._source = source
        self.streamer.set_source(source)
        start = self.clock.now()
        settle_deadline: float | None = None
        while True:
            snap = self._tick_checks(phase=phase)
            now = self.clock.now()
            if isinstance(source, TrajectorySource):
                self.progress = source.progress(now)
                done = source.finished(now)
            else:
                done = duration_s is None or now - start >= duration_s
            if done:
                if radius_m is None:
                    return
                if snap.position_m is not None and np.linalg.norm(np.subtract(snap.position_m, goal)) <= radius_m:
                    return
                settle_deadline = settle_deadline or now + self.cfg.mission.settle_deadline_s
                if now >= settle_deadline:
                    if phase == "leg":
                        raise _Replan(fs.Reason.TRACKING_ERROR, "did not reach the goal after the trajectory")
                    raise MissionAbort(fs.Reason.TRACKING_ERROR, fs.Action.LAND, f"{phase}: goal not reached")
            self._sleep(TICK_S)

    def _tick_checks(self, phase: str) -> Snapshot:
        """One monitoring tick: record, apply operator commands, check failsafes (raises to act)."""
        snap = self._snapshot()
        self._record(snap, phase)
        self._apply_commands(phase)
        ctx = self._context(phase)
        if self._map_version != self._checked_map_version and phase == "leg":
            self._checked_map_version = self._map_version
            ctx = replace(ctx, remaining_path_m=self._remaining_path())
        reason = fs.check(snap, ctx)
        if reason is None:
            return snap
        action = fs.ACTIONS[reason]
        detail = self._describe(reason, snap, ctx)
        now = self.clock.now()
        last = self._last_failsafe
        if last is None or last[0] != (reason, phase) or now - last[1] > 2.0:  # no event spam while it lasts
            self.events.emit("failsafe", f"{reason.value}: {detail} -> {action.value}", reason=reason.value,
                             action=action.value, phase=phase)
            self._failsafes.append(reason.value)
            self._last_failsafe = ((reason, phase), now)
        self.failsafe_status = FailsafeStatus(reason=reason.value, action=action.value, detail=detail)
        if action is fs.Action.REPLAN:
            if phase == "leg":
                raise _Replan(reason, detail)
            if reason is fs.Reason.TRACKING_ERROR:
                return snap  # hovering or climbing: the hold keeps correcting; not a reason to land
            raise MissionAbort(reason, fs.Action.LAND, detail)
        raise MissionAbort(reason, action, detail)

    def _context(self, phase: str) -> fs.Context:
        sp = self.streamer.last_setpoint if self.streamer.running else None
        d = self.dialect
        sp_pos = None if sp is None else sp.position_m
        sp_vel = None if sp is None else sp.velocity_m_s
        ref_ahead = ref_times = None
        source = self._source
        if phase == "leg" and isinstance(source, TrajectorySource) and self.streamer.running:
            now = self.clock.now()
            ref_times = np.linspace(0.0, self.cfg.safety.lookahead_s, 11)
            ref_ahead, ref_vel = source.reference_many(now + ref_times)
            sp_pos = _vec3(ref_ahead[0])
            sp_vel = _vec3(ref_vel[0])
        return fs.Context(
            in_flight=getattr(self, "_in_flight", False),
            control_mode=d.control_mode if self.streamer.running else "",
            expected_modes=frozenset(self._expected_modes),
            fc_failsafe_modes=d.fc_failsafe_modes,
            heartbeat_timeout_s=self.cfg.link.heartbeat_timeout_s,
            telemetry_timeout_s=self.cfg.safety.telemetry_timeout_s,
            setpoint_m=sp_pos,
            setpoint_velocity_m_s=sp_vel,
            reference_ahead_m=ref_ahead,
            reference_times_s=ref_times,
            breach_tolerance_m=self.cfg.safety.breach_tolerance_m,
            tracking_error_max_m=self.cfg.safety.tracking_error_max_m,
            check_tracking=phase in ("leg", "hover"),
            check_clearance=phase == "leg",
            lookahead_s=self.cfg.safety.lookahead_s,
            clearance_fn=lambda pts: self.room_map.clearance_margin(pts, self.profile),
            battery_land_reserve_pct=self.cfg.safety.battery_land_pct,
            battery_min_v=self.cfg.safety.battery_min_v,
        )

    def _describe(self, reason: fs.Reason, snap: Snapshot, ctx: fs.Context) -> str:
        if reason is fs.Reason.HEARTBEAT_LOST:
            return f"no heartbeat for {snap.heartbeat_age_s or 0:.1f} s"
        if reason is fs.Reason.TELEMETRY_STALE:
            return f"local position {snap.age_s('LOCAL_POSITION_NED'):.1f} s old"
        if reason in (fs.Reason.MODE_TAKEOVER, fs.Reason.FC_FAILSAFE):
            return f"mode {snap.mode} (status {snap.system_status})"
        if reason is fs.Reason.BATTERY_LOW:
            return f"battery {snap.battery_pct} % / {snap.battery_v} V"
        if reason is fs.Reason.TRACKING_ERROR and ctx.setpoint_m and snap.position_m:
            return f"tracking error {np.linalg.norm(np.subtract(snap.position_m, ctx.setpoint_m)):.2f} m"
        if reason is fs.Reason.PATH_BLOCKED:
            return "the remaining path is no longer clear (map update)"
        if reason is fs.Reason.PREDICTED_BREACH:
            return f"clearance breach predicted within {ctx.lookahead_s:g} s at {snap.position_m}"
        return reason.value

    def _remaining_path(self) -> np.ndarray | None:
        plan = getattr(self, "_current_plan", None)
        if plan is None:
            return None
        path = np.asarray(plan.path)
        return path[int(self.progress * (len(path) - 1)):]

    def _apply_commands(self, phase: str) -> None:
        while True:
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return
            name = cmd.get("cmd")
            if name == "land":
                raise MissionAbort(None, fs.Action.LAND, "operator land")
            if name == "abort":
                if self.leg == "return":
                    self.events.emit("command", "abort: already returning to the dock")
                    continue
                raise _ReturnHome()
            if name == "goto":
                place = str(cmd["place"])
                raise _Retarget(place, _vec3(self.room_map.resolve(place)))
            if name == "hold":
                self._operator_hold()

    def _operator_hold(self) -> None:
        here = self._position()
        self.streamer.set_source(HoldSource(here, self._yaw_rad))
        self._set_state("holding", "operator hold: waiting for goto, land or abort")
        while True:
            snap = self._snapshot()
            self._record(snap, "hold")
            reason = fs.check(snap, self._context("hold"))
            if reason is not None and fs.ACTIONS[reason] is not fs.Action.REPLAN:
                raise MissionAbort(reason, fs.ACTIONS[reason], self._describe(reason, snap, self._context("hold")))
            try:
                cmd = self._commands.get(timeout=TICK_S)
            except queue.Empty:
                if self.stop.is_set():
                    raise MissionAbort(None, fs.Action.LAND, "daemon stopping") from None
                continue
            name = cmd.get("cmd")
            if name == "land":
                raise MissionAbort(None, fs.Action.LAND, "operator land")
            if name == "abort":
                raise _ReturnHome()
            if name == "goto":
                place = str(cmd["place"])
                raise _Retarget(place, _vec3(self.room_map.resolve(place)))

    def _snapshot(self) -> Snapshot:
        """The latest telemetry; every mission loop reads it each tick, so it also marks liveness."""
        self.last_tick_s = self.clock.now()
        return self.telemetry.snapshot()

    def ticking(self, within_s: float) -> bool:
        """True while the mission loops keep running (read telemetry within ``within_s``)."""
        return self.clock.now() - self.last_tick_s <= within_s

    def _record(self, snap: Snapshot, phase: str) -> None:
        if snap.position_m is None:
            return
        p = snap.position_m
        if getattr(self, "_in_flight", False):
            if self.track and phase == "leg":
                self._flown_m += float(np.linalg.norm(np.subtract(p, self.track[-1])))
            self.track.append(p)
        if phase in ("leg", "hover"):
            sp = self.streamer.last_setpoint
            if sp is not None:
                err = float(np.linalg.norm(np.subtract(p, sp.position_m)))
                self._max_err_m = max(self._max_err_m, err)
            margin = float(self.room_map.clearance_margin(np.asarray([p]), self.profile)[0])
            self._min_clear_m = min(self._min_clear_m, margin)
        if self.stop.is_set() and phase not in ("landing",):
            raise MissionAbort(None, fs.Action.LAND, "daemon stopping")

    # ------------------------------------------------------------------ safe endings

    def _handle_abort(self, exc: MissionAbort) -> None:
        self._abort = exc
        self.events.emit("failsafe", f"abort: {exc.detail} -> {exc.action.value}",
                         reason=exc.reason.value if exc.reason else None, action=exc.action.value)
        self.failsafe_status = FailsafeStatus(reason=exc.reason.value if exc.reason else None,
                                              action=exc.action.value, detail=exc.detail)
        if not self._snapshot().armed and not getattr(self, "_in_flight", False):
            self.streamer.stop()
            return
        if exc.action is fs.Action.YIELD:
            self.streamer.stop()
            self._set_state("aborted", f"yielded control: {exc.detail}")
            self.events.emit("state", "stopped streaming; the flight controller has control")
            if exc.reason is fs.Reason.FC_FAILSAFE:
                self._wait_disarmed(self.cfg.mission.land_deadline_s, command_disarm=False)
            return
        self._set_state("landing", f"landing: {exc.detail}")
        try:
            self._land(self.cfg.mission.land_deadline_s)
        except MissionAbort as again:  # e.g. a pilot takes over during the landing: yield
            if again.action is fs.Action.YIELD:
                self.streamer.stop()
                self.events.emit("state", f"yielded during landing: {again.detail}")

    def _land(self, deadline_s: float) -> None:
        """Hold, command the land mode (retrying), stop streaming once it is in, wait landed + disarmed."""
        d = self.dialect
        here = self._position()
        self.streamer.set_source(HoldSource(here, self._yaw_rad))
        self._expected_modes.add(d.land_mode)
        deadline = self.clock.now() + deadline_s
        try:
            d.set_mode(self.link, self.telemetry, d.land_mode, self.clock.now() + min(15.0, deadline_s))
            self.events.emit("command", f"mode {d.land_mode}")
        except (DialectError, CommandError) as exc:
            self.events.emit("error", f"land mode not confirmed ({exc}); stopping the stream so the flight "
                             "controller's own setpoint-loss action takes over")
        self.streamer.stop()
        self._set_state("landing", "landing")
        self._wait_disarmed(max(1.0, deadline - self.clock.now()), command_disarm=True)

    def _wait_disarmed(self, timeout_s: float, command_disarm: bool) -> None:
        deadline = self.clock.now() + timeout_s
        on_ground_since: float | None = None
        land_sent = self.clock.now()
        while True:
            snap = self._snapshot()
            self._record(snap, "landing")
            if not snap.armed and snap.connected:
                self._in_flight = False
                self.events.emit("state", "landed and disarmed", position_m=list(snap.position_m or ()))
                self._landed_position = snap.position_m
                return
            now = self.clock.now()
            if snap.landed_state == "ON_GROUND":
                on_ground_since = on_ground_since or now
                if command_disarm and now - on_ground_since > 3.0:
                    try:
                        self.link.command_long(400, 0.0)
                    except CommandError as exc:
                        self.events.emit("error", f"disarm: {exc}")
            else:
                on_ground_since = None
            if command_disarm and snap.connected and snap.mode != self.dialect.land_mode and now - land_sent > 2.0:
                land_sent = now  # the link came back (or the command was lost): ask again
                try:
                    self.dialect._set_mode(self.link, self.dialect.land_mode)
                except CommandError:
                    pass  # no ACK yet: retried in 2 s; the link's error counter has it
            if now >= deadline:
                self.events.emit("error", f"not disarmed within {timeout_s:.0f} s (mode {snap.mode}, "
                                 f"{snap.landed_state})")
                return
            self._sleep(0.1)

    # ------------------------------------------------------------------ helpers

    def _check_stop_preflight(self) -> None:
        if self.stop.is_set():
            raise PreflightError("stopped before arming")

    def _position(self) -> Vec3:
        snap = self._snapshot()
        if snap.position_m is not None:
            return snap.position_m
        sp = self.streamer.last_setpoint
        return sp.position_m if sp is not None else tuple(self.room_map.dock)  # type: ignore[return-value]

    def _sleep(self, dt_s: float) -> None:
        self.clock.sleep_until(self.clock.now() + dt_s)

    def _set_state(self, state: str, message: str) -> None:
        if state != self.state or message != self.message:
            self.state, self.message = state, message
            self.events.emit("state", message, state=state)
        try:
            from companion import sdnotify  # optional, written by the console/service engineer

            sdnotify.notify(f"STATUS={state}: {message}")
        except Exception:  # noqa: S110 - optional module: absent or not under systemd
            pass

    def _write_plan(self, leg: str, plan: Any) -> None:
        log_dir = getattr(self, "_log_dir", None)
        if log_dir is None:
            return
        name = {"outbound": "plan-outbound.json", "return": "plan-return.json"}.get(leg)
        if name is None:
            self._replan_count_files = getattr(self, "_replan_count_files", 0) + 1
            name = f"plan-replan-{self._replan_count_files}.json"
        try:
            write_json(Path(log_dir) / name, plan.to_json_dict())
        except OSError as exc:
            self.events.emit("error", f"cannot write {name}: {exc.strerror}")

    def _updated_map(self, obstacles: list[Any]) -> tuple[Any, dict[str, Any]]:
        with self._lock:
            raw = self._map_raw
        if raw is None:
            try:
                raw = yaml.safe_load(Path(self.map_path).read_text())
            except (OSError, yaml.YAMLError) as exc:
                raise MapError(self.map_path, "", f"cannot reload for map_update: {exc}", has_value=False) from None
        new_raw = copy.deepcopy(raw)
        new_raw.setdefault("obstacles", [])
        new_raw["obstacles"] = list(new_raw["obstacles"] or [])
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, dict):
                raise MapError("map_update", f"obstacles[{i}]", "must be a mapping", ob)
            ob = dict(ob)
            index = ob.pop("index", None)
            if index is None:
                new_raw["obstacles"].append(ob)
            elif isinstance(index, int) and 0 <= index < len(new_raw["obstacles"]):
                new_raw["obstacles"][index] = ob
            else:
                raise MapError("map_update", f"obstacles[{i}].index", "no such obstacle", index)
        return parse_map(new_raw, source=f"{self.map_path} (+map_update)", profile=self.profile), new_raw

    def _stats_reset(self) -> None:
        self._in_flight = False
        self._expected_modes = set()
        self._flown_m = 0.0
        self._max_err_m = 0.0
        self._min_clear_m = math.inf
        self._replans = 0
        self._replan_times_s = []
        self._failsafes = []
        self._last_failsafe = None
        self._planned_length_m = None
        self._planned_energy_j = None
        self._arrived = False
        self._operator_abort = False
        self._landed_ok = False
        self._landed_position = None
        self._param_reports = []
        self._dock = _vec3(self.room_map.dock)
        self.track.clear()

    def _finish(self, result: str, code: int, reason: str) -> Outcome:
        if not self._snapshot().armed:
            self.streamer.stop()
        state = {"completed": "completed", "aborted": "aborted", "refused": "failed"}[result]
        snap = self._snapshot()
        intervals = np.asarray(self.streamer.stats().intervals_s)
        period = self.streamer.period_s
        alignment = getattr(self, "alignment", None)
        summary: dict[str, Any] = {
            "result": result,
            "exit_reason": reason,
            "exit_code": code,
            "map": self.room_map.name,
            "map_path": self.map_path,
            "place": self.target,
            "dialect": self.dialect.name,
            "frame": {"origin_m": list(alignment.origin_m) if alignment else None,
                      "yaw_deg": alignment.yaw_deg if alignment else None},
            "planned_length_m": self._planned_length_m,
            "flown_length_m": round(self._flown_m, 3),
            "max_tracking_error_m": round(self._max_err_m, 3),
            "min_clearance_m": None if not math.isfinite(self._min_clear_m) else round(self._min_clear_m, 3),
            "duration_s": round(self.clock.now() - self._mission_t0, 2),
            "energy_j": self._planned_energy_j,
            "battery_energy_used_j": snap.battery_energy_used_j,
            "battery_pct_end": snap.battery_pct,
            "arrived": self._arrived,
            "landed_position_m": list(self._landed_position) if self._landed_position else None,
            "replans": self._replans,
            "replan_times_s": [round(t, 3) for t in self._replan_times_s],
            "failsafes": self._failsafes,
            "failsafe_params": [{"name": r.name, "value": r.value, "ok": r.ok, "note": r.note}
                                for r in self._param_reports],
            "setpoints": {
                "rate_hz": self.cfg.setpoints.rate_hz,
                "sent": self.streamer.stats().sent,
                "interval_error_p50_ms": float(np.percentile(np.abs(intervals - period), 50) * 1e3)
                if len(intervals) else None,
                "interval_error_p99_ms": float(np.percentile(np.abs(intervals - period), 99) * 1e3)
                if len(intervals) else None,
            },
            "link": {"loss_pct": self.link.stats().loss_pct, "errors": self.link.stats().errors,
                     "signing": self.link.stats().signing},
        }
        self.events.emit("summary", f"{result}: {reason}", **{k: v for k, v in summary.items()
                                                             if k in ("result", "exit_reason", "flown_length_m")})
        self._set_state(state, f"{result}: {reason}")
        return Outcome(result, code, reason, summary)
