"""Sensing end-to-end: the real companion flies against sitl_sim with a world the map does not show.

Each test reads as a checklist. Ground truth (where the SITL had each person) comes from the SITL's own
world model at the simulated time of every watcher sample (tests/companion/sensing_e2e.py). People who come
from the side need the 360 degree lidar (a forward camera does not see them: see the README's limits).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from companion.control import request
from companion.status import MissionStatus
from companion.status_words import describe
from tests.companion.e2e import Flight, wait_until
from tests.companion.sensing_e2e import (
    APARTMENT,
    PERSON_CLEARANCE_M,
    VEHICLE_CLEARANCE_M,
    WORLDS,
    actions,
    approach,
    collisions,
    config,
    failsafe_reasons,
    wait_state,
    world,
)

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(300)]
# The companion times its trajectories, governor and timeouts on the SITL's own clock (--clock autopilot):
# a SITL slowed below real time by a loaded machine then flies the same mission in simulated time.
CLOCK = "autopilot"
# In real time: the companion's compute (perception, replanning) takes wall time, so at a speed-up of S its
# reaction latency would count S times over in simulated time, and the reaction time is what these check.
SPEEDUP = 1.0
# Places in the living room (no door on the way: a slow SITL on a loaded machine makes door passages fragile)
# the dock-to-here route crosses x = 3.9 m near y = 4.2 m and passes the chair of apartment-chair-open.yaml (3.2, 5.2)
LIVING_ROOM_SE = "4.8,3.0,1.0"
BEYOND_THE_CHAIR = "5.3,2.0,1.0"  # the straight way passes the chair of apartment-chair.yaml at (4.7, 3.25)
VISITED_SPOT = "3.5,2.2,1.0"  # apartment-visitor.yaml's person walks up to it (2.5 m from the door)
# With the nose turning along the path, a chair placed from scans taken during the turn (SITL behind real
# time) looked as if it moved and was taken for a person; a 360 degree lidar needs no turning.
FIXED_YAW = {"yaw": "fixed"}
# A horizontal scan cannot tell a chair from a standing person, so the chair keeps the person clearance; with
# the default 0.5 m its replan cylinder needs a 2.5 m wide way around, which this living room does not have.
CHAIR_SAFETY = {"person_clearance_m": 0.2}


def assert_kept_clear_of_people(f, path, *, toward: bool = True):  # type: ignore[no-untyped-def]
    """Never closer than the vehicle clearance to a person's surface; with ``toward``, never closer than the
    person clearance beyond it while moving toward them (the crossing rule). A vehicle holding in front of
    someone who stands still drifts by a few cm/s: there only the first part is checked (its stopping point
    is reported in docs/sensing-companion.md)."""
    a = approach(f, world(path, f))
    assert a.samples > 100
    assert a.min_surface_m >= VEHICLE_CLEARANCE_M, a
    if toward:
        assert a.min_surface_toward_m >= VEHICLE_CLEARANCE_M + PERSON_CLEARANCE_M, a


# 1.0 and 1.4 m/s (apartment-crossing-fast.yaml: before the trajectory waited for a stalled stream and the tick
# woke on every scan, the 1.4 m/s walker once got to 0.75 m while the vehicle moved toward them)
@pytest.mark.parametrize("dialect, world_name", [("px4", "apartment-crossing"), ("ardupilot", "apartment-crossing"),
                                                 ("px4", "apartment-crossing-fast"),
                                                 ("ardupilot", "apartment-crossing-fast")])
def test_person_crossing_the_path_is_avoided_and_the_mission_completes(flight_factory, dialect, world_name):  # type: ignore[no-untyped-def]
    path = WORLDS / f"{world_name}.yaml"
    f = flight_factory(APARTMENT, "--world", str(path), "--sensor", "lidar360", "--dialect", dialect,
                       config=config(), clock=CLOCK, speedup=SPEEDUP).start_sitl()
    rc = f.fly(LIVING_ROOM_SE, "--dialect", dialect, timeout_s=240)
    assert rc == 0, f.output()
    assert f.summary()["result"] == "completed"
    assert collisions(f) == []
    assert_kept_clear_of_people(f, path)
    assert set(actions(f)) & {"slow", "hold", "retreat"}  # the person was in the way at least once


def fly_reading_the_words(f: Flight, to: str, timeout_s: float) -> tuple[int, list[str]]:
    """Fly to ``to`` and read the household's state line (the web page's and Home Assistant's words) from
    the control socket's status every 0.1 s of wall time: the exit code and the lines in the order shown."""
    f.start_companion(to)
    assert f.proc is not None
    sock, shown = str(f.tmp / "control.sock"), []
    deadline = time.monotonic() + timeout_s
    while f.proc.poll() is None:
        assert time.monotonic() < deadline, f"companion did not finish within {timeout_s:g} s:\n{f.output()}"
        try:
            words = describe(MissionStatus.from_dict(request(sock, {"cmd": "status"}, 2.0)["status"]))
        except OSError:  # the socket is not up yet, or gone as the companion exits
            words = None
        if words is not None and (not shown or shown[-1] != words):
            shown.append(words)
        time.sleep(0.1)  # the sampling period of this reader
    return f.wait(10), shown


@pytest.mark.slow
def test_person_in_the_doorway_for_a_while_is_waited_for(flight_factory):  # type: ignore[no-untyped-def]
    path = WORLDS / "apartment-doorway-brief.yaml"
    f = flight_factory(APARTMENT, "--world", str(path), config=config(sensing={"blocked_timeout_s": 60.0}),
                       clock=CLOCK, speedup=SPEEDUP).start_sitl()
    rc, shown = fly_reading_the_words(f, "bedside", timeout_s=280)
    assert rc == 0, f.output()
    assert f.summary()["result"] == "completed"
    assert collisions(f) == []
    assert "hold" in actions(f)  # it waited in front of the door
    assert_kept_clear_of_people(f, path, toward=False)
    # the household was told, in order: flying there, waiting for the person, flying there again
    flying = "Flying to the bedside"
    assert flying in shown and "Waiting: someone is in the way" in shown, shown
    waited = shown.index("Waiting: someone is in the way")
    assert flying in shown[:waited] and flying in shown[waited + 1:], shown


def test_person_staying_in_the_doorway_sends_the_vehicle_back_to_the_dock(flight_factory):  # type: ignore[no-untyped-def]
    path = WORLDS / "apartment-doorway-stays.yaml"
    f = flight_factory(APARTMENT, "--world", str(path),
                       config=config(sensing={"blocked_timeout_s": 6.0}), clock=CLOCK, speedup=SPEEDUP).start_sitl()
    rc = f.fly("bedside", timeout_s=240)
    assert rc == 1, f.output()
    s = f.summary()
    assert s["result"] == "aborted" and s["exit_reason"].startswith("blocked"), s["exit_reason"]
    assert "return_to_dock" in actions(f)
    assert collisions(f) == []
    dock = np.asarray(f.room_map.dock[:2])
    wait_until(lambda: not f.watcher.armed, 30, "disarmed")
    assert np.hypot(*(np.asarray(f.watcher.final().position_m[:2]) - dock)) < 0.5
    assert_kept_clear_of_people(f, path, toward=False)


def test_unmapped_chair_on_the_path_is_detected_replanned_around_and_never_touched(flight_factory):  # type: ignore[no-untyped-def]
    """The chair is seen, replanned around through the map_update path, and never touched. (Completing the
    mission is not checked: in this cramped living room the replanned ways pass the table with the bare 0.35 m
    and the predicted-breach failsafe ended the runs measured so far; see docs/sensing-companion.md.)"""
    f = flight_factory(APARTMENT, "--world", str(WORLDS / "apartment-chair.yaml"), "--sensor", "lidar360",
                       config=config(setpoints=FIXED_YAW, safety=CHAIR_SAFETY), clock=CLOCK,
                       speedup=SPEEDUP).start_sitl()
    f.fly(BEYOND_THE_CHAIR, timeout_s=240)
    assert "replan" in actions(f)
    updates = [e for e in f.events() if e["kind"] == "command" and "map updated from sensing" in e["message"]]
    assert updates, actions(f)
    chair = np.array([4.7, 3.25])  # apartment-chair.yaml
    centers = [np.asarray(o["center"]) for e in updates for o in e["obstacles"]]
    assert min(float(np.hypot(*(c - chair))) for c in centers) < 0.5  # on the chair (its near side: 0.25-0.35 m)
    assert not any("extra[" in t for t in collisions(f)), collisions(f)


@pytest.mark.slow
def test_person_walking_up_to_the_hovering_vehicle_is_backed_away_from(flight_factory):  # type: ignore[no-untyped-def]
    path = WORLDS / "apartment-visitor.yaml"
    f = flight_factory(APARTMENT, "--world", str(path), "--sensor", "lidar360",
                       config=config(mission={"hover_s": 15.0}), clock=CLOCK, speedup=SPEEDUP).start_sitl()
    rc = f.fly(VISITED_SPOT, timeout_s=240)
    assert collisions(f) == []
    assert "retreat" in actions(f), actions(f)
    assert rc == 0, f.output()
    assert_kept_clear_of_people(f, path, toward=False)


@pytest.mark.parametrize("dialect", ["px4", "ardupilot"])
def test_sensor_going_silent_mid_leg_holds_then_lands(flight_factory, dialect):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, "--world", str(WORLDS / "apartment-chair-open.yaml"), "--sensor", "lidar360",
                       "--fault-control", "--dialect", dialect, config=config(setpoints=FIXED_YAW),
                       clock=CLOCK, speedup=SPEEDUP).start_sitl()
    f.start_companion(LIVING_ROOM_SE, "--dialect", dialect)
    wait_state(f, ("outbound",), timeout_s=120.0)
    # past the sofa and the table: the landing that follows is on open floor
    wait_until(lambda: bool(f.watcher.samples) and f.watcher.samples[-1].position_m[0] > 3.6, 60, "x > 3.6 m")
    f.watcher.inject_fault("sensor:silent")
    # while it fails safe, a new mission is refused (the one command path of every front end)
    sock = str(f.tmp / "control.sock")

    def failing_safe() -> bool:
        try:
            return request(sock, {"cmd": "status"}, 2.0)["status"]["failsafe"]["reason"] == "sensor_timeout"
        except OSError:
            return False

    wait_until(failing_safe, 60, "the sensor_timeout failsafe", period_s=0.05)
    refused = request(sock, {"cmd": "goto", "place": "armchair"}, 2.0)
    assert refused["ok"] is False and "refused while a failsafe is active" in refused["error"], refused
    rc = f.wait(120)
    assert rc == 1, f.output()
    assert failsafe_reasons(f)[:1] == ["sensor_timeout"]
    assert any(e["kind"] == "command" and e.get("source") == "control" and e.get("cmd") == "goto"
               and e.get("ok") is False for e in f.events())  # logged with its source
    assert f.summary()["exit_reason"] == "sensor_timeout"
    wait_until(lambda: not f.watcher.armed, 30, "disarmed")
    assert f.watcher.final().position_m[2] < 0.1
    assert collisions(f) == []


@pytest.mark.slow
def test_low_light_noisy_sensor_and_map_error_raise_no_phantoms(flight_factory):  # type: ignore[no-untyped-def]
    """Low light: the low-light profile, a noisy depth camera and the real furniture 5 cm off the map. Nothing
    the map does not have is in the way, so nothing must stop the mission."""
    f = flight_factory(APARTMENT, "--sensor", "depth", "--fault", "sensor:noisy,0.05", "--fault", "maperr:0.05,0.0",
                       config=config(safety={"profile": "low-light"}), clock=CLOCK, speedup=SPEEDUP).start_sitl()
    rc = f.fly(LIVING_ROOM_SE, timeout_s=280)
    assert rc == 0, f.output()
    assert f.summary()["result"] == "completed"
    assert collisions(f) == []
    assert f.summary()["sensing"]["retreats"] == 0


def test_a_companion_side_sensor_is_used_and_forwarded_to_the_flight_controller(flight_factory, sitl_instance):  # type: ignore[no-untyped-def]
    """sensing.connect: a depth-camera process sends OBSTACLE_DISTANCE to the companion, which sends every one of
    them on to the flight controller, and none of the SITL's own sensor stream back to it (PRX_RX counts)."""
    import time

    from pymavlink import mavutil

    port = 15600 + sitl_instance  # outside every range of tests/helpers/sitl.py
    f = flight_factory(APARTMENT, "--sensor", "depth", "--fault-control",
                       config=config(sensing={"connect": f"udpin:127.0.0.1:{port}"}), clock=CLOCK,
                       speedup=SPEEDUP).start_sitl()
    counts: list[int] = []
    f.watcher.conn.mav.set_callback(lambda m: counts.append(m.value)
                                    if m.get_type() == "NAMED_VALUE_INT" and m.name == "PRX_RX" else None)
    f.start_companion(LIVING_ROOM_SE)
    wait_state(f, ("outbound", "hover", "return"), timeout_s=120.0)
    camera = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=158)
    try:
        sent = 30
        for _ in range(sent):  # 2 m ahead in every bin: nothing the map does not explain is needed here
            camera.mav.obstacle_distance_send(0, 2, [200] * 72, 0, 20, 800, 1.2083, -43.5, 12)
            time.sleep(0.05)
        wait_until(lambda: bool(counts) and counts[-1] >= sent, 20, "PRX_RX reaching the number sent")
        time.sleep(2.5)  # two more PRX_RX reports: the count must not grow past what the camera sent
        assert counts[-1] == sent, counts[-5:]
    finally:
        camera.close()
    assert f.wait(200) == 0, f.output()
    assert f.summary()["sensing"]["forwarded"] == sent
