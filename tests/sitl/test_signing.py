"""MAVLink 2 signing (SPEC section 7): the SITL signs what it sends and ignores unsigned or wrongly
signed input except HEARTBEAT and RADIO_STATUS. In-memory first, then over UDP with a key file."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl_sim.signing import SigningKeyError, load_key, parse_key
from tests.helpers.pipes import PipeClient, make_endpoint

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))


def test_unsigned_command_ignored_signed_accepted_unsigned_heartbeat_accepted() -> None:
    ep = make_endpoint(signing_key=KEY)
    plain = PipeClient(ep, 0)
    signed = PipeClient(ep, 0, key=KEY)
    wrong = PipeClient(ep, 0, component_id=191, key=OTHER_KEY)  # own stream: pymavlink keys timestamps by ids
    plain.run(1.2)
    plain.command(512, 148)
    wrong.command(512, 148)
    plain.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    plain.send(mavlink.MAVLink_radio_status_message(200, 190, 90, 80, 70, 0, 0))
    rx_before = ep.links[0].stats.rx_messages
    signed.command(512, 148)
    signed.run(0.5)
    assert signed.acks(512) == [0] and signed.of_type("AUTOPILOT_VERSION")  # exactly one: the signed one
    stats = ep.stats()["links"]["api"]
    assert stats["signature_rejected"] == 2
    assert ep.commander._last_gcs_s is not None  # the unsigned HEARTBEAT was taken
    assert ep.links[0].stats.rx_messages == rx_before + 1


def test_everything_sent_is_signed_with_the_key() -> None:
    ep = make_endpoint(signing_key=KEY)
    c = PipeClient(ep, 0, key=KEY)
    c.run(2.0)
    assert c.raw and all(d[0] == 0xFD and d[2] & 0x01 for d in c.raw)  # incompat flag: signed
    assert all(len(d) >= 12 + 13 for d in c.raw)
    assert c.of_type("HEARTBEAT")  # the client's codec verified the signatures
    assert c.mav.signing.badsig_count == 0 and c.mav.signing.goodsig_count > 0
    other = PipeClient(ep, 0, key=OTHER_KEY)
    other.mav.signing.allow_unsigned_callback = None
    other.run(1.0)
    assert other.mav.signing.badsig_count > 0


def test_setup_signing_refused_while_armed() -> None:
    ep = make_endpoint()
    c = PipeClient(ep, 0)
    c.run(1.2)
    c.command(400, 1)
    c.run(0.1)
    c.send(mavlink.MAVLink_setup_signing_message(1, 1, list(KEY), 1_000_000))
    c.run(0.1)
    assert ep.stats()["setup_signing_refused"] == 1
    assert not ep.links[0].signed


def test_key_file_validation(tmp_path: Path) -> None:
    good = tmp_path / "key"
    good.write_text(KEY.hex() + "\n")
    os.chmod(good, 0o600)
    assert load_key(good) == KEY
    os.chmod(good, 0o644)
    with pytest.raises(SigningKeyError, match="group/others"):
        load_key(good)
    for text in ("abc", KEY.hex() + "\n" + KEY.hex(), "zz" * 32, ""):
        with pytest.raises(SigningKeyError) as err:
            parse_key(text, "k")
        assert "\n" not in str(err.value) and KEY.hex() not in str(err.value)
    with pytest.raises(SigningKeyError, match="no such"):
        load_key(tmp_path / "missing")


@pytest.mark.sitl
def test_signing_over_udp(sitl: Callable[..., Any], tmp_path: Path) -> None:
    key_file = tmp_path / "signing.key"
    key_file.write_text(KEY.hex() + "\n")
    os.chmod(key_file, 0o600)
    h = sitl(9, "--speedup", "2", "--signing-key", str(key_file))
    conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{h.api_port}", source_system=255,
                                      source_component=190)
    try:
        assert conn.wait_heartbeat(timeout=10) is not None  # mavutil switches to MAVLink 2 on the first one
        conn.setup_signing(KEY, sign_outgoing=False, allow_unsigned_callback=None)  # verify what it sends
        hb = conn.wait_heartbeat(timeout=10)
        assert hb is not None and conn.mav.signing.goodsig_count > 0
        # unsigned COMMAND_LONG (REQUEST_MESSAGE 148), then a signed one with another command
        conn.mav.command_long_send(h.system_id, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0)
        conn.mav.signing.sign_outgoing = True
        conn.mav.command_long_send(h.system_id, 1, 512, 0, 242, 0, 0, 0, 0, 0, 0)  # HOME_POSITION
        acks = []
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            m = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
            if m is not None:
                acks.append(m)
                break
        assert acks, h.log_text()
        assert acks[0].command == 512
        # the only ACK is for the signed request: AUTOPILOT_VERSION must not have been sent
        home = conn.recv_match(type=["HOME_POSITION", "AUTOPILOT_VERSION"], blocking=True, timeout=5)
        assert home is not None and home.get_type() == "HOME_POSITION"
    finally:
        conn.close()
