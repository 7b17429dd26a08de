"""describe(status): the household's state line in words."""

from __future__ import annotations

import pytest

from companion.status import FailsafeStatus, LinkStatus, MissionStatus, VehicleStatus
from companion.status_words import describe, place_words

UP = LinkStatus(connected=True)


@pytest.mark.parametrize(("status", "words"), [
    (MissionStatus(state="idle", link=LinkStatus(connected=False)), "Not connected to the drone"),
    (MissionStatus(state="idle", link=UP, vehicle=VehicleStatus(landed_state="ON_GROUND")), "Ready on the dock"),
    (MissionStatus(state="idle", link=UP, message="completed: completed"), "Back on the dock"),
    (MissionStatus(state="idle", link=UP, message="aborted: operator abort: returned to the dock and landed"),
     "Stopped: operator abort: returned to the dock and landed"),
    (MissionStatus(state="idle", link=UP, message="refused: battery too low"), "Could not fly: battery too low"),
    (MissionStatus(state="preflight", target="armchair"), "Checking the way to the armchair"),
    (MissionStatus(state="takeoff", target="armchair"), "Taking off"),
    (MissionStatus(state="outbound", target="armchair"), "Flying to the armchair"),
    (MissionStatus(state="outbound", target="kitchen_table"), "Flying to the kitchen table"),
    (MissionStatus(state="outbound", target="2.5,1,1.2"), "Flying to 2.5, 1, 1.2"),
    (MissionStatus(state="hover", target="armchair"), "At the armchair"),
    (MissionStatus(state="return", target="armchair"), "Coming back to the dock"),
    (MissionStatus(state="landing"), "Landing"),
    (MissionStatus(state="holding"), "Holding still: waiting for your next command"),
    (MissionStatus(state="completed"), "Back on the dock"),
    (MissionStatus(state="aborted", message="aborted: battery_low"), "Stopped: battery_low"),
    (MissionStatus(state="failed", message="refused: no path to the armchair"),
     "Could not fly: no path to the armchair"),
    (MissionStatus(state="outbound", target="armchair", failsafe=FailsafeStatus(reason="battery_low", action="land")),
     "Battery low: landing where it is"),
    (MissionStatus(state="outbound", failsafe=FailsafeStatus(reason="path_blocked", action="replan")),
     "The way is blocked: finding another way"),
    (MissionStatus(state="landing", failsafe=FailsafeStatus(reason="predicted_breach", action="land")),
     "Too close to something: landing where it is"),
    (MissionStatus(state="holding", failsafe=FailsafeStatus(reason="predicted_breach", action="replan")),
     "Too close to something: finding another way"),
    (MissionStatus(state="outbound", failsafe=FailsafeStatus(reason="mode_takeover", action="yield")),
     "A pilot took over"),
    (MissionStatus(state="landing", failsafe=FailsafeStatus(reason="heartbeat_lost", action="land")),
     "Lost contact with the flight controller: landing where it is"),
    # a reason this module does not know (a newer daemon's): the action's verb and the failsafe's own detail
    (MissionStatus(state="holding", failsafe=FailsafeStatus(reason="some_new_reason", action="hold",
                                                             detail="the dock is occupied")),
     "Waiting: the dock is occupied"),
    # what sensing has the drone do, as companion.views.with_sensing reports it
    (MissionStatus(state="outbound", target="armchair", sensing="person_ahead: waiting: person 0.4 m ahead",
                   sensing_action="hold"), "Waiting: someone is in the way"),
    (MissionStatus(state="return", sensing="obstacle_ahead: waiting: obstacle 0.5 m ahead", sensing_action="hold"),
     "Waiting: something is in the way"),
    (MissionStatus(state="outbound", sensing="clear: waiting: clear for 0.4 s of 1.0 s", sensing_action="hold"),
     "Waiting a moment: the way is clear again"),
    (MissionStatus(state="outbound", sensing="person_ahead: slowing to 0.4 m/s: person 1.9 m ahead",
                   sensing_action="slow"), "Slowing down: someone is near the way"),
    (MissionStatus(state="outbound", target="armchair", sensing="obstacle_ahead: slowing to 0.6 m/s: obstacle "
                   "2.0 m ahead", sensing_action="slow"), "Flying to the armchair"),  # walls slow it all the time
    (MissionStatus(state="outbound", sensing="no_data_ahead: creeping at 0.2 m/s: no fresh sensor data for the "
                   "direction of travel", sensing_action="creep"), "Flying slowly: it cannot see ahead"),
    (MissionStatus(state="outbound", target="armchair", sensing="clear: clear", sensing_action="go"),
     "Flying to the armchair"),
    (MissionStatus(state="hover", target="armchair", sensing="person_approaching: backing away: person 0.6 m away",
                   sensing_action="retreat"), "Backing away from someone"),
    (MissionStatus(state="holding", message="backing away (person 0.6 m away, coming at 1.0 m/s)"),
     "Backing away from someone"),
    (MissionStatus(state="holding", message="blocked: flying to a landing spot (blocked for 30 s)"),
     "The way is blocked: landing nearby"),
    (MissionStatus(state="holding", message="operator hold: waiting for goto, land or abort",
                   sensing="person_ahead: waiting: person 0.4 m ahead", sensing_action="hold"),
     "Holding still: waiting for your next command"),
    (MissionStatus(state="landing", sensing="person_ahead: waiting: person 0.4 m ahead", sensing_action="hold"),
     "Landing"),  # on the way down it lands whatever sensing holds for
    (MissionStatus(state="holding", failsafe=FailsafeStatus(reason="sensor_timeout", action="land")),
     "Landing: sensor timeout"),
    # a failsafe left on the board after the mission ended is not the news any more
    (MissionStatus(state="completed", failsafe=FailsafeStatus(reason="tracking_error", action="replan")),
     "Back on the dock"),
    (MissionStatus(state="some_new_state"), "Some new state"),
])
def test_describe(status: MissionStatus, words: str) -> None:
    assert describe(status) == words


def test_place_words() -> None:
    assert place_words(None) == "the place"
    assert place_words("armchair") == "the armchair"
    assert place_words("-1.5, 2,0.8") == "-1.5, 2, 0.8"
