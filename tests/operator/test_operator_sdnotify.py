"""sd_notify against a test AF_UNIX datagram socket: READY, STATUS, WATCHDOG, and a stalled loop."""

from __future__ import annotations

import os
import socket
import threading
import time

import pytest
from operator_fake_daemon import short_socket_path

from companion import sdnotify
from companion.clock import ManualClock
from companion.supervisor import Liveness, supervise


class NotifySocket:
    """What systemd listens on: an AF_UNIX datagram socket (path or abstract name)."""

    def __init__(self, address: str):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(address)
        self.sock.settimeout(5.0)

    def recv(self) -> str:
        return self.sock.recv(4096).decode()

    def pending(self) -> list[str]:
        self.sock.setblocking(False)
        out = []
        try:
            while True:
                out.append(self.sock.recv(4096).decode())
        except BlockingIOError:
            pass
        finally:
            self.sock.settimeout(5.0)
        return out

    def close(self) -> None:
        self.sock.close()


@pytest.fixture
def listener(tmp_path):
    path = short_socket_path(tmp_path, "notify.sock")
    sock = NotifySocket(path)
    yield path, sock
    sock.close()


def test_ready_status_watchdog_reach_the_socket(listener):
    path, sock = listener
    env = {"NOTIFY_SOCKET": path}
    assert sdnotify.notify("READY=1", env)
    assert sock.recv() == "READY=1"
    assert sdnotify.status("flying to armchair\n45 %", env)
    assert sock.recv() == "STATUS=flying to armchair 45 %"
    assert sdnotify.notify("WATCHDOG=1", env)
    assert sock.recv() == "WATCHDOG=1"


def test_environment_is_read_by_default(listener, monkeypatch):
    path, sock = listener
    monkeypatch.setenv("NOTIFY_SOCKET", path)
    assert sdnotify.ready()
    assert sock.recv() == "READY=1"


def test_abstract_namespace_socket():
    name = f"companion-test-{os.getpid()}-{threading.get_ident()}"
    sock = NotifySocket("\0" + name)
    try:
        assert sdnotify.notify("READY=1", {"NOTIFY_SOCKET": "@" + name})
        assert sock.recv() == "READY=1"
    finally:
        sock.close()


def test_unset_or_dead_socket_returns_false(tmp_path):
    assert sdnotify.notify("READY=1", {}) is False
    assert sdnotify.notify("READY=1", {"NOTIFY_SOCKET": str(tmp_path / "gone.sock")}) is False


@pytest.mark.parametrize(("env", "interval"), [
    ({"WATCHDOG_USEC": "10000000"}, 5.0),
    ({"WATCHDOG_USEC": "0"}, None),
    ({"WATCHDOG_USEC": "abc"}, None),
    ({}, None),
    ({"WATCHDOG_USEC": "2000000", "WATCHDOG_PID": "1"}, None),  # meant for another process
    ({"WATCHDOG_USEC": "2000000", "WATCHDOG_PID": str(os.getpid())}, 1.0),
])
def test_watchdog_interval_is_half_of_watchdog_usec(env, interval):
    assert sdnotify.watchdog_interval_s(env) == interval


def test_watchdog_pings_only_while_the_loop_kicks():
    """Injected clock: the decision, tick by tick."""
    now = [0.0]
    sent: list[str] = []
    dog = sdnotify.Watchdog(1.0, send=lambda s: sent.append(s) or True, clock=lambda: now[0])
    for _ in range(5):
        now[0] += 1.0
        dog.kick()
        assert dog.tick()
    now[0] += 1.5
    assert dog.tick()  # a kick 1.5 s ago is still within two intervals
    now[0] += 1.0
    assert not dog.tick() and not dog.alive()  # 2.5 s without a kick: stalled, no more pings
    now[0] += 5.0
    assert not dog.tick()
    dog.kick()
    assert dog.tick()  # the loop came back
    assert sent == ["WATCHDOG=1"] * 7


def wait_until(cond, what: str, timeout_s: float = 10.0) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.005)


def test_the_daemon_supervisor_stops_feeding_systemd_when_the_mission_loop_stalls(listener):
    """The real loop of `companion run` (supervise) and the Watchdog thread, on one injected clock."""
    path, sock = listener
    clock = ManualClock()
    liveness = Liveness(clock)
    env_send = lambda state: sdnotify.notify(state, {"NOTIFY_SOCKET": path})  # noqa: E731
    dog = sdnotify.Watchdog(0.02, stall_after_s=0.2, send=env_send, clock=clock.now)
    mission_done = threading.Event()
    mission = threading.Thread(target=mission_done.wait, name="mission")  # stands in for the mission thread
    supervisor = threading.Thread(target=supervise, args=(mission, liveness, dog),
                                  kwargs={"stall_s": 1.0, "poll_s": 0.01})
    with dog:
        mission.start()
        supervisor.start()
        for _ in range(3):  # the mission loop beats: the supervisor kicks, pings keep arriving
            liveness.beat()
            assert sock.recv() == "WATCHDOG=1"
        # the mission loop stalls: no more beats while the clock runs on
        clock.advance(5.0)
        wait_until(lambda: not dog.alive(), "the watchdog to see the stall")
        assert not dog.tick()  # our own decision: the thread's earlier decisions are all done
        sock.pending()
        pings, decisions = dog.pings, dog.decisions
        wait_until(lambda: dog.decisions >= decisions + 10, "ten more decisions of the watchdog thread")
        assert dog.pings == pings and sock.pending() == []
        liveness.beat()  # the mission loop recovers: the supervisor kicks again
        assert sock.recv() == "WATCHDOG=1"
        mission_done.set()
        supervisor.join(timeout=5.0)
        assert not supervisor.is_alive()  # supervise returns when the mission thread ends
    assert dog._thread is None


def test_watchdog_without_systemd_is_a_no_op():
    dog = sdnotify.Watchdog(None)
    with dog:
        dog.kick()
        assert not dog.enabled and dog._thread is None


def test_startup_grace_covers_a_slow_start_until_the_first_kick():
    now = [0.0]
    dog = sdnotify.Watchdog(1.0, startup_grace_s=30.0, send=lambda s: True, clock=lambda: now[0])
    now[0] = 25.0  # still connecting, no kick yet: systemd keeps getting pings
    assert dog.tick()
    now[0] = 31.0  # start-up hung beyond the grace
    assert not dog.tick()
    dog.kick()  # the main loop runs: from now on the normal stall rule
    now[0] = 32.5
    assert dog.tick()
    now[0] = 34.0
    assert not dog.tick()
