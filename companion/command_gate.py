"""One command path: every front end (the control socket, the web page, the MQTT bridge) wraps the executor
in a :class:`GatedHandler`, so they cannot disagree about what is allowed.

The gate implements the same :class:`companion.control.Handler` protocol as the executor. Queries (status,
plan view, the event stream) pass straight through; a mission command (already a typed value, parsed by
:func:`companion.commands.parse_request` at the edge) is, in this order:

1. checked against the commands this source may send (the household page sends no ``map_update``) and
   against size limits (a place name of at most :data:`MAX_PLACE_CHARS` characters);
2. rate-limited: a token bucket per source (:class:`TokenBucket`, injected clock);
3. refused if it is unsafe while a failsafe is active (``goto`` while the mission is holding, replanning or
   landing for a failsafe: :data:`UNSAFE_DURING_FAILSAFE`);
4. handed to the inner handler, whose own checks (unknown place, nothing to hold while idle) still apply.

Every command, accepted or refused, is one ``command`` record in the event log (the flight log and the
event stream) with its ``source``: ``{"kind": "command", "message": "web: goto armchair: accepted",
"source": "web", "cmd": "goto", "ok": true}``.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Collection
from dataclasses import replace
from typing import Any, Protocol

from companion.clock import Clock
from companion.commands import CommandName, Goto, MissionCommand, Reply, command_name
from companion.control import EventSource, Handler
from companion.mission_state import AT_REST, MissionState
from companion.status import MissionStatus

MAX_PLACE_CHARS = 64  # a place name or "X,Y,Z"; longer is not a place
UNSAFE_DURING_FAILSAFE = frozenset({CommandName.GOTO})
# the control socket (the operator's, mode 0660): missions, map updates, teaching and the frame check
MISSION_COMMANDS = frozenset({CommandName.GOTO, CommandName.HOLD, CommandName.LAND, CommandName.ABORT,
                              CommandName.MAP_UPDATE, CommandName.TEACH, CommandName.FRAME_CHECK})
HOUSEHOLD_COMMANDS = frozenset({CommandName.GOTO, CommandName.HOLD, CommandName.LAND, CommandName.ABORT})

DEFAULT_RATE_PER_S = 1.0  # sustained commands per second and source
DEFAULT_BURST = 10  # commands a source may send at once after a quiet spell


class Verdict(enum.Enum):
    """Why a command got the reply it got (a web page maps it to an HTTP status, MQTT to its own words)."""

    ACCEPTED = "accepted"
    REFUSED = "refused"  # by the inner handler: unknown place, nothing to hold while idle, no heartbeat
    NOT_ALLOWED = "not_allowed"  # not a command this source may send, or oversized
    RATE_LIMITED = "rate_limited"
    FAILSAFE = "failsafe"  # unsafe while a failsafe is active


class CommandLog(Protocol):
    """Where the gate writes its records (:class:`companion.flightlog.EventLog`)."""

    def emit(self, kind: str, message: str, **extra: Any) -> dict[str, Any]: ...


class TokenBucket:
    """A token bucket per source: ``burst`` tokens, refilled at ``rate_per_s``; one command takes one.

    Thread-safe (the control socket serves each client on its own thread). Time comes from ``clock``.
    """

    def __init__(self, clock: Clock, rate_per_s: float = DEFAULT_RATE_PER_S, burst: int = DEFAULT_BURST):
        if rate_per_s <= 0 or burst < 1:
            raise ValueError(f"token bucket: rate_per_s must be > 0 and burst >= 1 (got {rate_per_s}, {burst})")
        self._clock = clock
        self.rate_per_s = rate_per_s
        self.burst = burst
        self._lock = threading.Lock()
        self._buckets: dict[str, tuple[float, float]] = {}  # source -> (tokens, time_s of that count)

    def allow(self, source: str) -> bool:
        """Take one token for ``source`` if there is one."""
        now_s = self._clock.now()
        with self._lock:
            tokens, then_s = self._buckets.get(source, (float(self.burst), now_s))
            tokens = min(float(self.burst), tokens + max(0.0, now_s - then_s) * self.rate_per_s)
            allowed = tokens >= 1.0
            self._buckets[source] = (tokens - 1.0 if allowed else tokens, now_s)
            return allowed

    def retry_after_s(self, source: str) -> float:
        """Seconds until ``source`` has a token again (0 when it has one now)."""
        now_s = self._clock.now()
        with self._lock:
            tokens, then_s = self._buckets.get(source, (float(self.burst), now_s))
        tokens = min(float(self.burst), tokens + max(0.0, now_s - then_s) * self.rate_per_s)
        return max(0.0, (1.0 - tokens) / self.rate_per_s)


def failsafe_active(status: MissionStatus) -> bool:
    """A mission is in progress and its failsafe board names a reason (holding, replanning, landing)."""
    try:
        at_rest = MissionState(status.state) in AT_REST
    except ValueError:
        at_rest = False
    return status.failsafe.reason is not None and not at_rest


class GatedHandler:
    """The :class:`~companion.control.Handler` every front end serves: validation, rate limit, failsafe
    check and a log record with the source, around the executor (``inner``)."""

    def __init__(self, inner: Handler, source: str, limiter: TokenBucket, log: CommandLog, *,
                 allowed: Collection[CommandName] = MISSION_COMMANDS):
        if not source:
            raise ValueError("a gated handler needs a source name")
        self.inner = inner
        self.source = source
        self.limiter = limiter
        self.log = log
        self.allowed = frozenset(allowed)

    @property
    def events(self) -> EventSource:
        return self.inner.events

    def status(self) -> MissionStatus:
        return self.inner.status()

    def plan_view(self) -> dict[str, Any]:
        return self.inner.plan_view()

    def with_source(self, source: str) -> GatedHandler:
        """The same gate (limiter, log, allowed commands) for another source, e.g. one web client."""
        return GatedHandler(self.inner, source, self.limiter, self.log, allowed=self.allowed)

    def submit(self, cmd: MissionCommand) -> Reply:
        return self.decide(cmd)[0]

    def decide(self, cmd: MissionCommand) -> tuple[Reply, Verdict]:
        """:meth:`submit` that also says which check decided (the same checks, the same log record)."""
        name = command_name(cmd)
        label = f"{name.value} {cmd.place[:MAX_PLACE_CHARS]}" if isinstance(cmd, Goto) else name.value
        checked = self._check(cmd, name)
        logged = threading.Event()
        if checked is None:
            # a goto carries its source (the daemon names the asker in the flight log it opens for it) and
            # the event this record sets once written (it opens that log only then)
            reply = self.inner.submit(replace(cmd, source=self.source, logged=logged) if isinstance(cmd, Goto) else cmd)
            verdict = Verdict.ACCEPTED if reply.ok else Verdict.REFUSED
        else:
            reply, verdict = checked
        outcome = "accepted" if reply.ok else f"refused: {reply.error}"
        try:
            self.log.emit("command", f"{self.source}: {label}: {outcome}", source=self.source, cmd=name.value,
                          ok=reply.ok, verdict=verdict.value)
        finally:
            logged.set()
        return reply, verdict

    def _check(self, cmd: MissionCommand, name: CommandName) -> tuple[Reply, Verdict] | None:
        """A refusal, or None when the command may go to the inner handler."""
        if name not in self.allowed:
            return Reply.refused(f"{name.value}: not accepted from {self.source}"), Verdict.NOT_ALLOWED
        if isinstance(cmd, Goto) and len(cmd.place) > MAX_PLACE_CHARS:
            return (Reply.refused(f"goto: a place is at most {MAX_PLACE_CHARS} characters (got {len(cmd.place)})"),
                    Verdict.NOT_ALLOWED)
        if not self.limiter.allow(self.source):
            wait_s = self.limiter.retry_after_s(self.source)
            return (Reply.refused(f"{name.value}: too many commands from {self.source}; try again in {wait_s:.1f} s"),
                    Verdict.RATE_LIMITED)
        if name in UNSAFE_DURING_FAILSAFE:
            status = self.inner.status()
            if failsafe_active(status):
                why = status.failsafe.detail or status.failsafe.reason
                return (Reply.refused(f"{name.value}: refused while a failsafe is active ({why})"),
                        Verdict.FAILSAFE)
        return None
