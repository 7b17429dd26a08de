"""The mission executor: a short loop over named steps, and the operator's entry points.

One mission is preflight -> wait armable -> align -> arm + take off -> legs (outbound, hover, return) ->
land at the dock, each step living with its own part (:mod:`companion.step_preflight`,
:mod:`companion.step_flight`, :mod:`companion.step_landing`). They share a
:class:`~companion.flight_context.Flight` and talk to the vehicle only through the vehicle actions
(:mod:`companion.actions`), the telemetry store and the setpoint streamer. Operator commands arrive as
typed values (:mod:`companion.commands`) through :meth:`Executor.submit` from the control thread and are
applied by the mission thread at its next tick.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from companion import failsafe as fs
from companion import heap
from companion.actions import VehicleActions
from companion.clock import Clock
from companion.commands import (
    Abort,
    FrameCheck,
    Goto,
    Hold,
    Land,
    MapUpdate,
    MissionCommand,
    Reply,
    Teach,
    command_name,
)
from companion.config import Config
from companion.dialects.base import Dialect, DialectError
from companion.energy_meter import EnergyMeter
from companion.failsafe_supervisor import FailsafeSupervisor
from companion.flight_context import Flight, MissionAbort, Parts, PreflightError, vec3
from companion.flight_summary import FlightSummary, LinkSummary, MissionResult
from companion.flightlog import EventLog
from companion.ground import GroundTools
from companion.interfaces import Link, Planner, TelemetrySource
from companion.map_updates import MapHolder
from companion.mission_state import AT_REST, MissionState, StateBoard
from companion.planning import PlanningError, plan_leg, with_vehicle
from companion.recorder import Ending, EnergySource, FlightRecorder
from companion.sensing import SensingRuntime
from companion.status import MissionStatus
from companion.step_flight import fly_legs
from companion.step_landing import handle_abort, land_at_dock
from companion.step_preflight import align, check_before_arming, wait_armable
from companion.step_sensing import sensing_ready
from companion.step_takeoff import arm_and_takeoff
from companion.streamer import Streamer
from companion.supervisor import Liveness
from mission.errors import MapError
from mission.frames import FrameAlignment
from mission.roommap import RoomMap

from . import views

log = logging.getLogger(__name__)

EXIT_COMPLETED, EXIT_ABORTED, EXIT_BAD_INPUT = 0, 1, 2


@dataclass(frozen=True)
class Step:
    name: str
    run: Callable[[Flight], None]


STEPS: tuple[Step, ...] = (
    Step("preflight", check_before_arming),
    Step("wait_armable", wait_armable),
    Step("align", align),
    Step("sensing_ready", sensing_ready),
    Step("arm_and_takeoff", arm_and_takeoff),
    Step("legs", fly_legs),
    Step("land_at_dock", land_at_dock),
)


@dataclass(frozen=True)
class Outcome:
    result: MissionResult
    exit_code: int
    reason: str
    flight_summary: FlightSummary

    @property
    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` object."""
        return self.flight_summary.to_dict()


class Executor:
    def __init__(self, cfg: Config, link: Link, telemetry: TelemetrySource, dialect: Dialect, room_map: RoomMap,
                 map_path: str, events: EventLog, clock: Clock, *, planner: Planner = plan_leg,
                 stop: threading.Event | None = None, origin_m: tuple[float, float, float] | None = None,
                 energy: Callable[[], EnergySource] | None = None,
                 notify: Callable[[str], object] | None = None):
        self.cfg = cfg
        self.link = link
        self.telemetry = telemetry
        self.dialect = dialect
        self.events = events
        self.clock = clock
        self.stop = stop or threading.Event()
        self.origin_m = origin_m if origin_m is not None else cfg.frame.origin_m
        self.profile = cfg.safety.safety_profile
        self.maps = MapHolder(room_map, map_path, self.profile)
        self.streamer = Streamer(link, clock, lambda: self.telemetry.alignment, dialect.setpoint_type_mask,
                                 cfg.setpoints.rate_hz, realtime_priority=cfg.setpoints.realtime_priority)
        self.liveness = Liveness(clock)
        self.board = StateBoard(events, notify)
        self._energy = energy or (lambda: EnergyMeter(cfg.vehicle_model))  # the vehicle model, whole flight
        self._commands: queue.Queue[MissionCommand] = queue.Queue()
        self.sensing = (SensingRuntime(cfg.sensing, self.profile, events, lambda: self.maps.room_map)
                        if cfg.sensing.enabled else None)
        self.parts = Parts(cfg, VehicleActions(link, telemetry, dialect, clock, self.stop), telemetry,
                           self.streamer, self.maps, self.board, self._commands, events, clock,
                           with_vehicle(planner, cfg.vehicle_model), self.stop, self.liveness, self.sensing)
        self.flight: Flight | None = None
        # the frame the first flight aligned at the dock, kept for the next ones (see forget_alignment)
        self.kept_alignment: FrameAlignment | None = None
        self._t0 = clock.now()
        self.ground = GroundTools(cfg, telemetry, self.maps, clock, events, self._flight_frame)

    @property
    def state(self) -> MissionState:
        return self.board.now.state

    @property
    def room_map(self) -> RoomMap:
        return self.maps.room_map

    @property
    def map_path(self) -> str:
        return self.maps.map_path

    # ------------------------------------------------------------------ public (control thread)

    def submit(self, cmd: MissionCommand) -> Reply:
        """Validate an operator command and queue it (a map update, teach and frame_check at once)."""
        if isinstance(cmd, Teach | FrameCheck):
            return self.ground.handle(cmd)
        flying = self.state not in AT_REST
        name = command_name(cmd).value
        if isinstance(cmd, MapUpdate):
            try:
                self.maps.apply(cmd.obstacles)
            except MapError as exc:
                return Reply.refused(str(exc))
            self.events.emit("command", f"map updated: {len(cmd.obstacles)} obstacle(s)",
                             obstacles=list(cmd.obstacles))
            return Reply.accepted()
        if isinstance(cmd, Goto):
            try:
                self.room_map.resolve(cmd.place)
            except Exception as exc:  # MapError / PlanningInputError: the message says what is wrong
                return Reply.refused(str(exc))
            link = self.link.stats()
            if not flying and not link.connected:  # an autopilot rebooting, a cable off: nothing to fly with
                age = "" if link.heartbeat_age_s is None else f" for {link.heartbeat_age_s:.1f} s"
                return Reply.refused(f"goto {cmd.place}: no autopilot heartbeat{age} on {self.link.url}")
        elif isinstance(cmd, Hold | Land | Abort) and not flying:
            return Reply.refused(f"{name}: no mission in progress")
        self._commands.put(cmd)
        self.events.emit("command", f"operator {name}" + (f" {cmd.place}" if isinstance(cmd, Goto) else ""))
        return Reply.accepted()

    def _flight_frame(self) -> tuple[FrameAlignment, float] | None:
        f = self.flight
        return None if f is None or f.alignment is None else (f.alignment, f.started_s)

    def next_goto(self, timeout_s: float) -> Goto | None:
        """Daemon idle loop: wait for a ``goto`` (other commands are meaningless while idle)."""
        try:
            cmd = self._commands.get(timeout=timeout_s)
        except queue.Empty:
            return None
        return cmd if isinstance(cmd, Goto) else None

    def status(self) -> MissionStatus:
        """The MissionStatus now (never counts as mission progress for the watchdog)."""
        src = views.ViewSources(self.link, self.telemetry, self.streamer, self.dialect.name, self.profile)
        status = views.mission_status(src, self.board.now, self.room_map, self.map_path, self.clock.now(), self._t0)
        return status if self.sensing is None else views.with_sensing(status, self.sensing)

    def plan_view(self) -> dict[str, Any]:
        f = self.flight
        return views.plan_view(self.map_path, None if f is None else f.planned_path,
                               () if f is None else list(f.recorder.track))

    def idle(self) -> None:
        """Back to idle after a mission (the daemon waits for the next goto)."""
        self.board.idle()

    # ------------------------------------------------------------------ the mission

    def fly(self, place_spec: str, log_dir: Path | None = None) -> Outcome:
        """Fly one mission to ``place_spec`` and back; never raises for vehicle-side problems."""
        supervisor = FailsafeSupervisor(self.cfg, self.dialect.control_mode, self.dialect.fc_failsafe_modes,
                                        lambda pts: self.room_map.clearance_margin(pts, self.profile), self.events)
        f = Flight(self.parts, FlightRecorder(self._energy()), supervisor, place_spec, origin_m=self.origin_m,
                   log_dir=log_dir, started_s=self.clock.now(), kept_alignment=self.kept_alignment)
        self.flight = f
        self.streamer.reset_stats()  # summary.json's setpoint figures are this flight's
        self.board.reset(place_spec)
        try:
            f.goal_m = vec3(self.room_map.resolve(place_spec))
            f.dock_m = vec3(self.room_map.dock)
            for step in STEPS:
                log.debug("mission step %s", step.name)
                step.run(f)
            if f.operator_abort:
                return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED,
                                    "operator abort: returned to the dock and landed")
            if f.sensing_abort is not None:
                return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED,
                                    f"blocked: returned to the dock and landed ({f.sensing_abort})")
            if not f.recorder.arrived:
                return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED, "never reached the place")
            return self._finish(f, MissionResult.COMPLETED, EXIT_COMPLETED, "completed")
        except (PreflightError, PlanningError, MapError) as exc:
            return self._refuse(f, str(exc), EXIT_BAD_INPUT)
        except MissionAbort as exc:
            handle_abort(f, exc)
            return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED, exc.reason.value if exc.reason else exc.detail)
        except DialectError as exc:
            if not f.armed_by_us or not f.snapshot().armed:
                return self._refuse(f, str(exc), EXIT_BAD_INPUT if not f.armed_by_us else EXIT_ABORTED)
            handle_abort(f, MissionAbort(None, fs.Action.LAND, str(exc)))
            return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED, str(exc))
        except Exception as exc:  # a bug: never leave the vehicle flying on its last setpoint
            log.exception("mission failed")
            self.events.emit("error", f"internal error: {type(exc).__name__}: {exc}")
            if f.snapshot().armed:
                handle_abort(f, MissionAbort(None, fs.Action.LAND, f"internal error: {exc}"))
            self.streamer.stop()
            return self._finish(f, MissionResult.ABORTED, EXIT_ABORTED, f"internal error: {type(exc).__name__}: {exc}")

    def _refuse(self, f: Flight, reason: str, code: int) -> Outcome:
        self.events.emit("error", f"refused: {reason}")
        self.streamer.stop()
        return self._finish(f, MissionResult.REFUSED, code, reason)

    def forget_alignment(self) -> None:
        """The flight controller may have moved its local origin (it rebooted, or the link was lost): the next
        flight aligns at the dock again."""
        if self.kept_alignment is not None:
            self.kept_alignment = None
            self.events.emit("state", "frame forgotten: the next flight aligns at the dock again")

    def _finish(self, f: Flight, result: MissionResult, code: int, reason: str) -> Outcome:
        if f.alignment is not None and self.origin_m is None:
            # Re-aligning at the dock before every flight would take where the last one landed (within the
            # arrival radius) for the dock, and those errors add up flight after flight: the twelfth flight
            # of a daemon touched a wall (bench/web_jitter.py, 17 Dec). The local origin does not move.
            self.kept_alignment = f.alignment
        if not f.snapshot().armed:
            self.streamer.stop()
        heap.release_after_flight()
        state = {MissionResult.COMPLETED: MissionState.COMPLETED, MissionResult.ABORTED: MissionState.ABORTED,
                 MissionResult.REFUSED: MissionState.FAILED}[result]
        snap = f.snapshot()
        f.recorder.energy.update(snap)
        f.recorder.failsafes = list(f.failsafes.tripped)
        lstats = self.link.stats()
        end = Ending(
            result=result, exit_code=code, reason=reason, final_state=state.value,
            duration_s=self.clock.now() - f.started_s, battery_pct_end=snap.battery_pct,
            frame_origin_m=None if f.alignment is None else vec3(f.alignment.origin_m),
            frame_yaw_deg=None if f.alignment is None else f.alignment.yaw_deg,
            setpoints=self.streamer.summary(),
            link=LinkSummary(loss_pct=lstats.loss_pct, errors=lstats.errors, signing=lstats.signing))
        summary = f.recorder.summary(end, map_name=self.room_map.name, map_path=self.map_path,
                                     place=self.board.now.target, dialect=self.dialect.name)
        if self.sensing is not None:
            summary = replace(summary, sensing=self.sensing.record.summary())
            self.sensing.write_log(f.log_dir)
        self.events.emit("summary", f"{result.value}: {reason}", result=result.value, exit_reason=reason,
                         flown_length_m=summary.flown_length_m)
        self.board.set(state, f"{result.value}: {reason}")
        return Outcome(result, code, reason, summary)

