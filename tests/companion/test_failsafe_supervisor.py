"""The failsafe supervisor's context: what the predicates are asked to judge."""

from __future__ import annotations

import numpy as np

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
