"""The service watchdog is fed only while the mission's own loop makes progress, not by status requests.

Runs the real parts: the executor on the fake flight controller, the control socket with a console-like
client asking for status, the daemon's supervisor loop (:func:`companion.supervisor.supervise`) and the
:class:`companion.sdnotify.Watchdog` thread on the executor's clock.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from companion.commands import Hold, Land
from companion.control import ControlServer, request
from companion.sdnotify import Watchdog
from companion.supervisor import supervise

from .test_executor_fake import make, wait_state

STALL_S = 0.5


def wait_until(cond: Callable[[], bool], what: str, timeout_s: float = 20.0,
               between: Callable[[], None] = lambda: None) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        between()
        time.sleep(0.02)


def test_console_status_requests_do_not_feed_the_watchdog_while_the_mission_is_wedged(small_map, fast_config,
                                                                                      tmp_path):
    fc, link, ex = make(small_map, fast_config)
    server = ControlServer(tmp_path / "c.sock", ex)
    server.start()
    pings: list[str] = []
    dog = Watchdog(interval_s=0.05, stall_after_s=0.3, send=lambda s: pings.append(s) or True, clock=ex.clock.now)
    release = threading.Event()
    real_snapshot = ex.telemetry.snapshot
    result: list = []  # type: ignore[type-arg]
    mission = threading.Thread(target=lambda: result.append(ex.fly("shelf", small_map.parent)), name="mission")
    replies: list[dict] = []  # type: ignore[type-arg]

    def console_poll() -> None:  # what an attached console does several times a second
        replies.append(request(server.path, {"cmd": "status"}))

    try:
        dog.start()
        mission.start()
        supervisor = threading.Thread(target=supervise, args=(mission, ex.liveness, dog),
                                      kwargs={"stall_s": STALL_S, "poll_s": 0.05}, daemon=True)
        supervisor.start()
        wait_state(ex, ("outbound",))
        assert ex.submit(Hold()).ok
        wait_state(ex, ("holding",))
        healthy = len(pings)
        wait_until(lambda: len(pings) >= healthy + 3, "pings while the mission loop runs")

        # the mission thread wedges inside a telemetry read (a stuck lock, a hung call); the console's
        # status requests read the same telemetry from the control thread and still get answers
        def snapshot(now: float | None = None):  # type: ignore[no-untyped-def]
            if threading.current_thread() is mission:
                release.wait()
            return real_snapshot(now)

        ex.telemetry.snapshot = snapshot  # type: ignore[method-assign]
        wait_until(lambda: not ex.liveness.ticking(STALL_S) and not dog.alive(), "the stall to be seen",
                   between=console_poll)
        assert not dog.tick()  # one decision of our own: every earlier decision of the thread is done
        stalled = len(pings)
        decisions = dog.decisions
        wait_until(lambda: dog.decisions >= decisions + 10, "ten more watchdog decisions", between=console_poll)
        assert len(pings) == stalled  # no WATCHDOG=1 while wedged, however often the console asks
        assert len(replies) >= 5 and all(r["ok"] and r["status"]["state"] == "holding" for r in replies)

        release.set()
        wait_until(lambda: len(pings) >= stalled + 3, "pings again once the mission loop runs")
        assert ex.submit(Land()).ok
        mission.join(timeout=30)
        supervisor.join(timeout=5)
        assert result and result[0].exit_code == 1 and result[0].reason == "operator land"
    finally:
        release.set()
        ex.telemetry.snapshot = real_snapshot  # type: ignore[method-assign]
        dog.stop()
        server.close()
        link.close()
        fc.close()
