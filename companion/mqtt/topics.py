"""The MQTT topic layout of one drone (pure).

Everything the bridge publishes or listens to lives under ``base_topic`` (default ``assistant_drone``)::

    assistant_drone/availability          online | offline (retained; offline is the last will)
    assistant_drone/state                 mission state: idle, outbound, hover, ... (retained)
    assistant_drone/status                the state in words (retained)
    assistant_drone/battery               battery percent, an integer (retained)
    assistant_drone/place                 the place the drone is at, or "between places" (retained)
    assistant_drone/last_result           "completed: ..." | "aborted: REASON" | "refused: ..." (retained)
    assistant_drone/in_flight             ON | OFF (retained)
    assistant_drone/last_command          the reply to the last button press (retained)
    assistant_drone/event                 {"event_type": "delivered", ...} (not retained)
    assistant_drone/command/goto/<id>     PRESS: fly to the place
    assistant_drone/command/return        PRESS: fly back to the dock and land
    assistant_drone/command/land          PRESS: land where it is

Discovery configs go to ``<discovery_prefix>/<component>/<base_topic>/<object_id>/config``.
"""

from __future__ import annotations

import enum
import hashlib
import re
from dataclasses import dataclass

PAYLOAD_ONLINE = "online"
PAYLOAD_OFFLINE = "offline"
PAYLOAD_PRESS = "PRESS"


class Value(enum.StrEnum):
    """A retained value topic (its last path element)."""

    STATE = "state"
    STATUS = "status"
    BATTERY = "battery"
    PLACE = "place"
    LAST_RESULT = "last_result"
    IN_FLIGHT = "in_flight"
    LAST_COMMAND = "last_command"


_CLEAN = re.compile(r"[a-z0-9_]+")


def place_id(name: str) -> str:
    """A topic- and id-safe name for a place: ``armchair`` stays, ``Kitchen table`` becomes
    ``kitchen_table_<6 hex>`` (the hash keeps two names that clean up alike apart)."""
    if _CLEAN.fullmatch(name):
        return name
    cleaned = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "place"
    return f"{cleaned}_{hashlib.sha1(name.encode()).hexdigest()[:6]}"


@dataclass(frozen=True)
class Topics:
    base: str = "assistant_drone"
    discovery_prefix: str = "homeassistant"

    @property
    def availability(self) -> str:
        return f"{self.base}/availability"

    @property
    def event(self) -> str:
        return f"{self.base}/event"

    @property
    def return_command(self) -> str:
        return f"{self.base}/command/return"

    @property
    def land_command(self) -> str:
        return f"{self.base}/command/land"

    @property
    def goto_prefix(self) -> str:
        return f"{self.base}/command/goto/"

    def value(self, which: Value) -> str:
        return f"{self.base}/{which.value}"

    def goto_command(self, place: str) -> str:
        return self.goto_prefix + place_id(place)

    def config(self, component: str, object_id: str) -> str:
        """The discovery config topic of one entity."""
        return f"{self.discovery_prefix}/{component}/{self.node_id}/{object_id}/config"

    @property
    def node_id(self) -> str:
        """The base topic as one id ([a-zA-Z0-9_-]): the device identifier and the prefix of unique ids."""
        return re.sub(r"[^A-Za-z0-9_-]+", "_", self.base)

    @property
    def command_filter(self) -> str:
        """The subscription that receives every button press."""
        return f"{self.base}/command/#"
