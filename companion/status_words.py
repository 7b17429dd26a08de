"""The state line in words for the household: ``describe(status) -> "Flying to the armchair"``.

Pure: a :class:`~companion.status.MissionStatus` in, one short sentence out (no numbers a household does not
need; the battery is shown beside it). Used by the web page and the MQTT bridge, so a phone and Home
Assistant say the same thing. A failsafe in progress wins over the mission state, because it is what the
drone is doing now (``"Battery low: landing where it is"``); then what sensing has it do (``"Waiting: someone
is in the way"``, ``"Backing away from someone"``); then the mission state.
"""

from __future__ import annotations

import re

from companion.mission_state import AT_REST, MissionState
from companion.status import MissionStatus

_XYZ = re.compile(r"^\s*-?\d+(\.\d*)?\s*,\s*-?\d+(\.\d*)?\s*,\s*-?\d+(\.\d*)?\s*$")

# what happened, for each failsafe reason of companion.failsafe
_CAUSE_WORDS = {
    "heartbeat_lost": "Lost contact with the flight controller",
    "telemetry_stale": "Lost track of its position",
    "fc_failsafe": "The flight controller took over",
    "mode_takeover": "A pilot took over",
    "battery_low": "Battery low",
    "predicted_breach": "Too close to something",
    "tracking_error": "Off its path",
    "path_blocked": "The way is blocked",
    "planner_failure": "No way through",
}
# what the drone does about it (companion.failsafe.Action values); a yield says it in the cause
_ACTION_WORDS = {"hold": "waiting", "replan": "finding another way", "land": "landing where it is",
                 "disarm": "stopping the motors", "yield": ""}
# a reason this module does not know (added later, e.g. by sensing): the action's verb and the detail
_UNKNOWN_VERBS = {"hold": "Waiting", "yield": "Waiting", "replan": "Finding another way", "land": "Landing",
                  "disarm": "Stopping the motors"}


# what sensing has the drone do, in flight (companion.perception: Reaction value, SenseReason value; None:
# any reason). Slowing for an obstacle is not news (it happens by every wall); slowing for someone is.
_SENSING_WORDS = {
    ("hold", "person_ahead"): "Waiting: someone is in the way",
    ("hold", "clear"): "Waiting a moment: the way is clear again",
    ("hold", None): "Waiting: something is in the way",
    ("retreat", None): "Backing away from someone",
    ("slow", "person_ahead"): "Slowing down: someone is near the way",
    ("creep", None): "Flying slowly: it cannot see ahead",
    ("replan", None): "Finding a way around something in the way",
    ("return_to_dock", None): "The way is blocked: coming back to the dock",
    ("land", "sensor_timeout"): "It cannot see: landing where it is",
    ("land", None): "The way is blocked: landing nearby",
}
_SENSED_STATES = frozenset({MissionState.OUTBOUND, MissionState.RETURN, MissionState.HOVER, MissionState.HOLDING})
# the holds that are not the operator's (MissionState.HOLDING's message prefix -> words)
_HOLD_WORDS = {"backing away": "Backing away from someone",
               "blocked: flying to a landing spot": "The way is blocked: landing nearby"}


def place_words(place: str | None) -> str:
    """``"armchair"`` -> ``"the armchair"``, ``"kitchen_table"`` -> ``"the kitchen table"``,
    ``"2.5,1,1.2"`` -> ``"2.5, 1, 1.2"`` (room metres), None -> ``"the place"``."""
    if not place:
        return "the place"
    if _XYZ.match(place):
        return ", ".join(p.strip() for p in place.split(","))
    return "the " + place.replace("_", " ").replace("-", " ").strip()


def _failsafe_words(reason: str, action: str | None, detail: str) -> str:
    cause = _CAUSE_WORDS.get(reason)
    if cause is not None:
        doing = _ACTION_WORDS.get(action or "", "")
        return f"{cause}: {doing}" if doing else cause
    verb = _UNKNOWN_VERBS.get(action or "", "Waiting")
    what = detail.strip().rstrip(".") or reason.replace("_", " ")
    return f"{verb}: {what}"


def describe(status: MissionStatus) -> str:
    """The state line in words (one short sentence, no trailing full stop)."""
    try:
        state = MissionState(status.state)
    except ValueError:
        return status.state.replace("_", " ").capitalize() or "Unknown"
    place = place_words(status.target)
    if status.failsafe.reason and state not in AT_REST:
        return _failsafe_words(status.failsafe.reason, status.failsafe.action, status.failsafe.detail)
    sensed = _sensing_words(status, state)
    if sensed is not None:
        return sensed
    if state is MissionState.IDLE:
        if not status.link.connected:
            return "Not connected to the drone"
        last = _last_result(status.message)  # idle keeps the message of the mission that ended
        if last is not None:
            return last
        landed = status.vehicle.landed_state in ("ON_GROUND", "UNKNOWN") and not status.vehicle.armed
        return "Ready on the dock" if landed else "Ready"
    words = {
        MissionState.CONNECTING: "Connecting to the drone",
        MissionState.PREFLIGHT: f"Checking the way to {place}",
        MissionState.WAITING_ARMABLE: "Waiting for the drone to be ready",
        MissionState.ARMING: "Starting the motors",
        MissionState.TAKEOFF: "Taking off",
        MissionState.OUTBOUND: f"Flying to {place}",
        MissionState.HOVER: f"At {place}",
        MissionState.RETURN: "Coming back to the dock",
        MissionState.LANDING: "Landing",
        MissionState.HOLDING: "Holding still: waiting for your next command",
        MissionState.COMPLETED: "Back on the dock",
    }
    if state in words:
        return words[state]
    reason = _after_colon(status.message)
    if state is MissionState.ABORTED:
        return f"Stopped: {reason}" if reason else "Stopped"
    return f"Could not fly: {reason}" if reason else "Could not fly"


def _sensing_words(status: MissionStatus, state: MissionState) -> str | None:
    """What sensing has the drone do now, in words (None: nothing the household needs to hear)."""
    if state is MissionState.HOLDING:
        for prefix, words in _HOLD_WORDS.items():
            if status.message.startswith(prefix):
                return words
        if status.message.startswith("operator hold"):
            return None
    if state not in _SENSED_STATES or not status.sensing_action:
        return None
    reason = status.sensing.split(":", 1)[0].strip()
    return _SENSING_WORDS.get((status.sensing_action, reason), _SENSING_WORDS.get((status.sensing_action, None)))


def _after_colon(message: str) -> str:
    return message.split(":", 1)[1].strip() if ":" in message else message.strip()


def _last_result(message: str) -> str | None:
    """The words for the mission that just ended (its ``"<result>: <reason>"`` message), if any."""
    result = message.split(":", 1)[0].strip()
    if result == "completed":
        return "Back on the dock"
    if result == "aborted":
        return f"Stopped: {_after_colon(message)}"
    if result == "refused":
        return f"Could not fly: {_after_colon(message)}"
    return None
