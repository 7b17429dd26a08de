"""The SITL endpoint driven through in-memory pipes: streams, replies, bad input, a flight (no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl_sim.modes import ARDUPILOT
from tests.helpers.pipes import PipeClient, make_endpoint

NAN = math.nan
OFFBOARD, LOITER, LAND = 393216, 50593792, 100925440


def fly_to_hover(c: PipeClient, alt: float = 1.0) -> None:
    c.run(1.2)
    c.command(400, 1)
    c.command(22, 0, 0, 0, NAN, NAN, NAN, alt)
    c.run(6.0)
    assert c.acks(400) == [0] and c.acks(22) == [0]
    assert c.last("HEARTBEAT").custom_mode == LOITER
    assert -c.last("LOCAL_POSITION_NED").z == pytest.approx(alt, abs=0.1)


def test_default_streams_per_link_px4() -> None:
    ep = make_endpoint()
    api, gcs = PipeClient(ep, 0), PipeClient(ep, 1)

    for _ in range(int(4.0 / 0.004)):
        ep.step(0.004)
        out = ep.take_outgoing()
        for i, data in out:
            client = api if i == 0 else gcs
            client.raw.append(data)
            for m in client.mav.parse_buffer(data) or []:
                client.received.append((ep.now_s, m))
    assert len(api.of_type("HEARTBEAT")) in (4, 5) and len(gcs.of_type("HEARTBEAT")) in (4, 5)
    # LOCAL_POSITION_NED: 30 Hz on the API link (onboard profile), 1 Hz on the GCS link, after the estimator
    assert len(api.of_type("LOCAL_POSITION_NED")) == pytest.approx(30 * 3, abs=3)
    assert len(gcs.of_type("LOCAL_POSITION_NED")) == pytest.approx(3, abs=1)
    assert len(api.of_type("ATTITUDE")) == pytest.approx(50 * 4, abs=3)
    for kind in ("SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE_QUATERNION", "HOME_POSITION", "BATTERY_STATUS"):
        assert api.of_type(kind), kind
    hb = api.last("HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent(), hb.autopilot) == (1, 1, 12)
    assert api.raw[0][0] == 0xFD  # MAVLink 2
    lp = api.last("LOCAL_POSITION_NED")
    assert (lp.x, lp.y, lp.z) == pytest.approx((2.0, 2.0, 0.0), abs=0.01)  # identity alignment: NED = (y, x, -z)
    assert lp.time_boot_ms == pytest.approx(4000, abs=40)  # simulated time


def test_set_message_interval_is_per_link() -> None:
    ep = make_endpoint()
    api = PipeClient(ep, 0)
    api.command(511, 32, 200000)  # LOCAL_POSITION_NED at 5 Hz on the API link
    api.run(3.0)
    assert api.acks(511) == [0]
    assert len(api.of_type("LOCAL_POSITION_NED", since_s=1.0)) == pytest.approx(10, abs=1)
    assert ep.links[1].session.scheduler.interval_s(32) == pytest.approx(1.0)


def test_ardupilot_streams_only_when_asked() -> None:
    ep = make_endpoint(dialect=ARDUPILOT)
    c = PipeClient(ep, 0)
    c.run(2.0)
    assert {m.get_type() for _, m in c.received} == {"HEARTBEAT"}
    assert c.last("HEARTBEAT").autopilot == 3
    c.send(mavlink.MAVLink_request_data_stream_message(1, 1, 6, 10, 1))  # POSITION at 10 Hz
    c.run(2.0)
    assert len(c.of_type("LOCAL_POSITION_NED", since_s=2.5)) == pytest.approx(15, abs=2)
    c.command(511, 30, 100000)  # ATTITUDE via SET_MESSAGE_INTERVAL
    c.run(1.0)
    assert len(c.of_type("ATTITUDE")) == pytest.approx(10, abs=1)


def test_malformed_datagrams_are_dropped_counted_and_flight_continues() -> None:
    ep = make_endpoint()
    c = PipeClient(ep, 0)
    fly_to_hover(c)
    hb = c.encode(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    bad_crc = bytearray(hb)
    bad_crc[-1] ^= 0xFF
    garbage = bytes(np.random.default_rng(1).integers(0, 256, 300, dtype=np.uint8))
    c.send_raw(garbage)
    c.send_raw(bytes(bad_crc))
    c.send_raw(hb[: len(hb) // 2])  # truncated
    c.send_raw(b"")
    c.send_raw(b"\xfd\xff")  # a header that promises more than it has
    c.command(400, 1, target=(7, 1))  # another system
    c.send(mavlink.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2496, NAN, 2.0, -1.0, 0, 0, 0,
                                                                 0, 0, 0, 0.0, 0.0))
    c.send(mavlink.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2496, 2.0, 2.0, -math.inf, 0, 0, 0,
                                                                 0, 0, 0, 0.0, 0.0))
    c.command(176, NAN, 6, 0)  # absurd parameters
    c.send(mavlink.MAVLink_param_set_message(1, 1, b"MPC_LAND_SPEED", 1e12, 9))
    c.run(1.0)
    s = ep.stats()
    api = s["links"]["api"]
    assert api["malformed"] >= 2 and api["truncated"] >= 2
    assert s["foreign_target"] == 1 and s["bad_setpoints"] == 2 and s["bad_commands"] >= 1
    assert s["params_rejected"] == 1
    assert c.acks(176) == [2]  # DENIED
    # after all that the link still works and the vehicle still hovers where it was
    c.command(512, 148)
    c.run(1.0)
    assert c.acks(512) == [0] and c.of_type("AUTOPILOT_VERSION")
    assert c.last("HEARTBEAT").custom_mode == LOITER
    lp = c.last("LOCAL_POSITION_NED")
    assert (lp.x, lp.y, -lp.z) == pytest.approx((2.0, 2.0, 1.0), abs=0.1)


def test_pymavlink_style_offboard_flight_through_pipes() -> None:
    ep = make_endpoint()
    c = PipeClient(ep, 0)
    fly_to_hover(c)
    target = [2.0, 2.0, -1.0]

    stream = c.position_setpoints(target)

    c.run(1.2, every=stream)
    c.command(176, 1, 6, 0)
    c.run(1.2, every=stream)
    assert c.acks(176) == [0] and c.last("HEARTBEAT").custom_mode == OFFBOARD
    target[:] = [3.5, 3.0, -1.4]
    c.run(6.0, every=stream)
    lp = c.last("LOCAL_POSITION_NED")
    assert math.dist((lp.x, lp.y, lp.z), target) < 0.1
    c.command(21)
    c.run(6.0)
    assert not c.last("HEARTBEAT").base_mode & 128  # landed and disarmed
    assert c.last("EXTENDED_SYS_STATE").landed_state == 1
    assert c.last("HEARTBEAT").custom_mode == LOITER  # back in Hold after the landing: ready to go again
    c.command(400, 1)
    c.command(22, 0, 0, 0, NAN, NAN, NAN, 1.0)
    c.run(4.0)
    assert c.acks(400) == [0, 0] and c.acks(22)[-1] == 0
    assert -c.last("LOCAL_POSITION_NED").z == pytest.approx(1.0, abs=0.1)  # a second flight


def test_collision_is_announced() -> None:
    ep = make_endpoint()
    c = PipeClient(ep, 0)
    fly_to_hover(c)
    target = [2.0, 2.0, -1.0]

    stream = c.position_setpoints(target)

    c.run(1.2, every=stream)
    c.command(176, 1, 6, 0)
    target[:] = [7.0, 7.5, -1.0]  # the column's centre (room x=7.5, y=7.0)
    c.run(10.0, every=stream)
    texts = [t for t in c.texts() if t.startswith("collision")]
    assert texts, c.texts()
    assert ep.stats()["collisions"] >= 1
    lp = c.last("LOCAL_POSITION_NED")
    assert math.hypot(lp.x - 7.0, lp.y - 7.5) > 0.5  # stopped outside the column
