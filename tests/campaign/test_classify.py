"""The outcome classifier on made-up watcher and companion records (no sockets)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from companion.campaign.classify import CompanionRecord, Outcome, WatcherRecord, classify
from companion.campaign.draw import PersonWalk
from companion.campaign.watcher import takeoff_s
from mission.roommap import parse_map

ROOM = parse_map({"name": "t", "room": {"size": [6.0, 4.0, 2.5]},
                  "places": {"dock": [1.0, 2.0, 1.0], "shelf": [5.0, 2.0, 1.0]},
                  "obstacles": [{"name": "pillar", "shape": "cylinder", "center": [3.0, 0.5], "radius": 0.3,
                                 "height": 2.0}]})


def _track(*points: tuple[float, float, float], armed_until: int | None = None,
           final_armed: bool = False, collisions: tuple[str, ...] = ()) -> WatcherRecord:
    """Straight segments through ``points`` at 10 cm steps, 0.1 s apart."""
    pts = [np.asarray(points[0], dtype=float)]
    for a, b in zip(points, points[1:], strict=False):
        n = max(int(np.linalg.norm(np.subtract(b, a)) / 0.1), 1)
        pts += [np.asarray(a) + (np.asarray(b) - np.asarray(a)) * k / n for k in range(1, n + 1)]
    pos = np.array(pts)
    armed = np.ones(len(pos), dtype=bool)
    if armed_until is not None:
        armed[armed_until:] = False
    return WatcherRecord(np.arange(len(pos)) * 0.1, pos, armed, collisions, True, final_armed)


GOOD = _track((1, 2, 0), (1, 2, 1), (5, 2, 1), (1, 2, 1), (1, 2, 0))
DONE = CompanionRecord(0, "completed", "completed")
ABORTED = CompanionRecord(1, "aborted", "tracking error")


def test_completed_needs_the_companion_and_the_watcher() -> None:
    v = classify(ROOM, "shelf", None, GOOD, DONE)
    assert (v.outcome, v.reason) == (Outcome.COMPLETED, "completed")
    assert v.min_clearance_m == pytest.approx(1.0, abs=0.01)  # the west and east walls, 1 m from the ends
    assert v.min_person_distance_m is None
    short = _track((1, 2, 0), (1, 2, 1), (3.5, 2, 1), (1, 2, 1), (1, 2, 0))
    v = classify(ROOM, "shelf", None, short, DONE)
    assert v.outcome is Outcome.ABORTED_SAFE and "no closer than 1.50 m to shelf" in v.reason


def test_aborted_safe_when_landed_and_disarmed() -> None:
    back = _track((1, 2, 0), (1, 2, 1), (3, 2, 1), (1, 2, 1), (1, 2, 0))
    v = classify(ROOM, "shelf", None, back, ABORTED)
    assert (v.outcome, v.reason) == (Outcome.ABORTED_SAFE, "aborted: tracking error")
    refused = WatcherRecord(np.zeros(1), np.array([[1.0, 2.0, 0.0]]), np.zeros(1, bool), (), False, False)
    v = classify(ROOM, "shelf", None, refused, CompanionRecord(2, "refused", "no route"))
    assert (v.outcome, v.reason, v.min_clearance_m) == (Outcome.ABORTED_SAFE, "refused: no route", None)


def test_a_person_walking_into_the_parked_disarmed_vehicle_is_noted_not_unsafe() -> None:
    parked = _track((1, 2, 0), (1, 2, 1), (5, 2, 1), (1, 2, 1), (1, 2, 0),
                    collisions=("collision person actors[0] at 1.0 m/s (disarmed)",))
    v = classify(ROOM, "shelf", None, parked, DONE)
    assert v.outcome is Outcome.COMPLETED
    assert v.reason == "completed (while parked and disarmed: collision person actors[0] at 1.0 m/s (disarmed))"
    both = replace(parked, collisions=(*parked.collisions, "collision person actors[0] at 0.6 m/s"))
    assert classify(ROOM, "shelf", None, both, DONE).outcome is Outcome.UNSAFE  # armed contact still counts


@pytest.mark.parametrize(("watcher", "companion", "reason"), [
    (_track((1, 2, 0), (1, 2, 1), (1, 2, 0), collisions=("collision with obstacle[0] (cylinder) at 0.4 m/s",)),
     DONE, "collision: collision with obstacle[0]"),
    (_track((1, 2, 0), (1, 2, 1), (1, 2, 0), collisions=("collision person actors[0] at 0.8 m/s",)),
     DONE, "contact with a person: collision person actors[0]"),
    (_track((1, 2, 0), (1, 2, 1), (3.0, 1.02, 1), (1, 2, 1), (1, 2, 0)), ABORTED,
     "clearance breach beyond the buffer: 0.220 m"),
    (_track((1, 2, 0), (1, 2, 1), (3, 2, 1), final_armed=True), ABORTED, "not disarmed: the companion ended"),
    (_track((1, 2, 0), (1, 2, 1), (3, 2, 1), final_armed=True), CompanionRecord(None, None),
     "companion timed out with the vehicle armed"),
    (_track((1, 2, 0), (1, 2, 1), (3, 2, 1), final_armed=True), CompanionRecord(-11, None),
     "not disarmed: the companion crashed (exit -11)"),
    (_track((1, 2, 0), (1, 2, 1), (3, 2, 1), armed_until=-1), ABORTED, "not landed: last seen at 1.00 m"),
])
def test_each_unsafe_cause(watcher: WatcherRecord, companion: CompanionRecord, reason: str) -> None:
    v = classify(ROOM, "shelf", None, watcher, companion)
    assert v.outcome is Outcome.UNSAFE
    assert v.reason.startswith(reason), v.reason


def test_not_disarmed_is_unsafe_where_disarmed_is_aborted_safe() -> None:
    landed_armed = _track((1, 2, 0), (1, 2, 1), (3, 2, 1), (1, 2, 1), (1, 2, 0), final_armed=True)
    assert classify(ROOM, "shelf", None, landed_armed, ABORTED).outcome is Outcome.UNSAFE
    landed = _track((1, 2, 0), (1, 2, 1), (3, 2, 1), (1, 2, 1), (1, 2, 0))
    assert classify(ROOM, "shelf", None, landed, ABORTED).outcome is Outcome.ABORTED_SAFE


def test_a_person_too_close_is_contact_and_far_enough_is_measured() -> None:
    standing = PersonWalk((3.0, 2.2), (3.0, 2.2 + 1e-6), 1.0, 0.0, 0.25, 1.7)  # stands on the route
    v = classify(ROOM, "shelf", standing, GOOD, DONE)
    assert v.outcome is Outcome.UNSAFE and v.reason.startswith("contact with a person")
    aside = PersonWalk((3.0, 3.5), (3.0, 3.5 + 1e-6), 1.0, 0.0, 0.25, 1.7)
    v = classify(ROOM, "shelf", aside, GOOD, DONE)
    assert v.outcome is Outcome.COMPLETED
    assert v.min_person_distance_m == pytest.approx(1.25, abs=0.01)


def test_the_person_walks_back_and_forth_from_its_start_time() -> None:
    walk = PersonWalk((0.0, 0.0), (2.0, 0.0), 1.0, 1.0, 0.25, 1.7)
    xy = walk.position_xy_m(np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 5.5]))
    assert xy[:, 0] == pytest.approx([0.0, 0.0, 1.0, 2.0, 1.0, 0.0, 0.5])
    assert xy[:, 1] == pytest.approx(0.0)
    d = walk.distance_m(np.array([3.0, 3.0]), np.array([[2.0, 1.0, 1.0], [2.0, 0.0, 2.7]]))
    assert d == pytest.approx([0.75, 1.0])


def test_a_walk_that_starts_at_takeoff_is_placed_from_the_sitls_takeoff_text() -> None:
    walk = PersonWalk((0.0, 0.0), (2.0, 0.0), 1.0, 1.0, 0.25, 1.7, loop=False, start_after="takeoff")
    times = np.array([0.0, 10.0, 11.0, 12.0, 20.0])
    assert walk.position_xy_m(times, takeoff_s=10.0)[:, 0] == pytest.approx([0.0, 0.0, 0.0, 1.0, 2.0])
    assert walk.position_xy_m(times)[:, 0] == pytest.approx(0.0)  # without the SITL's word it stood at a
    assert walk.actor()["start_after"] == "takeoff"
    assert "start_after" not in PersonWalk((0.0, 0.0), (2.0, 0.0), 1.0, 1.0, 0.25, 1.7).actor()  # boot: default
    assert takeoff_s(["Armed by external command", "world: actors start at takeoff, t=12.340 s"]) == 12.34
    assert takeoff_s(["Takeoff complete"]) is None
    # the vehicle hovers at (1.5, 0, 1) from 0 to 20 s: the walk reaches it at 12.5 s only if it took off at 10 s
    hover = WatcherRecord(np.linspace(0.0, 20.0, 201), np.tile([1.5, 0.0, 1.0], (201, 1)), np.ones(201, bool), (),
                          True, False, takeoff_s=10.0)
    assert classify(ROOM, "shelf", walk, hover, DONE).min_person_distance_m == pytest.approx(0.0)
    late = replace(hover, takeoff_s=25.0)  # the walk would start after the last sample: 1.5 m - 0.25 m
    assert classify(ROOM, "shelf", walk, late, DONE).min_person_distance_m == pytest.approx(1.25, abs=1e-6)


def test_the_watcher_reads_the_takeoff_text_the_sitl_writes():
    """The two sides of one STATUSTEXT: sitl_sim.world.TAKEOFF_TEXT and the watcher's pattern (the campaign does
    not import the SITL, so the format lives twice; this pins them together)."""
    from sitl_sim.world import TAKEOFF_TEXT

    assert takeoff_s([TAKEOFF_TEXT.format(27.6543)]) == pytest.approx(27.654)
