"""The flight recorder, the FlightSummary it produces, the summary table, and the failsafe responses."""

from __future__ import annotations

import io

import pytest

from companion import failsafe as fs
from companion.dialects.base import ParamReport
from companion.energy_meter import EnergyMeter
from companion.failsafe_supervisor import Phase, Response, respond
from companion.flight_summary import FlightSummary, LinkSummary, MissionResult, SetpointSummary
from companion.recorder import Ending, FlightRecorder
from companion.summary_table import print_summary, summary_file_rows
from companion.telemetry import Snapshot
from mission.vehicle import default_vehicle

# every key summary.json had before the executor was split: readers of old logs rely on them
LEGACY_KEYS = {"result", "exit_reason", "exit_code", "map", "map_path", "place", "dialect", "frame",
               "planned_length_m", "flown_length_m", "max_tracking_error_m", "min_clearance_m", "duration_s",
               "energy_j", "battery_energy_used_j", "battery_pct_end", "arrived", "landed_position_m", "replans",
               "replan_times_s", "failsafes", "failsafe_params", "setpoints", "link"}


def ending(**kw: object) -> Ending:
    base = {"result": MissionResult.COMPLETED, "exit_code": 0, "reason": "completed", "final_state": "completed",
            "duration_s": 12.345, "battery_pct_end": 81.0, "frame_origin_m": (1.0, 2.0, -0.3),
            "frame_yaw_deg": 0.0, "setpoints": SetpointSummary(20.0, 240, 0.4, 2.1),
            "link": LinkSummary(0.0, 0, False)}
    base.update(kw)
    return Ending(**base)  # type: ignore[arg-type]


def snap(position: tuple[float, float, float] | None, **kw: object) -> Snapshot:
    return Snapshot(time_s=0.0, position_m=position, **kw)  # type: ignore[arg-type]


def meter() -> EnergyMeter:
    return EnergyMeter(default_vehicle())


def test_recorder_counts_leg_length_error_and_clearance_only_where_they_mean_something():
    r = FlightRecorder(meter())
    r.plan([3.0, 4.0], [100.0, 120.0])
    r.sample(snap((0.0, 0.0, 1.0)), in_flight=False, on_leg=True, measure=True, setpoint_m=None, clearance_m=0.5)
    assert not r.track  # not in flight: no track
    for x in (0.0, 1.0, 2.0):
        r.sample(snap((x, 0.0, 1.0)), in_flight=True, on_leg=True, measure=True, setpoint_m=(x, 0.1, 1.0),
                 clearance_m=0.4 - x / 10)
    r.sample(snap((2.0, 3.0, 1.0)), in_flight=True, on_leg=False, measure=False, setpoint_m=(9.0, 9.0, 9.0),
             clearance_m=-5.0)  # landing: neither length nor error nor clearance
    r.sample(snap(None), in_flight=True, on_leg=True, measure=True, setpoint_m=None, clearance_m=None)
    assert r.flown_m == pytest.approx(2.0)
    assert r.max_err_m == pytest.approx(0.1)
    assert r.min_clear_m == pytest.approx(0.2)
    assert list(r.track)[-1] == (2.0, 3.0, 1.0)
    r.replans, r.arrived, r.landed_position_m = 1, True, (2.0, 3.0, 0.0)
    r.replanned(0.0314)
    r.failsafes = ["tracking_error"]
    r.param_reports = [ParamReport("COM_OF_LOSS_T", 1.0, True, "ok")]
    s = r.summary(ending(), map_name="small", map_path="small.yaml", place="shelf", dialect="px4")
    assert s.planned_length_m == 7.0 and s.planned_energy_j == 220.0 and s.energy_source == "model"
    assert s.energy_j == 0.0  # every sample at t = 0: no time, no energy
    assert s.flown_length_m == 2.0 and s.min_clearance_m == 0.2 and s.duration_s == 12.35
    assert s.replan_times_s == (0.031,) and s.battery_energy_used_j is None
    d = s.to_dict()
    assert LEGACY_KEYS <= set(d)
    assert d["frame"] == {"origin_m": [1.0, 2.0, -0.3], "yaw_deg": 0.0}
    assert d["failsafe_params"] == [{"name": "COM_OF_LOSS_T", "value": 1.0, "ok": True, "note": "ok"}]
    assert d["setpoints"]["sent"] == 240 and d["result"] == "completed"
    assert FlightSummary.from_dict(d) == s


def test_a_mission_that_never_measured_a_clearance_says_none():
    s = FlightRecorder(meter()).summary(ending(result=MissionResult.REFUSED, exit_code=2, reason="plan: infeasible"),
                                 map_name="m", map_path="m.yaml", place="x", dialect="px4")
    assert s.min_clearance_m is None and s.planned_length_m is None and s.planned_energy_j is None
    assert s.energy_j == 0.0
    assert s.to_dict()["result"] == "refused"


def test_the_recorder_takes_any_energy_source():
    class Meter:
        name = "meter"

        def __init__(self) -> None:
            self.seen = 0

        def update(self, snapshot: Snapshot) -> None:
            self.seen += 1

        @property
        def energy_j(self) -> float:
            return 42.0 * self.seen

        @property
        def battery_energy_used_j(self) -> float | None:
            return None

    r = FlightRecorder(Meter())
    r.sample(snap(None), in_flight=True, on_leg=True, measure=True, setpoint_m=None, clearance_m=None)
    r.sample(snap(None), in_flight=True, on_leg=True, measure=True, setpoint_m=None, clearance_m=None)
    s = r.summary(ending(), map_name="m", map_path="m.yaml", place="x", dialect="px4")
    assert s.energy_j == 84.0 and s.energy_source == "meter"


def test_summary_table_of_a_flight_summary():
    r = FlightRecorder(meter())
    r.plan([3.0, 4.0], [3600.0, 3600.0])
    s = r.summary(ending(), map_name="small", map_path="small.yaml", place="shelf", dialect="px4").to_dict()
    s["energy_j"] = 7200.0
    rows = dict(summary_file_rows(s))
    assert rows["result"] == "completed" and rows["planned length"] == "7.00 m"
    assert rows["energy"] == "7200 J (2.00 Wh)" and rows["failsafes"] == "none"
    out = io.StringIO()
    print_summary(summary_file_rows(s), "flight x", file=out)
    text = out.getvalue()
    assert "flight x" in text and "planned length" in text and "7.00 m" in text and "2.00 Wh" in text


@pytest.mark.parametrize(("reason", "phase", "response"), [
    (fs.Reason.TRACKING_ERROR, Phase.LEG, Response.REPLAN),
    (fs.Reason.TRACKING_ERROR, Phase.HOVER, Response.CONTINUE),
    (fs.Reason.TRACKING_ERROR, Phase.TAKEOFF, Response.CONTINUE),
    (fs.Reason.PATH_BLOCKED, Phase.LEG, Response.REPLAN),
    (fs.Reason.PREDICTED_BREACH, Phase.HOLD, Response.LAND),
    (fs.Reason.MODE_TAKEOVER, Phase.LEG, Response.YIELD),
    (fs.Reason.FC_FAILSAFE, Phase.LANDING, Response.YIELD),
    (fs.Reason.HEARTBEAT_LOST, Phase.HOVER, Response.LAND),
    (fs.Reason.PLANNER_FAILURE, Phase.LEG, Response.LAND),
])
def test_failsafe_response_depends_on_the_phase(reason, phase, response):  # type: ignore[no-untyped-def]
    assert respond(reason, phase) is response
