"""Home Assistant MQTT discovery configs for the drone (pure: values in, messages out).

One device (identifier = the base topic) with: a button per place ("Bring to <place>", the dock excluded:
"Return to dock" is that button), "Return to dock", "Land now", sensors for the mission state, the state in
words, battery, current place, last result and last command, a binary sensor "In flight", and an event
entity "Notification" (delivered, aborted, landed_away, battery_low). Every entity carries the same
availability topic, whose ``offline`` is the client's last will, and an ``origin`` naming this software.

Configs are retained, so Home Assistant finds them whenever it (re)starts; a place that went away gets an
empty retained payload on its config topic, which is how discovery removes an entity.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from companion.mission_state import MissionState
from companion.mqtt.topics import PAYLOAD_OFFLINE, PAYLOAD_ONLINE, PAYLOAD_PRESS, Topics, Value, place_id
from companion.mqtt.values import IN_FLIGHT_OFF, IN_FLIGHT_ON, Notice

DOCK = "dock"
SOFTWARE = "assistant-drone companion"


@dataclass(frozen=True)
class Message:
    """One MQTT publication: ``payload`` is UTF-8 text, ``""`` clears a retained topic."""

    topic: str
    payload: str
    retain: bool = True


def software_version() -> str:
    try:
        return metadata.version("assistant-drone-companion")
    except metadata.PackageNotFoundError:  # running from a source tree that was never installed
        return "0"


def goto_places(places: Iterable[str]) -> tuple[str, ...]:
    """The places that get a button, sorted (the dock has the return button)."""
    return tuple(sorted(p for p in set(places) if p != DOCK))


def _common(topics: Topics, component: str, object_id: str, name: str, version: str) -> dict[str, Any]:
    node = topics.node_id
    return {
        "name": name,
        "unique_id": f"{node}_{object_id}",
        # the entity id Home Assistant gives it (``object_id`` is deprecated for this since HA 2025.10)
        "default_entity_id": f"{component}.{node}_{object_id}",
        "availability": [{"topic": topics.availability, "payload_available": PAYLOAD_ONLINE,
                          "payload_not_available": PAYLOAD_OFFLINE}],
        "device": {"identifiers": [node], "name": node.replace("_", " ").capitalize(),
                   "manufacturer": "assistant-drone", "model": "indoor assistant quadrotor",
                   "sw_version": version},
        "origin": {"name": SOFTWARE, "sw_version": version},
    }


def _button(topics: Topics, object_id: str, name: str, command_topic: str, icon: str,
            version: str) -> tuple[str, str, dict[str, Any]]:
    cfg = {**_common(topics, "button", object_id, name, version), "command_topic": command_topic,
           "payload_press": PAYLOAD_PRESS, "icon": icon}
    return "button", object_id, cfg


def _sensor(topics: Topics, which: Value, name: str, version: str, **extra: Any) -> tuple[str, str, dict[str, Any]]:
    cfg = {**_common(topics, "sensor", which.value, name, version), "state_topic": topics.value(which), **extra}
    return "sensor", which.value, cfg


def place_button(topics: Topics, place: str, version: str) -> tuple[str, str, dict[str, Any]]:
    return _button(topics, f"goto_{place_id(place)}", f"Bring to {place}", topics.goto_command(place),
                   "mdi:map-marker", version)


def fixed_entities(topics: Topics, version: str) -> list[tuple[str, str, dict[str, Any]]]:
    """(component, object_id, config) of every entity that does not depend on the map."""
    return [
        _button(topics, "return", "Return to dock", topics.return_command, "mdi:home-import-outline", version),
        _button(topics, "land", "Land now", topics.land_command, "mdi:arrow-collapse-down", version),
        _sensor(topics, Value.STATE, "State", version, device_class="enum",
                options=[s.value for s in MissionState], icon="mdi:quadcopter"),
        _sensor(topics, Value.STATUS, "Status", version, icon="mdi:message-text-outline"),
        _sensor(topics, Value.BATTERY, "Battery", version, device_class="battery", unit_of_measurement="%",
                state_class="measurement"),
        _sensor(topics, Value.PLACE, "Current place", version, icon="mdi:map-marker-radius"),
        _sensor(topics, Value.LAST_RESULT, "Last result", version, icon="mdi:flag-checkered"),
        _sensor(topics, Value.LAST_COMMAND, "Last command", version, entity_category="diagnostic",
                icon="mdi:gesture-tap-button"),
        ("binary_sensor", Value.IN_FLIGHT.value,
         {**_common(topics, "binary_sensor", Value.IN_FLIGHT.value, "In flight", version),
          "state_topic": topics.value(Value.IN_FLIGHT),
          "payload_on": IN_FLIGHT_ON, "payload_off": IN_FLIGHT_OFF, "icon": "mdi:airplane"}),
        ("event", "notification",
         {**_common(topics, "event", "notification", "Notification", version), "state_topic": topics.event,
          "event_types": [n.value for n in Notice], "icon": "mdi:bell-ring"}),
    ]


def _message(topics: Topics, entity: tuple[str, str, dict[str, Any]]) -> Message:
    component, object_id, cfg = entity
    return Message(topics.config(component, object_id), json.dumps(cfg, sort_keys=True))


def discovery_messages(topics: Topics, places: Iterable[str], version: str) -> list[Message]:
    """Every discovery config for a map with ``places`` (retained)."""
    entities = fixed_entities(topics, version) + [place_button(topics, p, version) for p in goto_places(places)]
    return [_message(topics, e) for e in entities]


def place_changes(topics: Topics, old: Iterable[str], new: Iterable[str], version: str) -> list[Message]:
    """The messages that turn the buttons of ``old`` places into those of ``new``: a config for each new
    place, an empty retained config (removal) for each place that went away."""
    before, after = set(goto_places(old)), set(goto_places(new))
    added = [_message(topics, place_button(topics, p, version)) for p in sorted(after - before)]
    removed = [Message(topics.config("button", f"goto_{place_id(p)}"), "") for p in sorted(before - after)]
    return added + removed
