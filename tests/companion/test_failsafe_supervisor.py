"""The failsafe supervisor's context: what the predicates are asked to judge."""

from __future__ import annotations

import numpy as np
import pytest

from companion import failsafe as fs
from companion.clock import ManualClock
from companion.config import parse_config
from companion.failsafe_supervisor import Expectation, FailsafeSupervisor, Phase
from companion.flightlog import EventLog
from companion.setpoints import LineTrajectory, TrajectorySource
from companion.telemetry import Snapshot

WALL_X_M = 0.4  # a wall west of the dock (0.5 m away); the vehicle keeps 0.35 m from it


def clearance(points: np.ndarray) -> np.ndarray:
    """Margin (m) beyond the 0.35 m clearance to the wall at x = 0.4."""
    return np.asarray(points)[:, 0] - (WALL_X_M + 0.35)


def test_regression_a_late_position_is_judged_against_the_reference_when_it_was_measured():
    """A link cut at the start of a leg: the last position (on the dock) is 0.6 s old while the reference
    has moved on 0.6 m. Judged against the reference of now, the vehicle looked 0.6 m behind (and its
    prediction was shifted by as much: in the apartment that predicted a breach before the heartbeat
    failsafe could act); judged against the reference when the position was measured, it was where it was
    told to be. Real deviations are still caught."""
    cfg = parse_config({"safety": {"telemetry_timeout_s": 1.0, "tracking_error_max_m": 0.3}}, "test")
    dock, goal = (0.9, 7.5, 1.0), (4.0, 6.0, 1.0)
    source = TrajectorySource(LineTrajectory(dock, goal, 1.0, 1.0e6), t0_s=100.0, yaw_rad=0.0)
    now_s, age_s = 100.6, 0.6
    sup = FailsafeSupervisor(cfg, "OFFBOARD", frozenset(), clearance, EventLog(ManualClock()))
    exp = Expectation(phase=Phase.LEG, in_flight=True, streaming=True, setpoint=source.sample(now_s),
                      source=source, expected_modes=frozenset({"OFFBOARD"}))
    late = Snapshot(time_s=now_s, position_m=dock, velocity_m_s=(0.0, 0.0, 0.0), armed=True,
                    stream_ages_s=(("LOCAL_POSITION_NED", age_s),))
    then = sup.context(exp, now_s, position_age_s=age_s)
    assert then.setpoint_m == dock
    assert fs.tracking_error(late, then) is None and fs.predicted_breach(late, then) is None
    assert fs.tracking_error(late, sup.context(exp, now_s)) is fs.Reason.TRACKING_ERROR  # the old judgement
    # a fresh position 0.8 m off the reference, toward the wall, is a tracking error and a predicted breach
    off = Snapshot(time_s=now_s, position_m=(0.64, 7.24, 1.0), velocity_m_s=(0.0, 0.0, 0.0), armed=True)
    fresh = sup.context(exp, now_s, position_age_s=0.0)
    assert fs.tracking_error(off, fresh) is fs.Reason.TRACKING_ERROR
    assert fs.predicted_breach(off, fresh) is fs.Reason.PREDICTED_BREACH


def _leg(cfg_safety: dict | None = None, speed_m_s: float = 1.0):  # type: ignore[no-untyped-def,type-arg]
    cfg = parse_config({"safety": cfg_safety or {}}, "test")
    source = TrajectorySource(LineTrajectory((1.0, 2.0, 1.0), (6.0, 2.0, 1.0), speed_m_s, 1.0e6), t0_s=100.0,
                              yaw_rad=0.0)
    sup = FailsafeSupervisor(cfg, "OFFBOARD", frozenset(), lambda p: np.full(len(p), 1.0),
                             EventLog(ManualClock()))
    return sup, source


def _check(sup, source, now_s, position, velocity, *, target=True):  # type: ignore[no-untyped-def]
    """One check on the leg at ``now_s``; the autopilot reports the reference as its target (or nothing)."""
    sp = source.sample(now_s)
    exp = Expectation(phase=Phase.LEG, in_flight=True, streaming=True, setpoint=sp, source=source,
                      expected_modes=frozenset({"OFFBOARD"}))
    ages = [("LOCAL_POSITION_NED", 0.0), ("POSITION_TARGET_LOCAL_NED", 0.05)] if target else \
        [("LOCAL_POSITION_NED", 0.0)]
    snap = Snapshot(time_s=now_s, connected=True, heartbeat_age_s=0.1, mode="OFFBOARD", armed=True,
                    position_m=position, velocity_m_s=velocity,
                    target_position_m=sp.position_m if target else None,
                    target_velocity_m_s=sp.velocity_m_s if target else None, stream_ages_s=tuple(ages))
    return sup.check(snap, exp, now_s)


def test_with_the_autopilot_target_a_lag_along_the_track_is_tolerated_not_a_push_across_it():
    sup, source = _leg()
    # at 1 m/s, 1.2 m behind the reference on the line: PX4 SIH lags like this while accelerating
    assert _check(sup, source, 104.0, (3.8, 2.0, 1.0), (0.9, 0.0, 0.0)) is None
    # the same 1.2 m distance without a target from the autopilot: the plain distance check trips
    sup2, _ = _leg()
    old = _check(sup2, source, 104.0, (3.8, 2.0, 1.0), (0.9, 0.0, 0.0), target=False)
    assert old is not None and old.reason is fs.Reason.TRACKING_ERROR and "tracking error 1.20 m" in old.detail
    # 1.5 m across the track: caught, a replan on a leg, the detail names the split
    v = _check(sup, source, 104.1, (5.1, 3.5, 1.0), (1.0, 0.0, 0.0))
    assert v is not None and v.reason is fs.Reason.TRACKING_ERROR and v.detail.startswith("tracking cross_track")
    assert "1.50 m across" in v.detail
    assert sup.tripped == ["tracking_error"]
    assert sup.worst.cross_m == pytest.approx(1.5) and sup.worst.lag_m == pytest.approx(1.2, abs=0.01)


def test_with_the_autopilot_target_a_stuck_vehicle_is_caught():
    sup, source = _leg(speed_m_s=0.5)
    t, verdict = 101.0, None
    while verdict is None and t < 106.0:  # the target moves on at 0.5 m/s, the vehicle stays put
        verdict = _check(sup, source, t, (1.5, 2.0, 1.0), (0.0, 0.0, 0.0))
        t += 0.1
    assert verdict is not None and verdict.detail.startswith("tracking stuck"), verdict
    # after stuck_after_s (1.5 s), 0.75 m behind: before the lag limit (0.5 + 1.0 s x 0.5 m/s = 1.0 m)
    assert t - 101.0 == pytest.approx(1.6, abs=0.15)


def test_the_judge_distances_scale_with_tracking_error_max_m():
    sup, source = _leg({"tracking_error_max_m": 0.5})
    assert sup.tracking_tolerances.cross_track_max_m == pytest.approx(0.3)
    v = _check(sup, source, 104.0, (4.0, 2.4, 1.0), (1.0, 0.0, 0.0))  # 0.4 m across
    assert v is not None and v.detail.startswith("tracking cross_track")


def test_a_voltage_dip_under_the_takeoffs_load_does_not_land_a_sagging_pack_does_after_the_hold():
    """A full 3S pack read 10.92 V for a moment under the takeoff's load (clean run, 17 Dec) and a single
    sample below ``battery_min_v`` landed the vehicle before its leg. The voltage now trips once it has stayed
    below for ``safety.battery_low_hold_s`` (2 s); the percentage, which the autopilot filters, at once."""
    sup, source = _leg({"battery_min_v": 11.0, "tracking_error_max_m": 5.0})

    def check(now_s: float, volts: float, pct: float = 80.0):  # type: ignore[no-untyped-def]
        sp = source.sample(now_s)
        exp = Expectation(phase=Phase.LEG, in_flight=True, streaming=True, setpoint=sp, source=source,
                          expected_modes=frozenset({"OFFBOARD"}))
        snap = Snapshot(time_s=now_s, connected=True, heartbeat_age_s=0.1, mode="OFFBOARD", armed=True,
                        position_m=sp.position_m, velocity_m_s=sp.velocity_m_s, battery_v=volts, battery_pct=pct,
                        stream_ages_s=(("LOCAL_POSITION_NED", 0.0),))
        v = sup.check(snap, exp, now_s)
        return None if v is None else v.reason

    ticks = [100.0 + 0.05 * k for k in range(200)]
    dip = [check(t, 10.92 if t < 100.5 else 11.8) for t in ticks[:40]]  # 0.5 s below, then recovered
    assert dip == [None] * 40
    sag = {t: check(t, 10.6) for t in ticks[40:]}  # from 102.0 on, below for good
    tripped = [t for t, r in sag.items() if r is fs.Reason.BATTERY_LOW]
    assert tripped and tripped[0] == pytest.approx(104.0, abs=0.06) and all(r is None for t, r in sag.items()
                                                                           if t < tripped[0])
    assert check(ticks[-1] + 0.05, 11.8, pct=9.0) is fs.Reason.BATTERY_LOW  # the percentage: at once
