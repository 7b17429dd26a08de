"""Table-driven tests of every failsafe predicate (pure: a snapshot and a context in, a reason out)."""

from __future__ import annotations

import numpy as np
import pytest

from companion import failsafe as fs
from companion.telemetry import Snapshot

OK = dict(connected=True, heartbeat_age_s=0.2, mode="OFFBOARD", armed=True, position_m=(2.0, 2.0, 1.0),
          velocity_m_s=(0.0, 0.0, 0.0), battery_pct=80.0, battery_v=12.4, system_status=4,
          stream_ages_s=(("HEARTBEAT", 0.2), ("LOCAL_POSITION_NED", 0.05)))


def snap(**kw):  # type: ignore[no-untyped-def]
    return Snapshot(time_s=10.0, **{**OK, **kw})


def wall_at_x5(points):  # type: ignore[no-untyped-def]
    """A room whose only constraint is a wall at x = 5 with 0.35 m clearance."""
    return 5.0 - 0.35 - np.asarray(points)[:, 0]


CTX = fs.Context(in_flight=True, control_mode="OFFBOARD", fc_failsafe_modes=frozenset({"AUTO.RTL", "AUTO.LAND"}),
                 heartbeat_timeout_s=3.0, telemetry_timeout_s=1.0, setpoint_m=(2.0, 2.0, 1.0),
                 tracking_error_max_m=1.0, check_tracking=True, check_clearance=True, lookahead_s=1.0,
                 clearance_fn=wall_at_x5, battery_land_reserve_pct=15.0, battery_min_v=11.0)


def ctx(**kw):  # type: ignore[no-untyped-def]
    from dataclasses import replace

    return replace(CTX, **kw)


CASES = [
    # predicate, snapshot overrides, context overrides, expected
    (fs.heartbeat_lost, {}, {}, None),
    (fs.heartbeat_lost, {"heartbeat_age_s": 3.5}, {}, fs.Reason.HEARTBEAT_LOST),
    (fs.heartbeat_lost, {"connected": False}, {}, fs.Reason.HEARTBEAT_LOST),
    (fs.heartbeat_lost, {"heartbeat_age_s": None}, {}, fs.Reason.HEARTBEAT_LOST),
    (fs.heartbeat_lost, {"heartbeat_age_s": 9.0}, {"in_flight": False}, None),
    (fs.telemetry_stale, {}, {}, None),
    (fs.telemetry_stale, {"stream_ages_s": (("LOCAL_POSITION_NED", 1.5),)}, {}, fs.Reason.TELEMETRY_STALE),
    (fs.telemetry_stale, {"stream_ages_s": ()}, {}, fs.Reason.TELEMETRY_STALE),
    (fs.telemetry_stale, {"position_m": None}, {}, fs.Reason.TELEMETRY_STALE),
    (fs.fc_failsafe, {}, {}, None),
    (fs.fc_failsafe, {"mode": "AUTO.RTL"}, {}, fs.Reason.FC_FAILSAFE),
    (fs.fc_failsafe, {"system_status": 5}, {}, fs.Reason.FC_FAILSAFE),
    (fs.fc_failsafe, {"mode": "AUTO.LAND"}, {"expected_modes": frozenset({"AUTO.LAND"})}, None),
    (fs.mode_takeover, {}, {}, None),
    (fs.mode_takeover, {"mode": "POSCTL"}, {}, fs.Reason.MODE_TAKEOVER),
    (fs.mode_takeover, {"mode": "AUTO.LOITER"}, {"expected_modes": frozenset({"AUTO.LOITER"})}, None),
    (fs.mode_takeover, {"mode": "POSCTL"}, {"control_mode": ""}, None),  # not streaming: nothing to yield
    (fs.battery_low, {}, {}, None),
    (fs.battery_low, {"battery_pct": 14.0}, {}, fs.Reason.BATTERY_LOW),
    (fs.battery_low, {"battery_v": 10.8}, {}, fs.Reason.BATTERY_LOW),
    (fs.battery_low, {"battery_v": 10.8}, {"battery_low_hold_s": 2.0, "battery_v_low_s": 1.9}, None),
    (fs.battery_low, {"battery_v": 10.8}, {"battery_low_hold_s": 2.0, "battery_v_low_s": 2.0},
     fs.Reason.BATTERY_LOW),
    (fs.battery_low, {"battery_pct": 14.0}, {"battery_low_hold_s": 2.0}, fs.Reason.BATTERY_LOW),  # % at once
    (fs.battery_low, {"battery_pct": None, "battery_v": None}, {}, None),
    (fs.predicted_breach, {}, {}, None),
    (fs.predicted_breach, {"position_m": (4.4, 2.0, 1.0), "velocity_m_s": (0.5, 0.0, 0.0)}, {},
     fs.Reason.PREDICTED_BREACH),
    (fs.predicted_breach, {"position_m": (4.4, 2.0, 1.0), "velocity_m_s": (-0.5, 0.0, 0.0)}, {}, None),
    (fs.predicted_breach, {"position_m": (4.4, 2.0, 1.0), "velocity_m_s": (0.5, 0.0, 0.0)},
     {"check_clearance": False}, None),
    # following a reference that turns away from the wall: on the path, no breach
    (fs.predicted_breach, {"position_m": (4.5, 2.0, 1.0), "velocity_m_s": (0.5, 0.0, 0.0)},
     {"setpoint_m": (4.5, 2.0, 1.0), "setpoint_velocity_m_s": (0.5, 0.0, 0.0),
      "reference_ahead_m": np.array([[4.5, 2.0, 1.0], [4.55, 2.5, 1.0], [4.5, 3.0, 1.0]]),
      "reference_times_s": np.array([0.0, 0.5, 1.0])}, None),
    # pushed sideways off that reference (velocity error towards the wall): breach predicted
    (fs.predicted_breach, {"position_m": (4.55, 2.0, 1.0), "velocity_m_s": (0.6, 0.0, 0.0)},
     {"setpoint_m": (4.5, 2.0, 1.0), "setpoint_velocity_m_s": (0.0, 0.5, 0.0),
      "reference_ahead_m": np.array([[4.5, 2.0, 1.0], [4.5, 2.25, 1.0], [4.5, 2.5, 1.0]]),
      "reference_times_s": np.array([0.0, 0.5, 1.0])}, fs.Reason.PREDICTED_BREACH),
    (fs.tracking_error, {}, {}, None),
    (fs.tracking_error, {"position_m": (3.1, 2.0, 1.0)}, {}, fs.Reason.TRACKING_ERROR),
    (fs.tracking_error, {"position_m": (3.1, 2.0, 1.0)}, {"check_tracking": False}, None),
    (fs.path_blocked, {}, {"remaining_path_m": np.array([[1.0, 2.0, 1.0], [3.0, 2.0, 1.0]])}, None),
    (fs.path_blocked, {}, {"remaining_path_m": np.array([[3.0, 2.0, 1.0], [4.9, 2.0, 1.0]])},
     fs.Reason.PATH_BLOCKED),
    (fs.planner_failure, {}, {}, None),
    (fs.planner_failure, {}, {"planner_failed": True}, fs.Reason.PLANNER_FAILURE),
]


@pytest.mark.parametrize("predicate, s_kw, c_kw, expected", CASES,
                         ids=[f"{c[0].__name__}-{i}" for i, c in enumerate(CASES)])
def test_predicate_table(predicate, s_kw, c_kw, expected):  # type: ignore[no-untyped-def]
    assert predicate(snap(**s_kw), ctx(**c_kw)) == expected


def test_every_reason_has_an_action_and_a_predicate():
    assert set(fs.ACTIONS) == set(fs.Reason)
    assert len(fs.CHAIN) == len(fs.Reason)


def test_chain_reports_the_most_severe_first():
    s = snap(heartbeat_age_s=5.0, mode="POSCTL", battery_pct=5.0, position_m=(3.5, 2.0, 1.0))
    assert fs.check(s, CTX) is fs.Reason.HEARTBEAT_LOST
    s = snap(mode="POSCTL", battery_pct=5.0)
    assert fs.check(s, CTX) is fs.Reason.MODE_TAKEOVER
    assert fs.check(snap(), CTX) is None


def test_nothing_trips_on_the_ground():
    s = snap(heartbeat_age_s=None, connected=False, mode="POSCTL", battery_pct=5.0, stream_ages_s=())
    assert fs.check(s, ctx(in_flight=False)) is None
