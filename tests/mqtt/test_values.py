"""Mission status -> sensor values, flight-log records -> notifications (pure, table-driven)."""

from __future__ import annotations

import json

import pytest

from companion.flight_summary import MissionResult
from companion.mqtt.topics import Value
from companion.mqtt.values import (
    BETWEEN_PLACES,
    Arrived,
    Ended,
    Notice,
    Tripped,
    Watch,
    current_place,
    last_result,
    read_record,
    sensor_values,
    step,
)
from companion.status import MissionStatus, VehicleStatus

PLACES = {"dock": (1.0, 2.0, 1.0), "armchair": (4.0, 6.0, 1.0)}
DOCK = PLACES["dock"]


def status(state="idle", armed=False, landed="ON_GROUND", pos=(1.0, 2.0, 0.0), battery=80.4, target=None,
           message=""):  # type: ignore[no-untyped-def]
    return MissionStatus(state=state, target=target, message=message,
                         vehicle=VehicleStatus(armed=armed, landed_state=landed, position_m=pos, battery_pct=battery))


@pytest.mark.parametrize("kwargs, expected", [
    ({}, {Value.STATE: "idle", Value.STATUS: "idle", Value.PLACE: "dock", Value.IN_FLIGHT: "OFF",
          Value.BATTERY: "80"}),
    ({"state": "outbound", "armed": True, "landed": "IN_AIR", "pos": (2.5, 4.0, 1.0), "battery": 61.6,
      "message": "flying to armchair"},
     {Value.STATE: "outbound", Value.STATUS: "flying to armchair", Value.PLACE: BETWEEN_PLACES,
      Value.IN_FLIGHT: "ON", Value.BATTERY: "62"}),
    ({"state": "hover", "armed": True, "landed": "IN_AIR", "pos": (4.2, 5.9, 1.0)},
     {Value.STATE: "hover", Value.STATUS: "hover", Value.PLACE: "armchair", Value.IN_FLIGHT: "ON",
      Value.BATTERY: "80"}),
    ({"state": "landing", "armed": False, "landed": "LANDING", "battery": None, "pos": None},
     {Value.STATE: "landing", Value.STATUS: "landing", Value.PLACE: "unknown", Value.IN_FLIGHT: "ON"}),
])
def test_sensor_values(kwargs, expected):  # type: ignore[no-untyped-def]
    assert sensor_values(status(**kwargs), PLACES, lambda s: s.message or s.state) == expected


def test_current_place_takes_the_nearest_within_the_radius():
    places = {"a": (0.0, 0.0, 1.0), "b": (0.6, 0.0, 1.0)}
    assert current_place((0.4, 0.0, 0.0), places) == "b"
    assert current_place((0.2, 0.0, 0.0), places) == "a"
    assert current_place((0.3, 2.0, 0.0), places) == BETWEEN_PLACES


@pytest.mark.parametrize("record, expected", [
    ({"kind": "state", "state": "hover", "message": "hovering at armchair"}, Arrived("hovering at armchair")),
    ({"kind": "state", "state": "outbound", "message": "x"}, None),
    ({"kind": "summary", "result": "aborted", "exit_reason": "battery_low"},
     Ended(MissionResult.ABORTED, "battery_low")),
    ({"kind": "summary", "result": "completed", "exit_reason": "completed"},
     Ended(MissionResult.COMPLETED, "completed")),
    ({"kind": "summary", "result": "weird"}, None),
    ({"kind": "failsafe", "reason": "battery_low", "action": "land"}, Tripped("battery_low")),
    ({"kind": "command", "message": "operator goto armchair"}, None),
])
def test_read_record(record, expected):  # type: ignore[no-untyped-def]
    assert read_record(record) == expected


def run(seq):  # type: ignore[no-untyped-def]
    watch, sent = Watch(), []
    for seen in seq:
        watch, out = step(watch, seen, DOCK)
        sent += out
    return sent


def test_a_delivery_notifies_delivered_only():
    sent = run([status("outbound", True, "IN_AIR", (2.0, 3.0, 1.0), target="armchair"),
                Arrived("hovering at armchair"),
                status("return", True, "IN_AIR", (2.0, 3.0, 1.0), target="armchair"),
                status("completed", False, "ON_GROUND", (1.1, 2.1, 0.0), target="armchair"),
                Ended(MissionResult.COMPLETED, "completed")])
    assert [(n.notice, n.place) for n in sent] == [(Notice.DELIVERED, "armchair")]
    assert json.loads(sent[0].payload())["event_type"] == "delivered"


def test_a_battery_abort_away_from_the_dock_notifies_three_things_once():
    sent = run([status("outbound", True, "IN_AIR", (2.0, 3.0, 1.0), target="armchair"),
                Tripped("battery_low"), Tripped("battery_low"),
                status("landing", True, "LANDING", (2.5, 3.5, 0.3), target="armchair"),
                status("aborted", False, "ON_GROUND", (2.5, 3.5, 0.0), target="armchair"),
                status("aborted", False, "ON_GROUND", (2.5, 3.5, 0.0), target="armchair"),
                Ended(MissionResult.ABORTED, "battery_low")])
    assert [n.notice for n in sent] == [Notice.BATTERY_LOW, Notice.LANDED_AWAY, Notice.ABORTED]
    away = json.loads(sent[1].payload())
    assert away["position_m"] == [2.5, 3.5, 0.0] and away["message"] == "landed 2.1 m from the dock"
    assert json.loads(sent[2].payload())["message"] == "aborted: battery_low"


def test_the_battery_warning_rearms_for_the_next_mission():
    sent = run([Tripped("battery_low"), Ended(MissionResult.ABORTED, "battery_low"), Tripped("battery_low")])
    assert [n.notice for n in sent] == [Notice.BATTERY_LOW, Notice.ABORTED, Notice.BATTERY_LOW]


def test_other_failsafes_and_refusals_send_nothing():
    assert run([Tripped("tracking_error"), Ended(MissionResult.REFUSED, "preflight: battery"),
                status("idle", False, "ON_GROUND", (6.0, 6.0, 0.0))]) == []


def test_last_result_text():
    assert last_result(Ended(MissionResult.ABORTED, "operator abort")) == "aborted: operator abort"
    assert len(last_result(Ended(MissionResult.ABORTED, "x" * 400))) == 255
