"""End-to-end: `companion fly` against sitl_sim (PX4 dialect) on every shipped map.

Checked by the independent ground-station watcher, not by the companion's own account: clearance of
everything flown against the map, arrival within 0.3 m of the place, landing at the dock, disarmed.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.companion.e2e import assert_logs_intact, wait_until
from tests.helpers.sitl import REPO_ROOT

ROOMS = REPO_ROOT / "config" / "rooms"
# a room with space for a GPS-grade estimate around where the drone hovers (see the file)
GPS_ROOM = REPO_ROOT / "tests" / "companion" / "rooms" / "gps-living-room.yaml"

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]


def check_mission(flight, place_point, dock):  # type: ignore[no-untyped-def]
    w = flight.watcher
    wait_until(lambda: not w.armed and w.ever_armed, 10, "the watcher to see the disarm")
    assert w.ever_armed
    assert w.min_margin_m(flight.room_map) >= -0.05, "flew into the clearance margin"
    assert w.closest_approach_m(place_point) <= 0.3, "never within 0.3 m of the place"
    end = np.asarray(w.final().position_m)
    assert np.linalg.norm(end[:2] - np.asarray(dock[:2])) <= 0.3, f"landed at {end}, not at the dock {dock}"
    assert end[2] < 0.1
    assert not any("collision" in t.lower() for t in w.texts), w.texts
    s = flight.summary()
    assert s["result"] == "completed" and s["arrived"] is True
    assert s["dialect"] in ("px4", "ardupilot")
    assert s["planned_length_m"] > 0 and s["flown_length_m"] > 0.8 * s["planned_length_m"]
    # one vehicle model: its energy of the whole flight agrees with what the SITL's pack counted
    assert s["energy_source"] == "model" and s["battery_energy_used_j"] is not None, s
    assert s["energy_j"] == pytest.approx(s["battery_energy_used_j"], rel=0.15), s
    assert s["energy_j"] > s["planned_energy_j"] > 0  # takeoff, hover, landing and the ground are in it too
    assert_logs_intact(flight)
    for name in ("plan-outbound.json", "plan-return.json"):
        assert (flight.log_dir() / name).exists()


def test_apartment_dock_armchair_dock(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(ROOMS / "apartment.yaml").start_sitl()
    rc = f.fly("armchair")
    assert rc == 0, f.output()
    check_mission(f, f.room_map.places["armchair"], f.room_map.dock)
    # plain `companion fly` ends with the summary table, the rows of summary.json
    out, s = f.output(), f.summary()
    assert f"flight {f.log_dir().name}" in out
    for label, value in (("planned length", f"{s['planned_length_m']:.2f} m"),
                         ("flown length", f"{s['flown_length_m']:.2f} m"), ("result", "completed")):
        assert any(label in line and value in line for line in out.splitlines()), (label, value, out)


@pytest.mark.slow
@pytest.mark.parametrize("room", ["paper-35", "paper-50"])
def test_paper_start_goal_start(flight_factory, room):  # type: ignore[no-untyped-def]
    f = flight_factory(ROOMS / f"{room}.yaml", config={"mission": {"hover_s": 1.0}}).start_sitl()
    rc = f.fly("goal", timeout_s=200)
    assert rc == 0, f.output()
    check_mission(f, f.room_map.goal, f.room_map.dock)


# --------------------------------------------------------------------------------- the PX4-like mode

def px4_sih_safety() -> dict:  # type: ignore[type-arg]
    """The safety section the companion flies PX4 SIH with (config/companion-px4-sih.yaml)."""
    import yaml

    return dict(yaml.safe_load((REPO_ROOT / "config" / "companion-px4-sih.yaml").read_text())["safety"])


# The SITL's time slows down when the machine is loaded (measured 0.75x at load 19 on 2 cores, disarmed),
# the companion's deadlines are wall-clock: the realism's slow vertical (the height creeps up to the target
# for seconds, as PX4 SIH's did) gets room, and so does its 1 Hz simulated-time heartbeat.
REALISM_MISSION = {"hover_s": 2.0, "settle_deadline_s": 25.0}
REALISM_LINK = {"heartbeat_timeout_s": 6.0}


def judged_events(flight):  # type: ignore[no-untyped-def]
    return [e for e in flight.events() if e["kind"] == "state" and e["message"].startswith("takeoff done")]


def test_living_room_mission_with_the_px4_sih_realism(flight_factory):  # type: ignore[no-untyped-def]
    """A dock -> armchair -> dock mission against `--realism px4-sih` (a drifting GPS-grade estimate, a
    lagging response) with the PX4 SIH settings, in a living room with space for that estimate (in the
    apartment the dock is 0.5 m from a wall: the wander alone puts the true vehicle into it): it
    completes; the takeoff was judged against the autopilot's own target, the true vehicle touched
    nothing, and the estimate kept out of the map's normal margin."""
    f = flight_factory(GPS_ROOM, "--realism", "px4-sih", "--seed", "2",
                       config={"safety": px4_sih_safety(), "mission": REALISM_MISSION,
                               "link": REALISM_LINK}, clock="autopilot").start_sitl()
    rc = f.fly("armchair", timeout_s=200)
    assert rc == 0, f.output()
    s = f.summary()
    assert s["result"] == "completed" and s["arrived"] is True
    done = judged_events(f)
    assert len(done) == 1 and abs(done[0]["target_m"][2] - f.room_map.dock[2]) < 0.05, done
    assert_kept_clear(f, s)
    # The watcher sees the SITL's estimate in the SITL's frame, off the companion's by the drift when the
    # frame was aligned at the dock (0.2 m per axis; 0.45 m once): moved into the frame the companion
    # declared, the flight must have reached the armchair and landed on the dock. The landing is read at
    # the last armed sample: on the ground the estimate drifts on while the vehicle stands still.
    w = f.watcher
    origin = np.asarray(s["frame"]["origin_m"], dtype=float)
    assert s["frame"]["yaw_deg"] == 0.0
    flown = w.airborne_points() + origin
    armchair = np.asarray(f.room_map.places["armchair"], dtype=float)
    assert np.min(np.linalg.norm(flown - armchair, axis=1)) <= 0.35
    end = np.asarray([x for x in w.samples if x.armed][-1].position_m) + origin
    assert np.linalg.norm(end[:2] - np.asarray(f.room_map.dock[:2])) <= 0.6, f"landed at {end} (companion frame)"
    assert_logs_intact(f)


def assert_kept_clear(flight, summary):  # type: ignore[no-untyped-def]
    """With a drifting estimate the truth is what must stay clear: the SITL announces every contact of the
    true vehicle; and the companion's estimate, in its own frame, never came within the vehicle's radius
    of a surface (the low-light buffer is 0.25 m)."""
    w = flight.watcher
    wait_until(lambda: not w.armed and w.ever_armed, 10, "the watcher to see the disarm")
    assert not any("collision" in t.lower() for t in w.texts), w.texts
    assert summary["min_clearance_m"] is not None and summary["min_clearance_m"] >= -0.25, summary


def test_a_gust_is_caught_through_the_px4_sih_realism(flight_factory):  # type: ignore[no-untyped-def]
    """The failsafe suite's wind gust, held 3 s, with the realism's drift and lag and the default tracking
    tolerance: the lag-tolerant judge (or the breach prediction) still catches the push, the companion
    replans and completes. (Held 2 s, in this open room the push once stayed within the 1 m tolerance with
    nothing near to breach: then nothing should trip, and nothing did.)

    The push comes once the vehicle is 1.3 m into the leg (x >= 2.5 m), so it drives the vehicle 1.5-2 m
    south over open floor and the low coffee table. Given at the leg's start (x = 1.2 m) it drove the vehicle
    to 0.4 m (by the estimate) from the bookshelf's face, and an estimate that wanders 0.6 m from the truth
    then let the true vehicle touch it (CI, 17 Dec): a margin smaller than the estimate's error, which no
    companion can keep (docs/px4-sih.md, "A GPS-grade estimate indoors")."""
    from companion.control import request

    f = flight_factory(GPS_ROOM, "--realism", "px4-sih", "--seed", "2", "--fault-control",
                       config={"safety": px4_sih_safety(), "mission": REALISM_MISSION,
                               "link": REALISM_LINK}, clock="autopilot").start_sitl()
    f.start_companion("armchair")
    sock = str(f.tmp / "control.sock")

    def into_the_leg() -> bool:
        try:
            st = request(sock, {"cmd": "status"}, 2.0)["status"]
        except OSError:
            return False
        here = st["vehicle"]["position_m"]
        return st["state"] == "outbound" and here is not None and here[0] >= 2.5

    wait_until(into_the_leg, 120, "the vehicle 1.3 m into the outbound leg", period_s=0.05)
    f.watcher.inject_fault("gust:0,-50,0@0+3")
    rc = f.wait(170)
    trips = [e for e in f.events() if e["kind"] == "failsafe" and e.get("phase") == "leg"]
    assert trips, f"no failsafe tripped: {f.output()}"
    assert {e["reason"] for e in trips} & {"tracking_error", "predicted_breach"}, trips
    for e in trips:  # a tracking trip is the judge's, with its along / across split
        if e["reason"] == "tracking_error":
            assert "across" in e["message"], e
    assert rc == 0, f.output()
    assert any(e["kind"] == "plan" and "replanned" in e["message"] for e in f.events())
    assert_kept_clear(f, f.summary())
    assert_logs_intact(f)
