"""The steady-rate setpoint streamer (thin shell over the link) and its absolute-deadline schedule.

:class:`Streamer` is a thread that sends one setpoint of its source (companion.setpoints) per period and
never stops while the vehicle is in the companion's control mode unless told to hand control back.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from companion.clock import Clock
from companion.flight_summary import SetpointSummary
from companion.interfaces import Link
from companion.setpoints import RoomSetpoint, Source, to_mavlink
from mission.frames import FrameAlignment, wrap_pi

log = logging.getLogger(__name__)


class DeadlineSchedule:
    """Absolute-deadline ticks ``t0 + k * period``; a late tick skips to the next future deadline.

    Sleeping "period after the last send" drifts and stretches under load; this does not.
    """

    def __init__(self, t0_s: float, period_s: float):
        self.t0_s = t0_s
        self.period_s = period_s
        self.k = 0
        self.missed = 0

    def next_deadline(self, now_s: float) -> float:
        self.k += 1
        deadline = self.t0_s + self.k * self.period_s
        if now_s > deadline + self.period_s:  # more than one whole period late: skip, do not burst
            skip = int((now_s - deadline) // self.period_s) + 1  # to the first deadline after now
            self.k += skip
            self.missed += skip
            deadline = self.t0_s + self.k * self.period_s
        return deadline


@dataclass(frozen=True)
class StreamStats:
    sent: int
    missed_ticks: int
    last_sent_s: float | None
    intervals_s: tuple[float, ...]  # the most recent send intervals
    stalls: int = 0  # sends later than the stall threshold (the trajectory waited, see Streamer)
    stalled_s: float = 0.0  # clock time the trajectory waited for the stream, in all
    keepalives: int = 0  # the last setpoint sent again while the clock stood still


LOOK_AT_MAX_SPEED_M_S = 0.15  # set_look_at turns the nose right at the point while the setpoint is this slow
LOOK_AT_MIN_DISTANCE_M = 0.3  # ... and the point is at least this far from it
KEEPALIVE_MAX_RATE = 20.0  # keep-alives at most every keepalive_periods / 20 periods of wall time


class Streamer:
    """Sends the current source's setpoint at ``rate_hz`` on the link from its own thread.

    A send later than ``stall_periods`` periods after the previous one is a stall of the stream: a source
    that can (``pause(from_s, to_s)``, the trajectory sources) is told, so its reference resumes where the
    stream left off (counted in ``stalls`` and ``stalled_s``).

    Keep-alive. On the autopilot's clock the stream's own time can stand still while the flight controller's
    runs on: after the companion was stopped (a loaded computer), the clock is ahead of the messages still
    queued in the socket and waits for them (``AutopilotClock.max_lead_s``). The flight controller must hear
    from us all the same (PX4 declares offboard loss after ``COM_OF_LOSS_T``): when ``keepalive_periods``
    periods of wall time (at the clock's measured rate, taken within 1 and ``KEEPALIVE_MAX_RATE``) pass
    without the next deadline coming, the last setpoint is sent again unchanged (counted in ``keepalives``).
    On the wall clock this never happens.
    """

    def __init__(self, link: Link, clock: Clock, alignment_getter: Callable[[], FrameAlignment], type_mask: int,
                 rate_hz: float = 20.0,
                 keep_intervals: int = 20000, realtime_priority: int = 0, stall_periods: float = 2.5,
                 keepalive_periods: float = 2.0):
        self._link = link
        self._clock = clock
        self._alignment = alignment_getter
        self._mask = type_mask
        self.period_s = 1.0 / rate_hz
        self.stall_s = stall_periods * self.period_s
        self.stalls = 0
        self.stalled_s = 0.0
        self.keepalive_periods = keepalive_periods
        self.keepalives = 0
        self._last_msg: Any = None
        self._look_at_xy_m: tuple[float, float] | None = None
        self._look_off_travel_max_rad = 0.0
        self._source: Source | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._sent = 0
        self._last_sent_s: float | None = None
        self._intervals: list[float] = []
        self._keep = keep_intervals
        self._schedule: DeadlineSchedule | None = None
        self.realtime_priority = realtime_priority
        self.last_setpoint: RoomSetpoint | None = None
        self.started_s: float | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def set_source(self, source: Source) -> None:
        with self._lock:
            self._source = source

    @property
    def source(self) -> Source | None:
        with self._lock:
            return self._source

    def start(self, source: Source) -> None:
        self.set_source(source)
        if self.running:
            return
        self._stop.clear()
        self.set_look_at(None)
        with self._lock:  # a new stream: the time since the last one's final send is no interval of it
            self._last_sent_s = None
            self._last_msg = None
        self.started_s = self._clock.now()
        self._thread = threading.Thread(target=self._run, name="setpoint-streamer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop streaming: only when handing control back (hold/land mode, yield) or after disarm."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._thread = None

    def set_look_at(self, xy_m: tuple[float, float] | None, off_travel_max_rad: float = 0.0) -> None:
        """Turn the nose to ``xy_m`` (room frame); None: the source's own yaw. Sensing sets it while holding
        for, backing away from or crawling toward a person, to keep them in view. While the setpoint moves
        faster than ``LOOK_AT_MAX_SPEED_M_S`` the nose turns from the direction of travel toward the point by
        at most ``off_travel_max_rad`` (0: not at all), so that a forward sensor still sees the way ahead."""
        with self._lock:
            self._look_at_xy_m = xy_m
            self._look_off_travel_max_rad = off_travel_max_rad

    def _aimed(self, sp: RoomSetpoint) -> RoomSetpoint:
        with self._lock:
            look, off_max = self._look_at_xy_m, self._look_off_travel_max_rad
        if look is None:
            return sp
        dx, dy = look[0] - sp.position_m[0], look[1] - sp.position_m[1]
        if math.hypot(dx, dy) < LOOK_AT_MIN_DISTANCE_M:
            return sp
        bearing = math.atan2(dy, dx)
        vx, vy = sp.velocity_m_s[0], sp.velocity_m_s[1]
        if math.hypot(vx, vy) <= LOOK_AT_MAX_SPEED_M_S:
            return replace(sp, yaw_rad=bearing)
        if off_max <= 0.0:
            return sp
        travel = math.atan2(vy, vx)
        off = wrap_pi(bearing - travel)
        return replace(sp, yaw_rad=travel + max(-off_max, min(off_max, off)))

    @property
    def last_sent_s(self) -> float | None:
        """When the last setpoint went out (the stream's clock): what a status needs, without the copy of
        every interval that :meth:`stats` makes under the lock the stream thread takes at every send."""
        with self._lock:
            return self._last_sent_s

    def reset_stats(self) -> None:
        """Start the counts and intervals of :meth:`stats` afresh: the executor does at each flight's start,
        so a daemon's summary of its tenth flight is that flight's stream, not all ten."""
        with self._lock:
            self._sent = 0
            self._intervals = []
            if self._schedule is not None:
                self._schedule.missed = 0
            self.stalls = 0
            self.stalled_s = 0.0
            self.keepalives = 0

    def stats(self) -> StreamStats:
        with self._lock:
            return StreamStats(self._sent, self._schedule.missed if self._schedule else 0, self._last_sent_s,
                               tuple(self._intervals[-self._keep:]), self.stalls, self.stalled_s,
                               self.keepalives)

    def summary(self) -> SetpointSummary:
        """This flight's stream in ``summary.json``: |interval - period| percentiles and the stalls."""
        stats = self.stats()
        errors_ms = np.abs(np.asarray(stats.intervals_s) - self.period_s) * 1e3
        p50, p99 = (float(np.percentile(errors_ms, q)) for q in (50, 99)) if len(errors_ms) else (None, None)
        return SetpointSummary(rate_hz=1.0 / self.period_s, sent=stats.sent, interval_error_p50_ms=p50,
                               interval_error_p99_ms=p99, stalls=stats.stalls, stalled_s=round(stats.stalled_s, 3),
                               keepalives=stats.keepalives)

    def streamed_for_s(self) -> float:
        return 0.0 if self.started_s is None or not self.running else self._clock.now() - self.started_s

    def _realtime(self) -> None:
        """Best effort: SCHED_FIFO for this thread (needs CAP_SYS_NICE, e.g. systemd
        ``CPUSchedulingPolicy=fifo`` or ``AmbientCapabilities=CAP_SYS_NICE``); else a lower nice value."""
        import os

        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.realtime_priority))
            return
        except (AttributeError, PermissionError, OSError) as exc:
            log.info("setpoint streamer: no SCHED_FIFO (%s); running at normal priority", exc)

    def _run(self) -> None:
        if self.realtime_priority > 0:
            self._realtime()
        clock = self._clock
        schedule = DeadlineSchedule(clock.now(), self.period_s)
        self._schedule = schedule
        deadline = schedule.t0_s
        while not self._stop.is_set():
            now = clock.now()
            source = self.source
            if source is not None:
                last = self._last_sent_s
                pause = getattr(source, "pause", None)
                if last is not None and now - last > self.stall_s and pause is not None:
                    pause(last + self.period_s, now)  # the reference waits for the stream
                    self.stalls += 1
                    self.stalled_s += now - last - self.period_s
                sp = self._aimed(source.sample(now))
                target = self._link.target_system or 1
                msg = to_mavlink(sp, self._alignment(), self._mask, int(now * 1000), target, 1)
                self._link.send(msg)  # a failed send is recorded by the link; the stream keeps going
                self._last_msg = msg
                with self._lock:
                    if self._last_sent_s is not None:
                        self._intervals.append(now - self._last_sent_s)
                        if len(self._intervals) > 2 * self._keep:
                            del self._intervals[: self._keep]
                    self._last_sent_s = now
                    self._sent += 1
                    self.last_setpoint = sp
            deadline = schedule.next_deadline(clock.now())
            if not self._sleep_until(deadline):
                break

    def _sleep_until(self, deadline_s: float) -> bool:
        """Sleep to the next deadline, sending keep-alives while the clock stands still (see the class text);
        False when stopped."""
        clock = self._clock
        while True:
            # the clock's rate, within [1, KEEPALIVE_MAX_RATE]: its measurement means least while it stands still
            rate = min(max(clock.rate, 1.0), KEEPALIVE_MAX_RATE)
            keepalive_wall_s = self.keepalive_periods * self.period_s / rate
            if not clock.sleep_until(deadline_s, self._stop, max_wall_s=keepalive_wall_s):
                return False
            if clock.now() >= deadline_s:
                return True
            if self._last_msg is not None and self.source is not None:
                self._link.send(self._last_msg)
                self.keepalives += 1
