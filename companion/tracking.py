"""Judging takeoff and tracking against what the autopilot itself reports it is targeting (pure).

A real autopilot's estimate does not sit on the companion's setpoint: PX4 SIH overshoots a takeoff by tenths
of a metre and settles in seconds, and trails a 1 m/s ramp by up to a metre while it accelerates. Judging
either against the companion's own setpoint with one radius aborts good flights. These functions judge
against the autopilot's POSITION_TARGET_LOCAL_NED (what its position controller is steering to, the
companion's setpoint once it arrived) and split the error into along-track (lag, tolerated in proportion to
the speed) and cross-track / vertical (not tolerated), so a real fault is still caught: a vehicle pushed
sideways, one that does not follow at all (stuck), or an autopilot steering somewhere the companion did not
ask for.

Every vector is in one frame (the room frame ENU in the companion; index 2 is vertical), metres, m/s,
seconds of the companion's clock. No I/O, no clocks: the caller passes the time and the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

Vec3 = tuple[float, float, float]


# ---------------------------------------------------------------------------------------------- takeoff

class TakeoffVerdict(Enum):
    CLIMBING = "climbing"  # not there yet, deadline not passed
    DONE = "done"  # in air, on the autopilot's target and settled for the dwell
    TIMED_OUT = "timed_out"  # the deadline passed first


@dataclass(frozen=True)
class TakeoffTolerances:
    """When a takeoff counts as done.

    ``height_tolerance_m`` / ``horizontal_tolerance_m``: estimate to the reference (the autopilot's target);
    ``speed_max_m_s``: settled; ``dwell_s``: all of it continuously this long; ``target_mismatch_m``: the
    autopilot's target may differ this much from the companion's goal before it is not trusted (then the
    goal is the reference); ``target_max_age_s``: an older target is not used; ``deadline_s`` from the start.
    """

    height_tolerance_m: float = 0.20
    horizontal_tolerance_m: float = 0.45  # PX4 SIH's estimate wanders 0.2-0.45 m while it hovers
    speed_max_m_s: float = 0.50  # and its velocity estimate reads 0.2-0.45 m/s hovering
    dwell_s: float = 1.0
    target_mismatch_m: float = 0.30
    target_max_age_s: float = 0.5
    deadline_s: float = 30.0


@dataclass(frozen=True)
class TakeoffSample:
    """One look at the vehicle: ``in_air`` from EXTENDED_SYS_STATE (IN_AIR/TAKEOFF), the estimate, the
    autopilot's target (None if never received) and its age, and the companion's takeoff goal."""

    time_s: float
    in_air: bool
    position_m: Vec3
    velocity_m_s: Vec3
    goal_m: Vec3
    target_m: Vec3 | None = None
    target_age_s: float = math.inf


@dataclass(frozen=True)
class TakeoffState:
    """Carried from one sample to the next; start with ``TakeoffState(started_s=now)``."""

    started_s: float
    settled_since_s: float | None = None
    verdict: TakeoffVerdict = TakeoffVerdict.CLIMBING
    reference_m: Vec3 | None = None  # what the last sample was judged against


def takeoff_reference(sample: TakeoffSample, tol: TakeoffTolerances) -> Vec3:
    """The autopilot's target when fresh, finite and close to the goal; the goal otherwise."""
    t = sample.target_m
    if t is None or sample.target_age_s > tol.target_max_age_s or not all(math.isfinite(c) for c in t):
        return sample.goal_m
    if float(np.linalg.norm(np.subtract(t, sample.goal_m))) > tol.target_mismatch_m:
        return sample.goal_m
    return t


def judge_takeoff(state: TakeoffState, sample: TakeoffSample, tol: TakeoffTolerances) -> TakeoffState:
    """Advance the takeoff judgement by one sample (a decided verdict is kept)."""
    if state.verdict is not TakeoffVerdict.CLIMBING:
        return state
    ref = takeoff_reference(sample, tol)
    d = np.subtract(sample.position_m, ref)
    on_target = (sample.in_air and abs(float(d[2])) <= tol.height_tolerance_m
                 and math.hypot(float(d[0]), float(d[1])) <= tol.horizontal_tolerance_m
                 and float(np.linalg.norm(sample.velocity_m_s)) <= tol.speed_max_m_s)
    since = (state.settled_since_s if state.settled_since_s is not None else sample.time_s) if on_target else None
    if since is not None and sample.time_s - since >= tol.dwell_s:
        return TakeoffState(state.started_s, since, TakeoffVerdict.DONE, ref)
    if sample.time_s - state.started_s >= tol.deadline_s:
        return TakeoffState(state.started_s, since, TakeoffVerdict.TIMED_OUT, ref)
    return replace(state, settled_since_s=since, reference_m=ref)


# ---------------------------------------------------------------------------------------------- tracking

class TrackingFault(Enum):
    CROSS_TRACK = "cross_track"  # off the line sideways (or off a held point)
    VERTICAL = "vertical"  # above or below the target
    LAG = "lag"  # further behind than the speed explains
    LEAD = "lead"  # ahead of the target by more than an overshoot
    STUCK = "stuck"  # the target moves, the vehicle does not follow
    TARGET_MISMATCH = "target_mismatch"  # the autopilot steers somewhere the companion did not ask for


@dataclass(frozen=True)
class TrackingTolerances:
    """What an autopilot with a real estimator is allowed.

    Along the track the estimate may trail the target by ``lag_base_m + lag_time_s * speed`` (a position
    loop trails a moving target in proportion to its speed) and lead it by ``lead_max_m`` (overshoot when
    the target stops). ``cross_track_max_m`` sideways and ``vertical_max_m`` up/down are not speed-scaled:
    a good controller holds the line while it lags. Below ``moving_speed_m_s`` of target speed there is no
    track: the horizontal error must stay within ``hold_max_m``, except for ``stop_grace_s`` after the target
    stopped, while the error is still judged along the last track direction at the last speed (the vehicle
    catching up with a target that stopped). ``stuck_after_s``: a target moving faster
    than ``moving_speed_m_s`` while the vehicle moves slower than ``stuck_speed_fraction`` of it that long is
    STUCK. ``target_mismatch_m``: the autopilot's target vs the nearest of the companion's setpoints of the last
    ``target_age + target_latency_s`` (the target echoes the setpoint the autopilot had when it reported: on a
    loaded link, or in simulated time where every wall millisecond of queueing is ``speedup`` of them, that
    one is tenths of a second old, and at 0.9 m/s it lies 0.7 m behind the newest).
    """

    cross_track_max_m: float = 0.60
    vertical_max_m: float = 0.50
    lag_base_m: float = 0.50
    lag_time_s: float = 1.0
    lead_max_m: float = 0.60
    hold_max_m: float = 0.60
    moving_speed_m_s: float = 0.15
    stop_grace_s: float = 3.0
    stuck_speed_fraction: float = 0.2
    stuck_after_s: float = 1.5
    target_mismatch_m: float = 0.60
    target_max_age_s: float = 0.5
    target_latency_s: float = 0.5  # the target may echo a setpoint sent this much before the target's age


@dataclass(frozen=True)
class TrackingSample:
    """The estimate, the companion's current setpoint, and the autopilot's reported target (None if never
    received; then the setpoint is the reference) with its age."""

    time_s: float
    position_m: Vec3
    velocity_m_s: Vec3
    setpoint_m: Vec3
    setpoint_velocity_m_s: Vec3
    target_m: Vec3 | None = None
    target_velocity_m_s: Vec3 | None = None
    target_age_s: float = math.inf
    # the setpoints streamed over the last target_age_s + target_latency_s (N, 3), if known: the target
    # echoes one of them (the one the autopilot had when it reported), not necessarily the newest
    recent_setpoints_m: np.ndarray | None = None


@dataclass(frozen=True)
class TrackingError:
    """The error of the estimate against the reference, split along the reference velocity.

    ``along_m`` > 0: behind the target; < 0: ahead. ``cross_m`` >= 0 horizontal off the track (the whole
    horizontal error when not moving); ``vertical_m`` signed (+ = above the target).
    """

    along_m: float
    cross_m: float
    vertical_m: float
    speed_m_s: float  # the reference's horizontal speed
    moving: bool
    mismatch_m: float  # autopilot target vs companion setpoint (0 without a target)
    reference_m: Vec3


@dataclass(frozen=True)
class TrackingState:
    """Carried between samples (the stuck timer, the last track); start with ``TrackingState()``."""

    stuck_since_s: float | None = None
    last_direction: tuple[float, float] | None = None  # unit horizontal vector of the last moving target
    last_speed_m_s: float = 0.0
    last_moving_s: float | None = None


def tracking_error(sample: TrackingSample, tol: TrackingTolerances,
                   direction: tuple[float, float] | None = None) -> TrackingError:
    """Decompose the estimate's error against the autopilot's fresh target (else the setpoint), along its
    velocity, or along ``direction`` (a unit horizontal vector) when the target is not moving."""
    fresh = (sample.target_m is not None and sample.target_age_s <= tol.target_max_age_s
             and all(math.isfinite(c) for c in sample.target_m))
    ref = np.asarray(sample.target_m if fresh else sample.setpoint_m, dtype=float)
    vel = sample.target_velocity_m_s if fresh else sample.setpoint_velocity_m_s
    v = np.asarray(vel if vel is not None and all(math.isfinite(c) for c in vel)
                   else sample.setpoint_velocity_m_s, dtype=float)
    mismatch = 0.0
    if fresh:
        mismatch = float(np.linalg.norm(ref - np.asarray(sample.setpoint_m, dtype=float)))
        if sample.recent_setpoints_m is not None and len(sample.recent_setpoints_m):
            recent = np.asarray(sample.recent_setpoints_m, dtype=float).reshape(-1, 3)
            mismatch = min(mismatch, float(np.min(np.linalg.norm(recent - ref, axis=1))))
    e = ref - np.asarray(sample.position_m, dtype=float)  # target minus estimate
    speed = math.hypot(float(v[0]), float(v[1]))
    moving = speed >= tol.moving_speed_m_s
    if moving or direction is not None:
        u = np.array([v[0], v[1]]) / speed if moving else np.asarray(direction, dtype=float)
        along = float(e[0] * u[0] + e[1] * u[1])
        cross = abs(float(-e[0] * u[1] + e[1] * u[0]))
    else:
        along, cross = 0.0, math.hypot(float(e[0]), float(e[1]))
    return TrackingError(along, cross, -float(e[2]), speed, moving, mismatch, (float(ref[0]), float(ref[1]),
                                                                                float(ref[2])))


def judge_tracking(state: TrackingState, sample: TrackingSample,
                   tol: TrackingTolerances) -> tuple[TrackingState, TrackingFault | None, TrackingError]:
    """One tracking check: the new state, the fault (None when tracking is acceptable) and the error."""
    t = sample.time_s
    grace = (state.last_direction is not None and state.last_moving_s is not None
             and t - state.last_moving_s <= tol.stop_grace_s)
    err = tracking_error(sample, tol)
    if not err.moving and grace:
        err = tracking_error(sample, tol, state.last_direction)
    stuck_since: float | None = None
    if err.moving:
        speed = math.hypot(float(sample.velocity_m_s[0]), float(sample.velocity_m_s[1]))
        if speed < tol.stuck_speed_fraction * err.speed_m_s:
            stuck_since = state.stuck_since_s if state.stuck_since_s is not None else t
        v = _target_velocity(sample, tol)
        new_state = TrackingState(stuck_since, (v[0] / err.speed_m_s, v[1] / err.speed_m_s), err.speed_m_s, t)
    else:
        new_state = replace(state, stuck_since_s=None)
    fault: TrackingFault | None = None
    allowed_lag_m = tol.lag_base_m + tol.lag_time_s * (err.speed_m_s if err.moving else state.last_speed_m_s)
    on_track = err.moving or grace
    if err.mismatch_m > tol.target_mismatch_m:
        fault = TrackingFault.TARGET_MISMATCH
    elif abs(err.vertical_m) > tol.vertical_max_m:
        fault = TrackingFault.VERTICAL
    elif on_track and err.cross_m > tol.cross_track_max_m:
        fault = TrackingFault.CROSS_TRACK
    elif not on_track and err.cross_m > tol.hold_max_m:
        fault = TrackingFault.CROSS_TRACK
    elif on_track and err.along_m > allowed_lag_m:
        fault = TrackingFault.LAG
    elif on_track and -err.along_m > tol.lead_max_m:
        fault = TrackingFault.LEAD
    elif stuck_since is not None and t - stuck_since >= tol.stuck_after_s:
        fault = TrackingFault.STUCK
    return new_state, fault, err


def _target_velocity(sample: TrackingSample, tol: TrackingTolerances) -> tuple[float, float]:
    fresh = (sample.target_m is not None and sample.target_age_s <= tol.target_max_age_s
             and all(math.isfinite(c) for c in sample.target_m))
    vel = sample.target_velocity_m_s if fresh else sample.setpoint_velocity_m_s
    if vel is None or not all(math.isfinite(c) for c in vel):
        vel = sample.setpoint_velocity_m_s
    return float(vel[0]), float(vel[1])
