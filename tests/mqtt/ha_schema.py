"""Home Assistant's MQTT discovery schema, as documented per component (home-assistant.io/integrations/
<component>.mqtt and /integrations/mqtt#discovery-messages), for the components the bridge announces.

Written from the docs, not from our payload builders: REQUIRED are the keys marked "Required", OPTIONS the
documented ones (a key outside them is a typo Home Assistant would reject). :func:`problems` lists what is
wrong with one config; an empty list is a valid config.
"""

from __future__ import annotations

import re
from typing import Any

COMMON = {
    "availability", "availability_mode", "availability_template", "availability_topic", "default_entity_id",
    "device", "enabled_by_default", "encoding", "entity_category", "entity_picture", "icon",
    "json_attributes_template", "json_attributes_topic", "name", "object_id", "origin", "payload_available",
    "payload_not_available", "platform", "qos", "unique_id",
}
REQUIRED: dict[str, set[str]] = {
    "button": {"command_topic"},
    "sensor": {"state_topic"},
    "binary_sensor": {"state_topic"},
    "event": {"state_topic", "event_types"},
}
OPTIONS: dict[str, set[str]] = {
    "button": {"command_template", "command_topic", "device_class", "payload_press", "retain"},
    "sensor": {"device_class", "expire_after", "force_update", "last_reset_value_template", "options",
               "state_class", "state_topic", "suggested_display_precision", "unit_of_measurement",
               "value_template"},
    "binary_sensor": {"device_class", "expire_after", "force_update", "off_delay", "payload_off", "payload_on",
                      "state_topic", "value_template"},
    "event": {"device_class", "event_types", "state_topic", "value_template"},
}
DEVICE = {"configuration_url", "connections", "hw_version", "identifiers", "manufacturer", "model", "model_id",
          "name", "serial_number", "suggested_area", "sw_version", "via_device"}
ORIGIN = {"name", "sw_version", "support_url"}
AVAILABILITY = {"topic", "payload_available", "payload_not_available", "value_template"}
ENTITY_CATEGORIES = {"config", "diagnostic"}
SENSOR_STATE_CLASSES = {"measurement", "measurement_angle", "total", "total_increasing"}
# what Home Assistant matches after the discovery prefix
CONFIG_TOPIC = re.compile(r"^(?P<component>\w+)/(?:(?P<node>[A-Za-z0-9_-]+)/)?(?P<object>[A-Za-z0-9_-]+)/config$")


def _topic_ok(topic: Any) -> bool:
    return isinstance(topic, str) and bool(topic) and not any(c in topic for c in "+#")


def problems(topic: str, cfg: dict[str, Any], prefix: str = "homeassistant") -> list[str]:
    """What Home Assistant (discovery prefix ``prefix``) would object to in the config ``cfg`` on ``topic``."""
    m = CONFIG_TOPIC.match(topic[len(prefix) + 1:]) if topic.startswith(prefix + "/") else None
    if m is None:
        return [f"{topic}: not <prefix>/<component>/[<node_id>/]<object_id>/config"]
    component = m["component"]
    if component not in REQUIRED:
        return [f"{topic}: component {component!r} not covered by this schema"]
    out = [f"missing required {k}" for k in sorted(REQUIRED[component] - set(cfg))]
    out += [f"unknown option {k}" for k in sorted(set(cfg) - COMMON - OPTIONS[component])]
    for key in ("state_topic", "command_topic"):
        if key in cfg and not _topic_ok(cfg[key]):
            out.append(f"{key} {cfg[key]!r} is not a topic one can publish to")
    if not isinstance(cfg.get("unique_id"), str) or not cfg["unique_id"]:
        out.append("unique_id missing (needed for a device and for the entity registry)")
    dev = cfg.get("device")
    if not isinstance(dev, dict) or not (dev.get("identifiers") or dev.get("connections")):
        out.append("device needs identifiers or connections")
    else:
        out += [f"unknown device option {k}" for k in sorted(set(dev) - DEVICE)]
    origin = cfg.get("origin")
    if origin is not None and (not isinstance(origin, dict) or not origin.get("name")):
        out.append("origin needs a name")
    elif isinstance(origin, dict):
        out += [f"unknown origin option {k}" for k in sorted(set(origin) - ORIGIN)]
    avail = cfg.get("availability")
    if avail is not None:
        if "availability_topic" in cfg:
            out.append("availability and availability_topic are exclusive")
        if not isinstance(avail, list) or not avail:
            out.append("availability must be a non-empty list")
        else:
            for item in avail:
                if not isinstance(item, dict) or not _topic_ok(item.get("topic")):
                    out.append(f"availability item {item!r} needs a topic")
                else:
                    out += [f"unknown availability option {k}" for k in sorted(set(item) - AVAILABILITY)]
    if "entity_category" in cfg and cfg["entity_category"] not in ENTITY_CATEGORIES:
        out.append(f"entity_category {cfg['entity_category']!r}")
    if "default_entity_id" in cfg and not str(cfg["default_entity_id"]).startswith(component + "."):
        out.append(f"default_entity_id {cfg['default_entity_id']!r} must start with {component}.")
    if component == "sensor":
        if cfg.get("device_class") == "enum" and not (cfg.get("options") and "unit_of_measurement" not in cfg):
            out.append("an enum sensor needs options and no unit")
        if "options" in cfg and cfg.get("device_class") != "enum":
            out.append("options only with device_class enum")
        if "state_class" in cfg and cfg["state_class"] not in SENSOR_STATE_CLASSES:
            out.append(f"state_class {cfg['state_class']!r}")
    if component == "event":
        types = cfg.get("event_types")
        if not isinstance(types, list) or not types or not all(isinstance(t, str) and t for t in types):
            out.append("event_types must be a non-empty list of strings")
    return out
