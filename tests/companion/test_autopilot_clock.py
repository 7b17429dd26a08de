"""The autopilot clock: follows time_boot_ms at any speed-up, stays monotonic through jumps, keeps running
through stalls and link loss (so the companion's timeouts still fire), and times sleeps in autopilot time."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import pytest

from companion.autopilot_clock import AutopilotClock, AutopilotClockConfig
from companion.clock import MonotonicClock


class FakeWall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def feed(clock: AutopilotClock, wall: FakeWall, sim_s: float, *, speedup: float, seconds: float,
         period_s: float = 0.02) -> float:
    """Observations every ``period_s`` of wall time of an autopilot at ``speedup``; returns its last time."""
    for _ in range(int(round(seconds / period_s))):
        wall.t += period_s
        sim_s += speedup * period_s
        clock.observe(sim_s)
    return sim_s


def test_it_follows_an_autopilot_running_ten_times_faster_than_the_wall() -> None:
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    sim = feed(clock, wall, 50.0, speedup=10.0, seconds=3.0)
    offset = clock.now() - sim
    assert clock.rate == pytest.approx(10.0, rel=0.02)
    before = clock.now()
    sim = feed(clock, wall, sim, speedup=10.0, seconds=2.0)
    assert clock.now() - before == pytest.approx(20.0, rel=0.01)  # 2 wall seconds are 20 of its seconds
    assert clock.now() - sim == pytest.approx(offset, abs=0.05)
    wall.t += 0.01  # between two observations it runs on at the measured rate
    assert clock.now() - sim == pytest.approx(offset + 0.1, abs=0.05)
    assert clock.jumps == 0 and not clock.free_running


def test_it_never_goes_back_when_the_autopilot_reboots() -> None:
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    feed(clock, wall, 300.0, speedup=1.0, seconds=2.0)
    before = clock.now()
    readings = []
    sim = 0.5  # time_boot_ms starts again near 0
    for _ in range(100):
        wall.t += 0.02
        sim += 0.02
        clock.observe(sim)
        readings.append(clock.now())
    assert clock.jumps == 1
    assert readings[0] >= before
    assert all(b >= a for a, b in zip(readings, readings[1:], strict=False))
    assert readings[-1] - before == pytest.approx(2.0, abs=0.1)  # it goes on at the autopilot's pace


def test_a_leap_forward_is_not_a_leap_of_the_clock() -> None:
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    sim = feed(clock, wall, 10.0, speedup=1.0, seconds=2.0)
    before = clock.now()
    wall.t += 0.02
    clock.observe(sim + 3600.0)  # a new time base an hour ahead
    assert clock.jumps == 1
    assert clock.now() - before < 0.1  # deadlines set before it are not all expired at once


def test_a_small_difference_is_followed_at_once_and_the_clock_stays_monotonic() -> None:
    """Within the jump tolerance the clock is the autopilot's time: 0.3 s ahead is followed at the next
    observation (a slew would fly a trajectory timed on it faster than planned in the autopilot's time),
    0.2 s behind is waited out, never gone back on."""
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    sim = feed(clock, wall, 10.0, speedup=1.0, seconds=2.0)
    offset = clock.now() - sim
    sim += 0.3  # the autopilot is 0.3 s ahead (within the jump tolerance)
    wall.t += 0.02
    sim += 0.02
    clock.observe(sim)
    assert clock.jumps == 0
    assert clock.now() - sim == pytest.approx(offset, abs=1e-6)  # followed: no difference left
    sim -= 0.2  # now 0.2 s behind (a late, stale stamp)
    before = clock.now()
    readings = []
    for _ in range(20):
        wall.t += 0.02
        sim += 0.02
        clock.observe(sim)
        readings.append(clock.now())
    assert clock.jumps == 0
    assert all(b >= a for a, b in zip([before, *readings], readings, strict=False))  # never back
    assert readings[8] == pytest.approx(readings[0], abs=1e-9)  # it stood still while the autopilot caught up
    assert clock.now() - sim == pytest.approx(offset, abs=1e-6)  # and follows it again


def test_through_a_stall_or_a_lost_link_it_keeps_running_at_the_last_rate() -> None:
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    sim = feed(clock, wall, 10.0, speedup=5.0, seconds=2.0)
    before = clock.now()
    cfg = AutopilotClockConfig()
    wall.t += 3.0  # nothing for 3 s of wall time
    assert clock.free_running
    # held within max_lead_s of the last observation for hold_s, then running at 5x: a 1 s telemetry
    # timeout would have fired
    silence_s = cfg.max_lead_s + 5.0 * (3.0 - cfg.hold_s)
    assert clock.now() - before == pytest.approx(silence_s, rel=0.02)
    assert silence_s > 10.0
    wall.t += 0.02
    clock.observe(sim + 0.1)  # the autopilot was paused: its time barely moved
    assert clock.jumps == 1 and not clock.free_running
    assert clock.now() >= before + silence_s  # still monotonic
    sim = feed(clock, wall, sim + 0.1, speedup=5.0, seconds=1.0)
    assert clock.rate == pytest.approx(5.0, rel=0.05)  # measured afresh, not across the silence


def test_an_autopilot_slowed_by_a_loaded_machine_is_never_overtaken_by_more_than_the_lead() -> None:
    """Measured at 10x, the autopilot drops to 2x (a SITL starved of CPU): the clock must not run on at 10x,
    or a 1.5 s heartbeat timeout fires after 0.15 s of wall time while the heartbeats, 0.5 s apart in wall
    time now, are all on time."""
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    sim = feed(clock, wall, 20.0, speedup=10.0, seconds=3.0)
    offset = clock.now() - sim
    ahead = []
    for _ in range(100):  # 2 s of wall time at 2x, observed every 20 ms
        for _ in range(4):  # read between observations, as the 20 Hz streamer and timers do
            wall.t += 0.005
            ahead.append(clock.now() - offset - sim)
        sim += 2.0 * 0.02
        clock.observe(sim)
    assert max(ahead) <= AutopilotClockConfig().max_lead_s + 1e-3  # (the offset is measured to a few us)
    assert clock.rate == pytest.approx(2.0, rel=0.05)  # and it has measured the new pace
    assert clock.jumps == 0


def test_a_flood_of_observations_is_thinned_for_the_rate() -> None:
    """A 10x autopilot sends hundreds of stamped messages per wall second: the rate is measured from one
    every ``sample_wall_s`` and comes out the same."""
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    feed(clock, wall, 5.0, speedup=10.0, seconds=3.0, period_s=0.001)
    assert clock.observations == 3000
    assert len(clock._samples) <= AutopilotClockConfig().rate_window_s / AutopilotClockConfig().sample_wall_s + 2
    assert clock.rate == pytest.approx(10.0, rel=0.02)


def test_it_reads_time_boot_ms_and_timesync_from_messages() -> None:
    wall = FakeWall()
    clock = AutopilotClock(wall=wall)
    for i in range(50):
        wall.t += 0.02
        msg = SimpleNamespace(time_boot_ms=1000 + 40 * i, get_type=lambda: "ATTITUDE")
        clock.observe_message(msg)
    assert clock.observations == 50 and clock.rate == pytest.approx(2.0, rel=0.02)
    wall.t += 0.02
    clock.observe_message(SimpleNamespace(tc1=int(3.04e9), ts1=1, get_type=lambda: "TIMESYNC"))
    assert clock.observations == 51
    clock.observe_message(SimpleNamespace(get_type=lambda: "HEARTBEAT"))  # nothing to read
    assert clock.observations == 51


@pytest.mark.parametrize("field, value", [("hold_s", 0.0), ("jump_tolerance_s", 0.0), ("rate_window_s", -1.0),
                                          ("max_lead_s", 0.0), ("sample_wall_s", -0.1)])
def test_bad_settings_are_refused_with_the_key(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"clock.{field}"):
        AutopilotClockConfig(**{field: value})


class Autopilot(threading.Thread):
    """An autopilot whose time runs ``speedup`` times faster than the wall, observed every 10 ms."""

    def __init__(self, clock: AutopilotClock, speedup: float):
        super().__init__(daemon=True)
        self.clock, self.speedup = clock, speedup
        self.start_wall = time.monotonic()
        self.stop = threading.Event()

    def sim_s(self) -> float:
        return self.speedup * (time.monotonic() - self.start_wall)

    def run(self) -> None:
        while not self.stop.wait(0.01):
            self.clock.observe(self.sim_s())


def test_a_timer_runs_in_autopilot_time_where_the_wall_clock_timer_does_not() -> None:
    clock = AutopilotClock()
    ap = Autopilot(clock, speedup=5.0)
    ap.start()
    try:
        deadline = time.monotonic() + 10.0
        while clock.observations < 50 and time.monotonic() < deadline:  # let it measure the rate
            time.sleep(0.01)
        assert clock.rate == pytest.approx(5.0, rel=0.2)
        # a 2 s failsafe timer on the autopilot clock expires after 2 s of the autopilot's time ...
        start_sim = ap.sim_s()
        assert clock.sleep_until(clock.now() + 2.0)
        on_autopilot = ap.sim_s() - start_sim
        # ... and on the wall clock after 2 s of the wall, 10 s of the autopilot's
        start_sim = ap.sim_s()
        wall = MonotonicClock()
        assert wall.sleep_until(wall.now() + 2.0)
        on_wall = ap.sim_s() - start_sim
    finally:
        ap.stop.set()
        ap.join()
    assert 1.9 <= on_autopilot <= 3.0
    assert on_wall >= 9.5


def test_a_sleep_ends_early_when_told_to_stop() -> None:
    clock = AutopilotClock()
    stop = threading.Event()
    stop.set()
    assert clock.sleep_until(clock.now() + 100.0, stop) is False
    assert clock.sleep_until(clock.now() - 1.0) is True


def test_a_sleep_with_a_wall_limit_returns_while_the_clock_stands_still() -> None:
    """Observations that keep the same stamp (a backlog, a stuck autopilot) hold the clock within max_lead_s
    of it; a sleep toward a later deadline still hands control back after ``max_wall_s`` of wall time."""
    clock = AutopilotClock()
    stop = threading.Event()

    def stuck_autopilot() -> None:
        while not stop.is_set():
            clock.observe(42.0)
            time.sleep(0.01)

    feeder = threading.Thread(target=stuck_autopilot)
    feeder.start()
    try:
        while clock.observations < 5:
            time.sleep(0.01)
        held = clock.now() + clock.config.max_lead_s
        t0 = time.monotonic()
        assert clock.sleep_until(held + 1.0, max_wall_s=0.2) is True
        waited = time.monotonic() - t0
        assert clock.now() <= held + 1e-9  # the deadline never came: the clock stood still
    finally:
        stop.set()
        feeder.join()
    assert 0.2 <= waited < 1.0
