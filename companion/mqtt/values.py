"""What the drone's Home Assistant entities show, and when it notifies (pure: no client, no clock).

:func:`sensor_values` turns a :class:`~companion.status.MissionStatus` into the retained value of each
sensor topic. Flight-log records (the daemon's event stream) are read once, at this edge, into typed
:data:`Happening` values (:func:`read_record`); :func:`step` folds them and status snapshots into
:class:`Notification` values, the MQTT events an automation can forward to a phone:

- ``delivered``: the drone reached the place and hovers there;
- ``aborted``: a mission ended aborted (a failsafe, the operator, an error after arming);
- ``landed_away``: it came down more than :data:`LANDED_AWAY_M` (horizontally) from the dock;
- ``battery_low``: the battery failsafe tripped in flight (once per mission).
"""

from __future__ import annotations

import enum
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

from companion.flight_summary import MissionResult
from companion.mission_state import MissionState
from companion.mqtt.topics import Value
from companion.status import MissionStatus

IN_FLIGHT_ON, IN_FLIGHT_OFF = "ON", "OFF"
BETWEEN_PLACES = "between places"
AT_PLACE_RADIUS_M = 0.5  # horizontal distance within which the drone is "at" a place
LANDED_AWAY_M = 0.5  # horizontal distance from the dock beyond which a landing is "away"
_AIRBORNE = ("IN_AIR", "TAKEOFF", "LANDING")

Point = tuple[float, float, float]


class Notice(enum.StrEnum):
    DELIVERED = "delivered"
    ABORTED = "aborted"
    LANDED_AWAY = "landed_away"
    BATTERY_LOW = "battery_low"


@dataclass(frozen=True)
class Notification:
    notice: Notice
    message: str
    place: str | None = None  # the mission's place
    position_m: Point | None = None  # room frame (ENU, metres) when it happened

    def payload(self) -> str:
        """The event topic payload: Home Assistant reads ``event_type``; the rest become attributes."""
        return json.dumps({"event_type": self.notice.value, "message": self.message, "place": self.place,
                           "position_m": None if self.position_m is None else list(self.position_m)})


# ---------------------------------------------------------------- sensors

def in_flight(status: MissionStatus) -> bool:
    """Armed, or the autopilot says it is in the air (taking off, flying, landing)."""
    return status.vehicle.armed or status.vehicle.landed_state in _AIRBORNE


def current_place(position_m: Point | None, places: Mapping[str, Point],
                  radius_m: float = AT_PLACE_RADIUS_M) -> str:
    """The place nearest to ``position_m`` within ``radius_m`` horizontally, else :data:`BETWEEN_PLACES`;
    ``"unknown"`` without a position."""
    if position_m is None:
        return "unknown"
    best, best_d = BETWEEN_PLACES, radius_m
    for name in sorted(places):
        p = places[name]
        d = math.hypot(position_m[0] - p[0], position_m[1] - p[1])
        if d <= best_d:
            best, best_d = name, d
    return best


def sensor_values(status: MissionStatus, places: Mapping[str, Point],
                  describe: Callable[[MissionStatus], str]) -> dict[Value, str]:
    """The retained value of every status sensor (battery left out while unknown: HA wants a number)."""
    values = {
        Value.STATE: status.state,
        Value.STATUS: describe(status),
        Value.PLACE: current_place(status.vehicle.position_m, places),
        Value.IN_FLIGHT: IN_FLIGHT_ON if in_flight(status) else IN_FLIGHT_OFF,
    }
    if status.vehicle.battery_pct is not None and math.isfinite(status.vehicle.battery_pct):
        values[Value.BATTERY] = str(round(status.vehicle.battery_pct))
    return values


# ---------------------------------------------------------------- log records, read once

@dataclass(frozen=True)
class Arrived:
    """The mission entered ``hover`` at its place."""

    message: str


@dataclass(frozen=True)
class Ended:
    """A mission's ``summary`` record."""

    result: MissionResult
    reason: str


@dataclass(frozen=True)
class Tripped:
    """A ``failsafe`` record (its reason value, e.g. ``battery_low``)."""

    reason: str


Happening = Arrived | Ended | Tripped


def read_record(record: Mapping[str, Any]) -> Happening | None:
    """A flight-log record -> the typed happening it reports, or None for the others."""
    kind = record.get("kind")
    if kind == "state" and record.get("state") == MissionState.HOVER.value:
        return Arrived(str(record.get("message", "")))
    if kind == "summary":
        try:
            return Ended(MissionResult(str(record.get("result"))), str(record.get("exit_reason", "")))
        except ValueError:
            return None
    if kind == "failsafe" and isinstance(record.get("reason"), str):
        return Tripped(record["reason"])
    return None


def last_result(ended: Ended) -> str:
    """The "Last result" sensor value: ``completed: completed``, ``aborted: battery_low`` ..."""
    return f"{ended.result.value}: {ended.reason}"[:255]  # HA keeps at most 255 characters of a state


# ---------------------------------------------------------------- notifications

@dataclass(frozen=True)
class Watch:
    """What the notifier remembers between inputs."""

    flying: bool = False  # in flight at the last status
    battery_warned: bool = False  # this mission's battery_low already sent
    target: str | None = None  # the place of the mission in progress (or the last one)


def step(watch: Watch, seen: MissionStatus | Happening, dock_m: Point) -> tuple[Watch, tuple[Notification, ...]]:
    """Fold one status snapshot or one happening into the watch; returns the new watch and what to send."""
    if isinstance(seen, MissionStatus):
        return _status(watch, seen, dock_m)
    if isinstance(seen, Arrived):
        return watch, (Notification(Notice.DELIVERED, seen.message or f"at {watch.target}", watch.target),)
    if isinstance(seen, Ended):
        out: tuple[Notification, ...] = ()
        if seen.result is MissionResult.ABORTED:
            out = (Notification(Notice.ABORTED, f"aborted: {seen.reason}", watch.target),)
        return replace(watch, battery_warned=False), out
    if seen.reason == Notice.BATTERY_LOW.value and not watch.battery_warned:
        return replace(watch, battery_warned=True), (
            Notification(Notice.BATTERY_LOW, "battery low: landing", watch.target),)
    return watch, ()


def _status(watch: Watch, status: MissionStatus, dock_m: Point) -> tuple[Watch, tuple[Notification, ...]]:
    flying = in_flight(status)
    target = status.target if status.target is not None else watch.target
    out: tuple[Notification, ...] = ()
    pos = status.vehicle.position_m
    if watch.flying and not flying and pos is not None:
        away_m = math.hypot(pos[0] - dock_m[0], pos[1] - dock_m[1])
        if away_m > LANDED_AWAY_M:
            out = (Notification(Notice.LANDED_AWAY, f"landed {away_m:.1f} m from the dock", target,
                                (float(pos[0]), float(pos[1]), float(pos[2]))),)
    return replace(watch, flying=flying, target=target), out
