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
from dataclasses import dataclass, replace

import numpy as np

from companion import failsafe as fs
from companion import tracking as trk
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
        self.tracking_tolerances = tracking_tolerances(cfg.safety.tracking_error_max_m)
        self._tracking = trk.TrackingState()
        self._tracking_key: tuple[Phase, int] | None = None
        self.worst = TrackingWorst()
        self._v_low_since_s: float | None = None  # the pack's voltage below safety.battery_min_v since then

    def reset(self) -> None:
        self.tripped = []
        self._last = None
        self._v_low_since_s = None
        self._tracking, self._tracking_key = trk.TrackingState(), None
        self.worst = TrackingWorst()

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
            battery_low_hold_s=safety.battery_low_hold_s,
            battery_v_low_s=0.0 if self._v_low_since_s is None else now_s - self._v_low_since_s,
            remaining_path_m=exp.remaining_path_m,
            sensor_timeout_detail=exp.sensor_timeout_detail,
        )

    def check(self, snap: Snapshot, exp: Expectation, now_s: float, *, log: bool = True) -> Verdict | None:
        """Run the chain; None when all is well, else the verdict (logged once per reason and phase,
        unless ``log`` is False: the operator hold reports only what ends it)."""
        self._count_low_voltage(snap, now_s)
        age_s = snap.age_s("LOCAL_POSITION_NED")  # beyond the telemetry timeout the stale check acts first
        ctx = self.context(exp, now_s, min(age_s, self.cfg.safety.telemetry_timeout_s) if math.isfinite(age_s) else 0.0)
        judged = ctx.check_tracking and ctx.in_flight and has_target(snap, self.tracking_tolerances)
        reason = fs.check(snap, ctx, JUDGED_CHAIN if judged else fs.CHAIN)
        detail = None
        if reason is None and judged:
            fault = self._judge_tracking(snap, exp, ctx, now_s)
            if fault is not None:
                reason, detail = fs.Reason.TRACKING_ERROR, fault
        if reason is None:
            return None
        verdict = Verdict(reason, fs.ACTIONS[reason], respond(reason, exp.phase),
                          detail or describe(reason, snap, ctx))
        key = (reason, exp.phase)
        if log and (self._last is None or self._last[0] != key or now_s - self._last[1] > REPEAT_EVENT_AFTER_S):
            self.events.emit("failsafe", f"{reason.value}: {verdict.detail} -> {verdict.action.value}",
                             reason=reason.value, action=verdict.action.value, phase=exp.phase.value)
            self.tripped.append(reason.value)
            self._last = (key, now_s)
        return verdict

    def _count_low_voltage(self, snap: Snapshot, now_s: float) -> None:
        """Since when the voltage has been below ``safety.battery_min_v`` in every snapshot (None: it is not)."""
        min_v = self.cfg.safety.battery_min_v
        if min_v is None or snap.battery_v is None or snap.battery_v >= min_v:
            self._v_low_since_s = None
        elif self._v_low_since_s is None:
            self._v_low_since_s = now_s

    def _judge_tracking(self, snap: Snapshot, exp: Expectation, ctx: fs.Context, now_s: float) -> str | None:
        """The tracking judgement against the autopilot's own target (:mod:`companion.tracking`): lag along
        the track tolerated in proportion to the speed, cross-track and vertical error not; a detail line
        when it faults, else None. Its state restarts with each phase and setpoint source."""
        if ctx.setpoint_m is None or snap.position_m is None:
            return None
        key = (exp.phase, id(exp.source))
        if key != self._tracking_key:
            self._tracking, self._tracking_key = trk.TrackingState(), key
        target_age_s = snap.age_s("POSITION_TARGET_LOCAL_NED")
        recent = None
        if isinstance(exp.source, TrajectorySource) and exp.streaming and math.isfinite(target_age_s):
            window_s = min(target_age_s, self.tracking_tolerances.target_max_age_s)
            back_s = np.linspace(0.0, window_s + self.tracking_tolerances.target_latency_s, 11)
            recent = exp.source.reference_many(now_s - back_s)[0]  # what the stream sent over that time
        sample = trk.TrackingSample(
            time_s=now_s, position_m=snap.position_m, velocity_m_s=snap.velocity_m_s or (0.0, 0.0, 0.0),
            setpoint_m=ctx.setpoint_m, setpoint_velocity_m_s=ctx.setpoint_velocity_m_s or (0.0, 0.0, 0.0),
            target_m=snap.target_position_m, target_velocity_m_s=snap.target_velocity_m_s,
            target_age_s=target_age_s, recent_setpoints_m=recent)
        self._tracking, fault, err = trk.judge_tracking(self._tracking, sample, self.tracking_tolerances)
        self.worst = self.worst.add(err, exp.phase)
        if fault is None:
            return None
        return (f"tracking {fault.value}: {err.along_m:+.2f} m along, {err.cross_m:.2f} m across, "
                f"{err.vertical_m:+.2f} m vertical at {err.speed_m_s:.2f} m/s (target vs setpoint "
                f"{err.mismatch_m:.2f} m)")


# Without the plain distance check: the judgement against the autopilot's target replaces it.
JUDGED_CHAIN = tuple(c for c in fs.CHAIN if c is not fs.tracking_error)


def has_target(snap: Snapshot, tol: trk.TrackingTolerances) -> bool:
    """The autopilot reports a fresh, finite position target (POSITION_TARGET_LOCAL_NED); autopilots
    that send none keep the plain distance check against the companion's setpoint."""
    t = snap.target_position_m
    return (t is not None and all(math.isfinite(c) for c in t)
            and snap.age_s("POSITION_TARGET_LOCAL_NED") <= tol.target_max_age_s)


def tracking_tolerances(tracking_error_max_m: float) -> trk.TrackingTolerances:
    """The judge's distance tolerances scaled by ``safety.tracking_error_max_m`` (1.0 m, the default, gives
    :class:`companion.tracking.TrackingTolerances` unchanged; 0.5 halves every error distance; neither the times
    nor the target-vs-setpoint mismatch, which is about the link, not the vehicle)."""
    k = tracking_error_max_m / 1.0
    d = trk.TrackingTolerances()
    return replace(d, cross_track_max_m=d.cross_track_max_m * k, vertical_max_m=d.vertical_max_m * k,
                   lag_base_m=d.lag_base_m * k, lead_max_m=d.lead_max_m * k, hold_max_m=d.hold_max_m * k)


@dataclass(frozen=True)
class TrackingWorst:
    """The largest judged errors of a flight on its legs (m): lag (behind the target), lead, cross-track,
    vertical; zero when the autopilot reported no target."""

    lag_m: float = 0.0
    lead_m: float = 0.0
    cross_m: float = 0.0
    vertical_m: float = 0.0
    samples: int = 0

    def add(self, err: trk.TrackingError, phase: Phase) -> TrackingWorst:
        if phase is not Phase.LEG:
            return self
        return TrackingWorst(max(self.lag_m, err.along_m), max(self.lead_m, -err.along_m),
                             max(self.cross_m, err.cross_m), max(self.vertical_m, abs(err.vertical_m)),
                             self.samples + 1)


def _vec3(p: np.ndarray) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]))
