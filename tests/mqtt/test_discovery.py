"""Discovery payloads against Home Assistant's documented schema (tests/mqtt/ha_schema.py), and the topic ids."""

from __future__ import annotations

import json

import pytest

from companion.mqtt.discovery import discovery_messages, goto_places, place_changes
from companion.mqtt.topics import Topics, place_id
from companion.mqtt.values import Notice
from tests.mqtt import ha_schema

TOPICS = Topics("assistant_drone", "homeassistant")
PLACES = ("dock", "armchair", "bedside", "Kitchen table")


def configs(places=PLACES, topics=TOPICS):  # type: ignore[no-untyped-def]
    return {m.topic: json.loads(m.payload) for m in discovery_messages(topics, places, "1.2.3")}


def test_every_config_matches_the_documented_schema():
    got = configs()
    for topic, cfg in got.items():
        assert ha_schema.problems(topic, cfg) == [], topic
    assert all(m.retain for m in discovery_messages(TOPICS, PLACES, "1"))


def test_the_schema_check_can_fail():
    topic, cfg = next((t, c) for t, c in configs().items() if "/button/" in t)
    assert ha_schema.problems(topic, {k: v for k, v in cfg.items() if k != "command_topic"}) == [
        "missing required command_topic"]
    assert ha_schema.problems(topic, {**cfg, "comand_topic": "x"}) == ["unknown option comand_topic"]
    assert ha_schema.problems(topic, {**cfg, "device": {"name": "x"}}) == ["device needs identifiers or connections"]
    assert ha_schema.problems("homeassistant/button/x/config/extra", cfg)


def test_one_device_and_unique_ids():
    got = configs()
    ids = [c["unique_id"] for c in got.values()]
    assert len(ids) == len(set(ids))
    devices = {json.dumps(c["device"], sort_keys=True) for c in got.values()}
    assert len(devices) == 1
    assert json.loads(devices.pop())["identifiers"] == ["assistant_drone"]
    assert {c["availability"][0]["topic"] for c in got.values()} == {"assistant_drone/availability"}
    assert {c["origin"]["name"] for c in got.values()} == {"assistant-drone companion"}


@pytest.mark.parametrize("component, object_id, name, key, topic", [
    ("button", "goto_armchair", "Bring to armchair", "command_topic", "assistant_drone/command/goto/armchair"),
    ("button", "goto_bedside", "Bring to bedside", "command_topic", "assistant_drone/command/goto/bedside"),
    ("button", f"goto_{place_id('Kitchen table')}", "Bring to Kitchen table", "command_topic",
     f"assistant_drone/command/goto/{place_id('Kitchen table')}"),
    ("button", "return", "Return to dock", "command_topic", "assistant_drone/command/return"),
    ("button", "land", "Land now", "command_topic", "assistant_drone/command/land"),
    ("sensor", "state", "State", "state_topic", "assistant_drone/state"),
    ("sensor", "status", "Status", "state_topic", "assistant_drone/status"),
    ("sensor", "battery", "Battery", "state_topic", "assistant_drone/battery"),
    ("sensor", "place", "Current place", "state_topic", "assistant_drone/place"),
    ("sensor", "last_result", "Last result", "state_topic", "assistant_drone/last_result"),
    ("sensor", "last_command", "Last command", "state_topic", "assistant_drone/last_command"),
    ("binary_sensor", "in_flight", "In flight", "state_topic", "assistant_drone/in_flight"),
    ("event", "notification", "Notification", "state_topic", "assistant_drone/event"),
])
def test_entity_table(component, object_id, name, key, topic):  # type: ignore[no-untyped-def]
    cfg = configs()[f"homeassistant/{component}/assistant_drone/{object_id}/config"]
    assert cfg["name"] == name and cfg[key] == topic
    assert cfg["unique_id"] == f"assistant_drone_{object_id}"
    assert cfg["default_entity_id"] == f"{component}.assistant_drone_{object_id}"


def test_dock_has_no_goto_button_and_the_counts_add_up():
    got = configs()
    buttons = [t for t in got if "/button/" in t]
    assert not any("goto_dock" in t for t in buttons)
    assert len(buttons) == 2 + 3  # return, land, three places
    assert goto_places(PLACES) == ("Kitchen table", "armchair", "bedside")


def test_battery_event_and_enum_details():
    got = configs()
    battery = got["homeassistant/sensor/assistant_drone/battery/config"]
    assert (battery["device_class"], battery["unit_of_measurement"], battery["state_class"]) == (
        "battery", "%", "measurement")
    event = got["homeassistant/event/assistant_drone/notification/config"]
    assert event["event_types"] == ["delivered", "aborted", "landed_away", "battery_low"] == [n.value for n in Notice]
    state = got["homeassistant/sensor/assistant_drone/state/config"]
    assert {"idle", "outbound", "hover", "return", "landing", "aborted"} <= set(state["options"])


def test_place_changes_add_and_remove_buttons():
    msgs = place_changes(TOPICS, ["dock", "armchair", "bedside"], ["dock", "armchair", "sofa"], "1")
    assert [(m.topic, bool(m.payload), m.retain) for m in msgs] == [
        ("homeassistant/button/assistant_drone/goto_sofa/config", True, True),
        ("homeassistant/button/assistant_drone/goto_bedside/config", False, True),
    ]
    assert json.loads(msgs[0].payload)["command_topic"] == "assistant_drone/command/goto/sofa"
    assert place_changes(TOPICS, ["dock", "a"], ["a", "dock"], "1") == []


def test_other_prefix_and_base_topic():
    got = configs(("dock", "sofa"), Topics("house/drone-2", "ha"))
    cfg = got["ha/button/house_drone-2/goto_sofa/config"]
    assert cfg["command_topic"] == "house/drone-2/command/goto/sofa"
    assert cfg["unique_id"] == "house_drone-2_goto_sofa"
    for topic, c in got.items():
        assert ha_schema.problems(topic, c, "ha") == [], topic


@pytest.mark.parametrize("name, expected", [
    ("armchair", "armchair"), ("bed_2", "bed_2"),
    ("Kitchen table", "kitchen_table_"), ("sofa/left", "sofa_left_"), ("#+", "place_"),
])
def test_place_ids_are_topic_safe(name, expected):  # type: ignore[no-untyped-def]
    got = place_id(name)
    assert got == expected if not expected.endswith("_") else got.startswith(expected) and len(got) == len(expected) + 6
    assert all(c.isalnum() or c == "_" for c in got)


def test_place_ids_of_names_that_clean_up_alike_differ():
    assert place_id("Arm chair") != place_id("arm-chair")
