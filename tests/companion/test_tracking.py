"""Table tests of companion.tracking: what a real autopilot's lag and overshoot is allowed, and the faults
that must still be caught."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from companion.tracking import (
    TakeoffSample,
    TakeoffState,
    TakeoffTolerances,
    TakeoffVerdict,
    TrackingFault,
    TrackingSample,
    TrackingState,
    TrackingTolerances,
    judge_takeoff,
    judge_tracking,
    takeoff_reference,
    tracking_error,
)

TOL = TakeoffTolerances()
GOAL = (1.0, 2.0, 1.0)


def takeoff_run(heights_m: list[float], dt_s: float = 0.1, in_air: bool = True, target: tuple | None = GOAL,
                speed_m_s: float = 0.0, xy_m: tuple[float, float] = (1.0, 2.0)) -> TakeoffState:
    state = TakeoffState(started_s=0.0)
    for i, h in enumerate(heights_m):
        s = TakeoffSample(time_s=i * dt_s, in_air=in_air, position_m=(xy_m[0], xy_m[1], h),
                          velocity_m_s=(0.0, 0.0, speed_m_s), goal_m=GOAL, target_m=target, target_age_s=0.05)
        state = judge_takeoff(state, s, TOL)
    return state


@pytest.mark.parametrize("name, heights, kwargs, verdict", [
    # PX4 SIH: overshoot 0.3 m, settle within the tolerance, dwell 1 s -> done
    ("overshoot then settles", [0.5, 0.9, 1.3, 1.25, 1.15] + [1.1] * 12, {}, TakeoffVerdict.DONE),
    ("still 0.3 m high", [1.3] * 30, {}, TakeoffVerdict.CLIMBING),
    ("on height but not in air", [1.0] * 30, {"in_air": False}, TakeoffVerdict.CLIMBING),
    ("on height but still moving", [1.0] * 30, {"speed_m_s": 0.6}, TakeoffVerdict.CLIMBING),
    ("hovering with PX4's velocity noise", [1.0] * 30, {"speed_m_s": 0.4}, TakeoffVerdict.DONE),
    ("drifted sideways 0.5 m", [1.0] * 30, {"xy_m": (1.5, 2.0)}, TakeoffVerdict.CLIMBING),
    ("PX4's hover wander, 0.4 m sideways", [1.0] * 30, {"xy_m": (1.4, 2.0)}, TakeoffVerdict.DONE),
    ("dwell not yet long enough", [1.0] * 10, {}, TakeoffVerdict.CLIMBING),
    ("dwell exactly reached", [1.0] * 11, {}, TakeoffVerdict.DONE),
    ("stuck on the ground until the deadline", [0.0] * 301, {}, TakeoffVerdict.TIMED_OUT),
])
def test_takeoff_table(name: str, heights: list[float], kwargs: dict, verdict: TakeoffVerdict) -> None:
    assert judge_takeoff_verdict(heights, kwargs) is verdict, name


def judge_takeoff_verdict(heights: list[float], kwargs: dict) -> TakeoffVerdict:
    return takeoff_run(heights, **kwargs).verdict


def test_takeoff_dwell_restarts_when_leaving_the_band() -> None:
    # 0.8 s inside, one sample outside, then 0.8 s inside again: never 1 s continuously
    heights = [1.0] * 9 + [1.4] + [1.0] * 9
    assert takeoff_run(heights).verdict is TakeoffVerdict.CLIMBING


def test_takeoff_verdict_is_kept() -> None:
    done = takeoff_run([1.0] * 11)
    later = judge_takeoff(done, TakeoffSample(5.0, True, (1.0, 2.0, 3.0), (0, 0, 0), GOAL), TOL)
    assert later.verdict is TakeoffVerdict.DONE


@pytest.mark.parametrize("target, age_s, expected", [
    ((1.0, 2.0, 1.1), 0.1, (1.0, 2.0, 1.1)),  # the autopilot's own target, close to the goal
    ((1.0, 2.0, 1.1), 2.0, GOAL),  # stale
    ((1.0, 2.0, 2.0), 0.1, GOAL),  # steering somewhere else: not trusted
    ((math.nan, 2.0, 1.0), 0.1, GOAL),  # ignored fields come as NaN
    (None, 0.0, GOAL),
])
def test_takeoff_reference(target: tuple | None, age_s: float, expected: tuple) -> None:
    s = TakeoffSample(0.0, True, GOAL, (0, 0, 0), GOAL, target, age_s)
    assert takeoff_reference(s, TOL) == pytest.approx(expected)


def test_takeoff_judged_against_the_autopilot_target() -> None:
    # the autopilot targets 1.15 m (within the mismatch), the estimate sits at 1.30 m: done against the
    # target (0.15 m), though 0.30 m from the goal would not have been
    tol = TakeoffTolerances(height_tolerance_m=0.2)
    state = TakeoffState(0.0)
    for i in range(12):
        state = judge_takeoff(state, TakeoffSample(i * 0.1, True, (1.0, 2.0, 1.3), (0, 0, 0), GOAL,
                                                   (1.0, 2.0, 1.15), 0.05), tol)
    assert state.verdict is TakeoffVerdict.DONE
    assert state.reference_m == pytest.approx((1.0, 2.0, 1.15))


# ---------------------------------------------------------------------------------------------- tracking

TTOL = TrackingTolerances()


def sample(t: float, pos: tuple, vel: tuple, sp: tuple, sp_vel: tuple, target: tuple | None = None,
           target_vel: tuple | None = None) -> TrackingSample:
    return TrackingSample(t, pos, vel, sp, sp_vel, target, target_vel, 0.05 if target is not None else math.inf)


@pytest.mark.parametrize("name, s, fault", [
    # a 1 m/s ramp along +x; the PX4 SIH measured lag of 0.5-1 m is tolerated
    ("on the line", sample(0, (2.0, 0.0, 1.0), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), None),
    ("0.9 m behind at 1 m/s", sample(0, (1.1, 0.0, 1.0), (0.9, 0, 0), (2.0, 0, 1), (1, 0, 0)), None),
    ("1.4 m behind at 1 m/s", sample(0, (0.6, 0.0, 1.0), (0.9, 0, 0), (2.0, 0, 1), (1, 0, 0)), None),
    ("1.7 m behind at 1 m/s", sample(0, (0.3, 0.0, 1.0), (0.9, 0, 0), (2.0, 0, 1), (1, 0, 0)), TrackingFault.LAG),
    ("1.5 m cross-track", sample(0, (2.0, 1.5, 1.0), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), TrackingFault.CROSS_TRACK),
    ("0.4 m cross-track", sample(0, (2.0, 0.4, 1.0), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), None),
    ("0.7 m below", sample(0, (2.0, 0.0, 0.3), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), TrackingFault.VERTICAL),
    ("0.3 m above (takeoff-like overshoot)", sample(0, (2.0, 0, 1.3), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), None),
    ("0.8 m ahead", sample(0, (2.8, 0.0, 1.0), (1, 0, 0), (2.0, 0, 1), (1, 0, 0)), TrackingFault.LEAD),
    ("holding, 0.4 m off", sample(0, (2.4, 0.0, 1.0), (0, 0, 0), (2.0, 0, 1), (0, 0, 0)), None),
    ("holding, 1.5 m off", sample(0, (2.0, 1.5, 1.0), (0, 0, 0), (2.0, 0, 1), (0, 0, 0)), TrackingFault.CROSS_TRACK),
    # judged against the autopilot's own target when it reports one
    ("behind the setpoint, on the autopilot's target",
     sample(0, (1.5, 0.0, 1.0), (1, 0, 0), (2.0, 0, 1), (1, 0, 0), (1.6, 0, 1), (1, 0, 0)), None),
    ("autopilot steers elsewhere",
     sample(0, (5.0, 0.0, 1.0), (0, 0, 0), (2.0, 0, 1), (1, 0, 0), (5.0, 0, 1), (0, 0, 0)),
     TrackingFault.TARGET_MISMATCH),
])
def test_tracking_table(name: str, s: TrackingSample, fault: TrackingFault | None) -> None:
    _, got, _ = judge_tracking(TrackingState(), s, TTOL)
    assert got is fault, name


def test_a_target_that_echoes_an_older_setpoint_is_no_mismatch_one_beside_the_path_is() -> None:
    """A loaded link delivers POSITION_TARGET_LOCAL_NED for a setpoint streamed 0.8 s ago: at 0.9 m/s it lies
    0.72 m behind the newest setpoint, beyond the 0.6 m mismatch, yet on what the companion asked for.
    A target 0.8 m beside the path matches nothing streamed: a mismatch, recent setpoints or not."""
    recent = np.array([(2.0 - 0.9 * t, 0.0, 1.0) for t in np.linspace(0.0, 1.0, 11)])  # the last second's
    old = TrackingSample(0, (1.3, 0.0, 1.0), (0.9, 0, 0), (2.0, 0, 1), (0.9, 0, 0), (1.28, 0, 1), (0.9, 0, 0),
                         0.1, recent)
    assert judge_tracking(TrackingState(), old, TTOL)[1] is None
    assert judge_tracking(TrackingState(), replace(old, recent_setpoints_m=None), TTOL)[1] is (
        TrackingFault.TARGET_MISMATCH)  # against the newest alone it would have tripped
    beside = replace(old, target_m=(1.28, 0.8, 1.0), position_m=(1.3, 0.8, 1.0))
    assert judge_tracking(TrackingState(), beside, TTOL)[1] is TrackingFault.TARGET_MISMATCH


def test_lag_tolerance_scales_with_speed() -> None:
    # 1.2 m behind: fine at 1 m/s (allowed 1.5 m), a fault at 0.5 m/s (allowed 1.0 m)
    fast = sample(0, (0.8, 0, 1), (1, 0, 0), (2.0, 0, 1), (1, 0, 0))
    slow = sample(0, (0.8, 0, 1), (0.5, 0, 0), (2.0, 0, 1), (0.5, 0, 0))
    assert judge_tracking(TrackingState(), fast, TTOL)[1] is None
    assert judge_tracking(TrackingState(), slow, TTOL)[1] is TrackingFault.LAG


def test_error_decomposition() -> None:
    err = tracking_error(sample(0, (1.0, 0.3, 1.2), (1, 0, 0), (2.0, 0, 1), (0.0, 2.0, 0)), TTOL)
    # moving along +y: the 1 m x-difference is cross-track, the 0.3 m y-difference is a lead (-0.3)
    assert err.moving
    assert err.along_m == pytest.approx(-0.3)
    assert err.cross_m == pytest.approx(1.0)
    assert err.vertical_m == pytest.approx(0.2)
    assert err.speed_m_s == pytest.approx(2.0)


def run_ramp(positions: list[tuple], velocities: list[tuple], speed_m_s: float = 1.0, dt_s: float = 0.1,
             stop_at: int | None = None) -> list[TrackingFault | None]:
    """The companion's setpoint moves along +x at ``speed_m_s`` (stopping at index ``stop_at``)."""
    state = TrackingState()
    faults = []
    for i, (p, v) in enumerate(zip(positions, velocities, strict=True)):
        k = i if stop_at is None else min(i, stop_at)
        moving = stop_at is None or i < stop_at
        s = sample(i * dt_s, p, v, (k * dt_s * speed_m_s, 0.0, 1.0), (speed_m_s if moving else 0.0, 0, 0))
        state, fault, _ = judge_tracking(state, s, TTOL)
        faults.append(fault)
    return faults


def test_stuck_vehicle_is_caught_before_the_lag_limit() -> None:
    # the vehicle does not move at all; the setpoint leaves at 1 m/s: STUCK after 1.5 s (1.5 m behind)
    n = 20
    faults = run_ramp([(0.0, 0.0, 1.0)] * n, [(0.0, 0.0, 0.0)] * n)
    first = next(i for i, f in enumerate(faults) if f is not None)
    assert faults[first] is TrackingFault.STUCK
    assert first == 15


def test_px4_like_lag_through_a_stop_is_accepted() -> None:
    # the vehicle trails 0.8 s behind a 1 m/s ramp that stops after 3 s, then catches up within 2 s
    n = 60
    positions, velocities = [], []
    for i in range(n):
        t = i * 0.1
        x = min(max(t - 0.8, 0.0), 3.0)
        positions.append((x, 0.05, 1.1))
        velocities.append((1.0 if 0.8 <= t < 3.8 else 0.0, 0.0, 0.0))
    assert run_ramp(positions, velocities, stop_at=30) == [None] * n


def test_a_real_sideways_push_during_the_stop_is_caught() -> None:
    n = 40
    positions = [(min(i * 0.1, 3.0), 0.0 if i < 32 else 1.5, 1.0) for i in range(n)]
    velocities = [(1.0 if i < 30 else 0.0, 0.0, 0.0) for i in range(n)]
    faults = run_ramp(positions, velocities, stop_at=30)
    assert faults[:32] == [None] * 32
    assert faults[32] is TrackingFault.CROSS_TRACK


# ---------------------------------------------------------------------------------------------- telemetry

class _FakeLink:
    """The few link members companion.telemetry.Telemetry reads."""

    target_system = 1
    target_component = 1
    autopilot = 12

    def __init__(self) -> None:
        from types import SimpleNamespace

        from companion.clock import ManualClock

        self.clock = ManualClock(10.0)
        self._stats = SimpleNamespace(connected=True, loss_pct=0.0, latency_s=None, heartbeat_age_s=0.1)
        self.listeners: list = []

    def add_listener(self, fn: object) -> None:
        self.listeners.append(fn)

    def stats(self) -> object:
        return self._stats


def _packed(msg: object) -> object:
    from pymavlink.dialects.v20 import common as mavlink

    msg.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))  # type: ignore[attr-defined]
    return msg


def test_telemetry_snapshot_has_the_autopilot_target_and_landed_state() -> None:
    from pymavlink.dialects.v20 import common as mavlink

    from companion.telemetry import Telemetry
    from mission.frames import FrameAlignment

    link = _FakeLink()
    tel = Telemetry(link, FrameAlignment(origin_m=(1.0, 2.0, 0.0)))
    assert tel.snapshot().target_position_m is None
    nan = float("nan")
    tel.on_message(_packed(mavlink.MAVLink_position_target_local_ned_message(
        1000, mavlink.MAV_FRAME_LOCAL_NED, 0, 0.5, 3.0, -1.2, 0.0, 1.0, nan, 0, 0, 0, 0, 0)), 10.0)
    tel.on_message(_packed(mavlink.MAVLink_extended_sys_state_message(0, mavlink.MAV_LANDED_STATE_IN_AIR)), 10.0)
    snap = tel.snapshot()
    assert snap.target_position_ned_m == pytest.approx((0.5, 3.0, -1.2))
    # NED (north 0.5, east 3, down -1.2) -> room ENU (x east, y north, z up) + the origin
    assert snap.target_position_m == pytest.approx((4.0, 2.5, 1.2))
    assert snap.target_velocity_m_s is not None
    assert snap.target_velocity_m_s[:2] == pytest.approx((1.0, 0.0))
    assert math.isnan(snap.target_velocity_m_s[2])  # not controlled: stays NaN
    assert snap.age_s("POSITION_TARGET_LOCAL_NED") == pytest.approx(0.0)
    assert snap.landed_state == "IN_AIR" and snap.in_air
