"""The companion's own failsafes: pure predicates ``check(snapshot, context) -> Reason | None``.

Indoors the flight controller's defaults do not fail safe (neither PX4 nor ArduPilot acts on link loss by
default), so the companion watches for itself. Each predicate is a function of a telemetry
:class:`~companion.telemetry.Snapshot` and a :class:`Context` (what the executor expects right now); no
sockets, no clock. :data:`CHAIN` is checked in order (most severe first) and the executor acts on the first
reason with the documented :data:`ACTIONS`:

=================  =========  ===============================================================================
reason             action     what the executor does
=================  =========  ===============================================================================
HEARTBEAT_LOST     land       hold the last setpoint, command the land mode until it is seen (the FC's own
                              setpoint-loss action takes over if our stream cannot reach it), wait disarmed
TELEMETRY_STALE    land       no fresh LOCAL_POSITION_NED: we are blind, so hold and command land
FC_FAILSAFE        yield      the FC switched to its own failsafe mode or reports CRITICAL: stop streaming,
                              let it act, watch until landed/disarmed
MODE_TAKEOVER      yield      a pilot/GCS changed the mode: stop streaming at once, never fight for control
BATTERY_LOW        land       remaining charge below the reserve needed to land: land where we are
PREDICTED_BREACH   replan     the predicted position (commanded path ahead + current deviation, growing with
                              the velocity error) leaves the clearance margin within lookahead_s: hold,
                              replan from here, continue (land if replanning fails)
TRACKING_ERROR     replan     too far from the setpoint: hold, replan from the current position, continue
PATH_BLOCKED       replan     the rest of the planned path is no longer clear (a ``map_update``): hold, replan
PLANNER_FAILURE    land       no feasible path from here (in flight): hold, then land
SENSOR_TIMEOUT     land       sensing is on and no obstacle scan arrived for sensing.timeout_s: hold, then land
=================  =========  ===============================================================================
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from companion.telemetry import Snapshot

Vec3 = tuple[float, float, float]


class Reason(enum.Enum):
    HEARTBEAT_LOST = "heartbeat_lost"
    TELEMETRY_STALE = "telemetry_stale"
    FC_FAILSAFE = "fc_failsafe"
    MODE_TAKEOVER = "mode_takeover"
    BATTERY_LOW = "battery_low"
    PREDICTED_BREACH = "predicted_breach"
    TRACKING_ERROR = "tracking_error"
    PATH_BLOCKED = "path_blocked"
    PLANNER_FAILURE = "planner_failure"
    SENSOR_TIMEOUT = "sensor_timeout"


class Action(enum.Enum):
    HOLD = "hold"
    REPLAN = "replan"
    LAND = "land"
    YIELD = "yield"


ACTIONS: dict[Reason, Action] = {
    Reason.HEARTBEAT_LOST: Action.LAND,
    Reason.TELEMETRY_STALE: Action.LAND,
    Reason.FC_FAILSAFE: Action.YIELD,
    Reason.MODE_TAKEOVER: Action.YIELD,
    Reason.BATTERY_LOW: Action.LAND,
    Reason.PREDICTED_BREACH: Action.REPLAN,
    Reason.TRACKING_ERROR: Action.REPLAN,
    Reason.PATH_BLOCKED: Action.REPLAN,
    Reason.PLANNER_FAILURE: Action.LAND,
    Reason.SENSOR_TIMEOUT: Action.LAND,
}


@dataclass(frozen=True)
class Context:
    """What the executor expects at the moment of the check (limits come from the config)."""

    in_flight: bool = False  # armed and flying under our control (takeoff .. landing)
    control_mode: str = ""  # the mode we expect (dialect control mode) while we stream
    expected_modes: frozenset[str] = frozenset()  # modes we commanded ourselves (hold/land)
    fc_failsafe_modes: frozenset[str] = frozenset()
    heartbeat_timeout_s: float = 3.0
    telemetry_timeout_s: float = 1.0
    setpoint_m: Vec3 | None = None  # the room-frame position we currently command
    tracking_error_max_m: float = 1.0
    check_tracking: bool = False  # only while following a trajectory
    check_clearance: bool = False  # only on the legs (not during takeoff/landing near the floor)
    lookahead_s: float = 1.0
    breach_tolerance_m: float = 0.08  # how deep into the buffer a prediction may dip before we act
    setpoint_velocity_m_s: Vec3 | None = None
    reference_ahead_m: np.ndarray | None = field(default=None, compare=False)  # (M, 3) commanded positions
    reference_times_s: np.ndarray | None = field(default=None, compare=False)  # (M,) seconds from now
    clearance_fn: Callable[[np.ndarray], np.ndarray] | None = field(default=None, compare=False)
    battery_land_reserve_pct: float = 15.0
    battery_min_v: float | None = None
    battery_low_hold_s: float = 0.0  # the voltage trips only once below battery_min_v this long
    battery_v_low_s: float = 0.0  # how long it has been below (the supervisor's count)
    remaining_path_m: np.ndarray | None = field(default=None, compare=False)  # (N, 3), after a map update
    planner_failed: bool = False
    sensor_timeout_detail: str | None = None  # the perception core's failsafe detail, when it decided one


def heartbeat_lost(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight:
        return None
    if s.heartbeat_age_s is None or s.heartbeat_age_s > c.heartbeat_timeout_s or not s.connected:
        return Reason.HEARTBEAT_LOST
    return None


def telemetry_stale(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight:
        return None
    if s.position_m is None or s.age_s("LOCAL_POSITION_NED") > c.telemetry_timeout_s:
        return Reason.TELEMETRY_STALE
    return None


def fc_failsafe(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight:
        return None
    if s.mode in c.expected_modes:
        return None
    if s.mode in c.fc_failsafe_modes or s.system_status in (5, 6):  # MAV_STATE_CRITICAL, EMERGENCY
        return Reason.FC_FAILSAFE
    return None


def mode_takeover(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight or not c.control_mode:
        return None
    if s.mode == c.control_mode or s.mode in c.expected_modes:
        return None
    return Reason.MODE_TAKEOVER


def battery_low(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight:
        return None
    if s.battery_pct is not None and s.battery_pct < c.battery_land_reserve_pct:
        return Reason.BATTERY_LOW
    if (c.battery_min_v is not None and s.battery_v is not None and s.battery_v < c.battery_min_v
            and c.battery_v_low_s >= c.battery_low_hold_s):
        return Reason.BATTERY_LOW
    return None


# How fast a multicopter position controller (PX4 MPC, ArduPilot PSC) closes a velocity error.
VELOCITY_ERROR_TAU_S = 0.5


def predicted_points(s: Snapshot, c: Context) -> np.ndarray | None:
    """Where the vehicle will be over the next ``lookahead_s`` (M, 3), room frame.

    The reference (the commanded trajectory ahead, ``reference_ahead_m`` sampled at ``reference_times_s``)
    plus the current deviation from it, growing with the velocity difference as the position controller
    closes it (first order, ``VELOCITY_ERROR_TAU_S``): a vehicle that tracks well is predicted on its
    (verified) path, one pushed off it by a gust is predicted where it drifts to. Without a reference
    (holding) it is the straight line along the current velocity.
    """
    if s.position_m is None:
        return None
    p = np.asarray(s.position_m, dtype=float)
    v = np.asarray(s.velocity_m_s or (0.0, 0.0, 0.0), dtype=float)
    if c.reference_ahead_m is not None and c.reference_times_s is not None and c.setpoint_m is not None:
        ref = np.asarray(c.reference_ahead_m, dtype=float)
        tau = np.asarray(c.reference_times_s, dtype=float)[:, None]
        v_ref = np.asarray(c.setpoint_velocity_m_s or (0.0, 0.0, 0.0), dtype=float)
        growth = VELOCITY_ERROR_TAU_S * (1.0 - np.exp(-tau / VELOCITY_ERROR_TAU_S))
        return ref + (p - np.asarray(c.setpoint_m)) + growth * (v - v_ref)
    reach = float(np.linalg.norm(v)) * c.lookahead_s
    n = max(2, int(math.ceil(reach / 0.02)) + 1)
    return p + np.linspace(0.0, c.lookahead_s, n)[:, None] * v


def predicted_breach(s: Snapshot, c: Context) -> Reason | None:
    """Any predicted point deeper than ``breach_tolerance_m`` into the clearance margin trips."""
    if not (c.in_flight and c.check_clearance) or c.clearance_fn is None:
        return None
    pts = predicted_points(s, c)
    if pts is None:
        return None
    if float(np.min(c.clearance_fn(pts))) < -c.breach_tolerance_m:
        return Reason.PREDICTED_BREACH
    return None


def tracking_error(s: Snapshot, c: Context) -> Reason | None:
    if not (c.in_flight and c.check_tracking) or c.setpoint_m is None or s.position_m is None:
        return None
    err = float(np.linalg.norm(np.subtract(s.position_m, c.setpoint_m)))
    return Reason.TRACKING_ERROR if err > c.tracking_error_max_m else None


def path_blocked(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight or c.remaining_path_m is None or c.clearance_fn is None or len(c.remaining_path_m) == 0:
        return None
    return Reason.PATH_BLOCKED if float(np.min(c.clearance_fn(c.remaining_path_m))) < 0.0 else None


def sensor_timeout(s: Snapshot, c: Context) -> Reason | None:
    if not c.in_flight or c.sensor_timeout_detail is None:
        return None
    return Reason.SENSOR_TIMEOUT


def planner_failure(s: Snapshot, c: Context) -> Reason | None:
    return Reason.PLANNER_FAILURE if c.planner_failed else None


Check = Callable[[Snapshot, Context], "Reason | None"]

# Most severe first: without a link or a position nothing else can be judged.
CHAIN: tuple[Check, ...] = (
    heartbeat_lost,
    telemetry_stale,
    fc_failsafe,
    mode_takeover,
    battery_low,
    sensor_timeout,
    planner_failure,
    predicted_breach,
    path_blocked,
    tracking_error,
)


def check(s: Snapshot, c: Context, chain: tuple[Check, ...] = CHAIN) -> Reason | None:
    """First reason of the chain, or None when all is well."""
    for predicate in chain:
        reason = predicate(s, c)
        if reason is not None:
            return reason
    return None
