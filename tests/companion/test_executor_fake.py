"""The whole mission against the in-memory fake flight controller (no sockets, straight-line planner)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from companion.clock import MonotonicClock
from companion.commands import Abort, Goto, Hold, Land, MapUpdate, Reply
from companion.dialects import make_dialect
from companion.executor import Executor
from companion.flightlog import EventLog
from companion.link import MavLink
from companion.planning import PlanningError, straight_line_plan
from companion.telemetry import Telemetry
from companion.transport import pipe_pair
from mission.roommap import load_map

from .fakefc import FakeFC


def line_planner(room_map, start, goal, settings, profile, replan=False):  # type: ignore[no-untyped-def]
    plan = straight_line_plan(room_map, start, goal, profile, energy_j_per_m=50.0)
    if not plan.feasible:
        raise PlanningError("straight line blocked")
    return plan


def make(small_map: Path, cfg, dialect="px4", ground=(0.0, 0.0, -0.3), **fc_kw):  # type: ignore[no-untyped-def]
    a, b = pipe_pair()
    fc = FakeFC(b, dialect=dialect, ground_ned_m=ground, **fc_kw).start()
    clock = MonotonicClock()
    link = MavLink(lambda: a, clock=clock, url="pipe")
    link.start()
    assert link.wait_heartbeat(5.0)
    tel = Telemetry(link)
    d = make_dialect(dialect)
    tel.mode_namer = d.mode_name
    events = EventLog(clock, small_map.parent / "events.jsonl")
    ex = Executor(cfg, link, tel, d, load_map(small_map), str(small_map), events, clock, planner=line_planner)
    return fc, link, ex


def fly_then_close(fc, link, ex, log_dir: Path, place: str = "shelf"):  # type: ignore[no-untyped-def]
    """One whole mission to ``place``; the link and the fake flight controller closed whatever happens."""
    try:
        return ex.fly(place, log_dir)
    finally:
        link.close()
        fc.close()


@pytest.mark.parametrize("dialect", ["px4", "ardupilot"])
def test_fake_mission_completes_and_lands_at_dock(small_map, fast_config, dialect):
    fc, link, ex = make(small_map, fast_config, dialect)
    out = fly_then_close(fc, link, ex, small_map.parent)
    assert out.result == "completed", out
    assert out.exit_code == 0
    s = out.summary
    assert s["arrived"] is True
    # aligned at the dock: on the ground the FC reads down = -0.3, so its origin is 0.3 m under the floor
    assert s["frame"]["origin_m"] == pytest.approx([1.0, 2.0, -0.3])
    assert s["planned_length_m"] == pytest.approx(7.0, abs=0.01)
    assert s["flown_length_m"] > 6.5
    assert s["min_clearance_m"] > 0
    assert not fc.armed
    # landed at the dock: FC local (0, 0) is the dock
    assert abs(fc.pos[0]) < 0.3 and abs(fc.pos[1]) < 0.3
    # every setpoint had a finite yaw and the requested mask
    assert fc.setpoints and all(np.isfinite(m.yaw) for m in fc.setpoints)
    assert {m.type_mask for m in fc.setpoints} == {2048}
    assert all(m.target_component == 1 and m.coordinate_frame == 1 for m in fc.setpoints)
    # the first setpoint is the current position (PX4: on the ground; ArduPilot: after NAV_TAKEOFF), not 0
    first = fc.setpoints[0]
    expected_z = -0.3 if dialect == "px4" else -1.3
    assert (first.x, first.y, first.z) == pytest.approx((0.0, 0.0, expected_z), abs=0.1)
    assert (small_map.parent / "plan-outbound.json").exists()
    assert (small_map.parent / "plan-return.json").exists()


def test_px4_offboard_only_after_streaming_and_arm_in_loiter(small_map, fast_config):
    fc, link, ex = make(small_map, fast_config, "px4")
    try:
        out = ex.fly("near", small_map.parent)
    finally:
        link.close()
        fc.close()
    assert out.exit_code == 0
    # neutral mode first, armed there, then OFFBOARD (which the fake only grants after ~1 s of setpoints)
    assert fc.mode_log[:3] == [("AUTO.LOITER", False), ("AUTO.LOITER", True), ("OFFBOARD", True)]
    assert fc.mode_log[-1] == ("AUTO.LAND", True) and not fc.armed  # landed, then auto-disarmed


def test_refuses_when_battery_too_low(small_map, fast_config):
    fc, link, ex = make(small_map, fast_config, "px4", battery_pct=20.2)
    try:
        out = ex.fly("near", small_map.parent)
    finally:
        link.close()
        fc.close()
    assert out.exit_code == 2 and out.result == "refused"
    assert "battery" in out.reason
    assert (400, 1.0) not in fc.commands


def test_refuses_when_plan_infeasible(small_map, fast_config):
    fc, link, ex = make(small_map, fast_config, "px4")
    try:
        out = ex.fly("4.5,0.5,1.0", small_map.parent)  # through the cylinder at (3, 0.5)
    finally:
        link.close()
        fc.close()
    assert out.exit_code == 2
    assert "plan" in out.reason
    assert (400, 1.0) not in fc.commands


def test_external_mode_change_yields(small_map, fast_config):
    fc, link, ex = make(small_map, fast_config, "px4")
    result = []
    t = threading.Thread(target=lambda: result.append(ex.fly("near", small_map.parent)))
    t.start()
    deadline = time.monotonic() + 20
    while ex.state != "outbound" and time.monotonic() < deadline:
        time.sleep(0.05)
    fc.mode = "POSCTL"  # a pilot takes over
    t.join(timeout=20)
    link.close()
    fc.close()
    out = result[0]
    assert out.exit_code == 1
    assert out.reason == "mode_takeover"
    assert not ex.streamer.running


def run_in_thread(ex, place, log_dir):  # type: ignore[no-untyped-def]
    result: list = []  # type: ignore[type-arg]
    t = threading.Thread(target=lambda: result.append(ex.fly(place, log_dir)))
    t.start()
    return t, result


def wait_state(ex, states, timeout_s=20.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while ex.state not in states:
        assert time.monotonic() < deadline, f"state {ex.state}, wanted {states}"
        time.sleep(0.02)


def test_operator_hold_then_abort_returns_to_the_dock(small_map, fast_config):  # type: ignore[no-untyped-def]
    fc, link, ex = make(small_map, fast_config, "px4")
    try:
        assert ex.submit(Hold()).ok is False  # nothing to hold yet
        assert ex.submit(Goto("garage")).ok is False
        t, result = run_in_thread(ex, "near", small_map.parent)
        wait_state(ex, ("outbound",))
        assert ex.submit(Hold()) == Reply.accepted()
        wait_state(ex, ("holding",))
        assert ex.submit(Abort()) == Reply.accepted()
        t.join(30)
    finally:
        link.close()
        fc.close()
    out = result[0]
    assert out.exit_code == 1 and out.result == "aborted" and "operator abort" in out.reason
    assert not fc.armed and abs(fc.pos[0]) < 0.3 and abs(fc.pos[1]) < 0.3  # back on the dock


def test_operator_land_lands_where_it_is(small_map, fast_config):  # type: ignore[no-untyped-def]
    fc, link, ex = make(small_map, fast_config, "px4")
    try:
        t, result = run_in_thread(ex, "near", small_map.parent)
        wait_state(ex, ("outbound",))
        deadline = time.monotonic() + 20
        while fc.pos[1] < 0.3:  # on its way: well off the dock (FC local east = room x)
            assert time.monotonic() < deadline, f"never left the dock: {fc.pos}"
            time.sleep(0.02)
        assert ex.submit(Land()) == Reply.accepted()
        t.join(30)
    finally:
        link.close()
        fc.close()
    out = result[0]
    assert out.exit_code == 1 and out.reason == "operator land"
    assert not fc.armed and fc.pos[1] > 0.15  # landed on the way, not at the dock


def test_map_update_validation(small_map, fast_config):  # type: ignore[no-untyped-def]
    fc, link, ex = make(small_map, fast_config, "px4")
    try:
        bad = ex.submit(MapUpdate(({"shape": "cylinder", "center": [2, 2], "radius": -1, "height": 1},)))
        assert bad.ok is False and "radius" in bad.error and "\n" not in bad.error
        good = ex.submit(MapUpdate(({"shape": "cylinder", "center": [3, 3.5], "radius": 0.2, "height": 1},)))
        assert good == Reply.accepted() and len(ex.room_map.obstacles) == 2
        moved = ex.submit(MapUpdate(({"index": 1, "shape": "cylinder", "center": [3, 3.6], "radius": 0.2,
                                      "height": 1},)))
        assert moved == Reply.accepted() and len(ex.room_map.obstacles) == 2
        assert ex.room_map.obstacles[1].center_xy_m == (3.0, 3.6)
    finally:
        link.close()
        fc.close()


def test_the_heap_is_frozen_in_the_air_and_released_on_the_ground(small_map, fast_config):  # type: ignore[no-untyped-def]
    """No full collection walks the imported world in flight (companion/heap.py): frozen before arming,
    handed back to the collector once the mission is over."""
    import gc

    fc, link, ex = make(small_map, fast_config)
    frozen_by_state: dict[str, int] = {}
    ex.events.subscribe(lambda rec: frozen_by_state.setdefault(rec.get("state", ""), gc.get_freeze_count()))
    out = fly_then_close(fc, link, ex, small_map.parent)
    assert out.result == "completed", out
    assert frozen_by_state["preflight"] == 0
    assert frozen_by_state["takeoff"] > 10_000  # numpy, pymavlink's dialect, the map, the plans
    assert frozen_by_state["outbound"] > 10_000
    assert gc.get_freeze_count() == 0


def test_the_frame_of_the_first_flight_is_kept_and_the_next_starts_where_the_vehicle_sits(small_map, fast_config,
                                                                                            tmp_path):  # type: ignore[no-untyped-def]
    """Re-aligned at the dock before every flight, a daemon took where the last flight landed for the dock, and
    the errors added up until a flight touched a wall. The first flight's frame is kept; a vehicle left 0.2 m
    east of the dock starts its outbound leg there; after the flight controller reconnects, the next flight
    aligns at the dock again."""
    import json

    fc, link, ex = make(small_map, fast_config, "px4")
    logs = [tmp_path / f"flight-{i}" for i in range(3)]
    try:
        first = ex.fly("near", logs[0])
        assert first.result == "completed", first
        fc.pos = fc.pos + np.array([0.0, 0.2, 0.0])  # nudged 0.2 m east (room +x) on the ground
        sits_ned = fc.pos.copy()
        deadline = time.monotonic() + 5
        while (ex.telemetry.snapshot().position_ned_m or (0.0, 0.0, 0.0))[1] < sits_ned[1] - 0.01:
            assert time.monotonic() < deadline, "the nudge never reached the telemetry"
            time.sleep(0.02)
        second = ex.fly("near", logs[1])
        assert second.result == "completed", second
        ex.forget_alignment()  # what the daemon does when the heartbeat comes back
        third = ex.fly("near", logs[2])
        assert third.result == "completed", third
    finally:
        link.close()
        fc.close()
    origins = [out.summary["frame"]["origin_m"] for out in (first, second, third)]
    assert origins[0] == pytest.approx([1.0, 2.0, -0.3])
    assert origins[1] == origins[0]  # kept
    # the second outbound leg starts where the vehicle sat (room x = 1 + east, y = 2 + north), not at the dock
    start = json.loads((logs[1] / "plan-outbound.json").read_text())["path"][0]
    assert start == pytest.approx([1.0 + sits_ned[1], 2.0 + sits_ned[0], 1.0], abs=0.02)
    assert start[0] > 1.15
    assert origins[2] != pytest.approx(origins[0], abs=1e-3)  # aligned afresh where it stood
    texts = [json.loads(line)["message"] for line in (small_map.parent / "events.jsonl").read_text().splitlines()]
    assert sum("frame aligned at the dock" in t for t in texts) == 2
    assert sum("frame kept from an earlier flight" in t for t in texts) == 1
    off = [t for t in texts if t.startswith("on the ground ") and "from the dock" in t]
    assert off == [f"on the ground {np.hypot(sits_ned[0], sits_ned[1]):.2f} m from the dock, at "
                   f"({start[0]:.2f}, {start[1]:.2f}): the outbound leg starts there"]
    assert "frame forgotten: the next flight aligns at the dock again" in texts
