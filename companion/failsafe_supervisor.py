"""The failsafe supervisor: builds the failsafe context, runs the predicates, decides what the mission does.

:mod:`companion.failsafe` holds the pure predicates and the reason -> action table; this module adds what
the mission's phase changes about that (a tracking error while hovering is corrected by the hold, not by
a landing; a replan is only possible on a leg), the human-readable detail, and the event log entry (once
per reason and phase, not at every tick while it lasts). Pure apart from the event log; times come in.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from companion import failsafe as fs
from companion.config import Config
from companion.flightlog import EventLog
from companion.setpoints import RoomSetpoint, Source, TrajectorySource
from companion.telemetry import Snapshot

Vec3 = tuple[float, float, float]
REPEAT_EVENT_AFTER_S = 2.0  # the same reason in the same phase is logged again only after this long


class Phase(enum.StrEnum):
    """What the vehicle is doing while the failsafes are checked."""

    TAKEOFF = "takeoff"
    LEG = "leg"
    HOVER = "hover"
    HOLD = "hold"
    LANDING = "landing"


class Response(enum.Enum):
    """What the mission does about a tripped failsafe."""

    CONTINUE = "continue"  # keep going (the hold corrects it)
    REPLAN = "replan"  # hold, plan again from here, continue the leg
    LAND = "land"  # hold, land where it is
    YIELD = "yield"  # stop streaming at once: the flight controller (or a pilot) has control


@dataclass(frozen=True)
class Verdict:
    reason: fs.Reason
    action: fs.Action  # the documented action of the reason (companion.failsafe.ACTIONS)
    response: Response  # what the mission does in this phase
    detail: str


def respond(reason: fs.Reason, phase: Phase) -> Response:
    """The documented action, adapted to the phase (pure)."""
    action = fs.ACTIONS[reason]
    if action is fs.Action.REPLAN:
        if phase is Phase.LEG:
            return Response.REPLAN
        if reason is fs.Reason.TRACKING_ERROR:
            return Response.CONTINUE  # hovering or climbing: the hold keeps correcting; not a reason to land
        return Response.LAND
    if action is fs.Action.YIELD:
        return Response.YIELD
    return Response.LAND


def describe(reason: fs.Reason, snap: Snapshot, ctx: fs.Context) -> str:
    """One line for the operator: what tripped, with the measured number."""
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
    if reason is fs.Reason.SENSOR_TIMEOUT:
        return ctx.sensor_timeout_detail or "no sensor data"
    if reason is fs.Reason.PREDICTED_BREACH:
        return f"clearance breach predicted within {ctx.lookahead_s:g} s at {snap.position_m}"
    return reason.value


@dataclass(frozen=True)
class Expectation:
    """What the mission expects of the vehicle right now (the mission's side of the context)."""

    phase: Phase
    in_flight: bool
    streaming: bool  # our setpoints are flying the vehicle
    setpoint: RoomSetpoint | None
    source: Source | None
    expected_modes: frozenset[str]
    remaining_path_m: np.ndarray | None = None  # set once after a map update, on a leg
    sensor_timeout_detail: str | None = None  # sensing decided its failsafe (no scans for sensing.timeout_s)


class FailsafeSupervisor:
    def __init__(self, cfg: Config, control_mode: str, fc_failsafe_modes: frozenset[str],
                 clearance_fn: Callable[[np.ndarray], np.ndarray], events: EventLog):
        self.cfg = cfg
        self.control_mode = control_mode
        self.fc_failsafe_modes = fc_failsafe_modes
        self.clearance_fn = clearance_fn
        self.events = events
        self.tripped: list[str] = []  # reason values, in order, one per logged trip
        self._last: tuple[tuple[fs.Reason, Phase], float] | None = None

    def reset(self) -> None:
        self.tripped = []
        self._last = None

    def context(self, exp: Expectation, now_s: float, position_age_s: float = 0.0) -> fs.Context:
        """The failsafe context at ``now_s``. On a leg the reference is taken at the time the position was
        measured (``position_age_s`` ago), so a late position is compared with where the vehicle was told
        to be then, not with a reference that has moved on (which once predicted a breach from a position
        0.6 s old during a link cut); the look-ahead grows by the same age."""
        sp = exp.setpoint if exp.streaming else None
        sp_pos = None if sp is None else sp.position_m
        sp_vel = None if sp is None else sp.velocity_m_s
        ref_ahead = ref_times = None
        safety = self.cfg.safety
        if exp.phase is Phase.LEG and isinstance(exp.source, TrajectorySource) and exp.streaming:
            ref_times = np.linspace(0.0, safety.lookahead_s + position_age_s, 11)
            ref_ahead, ref_vel = exp.source.reference_many(now_s - position_age_s + ref_times)
            sp_pos = _vec3(ref_ahead[0])
            sp_vel = _vec3(ref_vel[0])
        return fs.Context(
            in_flight=exp.in_flight,
            control_mode=self.control_mode if exp.streaming else "",
            expected_modes=exp.expected_modes,
            fc_failsafe_modes=self.fc_failsafe_modes,
            heartbeat_timeout_s=self.cfg.link.heartbeat_timeout_s,
            telemetry_timeout_s=safety.telemetry_timeout_s,
            setpoint_m=sp_pos,
            setpoint_velocity_m_s=sp_vel,
            reference_ahead_m=ref_ahead,
            reference_times_s=ref_times,
            breach_tolerance_m=safety.breach_tolerance_m,
            tracking_error_max_m=safety.tracking_error_max_m,
            check_tracking=exp.phase in (Phase.LEG, Phase.HOVER),
            check_clearance=exp.phase is Phase.LEG,
            lookahead_s=safety.lookahead_s,
            clearance_fn=self.clearance_fn,
            battery_land_reserve_pct=safety.battery_land_pct,
            battery_min_v=safety.battery_min_v,
            remaining_path_m=exp.remaining_path_m,
            sensor_timeout_detail=exp.sensor_timeout_detail,
        )

    def check(self, snap: Snapshot, exp: Expectation, now_s: float, *, log: bool = True) -> Verdict | None:
        """Run the chain; None when all is well, else the verdict (logged once per reason and phase,
        unless ``log`` is False: the operator hold reports only what ends it)."""
        age_s = snap.age_s("LOCAL_POSITION_NED")  # beyond the telemetry timeout the stale check acts first
        ctx = self.context(exp, now_s, min(age_s, self.cfg.safety.telemetry_timeout_s) if math.isfinite(age_s) else 0.0)
        reason = fs.check(snap, ctx)
        if reason is None:
            return None
        verdict = Verdict(reason, fs.ACTIONS[reason], respond(reason, exp.phase), describe(reason, snap, ctx))
        key = (reason, exp.phase)
        if log and (self._last is None or self._last[0] != key or now_s - self._last[1] > REPEAT_EVENT_AFTER_S):
            self.events.emit("failsafe", f"{reason.value}: {verdict.detail} -> {verdict.action.value}",
                             reason=reason.value, action=verdict.action.value, phase=exp.phase.value)
            self.tripped.append(reason.value)
            self._last = (key, now_s)
        return verdict


def _vec3(p: np.ndarray) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]))
