"""The sensing wiring, without sockets: config, the governed setpoint source, the runtime, the views."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.config import ConfigError, parse_config
from companion.flight_record import read_sensing_csv
from companion.flight_summary import FlightSummary, MissionResult, SensingSummary
from companion.flightlog import EventLog
from companion.governed import GovernedSource
from companion.perception.pose import ClockOffset
from companion.sensing import SensingRuntime
from companion.setpoints import LineTrajectory
from companion.summary_table import sensing_rows
from companion.topview import PERSON_GLYPH, draw
from mission.frames import FrameAlignment
from mission.roommap import parse_map
from mission.safety import NORMAL

ROOM = parse_map({"name": "r", "room": {"size": [6.0, 4.0, 2.5]}, "places": {"dock": [1.0, 2.0, 1.0]}})


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


# ---------------------------------------------------------------- config


def test_sensing_is_off_by_default_and_switched_on_with_its_keys():
    assert parse_config({}).sensing.enabled is False
    cfg = parse_config({"sensing": {"enabled": True, "connect": "udpin:127.0.0.1:14600", "blocked_timeout_s": 5,
                                    "forward": False}, "safety": {"person_clearance_m": 0.7}})
    s = cfg.sensing
    assert s.enabled and s.connect == "udpin:127.0.0.1:14600" and s.forward is False
    assert s.perception.blocked_timeout_s == 5.0
    assert s.perception.person_clearance_m == 0.7  # from safety, as the design names it


@pytest.mark.parametrize("data, text", [
    ({"sensing": {"enabled": 1}}, "c.yaml: sensing.enabled: must be true or false (got 1)"),
    ({"sensing": {"timeout_s": -1}}, "c.yaml: sensing.timeout_s: must be > 0 (got -1)"),
    ({"sensing": {"person_clearance_m": 1}}, "c.yaml: sensing.person_clearance_m: set it as "
     "safety.person_clearance_m (got 1)"),
    ({"safety": {"person_clearance_m": 9}}, "c.yaml: safety.person_clearance_m: must be between 0 and 5 (got 9)"),
    ({"sensing": {"scan_clock": "x"}}, "c.yaml: sensing.scan_clock: must be one of message, arrival (got 'x')"),
    ({"sensing": [1]}, "c.yaml: sensing: must be a mapping (got [1])"),
    ({"sensing": {"bogus": 1}}, "c.yaml: sensing.bogus: unknown key"),
    ({"sensing": {"connect": 5}}, "c.yaml: sensing.connect: must be a non-empty string (got 5)"),
])
def test_bad_sensing_keys_are_one_line_errors(data, text):  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError) as err:
        parse_config(data, "c.yaml")
    assert str(err.value).startswith(text), str(err.value)


# ---------------------------------------------------------------- the governed source


def _line(length_m: float = 6.0) -> LineTrajectory:
    return LineTrajectory((0.0, 0.0, 1.0), (length_m, 0.0, 1.0), 1.0, 1.0)


def _run(src: GovernedSource, until_s: float, dt_s: float = 0.05, t0_s: float = 0.0):  # type: ignore[no-untyped-def]
    ts = np.arange(t0_s, until_s, dt_s)
    sps = [src.sample(float(t)) for t in ts]
    return ts, np.array([s.position_m for s in sps]), np.array([s.velocity_m_s for s in sps])


def test_without_a_limit_it_is_the_planned_trajectory():
    line = _line()
    src = GovernedSource(line, 0.0, 0.0)
    ts, pos, vel = _run(src, line.duration_s)
    for t, p, v in zip(ts, pos, vel, strict=True):
        ref = line.sample(float(t))
        assert np.allclose(p, ref.position_m, atol=1e-6) and np.allclose(v, ref.velocity_m_s, atol=1e-6)


def test_a_hold_is_a_smooth_stop_on_the_path_and_go_resumes():
    src = GovernedSource(_line(), 0.0, 0.0, accel_m_s2=1.0)
    _run(src, 2.0)
    src.set_speed_limit(0.0, 2.0)
    ts, pos, vel = _run(src, 5.0, t0_s=2.0)
    speed = np.linalg.norm(vel, axis=1)
    assert speed[0] > 0.9 and speed[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(speed) <= 1e-9)  # never speeds up while stopping
    assert np.max(np.abs(np.diff(speed))) / 0.05 <= 1.0 + 1e-6  # decelerates at most at accel_m_s2
    assert np.allclose(pos[:, 1:], [0.0, 1.0])  # stays on the planned line
    # position and velocity consistent: the position advances by the commanded velocity
    assert np.allclose(np.diff(pos[:, 0]), 0.5 * (vel[1:, 0] + vel[:-1, 0]) * 0.05, atol=2e-3)
    stopped_at = pos[-1, 0]
    assert not src.finished(5.0)
    src.set_speed_limit(math.inf, 5.0)
    _, pos2, _ = _run(src, 20.0, t0_s=5.0)
    assert pos2[0, 0] == pytest.approx(stopped_at, abs=1e-6)  # no jump when going on
    assert src.finished(20.0) and pos2[-1, 0] == pytest.approx(6.0)


def test_a_slow_limit_caps_the_speed_and_the_reference_agrees_with_the_setpoint():
    src = GovernedSource(_line(), 0.0, 0.0, accel_m_s2=1.0)
    src.set_speed_limit(0.4, 0.0)
    ts, pos, vel = _run(src, 4.0)
    assert np.max(np.linalg.norm(vel[ts > 1.0], axis=1)) <= 0.4 * 1.01  # 1 %: the 20 ms integration step
    ref_pos, ref_vel = src.reference_many(np.array([4.0]))
    sp = src.sample(4.0)
    assert np.allclose(ref_pos[0], sp.position_m) and np.allclose(ref_vel[0], sp.velocity_m_s)
    ahead = src.path_ahead(4.0)
    assert np.allclose(ahead[0], sp.position_m) and ahead[-1][0] == pytest.approx(6.0)


# ---------------------------------------------------------------- the clock offset


def test_clock_offset_follows_a_remote_clock_running_slow():
    c = ClockOffset(window_s=0.5)
    for k in range(600):  # 20 s of local time at 30 Hz; the remote clock runs at 0.7x
        local = k / 30.0
        c.observe(0.7 * local, local + 0.01)
    assert c.to_local(0.7 * 20.0) == pytest.approx(20.0, abs=0.2)


# ---------------------------------------------------------------- the runtime


def _obstacle_distance(distances_cm: list[int]) -> object:
    return mavlink.MAVLink_obstacle_distance_message(0, 2, distances_cm + [65535] * (72 - len(distances_cm)), 0,
                                                      20, 800, 1.2083, -43.5, 12)


def test_decisions_are_events_only_when_they_change_and_sensor_input_is_forwarded():
    clock = Clock()
    events = EventLog(clock)
    rt = SensingRuntime(parse_config({"sensing": {"enabled": True}}).sensing, NORMAL, events, lambda: ROOM)
    sent: list[object] = []
    rt.forward_to(sent.append)
    assert rt.react(0.0, (1.0, 2.0, 1.0), (0.0, 0.0, 0.0), None, 1.0, in_flight=True, return_feasible=True) is None
    rt.start_flight(FrameAlignment())
    rt.on_input_message(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3), 0.0)  # not a sensor message
    rt.on_input_message(_obstacle_distance([100] * 72), 0.0)
    rt.on_message(_obstacle_distance([100] * 72), 0.0)  # from the autopilot link: never sent back
    assert len(sent) == 1 and rt.record.forwarded == 1
    for t in (0.0, 0.1, 0.2):
        d = rt.react(t, (1.0, 2.0, 1.0), (0.0, 0.0, 0.0), None, 1.0, in_flight=True, return_feasible=True)
        assert d is not None and d.action.value == "failsafe"  # no usable scan (no pose yet)
    sensing = [e for e in events.recent if e["kind"] == "sensing"]
    assert len(sensing) == 1 and sensing[0]["message"].startswith("sensor_timeout: no sensor data")
    assert len(rt.record.samples) == 3


def test_replan_obstacles_are_added_once():
    from mission.geometry import Cylinder

    rt = SensingRuntime(parse_config({"sensing": {"enabled": True}}).sensing, NORMAL, EventLog(Clock()),
                        lambda: ROOM)
    a, b = Cylinder((2.0, 2.0), 0.5, 2.5), Cylinder((4.0, 1.0), 0.4, 2.5)
    assert len(rt.new_obstacles((a,))) == 1
    again = rt.new_obstacles((Cylinder((2.1, 2.0), 0.5, 2.5), b))
    assert [o["center"] for o in again] == [[4.0, 1.0]]


# ---------------------------------------------------------------- views


def test_summary_round_trip_and_rows():
    s = FlightSummary(MissionResult.COMPLETED, "completed", 0,
                      sensing=SensingSummary(min_person_m=0.91, min_unmapped_m=None, holds=2, slows=3, retreats=1))
    d = s.to_dict()
    assert d["sensing"]["min_person_m"] == 0.91 and FlightSummary.from_dict(d).sensing == s.sensing
    assert FlightSummary.from_dict(FlightSummary(MissionResult.COMPLETED, "c", 0).to_dict()).sensing is None
    rows = dict(sensing_rows(d["sensing"]))
    assert rows["closest person"] == "0.91 m" and rows["closest unmapped"] == "none seen"
    assert rows["sensing"] == "2 holds, 3 slows, 0 creeps, 1 retreats, 0 replans"


def test_top_view_shows_people_and_returns():
    text = draw(ROOM, 60, 20, people_m=[(3.0, 2.0, 0.3)], returns_m=[(5.0, 1.0), (5.0, 1.05)]).plain
    assert text.count(PERSON_GLYPH) == 1
    assert any(0x2800 < ord(ch) <= 0x28FF for ch in text)
    assert PERSON_GLYPH not in draw(ROOM, 60, 20).plain


def test_sensing_csv_reads_back(tmp_path):  # type: ignore[no-untyped-def]
    from companion.sensing import SenseRecord, SenseSample

    rec = SenseRecord()
    rec.add(SenseSample(10.0, (1.0, 2.0, 1.0), "go", "clear", 1.0, None, 2.5, 0))
    rec.add(SenseSample(10.1, (1.1, 2.0, 1.0), "slow", "person_ahead", 0.6, 0.9, 0.8, 1))
    (tmp_path / "sensing.csv").write_text(rec.csv())
    series = read_sensing_csv(tmp_path / "sensing.csv", [])
    assert np.allclose(series.t_s, [0.0, 0.1])
    assert math.isnan(series.values[0, 0]) and series.values[1, 0] == pytest.approx(0.9)
    assert rec.summary().min_person_m == 0.9 and rec.summary().min_unmapped_m == 0.8


def test_a_sensed_obstacle_leaves_out_the_places_it_covers_but_never_the_dock():
    from companion.map_updates import uncovered_places

    places = {"dock": [1.0, 2.0, 1.0], "armchair": [4.0, 6.0, 1.0], "far": [9.0, 1.0, 1.0]}
    cyl = [{"shape": "cylinder", "center": [3.2, 5.2], "radius": 0.9, "height": 2.6, "base": 0.0},
           {"shape": "cylinder", "center": [1.2, 2.0], "radius": 0.5, "height": 2.6, "base": 0.0}]
    assert sorted(uncovered_places(places, cyl, 0.35)) == ["dock", "far"]


def test_a_braking_onset_is_timed_from_the_arrival_of_the_scan_it_was_decided_on():
    """A person 1.2 m ahead: the first react after the scans is a HOLD, timed on the injected wall clock from
    the last scan's arrival (here 37 ms later); a hold that goes on is not timed again."""
    from tests.companion.perception_raymodel import Circle, attitude_msg, local_position_msg
    from tests.companion.test_perception_pipeline import ROOM as OPEN_ROOM
    from tests.companion.test_perception_pipeline import scan

    wall = [100.0]
    events = EventLog(Clock())
    rt = SensingRuntime(parse_config({"sensing": {"enabled": True}}).sensing, NORMAL, events, lambda: OPEN_ROOM,
                        wall=lambda: wall[0])
    rt.start_flight(FrameAlignment())
    for t in np.arange(0.0, 2.0 + 1e-9, 1.0 / 30.0):
        rt.on_message(local_position_msg(t, 1.0, 3.0, 1.2), t)
        rt.on_message(attitude_msg(t, 0.0), t)
    path = np.array([[1.0, 3.0, 1.2], [9.0, 3.0, 1.2]])
    rt.on_message(scan(0.1), 0.1)  # nobody there yet
    d = rt.react(0.15, (1.0, 3.0, 1.2), (0.0, 0.0, 0.0), path, 1.0, in_flight=True, return_feasible=True)
    assert d is not None and d.action.value == "go"
    for t in np.arange(0.2, 2.0, 1 / 15):
        wall[0] += 1 / 15
        rt.on_message(scan(t, [Circle(2.2, 3.0, 0.25)]), t)
    assert rt.scan_arrived.is_set()  # what wakes the mission thread's tick
    wall[0] += 0.037
    d = rt.react(2.0, (1.0, 3.0, 1.2), (0.0, 0.0, 0.0), path, 1.0, in_flight=True, return_feasible=True)
    assert d is not None and (d.action.value, d.reason.value) == ("hold", "person_ahead")
    wall[0] += 0.05
    rt.react(2.05, (1.0, 3.0, 1.2), (0.0, 0.0, 0.0), path, 1.0, in_flight=True, return_feasible=True)
    assert rt.record.reaction_latencies_s == [pytest.approx(0.037)]
    s = rt.record.summary()
    assert (s.reactions_timed, s.reaction_latency_ms_p50, s.reaction_latency_ms_max) == (1, 37.0, 37.0)
    [hold] = [e for e in events.recent if e["kind"] == "sensing" and e["action"] == "hold"]
    assert hold["latency_ms"] == 37.0


def test_the_mission_tick_comes_as_soon_as_a_scan_has_been_through_perception():
    """``Flight.wait_tick``: a scan that arrived wakes the next tick at once (the event is consumed); without
    one the tick comes TICK_S later; without sensing it is the plain 10 Hz tick."""
    import threading
    from types import SimpleNamespace

    from companion.clock import ManualClock
    from companion.flight_context import TICK_S, Flight

    clock = ManualClock(10.0)
    sensing = SimpleNamespace(scan_arrived=threading.Event())
    f = SimpleNamespace(parts=SimpleNamespace(clock=clock, sensing=sensing))
    sensing.scan_arrived.set()
    Flight.wait_tick(f)  # type: ignore[arg-type]
    assert clock.now() == 10.0 and not sensing.scan_arrived.is_set()
    Flight.wait_tick(f)  # type: ignore[arg-type]
    assert clock.now() == pytest.approx(10.0 + TICK_S)
    Flight.wait_tick(SimpleNamespace(parts=SimpleNamespace(clock=clock, sensing=None)))  # type: ignore[arg-type]
    assert clock.now() == pytest.approx(10.0 + 2 * TICK_S)
