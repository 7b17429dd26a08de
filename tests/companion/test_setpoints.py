"""Setpoint generation (pure) and the absolute-deadline streamer on an injected clock."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from companion.clock import ManualClock
from companion.setpoints import (
    HoldSource,
    LineTrajectory,
    RoomSetpoint,
    TrajectorySource,
    to_mavlink,
)
from companion.streamer import DeadlineSchedule, Streamer
from mission.frames import FrameAlignment


def test_schedule_has_no_drift_and_skips_instead_of_bursting():
    s = DeadlineSchedule(100.0, 0.05)
    deadlines = [s.next_deadline(100.0 + 0.05 * k + 0.01) for k in range(1000)]
    assert deadlines[-1] == pytest.approx(100.0 + 0.05 * 1000)  # late wake-ups do not accumulate
    s = DeadlineSchedule(0.0, 0.05)
    assert s.next_deadline(0.0) == pytest.approx(0.05)
    d = s.next_deadline(0.33)  # stalled for ~6 periods: the next tick is in the future, not a burst
    assert d > 0.33 and d == pytest.approx(0.35)
    assert s.missed == 5


@pytest.mark.parametrize("length, v, a", [(4.0, 1.0, 1.0), (0.3, 1.0, 1.0), (1.0, 0.5, 0.6)])
def test_line_trajectory_respects_limits_and_ends_at_rest(length, v, a):  # type: ignore[no-untyped-def]
    traj = LineTrajectory((1.0, 1.0, 0.0), (1.0, 1.0 + length, 0.0), v, a)
    t = np.linspace(0, traj.duration_s, 400)
    samples = [traj.sample(x) for x in t]
    speeds = np.array([np.linalg.norm(s.velocity_m_s) for s in samples])
    assert speeds.max() <= v + 1e-9
    assert max(np.linalg.norm(s.acceleration_m_s2) for s in samples) <= a + 1e-9
    assert samples[0].position_m == pytest.approx([1, 1, 0])
    assert samples[-1].position_m == pytest.approx([1, 1 + length, 0])
    assert speeds[-1] == pytest.approx(0, abs=1e-9)
    pos = np.array([s.position_m[1] for s in samples])
    assert np.all(np.diff(pos) >= -1e-12)  # monotonic: never backs up


def test_trajectory_source_yaw_is_finite_and_follows_the_path():
    traj = LineTrajectory((0.0, 0.0, 1.0), (0.0, 3.0, 1.0), 1.0, 1.0)
    src = TrajectorySource(traj, 10.0, yaw_rad=float("nan"), yaw_mode="path")
    first = src.sample(10.0)
    assert math.isfinite(first.yaw_rad)
    mid = src.sample(11.5)
    assert mid.yaw_rad == pytest.approx(math.pi / 2)  # heading room north
    end = src.sample(100.0)
    assert end.velocity_m_s == (0.0, 0.0, 0.0) and end.position_m == pytest.approx((0, 3, 1))
    assert src.finished(100.0) and src.progress(100.0) == 1.0
    fixed = TrajectorySource(traj, 10.0, yaw_rad=0.3)
    assert fixed.sample(11.5).yaw_rad == pytest.approx(0.3)


def test_to_mavlink_local_ned_with_alignment():
    sp = RoomSetpoint((1.0, 2.0, 1.0), (0.5, 0.0, 0.1), (0.0, 0.2, 0.0), math.pi / 2)
    al = FrameAlignment((0.5, 0.5, -0.3), 0.0)
    m = to_mavlink(sp, al, 2048, 1234, 1, 1)
    assert (m.coordinate_frame, m.type_mask, m.target_system, m.target_component) == (1, 2048, 1, 1)
    assert (m.x, m.y, m.z) == pytest.approx((1.5, 0.5, -1.3))  # north = y - 0.5, east = x - 0.5, down
    assert (m.vx, m.vy, m.vz) == pytest.approx((0.0, 0.5, -0.1))
    assert (m.afx, m.afy, m.afz) == pytest.approx((0.2, 0.0, 0.0))
    assert m.yaw == pytest.approx(0.0)  # room north = NED yaw 0


class CountingLink:
    target_system = 1

    def __init__(self, clock: ManualClock, stop_after: int, streamer_holder: list):  # type: ignore[type-arg]
        self.clock = clock
        self.times: list[float] = []
        self.stop_after = stop_after
        self.holder = streamer_holder
        self.done = threading.Event()

    def send(self, msg) -> bool:  # type: ignore[no-untyped-def]
        self.times.append(self.clock.now())
        self.clock.advance(0.003)  # sending takes time: the schedule must absorb it
        if len(self.times) >= self.stop_after:
            self.holder[0]._stop.set()
            self.done.set()
        return True


@pytest.mark.parametrize("rate_hz", [20.0, 50.0])
def test_streamer_keeps_a_steady_period_on_an_injected_clock(rate_hz):  # type: ignore[no-untyped-def]
    clock = ManualClock(5.0)
    holder: list = []
    link = CountingLink(clock, 200, holder)
    streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, rate_hz)
    holder.append(streamer)
    streamer.start(HoldSource((1.0, 1.0, 0.0), 0.0))
    assert link.done.wait(10)
    streamer.stop()
    intervals = np.diff(link.times)
    assert intervals == pytest.approx(np.full(len(intervals), 1.0 / rate_hz))
    assert streamer.stats().sent == 200
    assert streamer.stats().keepalives == 0  # the clock always reached the next deadline
    assert streamer.last_setpoint is not None and streamer.last_setpoint.position_m == (1.0, 1.0, 0.0)


def test_a_second_flight_counts_only_its_own_stream():
    """A daemon streams for one flight, stands idle for a minute and streams for the next: the second
    flight's statistics hold its own sends and intervals, never the idle gap between the two streams."""
    clock = ManualClock(5.0)
    holder: list = []  # type: ignore[type-arg]
    link = CountingLink(clock, 40, holder)
    streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, 20.0)
    holder.append(streamer)
    streamer.start(HoldSource((1.0, 1.0, 0.0), 0.0))
    assert link.done.wait(10)
    streamer.stop()
    assert streamer.stats().sent == 40
    clock.advance(60.0)  # idle on the ground
    streamer.reset_stats()  # the executor, as the next flight begins
    link.stop_after, link.done = 40 + 25, threading.Event()
    streamer.start(HoldSource((2.0, 1.0, 0.0), 0.0))
    assert link.done.wait(10)
    streamer.stop()
    second = streamer.stats()
    assert second.sent == 25
    assert len(second.intervals_s) == 24  # between its own sends only
    assert max(second.intervals_s) == pytest.approx(0.05)
    assert second.stalls == 0 and second.missed_ticks == 0


def test_the_velocity_feed_forward_never_exceeds_the_trajectorys_speed_cap():
    """A slow zone's cap travels with the mission trajectory; the stream clamps to it even where the
    trajectory's own velocity is faster (here a 1 m/s line whose table says 0.3 m/s between x = 2 and 3 m)."""
    import dataclasses

    from mission.trajectory import time_path

    pts = np.linspace([0.0, 0.0, 1.0], [6.0, 0.0, 1.0], 601)
    traj = time_path(pts, 1.0, 1.0, 25.0)
    cap = np.where((traj.position_m[:, 0] >= 2.0) & (traj.position_m[:, 0] <= 3.0), 0.3, np.inf)
    capped = dataclasses.replace(traj, speed_cap_m_s=cap)
    source = TrajectorySource(capped, t0_s=10.0, yaw_rad=0.0)
    t_mid = 10.0 + float(np.interp(2.5, traj.position_m[:, 0], traj.time_s))  # at x = 2.5 m
    assert np.linalg.norm(traj.sample(t_mid - 10.0).velocity_m_s) == pytest.approx(1.0)
    assert np.linalg.norm(source.sample(t_mid).velocity_m_s) == pytest.approx(0.3)
    assert np.linalg.norm(source.reference(t_mid)[1]) == pytest.approx(0.3)
    times = 10.0 + np.linspace(0.0, traj.duration_s, 200)
    pos, vel = source.reference_many(times)
    speed = np.linalg.norm(vel, axis=1)
    inside = (pos[:, 0] >= 2.0) & (pos[:, 0] <= 3.0)
    assert inside.sum() > 10 and speed[inside].max() <= 0.3 + 1e-12
    assert speed[~inside].max() == pytest.approx(1.0, abs=0.02)  # only the zone is slowed
    plain = TrajectorySource(traj, t0_s=10.0, yaw_rad=0.0)
    assert np.linalg.norm(plain.sample(t_mid).velocity_m_s) == pytest.approx(1.0)


class StallingLink(CountingLink):
    """Records each setpoint's position; the send number ``stall_at`` blocks for ``stall_s`` (a loaded
    computer; in simulated time the SITL ran on meanwhile)."""

    def __init__(self, clock: ManualClock, stop_after: int, holder: list, stall_at: int, stall_s: float):  # type: ignore[type-arg]
        super().__init__(clock, stop_after, holder)
        self.stall_at, self.stall_s = stall_at, stall_s
        self.positions: list[tuple[float, float, float]] = []

    def send(self, msg) -> bool:  # type: ignore[no-untyped-def]
        self.positions.append((msg.x, msg.y, msg.z))
        if len(self.times) + 1 == self.stall_at:
            self.clock.advance(self.stall_s)
        return super().send(msg)


@pytest.mark.parametrize("governed", [False, True])
def test_after_a_stall_the_reference_goes_on_from_where_the_stream_left_off(governed: bool) -> None:
    """A 0.6 s silence of the stream at 0.5 m/s: without the pause the next setpoint would jump 0.3 m ahead of
    the one the flight controller held; with it the step is one period's worth, and the trajectory ends 0.6 s
    later."""
    from companion.governed import GovernedSource

    clock = ManualClock(5.0)
    holder: list = []
    link = StallingLink(clock, 120, holder, stall_at=40, stall_s=0.6)
    streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, 20.0)
    holder.append(streamer)
    line = LineTrajectory((0.0, 0.0, 1.0), (0.0, 20.0, 1.0), 0.5, 2.0)  # at 0.5 m/s after 0.25 s
    source = (GovernedSource(line, 5.0, 0.0) if governed else TrajectorySource(line, 5.0, 0.0))
    streamer.start(source)
    assert link.done.wait(10)
    streamer.stop()
    north = np.array([p[0] for p in link.positions])  # NED north = room y
    steps = np.diff(north)
    assert steps.max() <= 0.5 * 0.05 * 1.1, steps.max()  # never more than a period at 0.5 m/s
    assert np.diff(link.times).max() == pytest.approx(0.6 + 0.05, abs=0.004)  # the stall did happen
    stats = streamer.stats()
    assert stats.stalls == 1 and stats.stalled_s == pytest.approx(0.6, abs=0.004)
    # the trajectory waited: at the end it is 0.6 s of travel (0.3 m) behind the unpaused schedule
    unpaused = float(line.sample(link.times[-1] - 5.0).position_m[1])
    assert north[-1] == pytest.approx(unpaused - 0.3, abs=0.03)


def test_a_pause_takes_back_what_another_reader_advanced_into_the_silence() -> None:
    from companion.governed import GovernedSource

    line = LineTrajectory((0.0, 0.0, 1.0), (0.0, 20.0, 1.0), 0.5, 2.0)
    source = GovernedSource(line, 0.0, 0.0)
    before = source.reference(2.0)[0][1]
    source.reference(2.4)  # the mission thread read the reference during the stream's silence
    source.pause(2.0, 2.6)
    assert source.reference(2.6)[0][1] == pytest.approx(before, abs=1e-6)
    plain = TrajectorySource(line, 0.0, 0.0)
    plain.pause(-3.0, 0.5)  # only the part after the trajectory began counts
    assert plain.t0_s == pytest.approx(0.5)


class StandingClock:
    """A clock whose time stands still (the autopilot's, held while queued messages are read); its sleeps
    take real wall time, up to ``max_wall_s``."""

    rate = 1.0

    def now(self) -> float:
        return 7.0

    def sleep_until(self, deadline_s: float, stop: threading.Event | None = None,
                    max_wall_s: float | None = None) -> bool:
        if deadline_s <= 7.0:
            return True
        assert max_wall_s is not None, "a sleep on a clock that stands still must be bounded"
        return not (stop or threading.Event()).wait(max_wall_s)


class RecordingLink:
    target_system = 1

    def __init__(self) -> None:
        self.sent: list[tuple[float, int, float]] = []  # (wall time, time_boot_ms, north)

    def send(self, msg) -> bool:  # type: ignore[no-untyped-def]
        import time

        self.sent.append((time.monotonic(), msg.time_boot_ms, msg.x))
        return True


def test_while_the_clock_stands_still_the_last_setpoint_is_sent_again_unchanged() -> None:
    """The flight controller keeps hearing from us (PX4's COM_OF_LOSS_T) every two periods of wall time,
    the same setpoint with the same stamp: the trajectory does not move on while its time does not."""
    import time

    link = RecordingLink()
    streamer = Streamer(link, StandingClock(), lambda: FrameAlignment(), 2048, 20.0)  # type: ignore[arg-type]
    streamer.start(TrajectorySource(LineTrajectory((0.0, 0.0, 1.0), (0.0, 5.0, 1.0), 0.5, 2.0), 6.0, 0.0))
    deadline = time.monotonic() + 10.0
    while len(link.sent) < 6 and time.monotonic() < deadline:
        time.sleep(0.01)
    streamer.stop()
    assert len(link.sent) >= 6
    assert {(stamp, north) for _, stamp, north in link.sent} == {(link.sent[0][1], link.sent[0][2])}
    gaps = np.diff([w for w, _, _ in link.sent])
    assert np.median(gaps) == pytest.approx(0.1, abs=0.05)  # 2 periods of 50 ms at rate 1
    assert streamer.stats().keepalives >= 5
    assert streamer.stats().sent == 1  # a keep-alive is not a new setpoint


class GatedLink(CountingLink):
    """Its first send waits until ``gate`` is set: the test acts while the stream runs."""

    def __init__(self, clock: ManualClock, stop_after: int, holder: list):  # type: ignore[type-arg]
        super().__init__(clock, stop_after, holder)
        self.gate = threading.Event()

    def send(self, msg) -> bool:  # type: ignore[no-untyped-def]
        assert self.gate.wait(10)
        return super().send(msg)


def test_the_nose_turns_to_a_watched_point_only_while_the_setpoint_stands_still() -> None:
    clock = ManualClock(5.0)
    holder: list = []
    line = LineTrajectory((0.0, 0.0, 1.0), (20.0, 0.0, 1.0), 1.0, 100.0)  # at 1 m/s at once
    for source, yaw in ((HoldSource((1.0, 1.0, 1.0), 0.0), math.pi / 2),  # the point is due north
                        (TrajectorySource(line, clock.now() - 1.0, 0.0), 0.0)):  # moving: the source's yaw
        link = GatedLink(clock, 3, holder)
        streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, 20.0)
        holder[:] = [streamer]
        streamer.start(source)
        streamer.set_look_at((1.0, 3.0))
        link.gate.set()
        assert link.done.wait(10)
        streamer.stop()
        assert streamer.last_setpoint is not None
        assert streamer.last_setpoint.yaw_rad == pytest.approx(yaw)


def test_while_moving_the_nose_turns_toward_a_watched_point_only_as_far_as_keeps_the_way_ahead_in_view() -> None:
    """Slowing from 1 m/s to a crawl takes about a second; a person off the nose is to be watched from the
    start of it (bench/crossings.py: one 63 deg off the way ahead walked at the vehicle unseen meanwhile)."""
    clock = ManualClock(5.0)
    holder: list = []
    line = LineTrajectory((0.0, 0.0, 1.0), (20.0, 0.0, 1.0), 1.0, 100.0)  # east at 1 m/s
    def at(sp):  # the bearing from the setpoint to the point looked at
        return math.atan2(look[1] - sp.position_m[1], look[0] - sp.position_m[0])

    for look, off_max, yaw in (((1.0, 3.0), 0.58, lambda sp: 0.58),  # due north of it: turned 0.58 rad
                               ((1.0, -3.0), 0.58, lambda sp: -0.58),  # due south: the other way
                               ((6.0, 0.2), 0.58, at),  # within the limit: right at it
                               ((1.0, 3.0), 0.0, lambda sp: 0.0),  # no limit given: the source's own yaw
                               ((1.0, 3.0), math.pi, at)):  # a 360 deg sensor: right at it
        link = GatedLink(clock, 3, holder)
        streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, 20.0)
        holder[:] = [streamer]
        streamer.start(TrajectorySource(line, clock.now() - 1.0, 0.0))
        streamer.set_look_at(look, off_max)
        link.gate.set()
        assert link.done.wait(10)
        streamer.stop()
        sp = streamer.last_setpoint
        assert sp is not None and sp.velocity_m_s[0] == pytest.approx(1.0)
        assert sp.yaw_rad == pytest.approx(yaw(sp), abs=1e-6), (look, off_max)
