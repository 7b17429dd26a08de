"""Faults: the grammar, the schedule, and each fault visibly happening (in-memory, real physics; one UDP)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.roommap import load_map
from sitl_sim.faults import FaultPlan, FaultSpecError, displaced_map, parse_fault
from tests.helpers.pipes import OPEN_ROOM, PipeClient, make_endpoint

NAN = math.nan


# ---------------------------------------------------------------------------------------------------
# grammar and schedule (pure)


@pytest.mark.parametrize(("spec", "kind", "values", "start", "duration"), [
    ("loss:20", "loss", (20.0,), 0.0, math.inf),
    ("latency:150", "latency", (150.0,), 0.0, math.inf),
    ("cut:5@10", "cut", (5.0,), 10.0, 5.0),
    ("gust:3,0,0@8+2", "gust", (3.0, 0.0, 0.0), 8.0, 2.0),
    ("wind:1,0,0", "wind", (1.0, 0.0, 0.0), 0.0, math.inf),
    ("sag:1.5@20", "sag", (1.5,), 20.0, math.inf),
    ("noise:0.05", "noise", (0.05,), 0.0, math.inf),
    ("maperr:0.4,0.0", "maperr", (0.4, 0.0), 0.0, math.inf),
    ("motor:2@15", "motor", (2.0,), 15.0, math.inf),
    ("loss:50@3+2", "loss", (50.0,), 3.0, 2.0),
])
def test_parse_fault(spec: str, kind: str, values: tuple[float, ...], start: float, duration: float) -> None:
    f = parse_fault(spec)
    assert (f.kind, f.values, f.start_s, f.duration_s) == (kind, values, start, duration)


@pytest.mark.parametrize("spec", [
    "", "loss", "flood:3", "loss:abc", "loss:120", "loss:1,2", "cut:5", "cut:0@3", "gust:3,0,0",
    "gust:3,0,0@2", "motor:4@1", "latency:-5", "sag:nan", "wind:1,0", "maperr:0.4,0@3", "loss:5@-1",
    "loss:5@1+0",
])
def test_bad_fault_specs_are_one_line_errors(spec: str) -> None:
    with pytest.raises(FaultSpecError) as err:
        parse_fault(spec)
    assert "\n" not in str(err.value) and "--fault" in str(err.value)


def test_plan_queries_follow_the_schedule() -> None:
    plan = FaultPlan.parse(["cut:2@3", "gust:3,0,0@8+2", "wind:1,0,0", "motor:1@5", "loss:50@1+1",
                            "loss:50@1+1", "maperr:0.4,-0.2"])
    assert not plan.link_cut(2.99) and plan.link_cut(3.0) and plan.link_cut(4.99) and not plan.link_cut(5.0)
    assert plan.wind_m_s(7.0) == pytest.approx([1, 0, 0]) and plan.wind_m_s(9.0) == pytest.approx([4, 0, 0])
    assert plan.motor_efficiency(4.0) == pytest.approx([1, 1, 1, 1])
    assert plan.motor_efficiency(6.0) == pytest.approx([1, 0, 1, 1])
    assert plan.loss_fraction(1.5) == pytest.approx(0.75) and plan.loss_fraction(2.5) == 0.0
    assert plan.map_offset_m() == (0.4, -0.2)
    assert [f.kind for f in plan.started_between(2.0, 6.0)] == ["cut", "motor"]


def test_displaced_map_moves_only_obstacles() -> None:
    room = load_map(OPEN_ROOM)
    moved = displaced_map(room, 0.4, -1.0)
    assert moved.obstacles[0].center_xy_m == pytest.approx((7.9, 6.0))
    assert moved.places == room.places and moved.size_m == room.size_m


# ---------------------------------------------------------------------------------------------------
# each fault visibly happens (in-memory endpoint, real physics)


def hover(c: PipeClient, alt: float = 1.0) -> None:
    c.run(1.2)
    c.command(400, 1)
    c.command(22, 0, 0, 0, NAN, NAN, NAN, alt)
    c.run(5.0)
    assert -c.last("LOCAL_POSITION_NED").z == pytest.approx(alt, abs=0.1)


def positions(c: PipeClient, t0: float, t1: float) -> np.ndarray:
    return np.array([(m.x, m.y, m.z) for t, m in c.received
                     if m.get_type() == "LOCAL_POSITION_NED" and t0 <= t < t1])


def test_packet_loss_drops_about_that_share() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["loss:50"]), seed=3), 0)
    c.run(5.0)
    n = len(c.of_type("ATTITUDE"))
    assert 250 * 0.4 < n < 250 * 0.6  # 50 Hz for 5 s, half lost
    assert c.last("SYS_STATUS").drop_rate_comm == 5000
    assert c.ep.stats()["links"]["api"]["dropped_by_fault"] > 100


def test_latency_delays_both_directions() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["latency:150"])), 0)
    c.run(1.0)
    ages = [t - m.time_boot_ms / 1000.0 for t, m in c.received if m.get_type() == "ATTITUDE"]
    assert np.median(ages) == pytest.approx(0.15, abs=0.01)
    sent_at = c.ep.now_s
    c.command(512, 148)
    c.run(0.5)
    arrival = next(t for t, m in c.received if m.get_type() == "COMMAND_ACK")
    assert arrival - sent_at == pytest.approx(0.3, abs=0.02)  # 150 ms there, 150 ms back


def test_link_cut_silences_the_link_for_its_duration() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["cut:2@3"])), 0)
    c.run(6.0)
    times = [t for t, _ in c.received]
    assert not [t for t in times if 3.0 + 0.005 < t < 5.0]
    assert [t for t in times if t < 3.0] and [t for t in times if t > 5.0]
    assert any(t.startswith("fault: cut ended") for t in c.texts())
    c.command(400, 1, target=(1, 1))
    assert c.ep.stats()["links"]["api"]["dropped_by_fault"] > 0


def test_gust_pushes_the_hovering_vehicle_and_is_announced() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["gust:4,0,0@8+2"])), 0)
    hover(c)
    c.run(6.0)
    calm = positions(c, 6.0, 8.0)
    gusty = positions(c, 8.0, 10.5)
    assert np.ptp(calm[:, 1]) < 0.05
    assert gusty[:, 1].max() - calm[:, 1].mean() > 0.05  # pushed east (NED y)
    assert any(t.startswith("fault: gust 4,0,0") for t in c.texts())


def test_steady_wind_makes_the_vehicle_lean_into_it() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["wind:2,0,0"])), 0)
    hover(c)
    c.run(4.0)
    att = c.last("ATTITUDE")
    assert math.hypot(att.roll, att.pitch) > math.radians(0.5)
    calm = PipeClient(make_endpoint(), 0)
    hover(calm)
    calm.run(4.0)
    assert math.hypot(calm.last("ATTITUDE").roll, calm.last("ATTITUDE").pitch) < math.radians(0.1)


def test_battery_sag_drops_the_reported_voltage() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["sag:1.5@3"])), 0)
    c.run(2.9)
    before = c.last("SYS_STATUS").voltage_battery
    c.run(1.0)
    after = c.last("SYS_STATUS").voltage_battery
    assert before - after == pytest.approx(1500, abs=150)
    assert any(t.startswith("fault: sag 1.5 V") for t in c.texts())


def test_position_noise_is_on_the_report_only() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["noise:0.05"]), seed=2), 0)
    c.run(5.0)
    p = positions(c, 1.0, 5.0)
    assert np.std(p[:, 0]) == pytest.approx(0.05, rel=0.25)
    truth = c.ep.vehicle.state.position_m
    assert truth[:2] == pytest.approx([2.0, 2.0], abs=1e-6)


def test_map_error_collides_where_the_map_is_free() -> None:
    room = load_map(OPEN_ROOM)
    target_room = (7.5, 5.6, 1.0)  # free on the map (column at y=7.0), inside the column displaced by -1.4
    assert room.is_free(np.array(target_room))
    c = PipeClient(make_endpoint(FaultPlan.parse(["maperr:0.0,-1.4"])), 0)
    hover(c)
    target = [target_room[1], target_room[0], -1.0]

    stream = c.position_setpoints(target, type_mask=2552)

    c.run(1.2, every=stream)
    c.command(176, 1, 6, 0)
    c.run(12.0, every=stream)
    assert [t for t in c.texts() if t.startswith("collision")], c.texts()
    lp = c.last("LOCAL_POSITION_NED")
    assert math.hypot(lp.x - target[0], lp.y - target[1]) > 0.3  # never reached the point


def test_motor_failure_brings_the_vehicle_down() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["motor:2@8"])), 0)
    hover(c)
    c.run(6.0)
    assert any(t.startswith("fault: motor 2 failed") for t in c.texts())
    assert -positions(c, 10.0, 14.0)[:, 2].min() < 0.5  # well below the 1 m hover


# ---------------------------------------------------------------------------------------------------
# from the command line, over UDP


@pytest.mark.sitl
def test_cli_faults_over_udp(sitl: Callable[..., Any]) -> None:
    h = sitl(5, "--speedup", "4", "--fault", "cut:2@6", "--fault", "loss:20@9")
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{h.api_port}", source_system=255,
                                      source_component=190)
    try:
        seen: list[tuple[float, Any]] = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            m = conn.recv_match(blocking=True, timeout=0.5)
            if m is None:
                continue
            if m.get_type() in ("ATTITUDE", "STATUSTEXT", "SYS_STATUS"):
                seen.append((getattr(m, "time_boot_ms", -1), m))
            if m.get_type() == "SYS_STATUS" and m.drop_rate_comm == 2000 and any(
                    x.get_type() == "STATUSTEXT" and x.text.startswith("fault: cut ended") for _, x in seen):
                break
        else:
            raise AssertionError(f"no 'fault: cut ended' STATUSTEXT then loss; log: {h.log_text()}")
        stamps = sorted(t for t, m in seen if m.get_type() == "ATTITUDE")
        gaps = np.diff(stamps)
        assert gaps.max() >= 1900  # about 2 s of simulated time with nothing
    finally:
        conn.close()


# ---------------------------------------------------------------------------------------------------
# at runtime: from Python and with PX4's MAV_CMD_INJECT_FAILURE


def test_faults_added_at_runtime_from_python() -> None:
    c = PipeClient(make_endpoint(), 0)
    c.run(2.0)
    c.ep.add_faults("sag:2.0@1")  # already started: announced at once
    c.ep.add_faults("cut:1@3")
    c.run(3.0)
    assert any(t.startswith("fault: sag 2 V") for t in c.texts())
    assert any(t.startswith("fault: cut ended") for t in c.texts())
    assert not [t for t, _ in c.received if 3.01 < t < 4.0]
    with pytest.raises(ValueError, match="maperr"):
        c.ep.add_faults("maperr:1,0")


def test_inject_failure_needs_sys_failure_en_and_position_loss_ends_landed_disarmed() -> None:
    c = PipeClient(make_endpoint(), 0)
    hover(c)
    c.command(420, 6, 1, 0)  # VIO off
    c.run(0.1)
    assert c.acks(420) == [2]  # DENIED: SYS_FAILURE_EN is 0
    c.send(mavlink.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", 1.401298464324817e-45, 6))  # int 1
    c.command(420, 6, 1, 0)
    c.command(420, 7, 1, 0)  # distance sensor: not emulated
    c.run(0.5)
    assert c.acks(420) == [2, 0, 3]
    since = c.ep.now_s
    c.run(8.0)
    assert any("no local position" in t for t in c.texts())
    assert not c.of_type("LOCAL_POSITION_NED", since_s=since + 0.1)  # no estimate, no position
    sys_status = c.last("SYS_STATUS")
    assert not sys_status.onboard_control_sensors_health & 128
    hb = c.last("HEARTBEAT")
    assert hb.custom_mode == 100925440 and not hb.base_mode & 128  # AUTO.LAND, landed and disarmed
    assert c.ep.vehicle.state.landed


def test_inject_motor_failure_at_runtime() -> None:
    c = PipeClient(make_endpoint(), 0)
    hover(c)
    c.send(mavlink.MAVLink_param_set_message(1, 1, b"SYS_FAILURE_EN", 1.401298464324817e-45, 6))
    c.command(420, 101, 1, 3)  # motor 3 off
    c.run(3.0)
    assert c.acks(420) == [0]
    assert list(c.ep.vehicle.disturbances.motor_efficiency) == [1.0, 1.0, 0.0, 1.0]
    assert any(t.startswith("fault: motor 3 off") for t in c.texts())
    assert -positions(c, c.ep.now_s - 1.0, c.ep.now_s)[:, 2].min() < 0.5


def test_statustext_fault_control_only_when_enabled() -> None:
    off = PipeClient(make_endpoint(), 0)
    off.run(1.0)
    off.send(mavlink.MAVLink_statustext_message(4, b"fault:cut:1@0"))
    off.run(2.0)
    assert off.ep.stats()["fault_texts_rejected"] == 1
    assert not off.ep.faults.faults
    ep = make_endpoint()
    ep.fault_control = True
    on = PipeClient(ep, 0)
    on.run(1.0)
    on.send(mavlink.MAVLink_statustext_message(4, b"fault:cut:1@0.5"))  # starts 0.5 s from now
    on.send(mavlink.MAVLink_statustext_message(4, b"fault:bogus"))
    on.run(3.0)
    assert not [t for t, _ in on.received if 1.51 < t < 2.5]
    assert any(t.startswith("fault: cut ended") for t in on.texts())
    assert any(t.startswith("fault rejected") for t in on.texts())
    assert ep.stats()["fault_texts_rejected"] == 1


def test_active_faults_are_told_to_a_client_that_connects_later() -> None:
    c = PipeClient(make_endpoint(FaultPlan.parse(["noise:0.02", "maperr:0.3,0", "sag:1@50"])), 0)
    c.run(3.0)
    booted = len(c.texts())  # announced at boot, before any client (lost on a real UDP link)
    c.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    c.run(0.1)
    texts = c.texts()[booted:]
    assert any(t.startswith("fault: noise 0.02 m") for t in texts)
    assert any(t.startswith("fault: maperr 0.3,0 m") for t in texts)
    assert not any("sag" in t for t in texts)  # not active yet
    c.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    c.run(0.1)
    assert len(c.texts()) == booted + len(texts)  # once per link
