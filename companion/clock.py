"""Injected monotonic clocks: the real one for flights, a manual one for unit tests."""

from __future__ import annotations

import threading
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds on a monotonic time line."""
        ...

    @property
    def rate(self) -> float:
        """This clock's seconds per wall-clock second (1 for the wall clock; measured for the autopilot's)."""
        ...

    def sleep_until(self, deadline_s: float, stop: threading.Event | None = None,
                    max_wall_s: float | None = None) -> bool:
        """Sleep until ``deadline_s``; return False early if ``stop`` got set. With ``max_wall_s``, return True
        after at most that much wall-clock time even before the deadline (the caller re-reads ``now()``)."""
        ...


class MonotonicClock:
    """``time.monotonic`` with absolute-deadline sleeping (no drift accumulates across periods)."""

    rate = 1.0

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, deadline_s: float, stop: threading.Event | None = None,
                    max_wall_s: float | None = None) -> bool:
        if max_wall_s is not None:
            deadline_s = min(deadline_s, time.monotonic() + max_wall_s)
        while True:
            remaining = deadline_s - time.monotonic()
            if remaining <= 0:
                return True
            if stop is not None:
                if stop.wait(remaining):
                    return False
            else:
                time.sleep(remaining)


class ManualClock:
    """A clock that only moves when told (or when something sleeps on it): deterministic unit tests."""

    def __init__(self, start_s: float = 0.0):
        self._t = start_s
        self._lock = threading.Lock()

    def now(self) -> float:
        with self._lock:
            return self._t

    def advance(self, dt_s: float) -> None:
        with self._lock:
            self._t += dt_s

    rate = 1.0

    def sleep_until(self, deadline_s: float, stop: threading.Event | None = None,
                    max_wall_s: float | None = None) -> bool:
        """Jumps to the deadline (``max_wall_s``: no wall time passes on this clock)."""
        if stop is not None and stop.is_set():
            return False
        with self._lock:
            self._t = max(self._t, deadline_s)
        return True
