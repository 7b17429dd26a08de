"""A clock that follows the autopilot's time (``time_boot_ms`` of its messages), for simulated-time flights.

``companion --clock autopilot`` (SITL tests, campaigns) runs every rate, deadline and failsafe timer of the
companion on the flight controller's boot clock, so a SITL at ``--speedup 10`` flies ten times faster with
the same setpoint rate *in simulated time*. The wall clock (:class:`companion.clock.MonotonicClock`) stays
the default and the only choice on a real flight controller.

How it follows the autopilot. Every message that carries ``time_boot_ms`` (ATTITUDE, LOCAL_POSITION_NED,
SYSTEM_TIME, ...; 30-50 per second from PX4 and from our SITL) and every TIMESYNC reply (``tc1``, ns) is an
observation ``(autopilot time, wall time of arrival)``. Between observations the clock runs on at the
measured rate (autopilot seconds per wall second: the median slope over pairs of observations
``rate_pair_s`` apart within the last ``rate_window_s`` of wall time, so bursts and a single odd stamp do
not move it),
so ``now()`` is smooth at 20 Hz setpoint ticks although messages come in bursts.

What it does when the autopilot's time misbehaves (documented in docs/simulated-time.md):

- *It is monotonic, always.* ``now()`` never goes back and never leaps: whatever the autopilot reports.
- *Jumps.* An observation more than ``jump_tolerance_s`` behind the running value (an autopilot reboot,
  ``time_boot_ms`` back near 0) or more than ``jump_tolerance_s`` ahead of it (a new time base) is a jump:
  the clock re-anchors the autopilot's new time line onto its own, continuing from where it was, counts it
  (``jumps``) and measures the rate afresh.
- *Following.* Within the tolerance the clock is the autopilot's time: each observation re-anchors it (a
  clock that was behind steps up to it, one that was ahead stands still until the autopilot passes it),
  and while observations flow it never runs more than ``max_lead_s`` (0.3 s) beyond the last one, so an
  autopilot slowed by a loaded machine is not overtaken and a timeout never fires early. It does not slew:
  a trajectory timed on this clock then flies at its planned speed in the autopilot's time.
- *Stalls and link loss.* Without observations the clock extrapolates at the last rate for ``hold_s``
  (wall) and then goes on at that rate as a *free-running* clock (``free_running`` True): it never stops, so
  the companion's own link-loss and telemetry-timeout failsafes still fire, in autopilot time as measured
  before the loss. A simulator that pauses is, to the companion, a link that went silent; it fails safe.
  When observations come back the clock re-anchors (a jump, if the gap does not match) and follows again.
- *Before the first observation* it runs at wall rate from 0.

Thread-safe: ``observe`` is called by the link's reader thread, ``now`` and ``sleep_until`` by every other.
``sleep_until`` waits on the wall clock in slices of at most ``slice_wall_s``, re-reading ``now()`` after
each slice and after every observation, so a deadline is met within one observation period of simulated time.
"""

from __future__ import annotations

import bisect
import statistics
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

AUTOPILOT_COMPONENT = 1  # MAV_COMP_ID_AUTOPILOT1


@dataclass(frozen=True)
class AutopilotClockConfig:
    rate_window_s: float = 2.0  # wall seconds of observations the rate is measured over
    rate_pair_s: float = 0.25  # the rate is the median slope over pairs of observations this far apart
    jump_tolerance_s: float = 1.0  # an observation this far from the running value re-anchors the clock
    hold_s: float = 0.5  # wall seconds without observations before the clock is free-running
    max_lead_s: float = 0.3  # while observations flow, the clock runs at most this far beyond the last one
    sample_wall_s: float = 0.02  # observations closer (wall) to the last one kept are not kept for the rate
    slice_wall_s: float = 0.02  # sleep_until re-reads the clock at least this often (wall)
    min_rate: float = 0.05  # a measured rate is kept within [min_rate, max_rate]
    max_rate: float = 200.0

    def __post_init__(self) -> None:
        for name in ("rate_window_s", "rate_pair_s", "jump_tolerance_s", "hold_s", "slice_wall_s", "min_rate",
                     "max_lead_s", "sample_wall_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"clock.{name}: must be > 0 (got {getattr(self, name)})")
        if not self.max_rate > self.min_rate:
            raise ValueError(f"clock.max_rate: must be > min_rate (got {self.max_rate})")


class AutopilotClock:
    """:class:`companion.clock.Clock` on the autopilot's time line (see the module docstring)."""

    def __init__(self, config: AutopilotClockConfig | None = None,
                 wall: Callable[[], float] = time.monotonic):
        self.config = config or AutopilotClockConfig()
        self._wall = wall
        self._cond = threading.Condition()
        start = wall()
        # the running value is anchor_s + rate * (wall - anchor_wall_s)
        self._anchor_s = 0.0
        self._anchor_wall_s = start
        self._rate = 1.0  # measured
        self._offset_s = 0.0  # own time = autopilot time + offset (changes only at a jump)
        self._samples: deque[tuple[float, float]] = deque()  # (wall, autopilot) since the last jump
        self._last_wall_s: float | None = None
        self._cap_s = 0.0  # the last observation (own time line) + max_lead_s
        self._floor_s = 0.0  # the latest value read: the clock never reads less
        self.jumps = 0
        self.observations = 0

    # -- reading ---------------------------------------------------------------------------------------

    def now(self) -> float:
        with self._cond:
            return self._value(self._wall())

    @property
    def rate(self) -> float:
        """Autopilot seconds per wall second, as measured (1.0 before there is anything to measure)."""
        with self._cond:
            return self._rate

    @property
    def free_running(self) -> bool:
        """True when no observation came for ``hold_s`` of wall time (stall or link loss), or none ever."""
        with self._cond:
            return self._last_wall_s is None or self._wall() - self._last_wall_s > self.config.hold_s

    def _running(self, wall_s: float) -> float:
        return self._anchor_s + self._rate * max(wall_s - self._anchor_wall_s, 0.0)

    def _value(self, wall_s: float) -> float:
        """The clock at ``wall_s``: the running value, held within ``max_lead_s`` of the last observation
        while they flow (an autopilot slowed by a loaded machine is never overtaken by more than that),
        free-running at the measured rate from where it was held once ``hold_s`` passed without one, and
        never less than any value already read."""
        if self._last_wall_s is None:
            value = self._running(wall_s)
        else:
            hold_end_wall_s = self._last_wall_s + self.config.hold_s
            value = min(self._running(min(wall_s, hold_end_wall_s)), self._cap_s)
            if wall_s > hold_end_wall_s:
                value += self._rate * (wall_s - hold_end_wall_s)
        self._floor_s = max(self._floor_s, value)
        return self._floor_s

    # -- feeding ---------------------------------------------------------------------------------------

    def observe(self, autopilot_s: float, wall_s: float | None = None) -> None:
        """One observation of the autopilot's time (seconds since its boot) arriving at ``wall_s``."""
        wall_s = self._wall() if wall_s is None else wall_s
        cfg = self.config
        with self._cond:
            current = self._value(wall_s)
            target = autopilot_s + self._offset_s
            gap_wall = None if self._last_wall_s is None else wall_s - self._last_wall_s
            if self.observations == 0:
                self._offset_s = current - autopilot_s  # the first observation continues from the start
                target = current
            elif abs(target - current) > cfg.jump_tolerance_s:
                self.jumps += 1
                self._offset_s = current - autopilot_s
                target = current
                self._samples.clear()
            if gap_wall is not None and gap_wall > cfg.hold_s:
                self._samples.clear()  # never measure a rate across a silence
            self.observations += 1
            self._last_wall_s = wall_s
            self._cap_s = target + cfg.max_lead_s
            # the rate from observations at least sample_wall_s apart: a 10x autopilot's hundreds per
            # second would make the median cost a core and say nothing more
            if not self._samples or wall_s - self._samples[-1][0] >= cfg.sample_wall_s - 1e-6:
                self._samples.append((wall_s, target))
                while len(self._samples) > 2 and wall_s - self._samples[0][0] > cfg.rate_window_s:
                    self._samples.popleft()
                measured = _median_rate(self._samples, cfg.rate_pair_s)
                first_wall, first_s = self._samples[0]
                if measured is None and wall_s - first_wall >= 0.05:  # too few yet for pairs: end to end
                    measured = (target - first_s) / (wall_s - first_wall)
                if measured is not None:
                    self._rate = min(max(measured, cfg.min_rate), cfg.max_rate)
            # follow the autopilot: run on from this observation at the measured rate. A clock that was
            # behind steps up to it (by less than the jump tolerance; at 10x, a few hundredths of a second);
            # one that was ahead is held by the floor of _value until the autopilot passes it. Slewing
            # instead (running faster or slower than the autopilot to close a difference) would make a
            # trajectory timed on this clock fly faster or slower than planned in the autopilot's time: a
            # 100 % catch-up flew a 0.5 m/s night profile at 0.63 m/s.
            self._anchor_s, self._anchor_wall_s = target, wall_s
            self._cond.notify_all()

    def observe_message(self, msg: object, wall_s: float | None = None) -> None:
        """Take the autopilot time of a pymavlink message if it has one (``time_boot_ms``, TIMESYNC tc1)."""
        boot_ms = getattr(msg, "time_boot_ms", None)
        if isinstance(boot_ms, int) and boot_ms > 0:
            self.observe(boot_ms / 1000.0, wall_s)
            return
        if getattr(msg, "get_type", lambda: "")() == "TIMESYNC":
            tc1 = getattr(msg, "tc1", 0)
            if isinstance(tc1, int) and tc1 > 0:
                self.observe(tc1 / 1e9, wall_s)

    def on_link_message(self, msg: Any, _now_s: float) -> None:
        """A link listener: observe the flight controller's own messages (component 1, MAV_COMP_ID_AUTOPILOT1),
        never a sensor's or a ground station's."""
        if msg.get_srcComponent() == AUTOPILOT_COMPONENT:
            self.observe_message(msg)

    # -- waiting ---------------------------------------------------------------------------------------

    def sleep_until(self, deadline_s: float, stop: threading.Event | None = None,
                    max_wall_s: float | None = None) -> bool:
        slice_s = self.config.slice_wall_s
        give_up_wall_s = None if max_wall_s is None else self._wall() + max_wall_s
        while True:
            if stop is not None and stop.is_set():
                return False
            with self._cond:
                wall_s = self._wall()
                now = self._value(wall_s)
                if now >= deadline_s:
                    return True
                if give_up_wall_s is not None and wall_s >= give_up_wall_s:
                    return True  # held (see max_lead_s): the caller decides what to do meanwhile
                wait_wall = min((deadline_s - now) / max(self._rate, self.config.min_rate), slice_s)
                if give_up_wall_s is not None:
                    wait_wall = min(wait_wall, give_up_wall_s - wall_s)
                self._cond.wait(wait_wall)


def _median_rate(samples: deque[tuple[float, float]], pair_s: float) -> float | None:
    """Median of (autopilot time step / wall step) over pairs at least ``pair_s`` of wall time apart."""
    walls = [w for w, _ in samples]
    slopes = []
    for i, (w0, s0) in enumerate(samples):
        j = bisect.bisect_left(walls, w0 + pair_s, lo=i + 1)
        if j >= len(walls):
            break
        w1, s1 = samples[j]
        slopes.append((s1 - s0) / (w1 - w0))
    return statistics.median(slopes) if slopes else None
