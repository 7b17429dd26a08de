"""What one mission's steps share: the parts, the mission's own data, and the monitoring tick.

A :class:`Flight` lives for one mission (``Executor.fly``). Its :meth:`Flight.tick` is the mission
thread's heartbeat: read telemetry (which refreshes the liveness the service watchdog is fed from),
record it, apply queued operator commands, run the failsafe supervisor; it raises to change course
(:class:`MissionAbort`, :class:`Replan`, :class:`Retarget`, :class:`ReturnHome`).
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion import failsafe as fs
from companion.actions import VehicleActions
from companion.clock import Clock
from companion.commands import Abort, Goto, Hold, Land, MissionCommand
from companion.config import Config
from companion.failsafe_supervisor import Expectation, FailsafeSupervisor, Phase, Response
from companion.flightlog import EventLog, write_json
from companion.governed import GovernedSource
from companion.interfaces import Plan, Planner, TelemetrySource
from companion.map_updates import MapHolder
from companion.mission_state import Leg, MissionState, StateBoard
from companion.perception import Decision, Reaction
from companion.recorder import FlightRecorder
from companion.sensing import SensingRuntime
from companion.setpoints import HoldSource, Source
from companion.status import FailsafeStatus
from companion.streamer import Streamer
from companion.supervisor import Liveness
from companion.telemetry import Snapshot
from mission.frames import FrameAlignment

Vec3 = tuple[float, float, float]
TICK_S = 0.1  # monitoring period: failsafes are checked at 10 Hz (setpoints stream on their own)
SENSED_PHASES = (Phase.LEG, Phase.HOVER, Phase.HOLD)


class PreflightError(Exception):
    """Refused before arming (nothing armed): exit 2."""


class MissionAbort(Exception):
    def __init__(self, reason: fs.Reason | None, action: fs.Action, detail: str):
        super().__init__(detail)
        self.reason = reason
        self.action = action
        self.detail = detail


class Replan(Exception):
    def __init__(self, reason: fs.Reason, detail: str):
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


class Retarget(Exception):
    def __init__(self, place: str, goal_m: Vec3):
        super().__init__(place)
        self.place = place
        self.goal_m = goal_m


class ReturnHome(Exception):
    pass


class Retreat(Exception):
    """Sensing: back away to ``setpoint_m`` (room frame, m), then hold."""

    def __init__(self, setpoint_m: Vec3, detail: str):
        super().__init__(detail)
        self.setpoint_m = setpoint_m
        self.detail = detail


class SenseReplan(Exception):
    """Sensing: replan around unmapped obstacles (the ``map_update`` obstacle list)."""

    def __init__(self, obstacles: list[dict[str, object]], detail: str):
        super().__init__(detail)
        self.obstacles = obstacles
        self.detail = detail


class Blocked(Exception):
    """Sensing: blocked too long; return to the dock (``land_at_m`` None) or land at ``land_at_m``."""

    def __init__(self, detail: str, land_at_m: Vec3 | None):
        super().__init__(detail)
        self.detail = detail
        self.land_at_m = land_at_m


def vec3(p: object) -> Vec3:
    q = np.asarray(p, dtype=float)
    return (float(q[0]), float(q[1]), float(q[2]))


@dataclass(frozen=True)
class Parts:
    """The long-lived parts a mission works with (built once by the executor)."""

    cfg: Config
    actions: VehicleActions
    telemetry: TelemetrySource
    streamer: Streamer
    maps: MapHolder
    board: StateBoard
    commands: queue.Queue[MissionCommand]
    events: EventLog
    clock: Clock
    planner: Planner
    stop: threading.Event
    liveness: Liveness
    sensing: SensingRuntime | None = None


@dataclass
class Flight:
    """One mission: the parts, the per-mission recorder and supervisor, and what the steps found out."""

    parts: Parts
    recorder: FlightRecorder
    failsafes: FailsafeSupervisor
    place: str
    origin_m: Vec3 | None = None
    log_dir: Path | None = None
    goal_m: Vec3 = (0.0, 0.0, 0.0)
    dock_m: Vec3 = (0.0, 0.0, 0.0)
    plans: dict[str, Plan | None] = field(default_factory=dict)
    alignment: FrameAlignment | None = None
    # the frame an earlier flight of this executor aligned at the dock, while the flight controller's local
    # origin has stayed where it was (no reboot, no link loss since): used again instead of re-aligning
    kept_alignment: FrameAlignment | None = None
    yaw_rad: float = 0.0
    source: Source | None = None
    in_flight: bool = False
    armed_by_us: bool = False
    operator_abort: bool = False
    expected_modes: set[str] = field(default_factory=set)
    current_plan: Plan | None = None
    planned_path: np.ndarray | None = None
    plan_versions: dict[int, int] = field(default_factory=dict)
    checked_map_version: int = 0
    replan_files: int = 0
    started_s: float = 0.0
    decision: Decision | None = None  # the sensing decision of the last tick (None: sensing off)
    sensing_paused: bool = False  # flying to a landing spot: decisions are not acted on
    sensing_abort: str | None = None  # blocked: returned to the dock instead of reaching the place

    # ------------------------------------------------------------------ reading and waiting

    def snapshot(self) -> Snapshot:
        """The latest telemetry; the mission loops read it every tick, so it also marks liveness."""
        self.parts.liveness.beat()
        return self.parts.telemetry.snapshot()

    def position(self) -> Vec3:
        snap = self.snapshot()
        if snap.position_m is not None:
            return snap.position_m
        sp = self.parts.streamer.last_setpoint
        return sp.position_m if sp is not None else vec3(self.parts.maps.room_map.dock)

    def sleep(self, dt_s: float) -> None:
        clock = self.parts.clock
        clock.sleep_until(clock.now() + dt_s)

    def wait_tick(self) -> None:
        """Until the next monitoring tick, ``TICK_S`` from now, or sooner: when sensing is on, as soon as a new
        obstacle scan has been through perception, so that a braking decision follows the scan it needs by
        its compute, not by up to a whole tick (a 10 Hz tick alone added 0-100 ms to the reaction)."""
        clock, rt = self.parts.clock, self.parts.sensing
        if rt is None:
            clock.sleep_until(clock.now() + TICK_S)
            return
        clock.sleep_until(clock.now() + TICK_S, rt.scan_arrived)
        rt.scan_arrived.clear()  # the tick that follows decides on it (and on any scan that comes meanwhile)

    def now(self) -> float:
        return self.parts.clock.now()

    def set_state(self, state: MissionState, message: str) -> None:
        self.parts.board.set(state, message)

    def set_failsafe(self, status: FailsafeStatus) -> None:
        self.parts.board.update(failsafe=status)

    def emit(self, kind: str, message: str, **extra: object) -> None:
        self.parts.events.emit(kind, message, **extra)

    # ------------------------------------------------------------------ the monitoring tick

    def record(self, snap: Snapshot, phase: Phase) -> None:
        measure = phase in (Phase.LEG, Phase.HOVER)
        clearance = None
        if measure and snap.position_m is not None:
            room_map = self.parts.maps.room_map
            clearance = float(room_map.clearance_margin(np.asarray([snap.position_m]), self.parts.maps.profile)[0])
        sp = self.parts.streamer.last_setpoint
        self.recorder.sample(snap, in_flight=self.in_flight, on_leg=phase is Phase.LEG, measure=measure,
                             setpoint_m=None if sp is None else sp.position_m, clearance_m=clearance)
        if snap.position_m is None:
            return
        if self.parts.stop.is_set() and phase is not Phase.LANDING:
            raise MissionAbort(None, fs.Action.LAND, "daemon stopping")

    def expectation(self, phase: Phase, remaining_path_m: np.ndarray | None = None) -> Expectation:
        streamer = self.parts.streamer
        d = self.decision
        return Expectation(phase=phase, in_flight=self.in_flight, streaming=streamer.running,
                           setpoint=streamer.last_setpoint, source=self.source,
                           expected_modes=frozenset(self.expected_modes), remaining_path_m=remaining_path_m,
                           sensor_timeout_detail=d.detail if d is not None and d.action is Reaction.FAILSAFE
                           else None)

    def sense(self, snap: Snapshot, phase: Phase) -> Decision | None:
        """One sensing decision for this tick (legs, hover, holds), kept in :attr:`decision`."""
        rt = self.parts.sensing
        self.decision = None
        if rt is None or phase not in SENSED_PHASES or snap.position_m is None:
            return None
        now = self.now()
        path = None
        if phase is Phase.LEG and isinstance(self.source, GovernedSource):
            path = np.vstack([np.asarray(snap.position_m, dtype=float)[None, :], self.source.path_ahead(now)])
        self.decision = rt.react(now, snap.position_m, snap.velocity_m_s or (0.0, 0.0, 0.0), path,
                                 self.parts.maps.profile.v_max_m_s, in_flight=self.in_flight,
                                 return_feasible=self.parts.board.now.leg is not Leg.RETURN)
        return self.decision

    def tick(self, phase: Phase) -> Snapshot:
        """One monitoring tick: record, apply operator commands, check failsafes (raises to act)."""
        snap = self.snapshot()
        self.record(snap, phase)
        self.apply_commands()
        self.sense(snap, phase)
        remaining = None
        version = self.parts.maps.version
        if version != self.checked_map_version and phase is Phase.LEG:
            self.checked_map_version = version
            remaining = self.remaining_path()
        verdict = self.failsafes.check(snap, self.expectation(phase, remaining), self.now())
        if verdict is None:
            return snap
        self.set_failsafe(FailsafeStatus(reason=verdict.reason.value, action=verdict.action.value,
                                         detail=verdict.detail))
        if verdict.response is Response.REPLAN:
            raise Replan(verdict.reason, verdict.detail)
        if verdict.response is Response.CONTINUE:
            return snap
        action = fs.Action.YIELD if verdict.response is Response.YIELD else fs.Action.LAND
        raise MissionAbort(verdict.reason, action, verdict.detail)

    def remaining_path(self) -> np.ndarray | None:
        plan = self.current_plan
        if plan is None:
            return None
        path = np.asarray(plan.path)
        return path[int(self.parts.board.now.progress * (len(path) - 1)):]

    # ------------------------------------------------------------------ operator commands

    def _raise_for(self, cmd: MissionCommand) -> None:
        if isinstance(cmd, Land):
            raise MissionAbort(None, fs.Action.LAND, "operator land")
        if isinstance(cmd, Goto):
            raise Retarget(cmd.place, vec3(self.parts.maps.room_map.resolve(cmd.place)))

    def apply_commands(self) -> None:
        while True:
            try:
                cmd = self.parts.commands.get_nowait()
            except queue.Empty:
                return
            self._raise_for(cmd)
            if isinstance(cmd, Abort):
                if self.parts.board.now.leg is Leg.RETURN:
                    self.emit("command", "abort: already returning to the dock")
                    continue
                raise ReturnHome()
            if isinstance(cmd, Hold):
                self.operator_hold()

    def operator_hold(self) -> None:
        """Hold where it is until goto, land or abort (or a failsafe that is not a replan)."""
        here = self.position()
        self.parts.streamer.set_source(HoldSource(here, self.yaw_rad))
        self.set_state(MissionState.HOLDING, "operator hold: waiting for goto, land or abort")
        while True:
            snap = self.snapshot()
            self.record(snap, Phase.HOLD)
            verdict = self.failsafes.check(snap, self.expectation(Phase.HOLD), self.now(), log=False)
            if verdict is not None and verdict.action is not fs.Action.REPLAN:
                raise MissionAbort(verdict.reason, verdict.action, verdict.detail)
            try:
                cmd = self.parts.commands.get(timeout=TICK_S)
            except queue.Empty:
                if self.parts.stop.is_set():
                    raise MissionAbort(None, fs.Action.LAND, "daemon stopping") from None
                continue
            self._raise_for(cmd)
            if isinstance(cmd, Abort):
                raise ReturnHome()

    # ------------------------------------------------------------------ plan files

    def write_plan(self, leg: str, plan: Plan) -> None:
        if self.log_dir is None:
            return
        name = {"outbound": "plan-outbound.json", "return": "plan-return.json"}.get(leg)
        if name is None:
            self.replan_files += 1
            name = f"plan-replan-{self.replan_files}.json"
        try:
            write_json(Path(self.log_dir) / name, plan.to_json_dict())
        except OSError as exc:
            self.emit("error", f"cannot write {name}: {exc.strerror}")
