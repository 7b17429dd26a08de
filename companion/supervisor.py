"""Mission liveness and the supervisor loop that feeds systemd's watchdog from it.

Only the mission thread's own loop calls :meth:`Liveness.beat` (every telemetry read of a mission step).
Status requests, the console and the control socket never do, so a wedged mission thread stops the
beats even while a console keeps asking for status. :func:`supervise` is the daemon's loop while a
mission runs: it kicks the :class:`companion.sdnotify.Watchdog` only while the beats are recent.
"""

from __future__ import annotations

import threading
from typing import Protocol

from companion.clock import Clock

MISSION_STALL_S = 3.0  # a mission loop that has not read telemetry for this long counts as stalled


class Liveness:
    """When the mission loop last made progress, on an injected clock."""

    def __init__(self, clock: Clock):
        self._clock = clock
        self._lock = threading.Lock()
        self._last_s = clock.now()

    def beat(self) -> None:
        """The mission loop made progress (called from the mission thread only)."""
        now = self._clock.now()
        with self._lock:
            self._last_s = now

    def ticking(self, within_s: float) -> bool:
        """True while the mission loop beat within the last ``within_s`` seconds."""
        with self._lock:
            last = self._last_s
        return self._clock.now() - last <= within_s


class Kickable(Protocol):
    def kick(self) -> None: ...


class Worker(Protocol):
    def is_alive(self) -> bool: ...

    def join(self, timeout: float | None = None) -> None: ...


def supervise(worker: Worker, liveness: Liveness, watchdog: Kickable | None, *,
              stall_s: float = MISSION_STALL_S, poll_s: float = 0.5) -> None:
    """Wait for ``worker`` (the mission thread) to end, kicking ``watchdog`` only while it is live.

    A stalled mission thread stops the kicks, the watchdog stops pinging, and systemd restarts the
    service (``WatchdogSec``).
    """
    while worker.is_alive():
        if watchdog is not None and liveness.ticking(stall_s):
            watchdog.kick()
        worker.join(timeout=poll_s)
