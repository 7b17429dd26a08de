"""The MAVLink link over in-memory pipes: heartbeat, target, commands, params, signing, loss, tlog."""

from __future__ import annotations

import threading
import time

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from companion.link import CommandError, MavLink, load_signing_key
from companion.transport import Endpoint, LinkError, parse_url, pipe_pair

KEY = bytes(range(32))


class Peer:
    """A raw pymavlink autopilot on the other end of the pipe, driven by the test."""

    def __init__(self, transport, key: bytes | None = None, sysid: int = 1):  # type: ignore[no-untyped-def]
        self.t = transport
        w = type("W", (), {"write": lambda _s, b: transport.send(bytes(b))})()
        self.mav = mavlink.MAVLink(w, srcSystem=sysid, srcComponent=1)
        self.mav.robust_parsing = True
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1420070400) * 1e5)
        self.received: list = []  # type: ignore[type-arg]
        self.on_message = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            data = self.t.recv(0.05)
            for m in (self.mav.parse_buffer(data) or []) if data else []:
                self.received.append(m)
                if self.on_message:
                    self.on_message(m)

    def heartbeat(self, autopilot: int = 12) -> None:
        self.mav.send(mavlink.MAVLink_heartbeat_message(2, autopilot, 1, 0, 3, 3))

    def of_type(self, name: str) -> list:  # type: ignore[type-arg]
        return [m for m in self.received if m.get_type() == name and m.get_type() != "BAD_DATA"]

    def close(self) -> None:
        self._stop.set()
        self.thread.join(2)


@pytest.fixture
def pair(tmp_path):  # type: ignore[no-untyped-def]
    a, b = pipe_pair()
    link = MavLink(lambda: a, url="pipe", heartbeat_period_s=0.1, heartbeat_timeout_s=0.5)
    link.set_tlog(tmp_path / "t.tlog")
    link.start()
    peer = Peer(b)
    yield link, peer
    link.close()
    peer.close()


def wait(cond, timeout_s=5.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.01)


def test_own_heartbeat_is_an_onboard_controller(pair):  # type: ignore[no-untyped-def]
    link, peer = pair
    wait(lambda: peer.of_type("HEARTBEAT"))
    hb = peer.of_type("HEARTBEAT")[0]
    assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER and hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 191)


def test_target_from_autopilot_heartbeat_and_loss_detection(pair):  # type: ignore[no-untyped-def]
    link, peer = pair
    assert not link.wait_heartbeat(0.2)
    peer.heartbeat(autopilot=3)
    assert link.wait_heartbeat(2)
    assert (link.target_system, link.target_component, link.autopilot) == (1, 1, 3)
    assert link.stats().connected
    wait(lambda: not link.stats().connected)  # no more heartbeats: lost after 0.5 s
    back = threading.Event()
    link.on_reconnect(back.set)
    peer.heartbeat()
    assert back.wait(2)


def test_command_ack_matching_and_retries(pair):  # type: ignore[no-untyped-def]
    link, peer = pair
    peer.heartbeat()
    link.wait_heartbeat(2)
    attempts = []

    def on(m):  # type: ignore[no-untyped-def]
        if m.get_type() == "COMMAND_LONG":
            attempts.append(m.confirmation)
            assert (m.target_system, m.target_component) == (1, 1)
            if m.confirmation >= 1:  # ignore the first try, like a lost packet
                peer.mav.send(mavlink.MAVLink_command_ack_message(m.command, 2))  # DENIED
    peer.on_message = on
    assert link.command_long(400, 1.0, timeout_s=0.2) == 2
    assert attempts[:2] == [0, 1]
    peer.on_message = None
    with pytest.raises(CommandError, match="COMPONENT_ARM_DISARM"):
        link.command_long(400, 1.0, timeout_s=0.05, retries=1)


def test_read_param(pair):  # type: ignore[no-untyped-def]
    link, peer = pair
    peer.heartbeat()
    link.wait_heartbeat(2)

    def on(m):  # type: ignore[no-untyped-def]
        if m.get_type() == "PARAM_REQUEST_READ" and m.param_id == "COM_OF_LOSS_T":
            peer.mav.send(mavlink.MAVLink_param_value_message(b"COM_OF_LOSS_T", 1.5, 9, 1, 0))
    peer.on_message = on
    assert link.read_param("COM_OF_LOSS_T", 0.3) == 1.5
    assert link.read_param("NOPE", 0.05, retries=0) is None


def test_loss_percent_from_sequence_gaps(pair):  # type: ignore[no-untyped-def]
    link, peer = pair
    for i in range(100):
        if i % 4 == 0:
            peer.mav.seq = (peer.mav.seq + 1) % 256  # one packet "lost" every 4
        peer.heartbeat()
    wait(lambda: link.stats().received >= 100)
    assert link.stats().loss_pct == pytest.approx(20.0, abs=2.0)


def test_tlog_is_readable_by_pymavlink_both_directions(pair, tmp_path):  # type: ignore[no-untyped-def]
    link, peer = pair
    peer.heartbeat()
    link.wait_heartbeat(2)
    wait(lambda: len(peer.of_type("HEARTBEAT")) >= 2)
    link.set_tlog(None)
    m = mavutil.mavlink_connection(str(tmp_path / "t.tlog"))
    types = set()
    while (msg := m.recv_match()) is not None:
        types.add((msg.get_type(), msg.get_srcComponent()))
    assert ("HEARTBEAT", 1) in types and ("HEARTBEAT", 191) in types


def test_setup_signing_is_never_sent(pair):  # type: ignore[no-untyped-def]
    link, _ = pair
    with pytest.raises(ValueError):
        link.send(mavlink.MAVLink_setup_signing_message(1, 1, KEY, 0))


def test_signing_both_ways(tmp_path):  # type: ignore[no-untyped-def]
    a, b = pipe_pair()
    link = MavLink(lambda: a, url="pipe", signing_key=KEY, heartbeat_period_s=0.1)
    link.start()
    peer = Peer(b, key=KEY)
    peer.mav.signing.allow_unsigned_callback = None
    try:
        wait(lambda: peer.of_type("HEARTBEAT"))
        assert peer.mav.signing.goodsig_count > 0 and peer.mav.signing.badsig_count == 0
        peer.heartbeat()
        assert link.wait_heartbeat(2)
        # an unsigned non-heartbeat message is rejected; an unsigned heartbeat is accepted (as PX4 does)
        got = []
        link.add_listener(lambda m, t: got.append(m.get_type()))
        peer.mav.signing.sign_outgoing = False
        peer.mav.send(mavlink.MAVLink_command_ack_message(400, 0))
        peer.heartbeat()
        # the pipe keeps order: once the later heartbeat is in, the unsigned ACK before it was judged
        wait(lambda: "HEARTBEAT" in got and link.stats().bad_signatures >= 1)
        assert "COMMAND_ACK" not in got
        assert link.stats().signing and link.stats().bad_signatures >= 1
    finally:
        link.close()
        peer.close()


def test_signing_key_file(tmp_path):  # type: ignore[no-untyped-def]
    f = tmp_path / "k"
    f.write_text(KEY.hex() + "\n")
    assert load_signing_key(f) == KEY
    f.write_text("abc")
    with pytest.raises(LinkError, match="64 hex"):
        load_signing_key(f)
    f.write_text("zz" * 32)
    with pytest.raises(LinkError, match="hexadecimal"):
        load_signing_key(f)


@pytest.mark.parametrize("url, endpoint", [
    ("udpin:0.0.0.0:14540", Endpoint("udpin", "0.0.0.0", 14540)),
    ("udpin:127.0.0.1:14541", Endpoint("udpin", "127.0.0.1", 14541)),
    ("udpin://0.0.0.0:14540", Endpoint("udpin", "0.0.0.0", 14540)),
    ("udp::14550", Endpoint("udpin", "0.0.0.0", 14550)),
    ("udpout:10.0.0.2:14550", Endpoint("udpout", "10.0.0.2", 14550)),
    ("tcp:127.0.0.1:5760", Endpoint("tcp", "127.0.0.1", 5760)),
    ("/dev/ttyACM0:57600", Endpoint("serial", device="/dev/ttyACM0", baud=57600)),
    ("/dev/ttyUSB0,baud=921600", Endpoint("serial", device="/dev/ttyUSB0", baud=921600)),
    ("serial:///dev/ttyACM0:115200", Endpoint("serial", device="/dev/ttyACM0", baud=115200)),
    ("/dev/serial0", Endpoint("serial", device="/dev/serial0", baud=57600)),
])
def test_connection_strings(url, endpoint):  # type: ignore[no-untyped-def]
    assert parse_url(url) == endpoint


@pytest.mark.parametrize("url", ["bogus:1", "udpin:host:notaport", "tcp:host:99999", "/dev/tty:fast"])
def test_bad_connection_strings(url):  # type: ignore[no-untyped-def]
    with pytest.raises(LinkError):
        parse_url(url)


@pytest.mark.sitl
def test_udpin_locks_onto_its_peer_and_replies_to_it():
    import socket

    from companion.transport import UdpInTransport

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    t = UdpInTransport("127.0.0.1", port, peer_timeout_s=5.0)
    fc = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stray = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        t.send(b"nobody yet")  # no peer: nothing to send to, no error
        fc.sendto(b"from-fc", ("127.0.0.1", port))
        assert t.recv(2.0) == b"from-fc"
        stray.sendto(b"from-stray", ("127.0.0.1", port))
        assert t.recv(2.0) == b""  # dropped and counted
        assert t.foreign_datagrams == 1
        t.send(b"reply")
        fc.settimeout(2.0)
        assert fc.recv(100) == b"reply"
    finally:
        t.close()
        fc.close()
        stray.close()
