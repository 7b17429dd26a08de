"""The one command path: validation, token bucket per source, failsafe refusal, a log record per command."""

from __future__ import annotations

from typing import Any

import pytest

from companion.clock import ManualClock
from companion.command_gate import (
    HOUSEHOLD_COMMANDS,
    MAX_PLACE_CHARS,
    GatedHandler,
    TokenBucket,
    Verdict,
    failsafe_active,
)
from companion.commands import Abort, Goto, Hold, Land, MapUpdate, MissionCommand, Reply
from companion.control import dispatch
from companion.flightlog import EventLog
from companion.status import FailsafeStatus, MissionStatus


class Inner:
    """A stand-in executor: records what reached it and answers with a fixed status."""

    def __init__(self, clock: ManualClock) -> None:
        self.events = EventLog(clock)
        self.submitted: list[MissionCommand] = []
        self.now = MissionStatus(state="idle")

    def status(self) -> MissionStatus:
        return self.now

    def plan_view(self) -> dict[str, Any]:
        return {"ok": True, "map_path": "m.yaml", "planned_path": [], "track": []}

    def submit(self, cmd: MissionCommand) -> Reply:
        self.submitted.append(cmd)
        if cmd == Goto("garage"):
            return Reply.refused("unknown place 'garage'")
        return Reply.accepted()


@pytest.fixture
def parts():  # type: ignore[no-untyped-def]
    clock = ManualClock()
    inner = Inner(clock)
    records: list[dict[str, Any]] = []
    inner.events.subscribe(records.append)
    return clock, inner, records


def test_token_bucket_burst_then_refill_per_source() -> None:
    clock = ManualClock()
    bucket = TokenBucket(clock, rate_per_s=0.5, burst=3)
    assert [bucket.allow("web") for _ in range(4)] == [True, True, True, False]
    assert bucket.allow("mqtt")  # another source has its own bucket
    assert bucket.retry_after_s("web") == pytest.approx(2.0)
    clock.advance(1.9)
    assert not bucket.allow("web")
    clock.advance(0.2)
    assert bucket.allow("web") and not bucket.allow("web")
    clock.advance(100.0)  # a long quiet spell refills at most to the burst
    assert [bucket.allow("web") for _ in range(4)] == [True, True, True, False]


def test_token_bucket_rejects_nonsense_settings() -> None:
    with pytest.raises(ValueError, match="rate_per_s"):
        TokenBucket(ManualClock(), rate_per_s=0.0)
    with pytest.raises(ValueError, match="burst"):
        TokenBucket(ManualClock(), burst=0)


def test_commands_pass_through_and_are_logged_with_their_source(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, records = parts
    gate = GatedHandler(inner, "web", TokenBucket(clock), inner.events)
    assert gate.submit(Goto("armchair")) == Reply.accepted()
    assert gate.submit(Goto("garage")) == Reply.refused("unknown place 'garage'")
    assert inner.submitted == [Goto("armchair"), Goto("garage")]
    assert [(r["kind"], r["message"], r["source"], r["cmd"], r["ok"]) for r in records] == [
        ("command", "web: goto armchair: accepted", "web", "goto", True),
        ("command", "web: goto garage: refused: unknown place 'garage'", "web", "goto", False),
    ]
    assert gate.status() is inner.now and gate.plan_view()["map_path"] == "m.yaml" and gate.events is inner.events


def test_a_flood_is_cut_off_by_the_bucket_and_never_reaches_the_executor(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, records = parts
    gate = GatedHandler(inner, "web", TokenBucket(clock, rate_per_s=1.0, burst=5), inner.events)
    replies = [gate.submit(Hold()) for _ in range(50)]
    assert sum(r.ok for r in replies) == 5 and len(inner.submitted) == 5
    assert "too many commands from web; try again in 1.0 s" in replies[-1].error
    assert gate.decide(Hold())[1] is Verdict.RATE_LIMITED
    assert len(records) == 51 and sum(not r["ok"] for r in records) == 46
    other = gate.with_source("control")  # same limiter, its own bucket
    assert other.submit(Land()).ok and records[-1]["source"] == "control"


def test_goto_refused_while_a_failsafe_is_active_but_land_and_abort_go_through(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, records = parts
    inner.now = MissionStatus(state="holding", failsafe=FailsafeStatus(reason="battery_low", action="land",
                                                                       detail="battery 9% below the reserve"))
    gate = GatedHandler(inner, "web", TokenBucket(clock), inner.events)
    reply, verdict = gate.decide(Goto("armchair"))
    assert not reply.ok and "failsafe is active (battery 9% below the reserve)" in reply.error
    assert verdict is Verdict.FAILSAFE and records[-1]["verdict"] == "failsafe"
    assert gate.submit(Land()).ok and gate.submit(Abort()).ok and gate.submit(Hold()).ok
    assert inner.submitted == [Land(), Abort(), Hold()]
    # a failsafe left on the board of a mission that ended does not block the next goto
    inner.now = MissionStatus(state="idle", failsafe=FailsafeStatus(reason="battery_low", action="land"))
    assert gate.submit(Goto("armchair")).ok


def test_failsafe_active_needs_a_reason_and_a_mission_in_progress() -> None:
    fs = FailsafeStatus(reason="tracking_error", action="replan")
    assert failsafe_active(MissionStatus(state="outbound", failsafe=fs))
    assert not failsafe_active(MissionStatus(state="outbound"))
    assert not failsafe_active(MissionStatus(state="aborted", failsafe=fs))


def test_commands_outside_the_sources_set_and_oversized_places_are_refused(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, records = parts
    gate = GatedHandler(inner, "web", TokenBucket(clock), inner.events, allowed=HOUSEHOLD_COMMANDS)
    reply, verdict = gate.decide(MapUpdate(({"shape": "box"},)))
    assert reply == Reply.refused("map_update: not accepted from web") and verdict is Verdict.NOT_ALLOWED
    long_place = "a" * (MAX_PLACE_CHARS + 1)
    assert gate.submit(Goto(long_place)) == Reply.refused(
        f"goto: a place is at most {MAX_PLACE_CHARS} characters (got {MAX_PLACE_CHARS + 1})")
    assert inner.submitted == []
    assert len(records[-1]["message"]) < 2 * MAX_PLACE_CHARS + 40  # the log line does not carry the whole input


def test_the_control_protocol_dispatches_through_the_gate(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, records = parts
    gate = GatedHandler(inner, "control", TokenBucket(clock, burst=1), inner.events)
    assert dispatch(gate, b'{"cmd": "goto", "place": "armchair"}') == ({"ok": True}, False)
    reply, _ = dispatch(gate, b'{"cmd": "land"}')
    assert reply["ok"] is False and "too many commands from control" in reply["error"]
    assert dispatch(gate, b'{"cmd": "status"}')[0]["status"]["state"] == "idle"  # queries are not limited
    assert inner.submitted == [Goto("armchair")]


def test_a_gate_needs_a_source(parts) -> None:  # type: ignore[no-untyped-def]
    clock, inner, _ = parts
    with pytest.raises(ValueError, match="source"):
        GatedHandler(inner, "", TokenBucket(clock), inner.events)


def test_an_accepted_goto_is_marked_logged_only_once_the_gates_record_is_written(parts) -> None:  # type: ignore[no-untyped-def]
    """The daemon opens a flight's log when the executor hands it the goto, which can be before the gate
    has written its record: the goto carries an event the gate sets after writing, and the daemon waits for
    it, so the record always lands in the idle log (a 10x SITL made this race show in the browser test)."""
    clock, inner, records = parts
    seen: list[tuple[bool, int]] = []  # (logged already?, records written) when the executor took it
    submit = inner.submit

    def take(cmd: MissionCommand) -> Reply:
        assert isinstance(cmd, Goto) and cmd.logged is not None
        seen.append((cmd.logged.is_set(), len(records)))
        return submit(cmd)

    inner.submit = take  # type: ignore[method-assign]
    gate = GatedHandler(inner, "web 10.0.0.2", TokenBucket(clock), inner.events)
    assert gate.submit(Goto("armchair")).ok
    assert seen == [(False, 0)]  # handed over before the record ...
    (goto,) = inner.submitted
    assert isinstance(goto, Goto) and goto.logged is not None and goto.logged.is_set()  # ... marked after it
    assert [r["message"] for r in records] == ["web 10.0.0.2: goto armchair: accepted"]
    assert goto == Goto("armchair") and goto.source == "web 10.0.0.2"
