"""The mission's states (an Enum) and the board that holds the current one for the status publisher.

The mission thread writes the board (:meth:`StateBoard.set`); the control thread reads it for
``{"cmd": "status"}``. Every change is one ``state`` event in the flight log and one ``STATUS=`` line
for systemd (the notifier is injected: :func:`companion.sdnotify.status` in the daemon).
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace

from companion.flightlog import EventLog
from companion.status import FailsafeStatus


class MissionState(enum.StrEnum):
    """Where the mission is; the value is what the control socket and the flight log carry."""

    IDLE = "idle"
    CONNECTING = "connecting"
    PREFLIGHT = "preflight"
    WAITING_ARMABLE = "waiting_armable"
    ARMING = "arming"
    TAKEOFF = "takeoff"
    OUTBOUND = "outbound"
    HOVER = "hover"
    RETURN = "return"
    LANDING = "landing"
    HOLDING = "holding"
    COMPLETED = "completed"
    ABORTED = "aborted"
    FAILED = "failed"


# States in which no mission is in progress: operator hold/land/abort are refused.
AT_REST = frozenset({MissionState.IDLE, MissionState.COMPLETED, MissionState.ABORTED, MissionState.FAILED})


class Leg(enum.StrEnum):
    NONE = ""
    OUTBOUND = "outbound"
    RETURN = "return"


@dataclass(frozen=True)
class Board:
    """What the status publisher shows about the mission (one frozen value, replaced on every change)."""

    state: MissionState = MissionState.IDLE
    message: str = ""
    target: str | None = None
    leg: Leg = Leg.NONE
    progress: float = 0.0  # 0..1 along the current leg
    failsafe: FailsafeStatus = FailsafeStatus()


class StateBoard:
    """Thread-safe holder of the current :class:`Board`."""

    def __init__(self, events: EventLog, notify: Callable[[str], object] | None = None):
        self._events = events
        self._notify = notify
        self._lock = threading.Lock()
        self._board = Board()

    @property
    def now(self) -> Board:
        with self._lock:
            return self._board

    def set(self, state: MissionState, message: str) -> None:
        """Enter ``state``; emits a ``state`` event when the state or message changed."""
        with self._lock:
            changed = state != self._board.state or message != self._board.message
            self._board = replace(self._board, state=state, message=message)
        if changed:
            self._events.emit("state", message, state=state.value)
        if self._notify is not None:
            self._notify(f"{state.value}: {message}")

    def update(self, *, target: str | None = None, leg: Leg | None = None, progress: float | None = None,
               failsafe: FailsafeStatus | None = None) -> None:
        """Change the other fields (those given) without an event."""
        with self._lock:
            b = self._board
            self._board = replace(
                b, target=b.target if target is None else target, leg=b.leg if leg is None else leg,
                progress=b.progress if progress is None else progress,
                failsafe=b.failsafe if failsafe is None else failsafe)

    def reset(self, target: str | None = None) -> None:
        """A new mission (or idle again): leg, progress and failsafe cleared, state unchanged."""
        with self._lock:
            self._board = replace(self._board, target=target, leg=Leg.NONE, progress=0.0,
                                  failsafe=FailsafeStatus())

    def idle(self) -> None:
        with self._lock:
            self._board = replace(self._board, state=MissionState.IDLE)
