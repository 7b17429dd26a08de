"""Every companion failsafe provoked against sitl_sim; each must end safe (holding, landed or disarmed)
with its logs intact. Faults are injected when the companion reports its outbound leg (STATUSTEXT
"fault:SPEC" through the SITL's --fault-control), not at a fixed SITL time: how long the preflight plan
takes depends on the machine's load, and a fault scheduled in SITL time once fell before the takeoff.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from companion.autopilot_clock import AutopilotClockConfig
from companion.control import request
from tests.companion.e2e import SPEEDUP, assert_logs_intact, wait_until
from tests.helpers.sitl import REPO_ROOT

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
FAST = {"planner": {"iterations": 300}, "mission": {"hover_s": 2.0}}

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(200)]


def merged(*dicts):  # type: ignore[no-untyped-def]
    out: dict = {}
    for d in dicts:
        for k, v in d.items():
            out.setdefault(k, {}).update(v)
    return out


def failsafes(flight):  # type: ignore[no-untyped-def]
    return [e for e in flight.events() if e["kind"] == "failsafe" and "reason" in e and e.get("phase")]


def assert_landed_disarmed(flight, timeout_s=30.0):  # type: ignore[no-untyped-def]
    w = flight.watcher
    wait_until(lambda: not w.armed, timeout_s, "disarmed")
    assert w.final().position_m[2] < 0.1


def wait_state(flight, states, timeout_s=40.0):  # type: ignore[no-untyped-def]
    sock = str(flight.tmp / "control.sock")

    def in_state() -> bool:
        try:
            return request(sock, {"cmd": "status"}, 2.0)["status"]["state"] in states
        except OSError:
            return False

    wait_until(in_state, timeout_s, f"companion state {states}", period_s=0.05)
    return sock


def fly_with_fault_on_the_leg(flight, spec, to="armchair", timeout_s=150.0):  # type: ignore[no-untyped-def]
    """Start the mission and inject ``spec`` as soon as the companion flies its outbound leg."""
    flight.start_companion(to)
    wait_state(flight, ("outbound",), timeout_s=90.0)
    flight.watcher.inject_fault(spec)
    return flight.wait(timeout_s)


def test_link_cut_lands_after_heartbeat_loss(flight_factory):  # type: ignore[no-untyped-def]
    # On the autopilot clock a silent link is noticed after hold_s of wall time, SPEEDUP x hold_s of the
    # SITL's (docs/simulated-time.md), and then the timeout runs. The cut outlasts both twice over, however
    # fast the SITL really runs: a 5 s cut at 10x ended just as the clock began to run free, and the first
    # thing the companion saw was the flight controller's own offboard-loss landing (fc_failsafe).
    heartbeat_timeout_s = 1.5
    cut_s = 2 * (SPEEDUP * AutopilotClockConfig().hold_s + heartbeat_timeout_s)
    f = flight_factory(APARTMENT, "--fault-control",
                       config=merged(FAST, {"link": {"heartbeat_timeout_s": heartbeat_timeout_s}})).start_sitl()
    rc = fly_with_fault_on_the_leg(f, f"cut:{cut_s:g}@0")
    assert rc == 1, f.output()
    assert [e["reason"] for e in failsafes(f)][:1] == ["heartbeat_lost"]
    assert_landed_disarmed(f)
    assert f.summary()["result"] == "aborted"
    assert_logs_intact(f)


def test_a_stop_with_the_autopilot_gone_does_not_wait_for_a_landing_it_cannot_confirm(flight_factory):  # type: ignore[no-untyped-def]
    """The SITL dies on the leg; the companion fails safe (telemetry stale, land), then is told to stop. With
    nothing left to hear it, it says so and exits instead of waiting out the landing deadline (it used to ask
    a dead link for a disarm for 60 s). On the wall clock: on the autopilot's a dead SITL's time runs free."""
    f = flight_factory(APARTMENT, config=FAST, clock="wall").start_sitl()
    f.start_companion("armchair")
    wait_state(f, ("outbound",), timeout_s=90.0)
    assert f.sitl is not None
    f.sitl.proc.kill()
    f.sitl.proc.wait(10)
    wait_until(lambda: {"telemetry_stale", "heartbeat_lost"} & {e["reason"] for e in failsafes(f)}, 30,
               "the link-loss failsafe")
    assert f.proc is not None
    os.killpg(f.proc.pid, signal.SIGTERM)
    rc = f.wait(20)  # the landing deadline is 60 s
    assert rc == 1, f.output()
    said = [e["message"] for e in f.events() if e["kind"] == "error"]
    assert any(m.startswith("stopping with the link lost: landing not confirmed") for m in said), said
    assert f.summary()["result"] == "aborted"
    assert_logs_intact(f)


def test_stale_telemetry_lands(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, "--fault-control", "--seed", "3",
                       config=merged(FAST, {"safety": {"telemetry_timeout_s": 0.5}})).start_sitl()
    rc = fly_with_fault_on_the_leg(f, "loss:97@0+6")
    assert rc == 1, f.output()
    reasons = [e["reason"] for e in failsafes(f)]
    assert {"telemetry_stale", "heartbeat_lost"} & set(reasons), reasons
    assert_landed_disarmed(f)
    assert_logs_intact(f)


# Below the takeoff's own sag on a full pack, above the sagged pack in flight. Measured (clean run, 17 Dec):
# at 11.0 V a full pack read 10.92 V for a moment under the takeoff's load at 10x, and the companion landed
# before its leg began; the 2.5 V sag puts the pack near 9.8 V on the leg. (A dip like that no longer trips:
# the voltage must stay below for safety.battery_low_hold_s, tests/companion/test_failsafe_supervisor.py.)
SAG_MIN_V = 10.5


def test_battery_sag_lands(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, "--fault-control",
                       config=merged(FAST, {"safety": {"battery_min_v": SAG_MIN_V}})).start_sitl()
    rc = fly_with_fault_on_the_leg(f, "sag:2.5")
    assert rc == 1, f.output()
    assert [e["reason"] for e in failsafes(f)][:1] == ["battery_low"]
    assert_landed_disarmed(f)
    assert_logs_intact(f)


def test_wind_gust_trips_tracking_and_replans(flight_factory):  # type: ignore[no-untyped-def]
    """A gust blows the vehicle off its path: the tracking failsafe holds, replans from where it is, and
    the mission still completes (a replan, not an abort, is the documented action)."""
    f = flight_factory(APARTMENT, "--fault-control",
                       config=merged(FAST, {"safety": {"tracking_error_max_m": 0.25}})).start_sitl()
    rc = fly_with_fault_on_the_leg(f, "gust:0,-25,0@0+2")
    reasons = [e["reason"] for e in failsafes(f)]
    assert reasons, f"no failsafe tripped: {f.output()}"
    assert set(reasons) & {"tracking_error", "predicted_breach"}, reasons
    assert rc == 0, f.output()
    assert any(e["kind"] == "plan" and "replanned" in e["message"] for e in f.events())
    assert f.summary()["result"] == "completed"
    assert_landed_disarmed(f)
    assert f.watcher.min_margin_m(f.room_map) >= -0.1
    assert_logs_intact(f)


def test_external_mode_change_yields(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, config=FAST).start_sitl()
    f.start_companion("armchair")
    wait_state(f, ("outbound", "hover", "return"))
    f.watcher.set_px4_mode("AUTO.LOITER")  # the pilot's ground station takes over
    rc = f.wait(60)
    assert rc == 1, f.output()
    assert [e["reason"] for e in failsafes(f)][:1] == ["mode_takeover"]
    w = f.watcher
    assert w.armed and w.custom_mode == (4 << 16 | 3 << 24), "not holding in AUTO.LOITER"
    # the companion stopped streaming: the FC keeps holding, for the next 1.5 s of its own telemetry
    since = w.final().boot_s
    wait_until(lambda: w.final().boot_s >= since + 1.5, 10, "1.5 s more telemetry from the FC")
    held = [s for s in w.samples if s.boot_s > since]
    assert held and all(s.armed and s.position_m[2] > 0.5 for s in held)
    assert_logs_intact(f)


def test_map_update_blocking_the_path_replans_and_completes(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, config=FAST).start_sitl()
    f.start_companion("armchair")
    sock = wait_state(f, ("outbound",))
    plan = request(sock, {"cmd": "plan"})
    path = np.asarray(plan["planned_path"])
    mid = path[int(len(path) * 0.7)]
    chair = {"shape": "cylinder", "center": [float(mid[0]), float(mid[1])], "radius": 0.2, "height": 1.5}
    reply = request(sock, {"cmd": "map_update", "obstacles": [chair]})
    assert reply == {"ok": True}
    rc = f.wait(90)
    assert rc == 0, f.output()
    replans = [e for e in f.events() if e["kind"] == "plan" and "replanned" in e["message"]]
    # the planner's own compute, in CPU seconds of its thread (replan_s is on the flight's clock, simulated
    # time here, and the wall time says as much about the other processes of a shared machine)
    assert replans and all(e["compute_cpu_s"] < 1.0 for e in replans)
    assert [e["reason"] for e in failsafes(f)][:1] == ["path_blocked"]
    # the vehicle stayed clear of the chair that appeared
    pts = f.watcher.airborne_points()
    d = np.hypot(pts[:, 0] - mid[0], pts[:, 1] - mid[1]) - 0.2
    assert d[pts[:, 2] < 1.5 + 0.3].min() > 0.25
    assert_landed_disarmed(f)
    assert_logs_intact(f)


def test_planner_failure_in_flight_lands(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, config=FAST).start_sitl()
    f.start_companion("armchair")
    sock = wait_state(f, ("outbound",))
    x, y, _ = f.room_map.places["armchair"]
    cage = [{"shape": "box", "center": [x + dx, y + dy], "size": [sx, sy], "height": 2.6}
            for dx, dy, sx, sy in ((0.55, 0, 0.1, 1.2), (-0.55, 0, 0.1, 1.2), (0, 0.55, 1.2, 0.1),
                                   (0, -0.55, 1.2, 0.1))]
    assert request(sock, {"cmd": "map_update", "obstacles": cage}) == {"ok": True}
    rc = f.wait(90)
    assert rc == 1, f.output()
    reasons = [e.get("reason") for e in f.events() if e["kind"] == "failsafe"]
    assert "planner_failure" in reasons, reasons
    assert_landed_disarmed(f)
    assert_logs_intact(f)


@pytest.mark.slow
def test_low_light_profile_stays_clear_with_map_error(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, "--fault", "maperr:0.12,0.12",
                       config=merged(FAST, {"safety": {"profile": "low-light"}})).start_sitl()
    rc = f.fly("armchair", timeout_s=150)
    assert rc == 0, f.output()
    s = f.summary()
    assert s["result"] == "completed"
    assert not any("collision" in t.lower() for t in f.watcher.texts), f.watcher.texts
    # clear of the true (displaced) obstacles by at least the vehicle radius
    true_map = displaced(f.room_map, 0.12, 0.12)
    pts = f.watcher.airborne_points()
    pts = pts[pts[:, 2] > 0.3]
    assert float(np.min(true_map.obstacle_distance(pts))) > 0.25
    assert_landed_disarmed(f)


def displaced(room_map, dx, dy):  # type: ignore[no-untyped-def]
    import dataclasses

    obstacles = tuple(dataclasses.replace(o, center_xy_m=(o.center_xy_m[0] + dx, o.center_xy_m[1] + dy))
                      for o in room_map.obstacles)
    return dataclasses.replace(room_map, obstacles=obstacles)
