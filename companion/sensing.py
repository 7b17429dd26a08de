"""The executor's side of sensing: messages into the perception core, one decision per tick, the record.

:class:`SensingRuntime` lives as long as the executor. The link's reader thread (and the optional extra
sensor input, ``sensing.connect``) call :meth:`SensingRuntime.on_message`; the mission thread calls
:meth:`SensingRuntime.react` once per monitoring tick. One lock serialises both (the perception core is not
thread-safe). A new :class:`~companion.perception.Perception` is made for every flight, once the room frame
is aligned (:meth:`start_flight`). Decisions that change are events (``kind: sensing``) whose message is
``d.reason.value: d.detail``; every tick is one :class:`SenseSample` for the flight log and the report.

Sensor messages from the extra input are forwarded to the flight controller (:meth:`on_input_message`) so
its own avoidance has them; messages from the flight controller's link are never sent back to it.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import SensingSettings
from companion.flight_summary import SensingSummary
from companion.flightlog import EventLog
from companion.perception import Decision, Perception, Reaction, SenseReason, Track, as_map_update
from mission.frames import FrameAlignment
from mission.geometry import Cylinder
from mission.roommap import RoomMap
from mission.safety import SafetyProfile

Vec3 = tuple[float, float, float]
SENSOR_MESSAGES = frozenset({"OBSTACLE_DISTANCE", "DISTANCE_SENSOR"})
SAME_OBSTACLE_M = 0.3  # a replan cylinder this close to one already added is the same obstacle
COUNTED = (Reaction.HOLD, Reaction.SLOW, Reaction.CREEP, Reaction.RETREAT, Reaction.REPLAN)
# a reaction onset that is timed: going from GO (or nothing) to braking or backing away for something seen
BRAKING = frozenset({Reaction.SLOW, Reaction.HOLD, Reaction.RETREAT})
SEEN = frozenset({SenseReason.PERSON_AHEAD, SenseReason.PERSON_APPROACHING, SenseReason.OBSTACLE_AHEAD})


@dataclass(frozen=True)
class SenseSample:
    """One tick: what the vehicle decided and how close the nearest person / unmapped return was (m)."""

    time_s: float
    position_m: Vec3
    action: str
    reason: str
    speed_limit_m_s: float
    nearest_person_m: float | None
    nearest_unmapped_m: float | None
    tracks: int


@dataclass
class SenseRecord:
    """A flight's sensing figures: per-tick samples, counts of entered reactions, closest distances (m)."""

    samples: list[SenseSample] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=lambda: {r.value: 0 for r in COUNTED})
    min_person_m: float = math.inf
    min_unmapped_m: float = math.inf
    forwarded: int = 0
    scans: int = 0
    # wall seconds from the arrival of the scan a braking onset was decided on to the decision
    reaction_latencies_s: list[float] = field(default_factory=list)

    def summary(self) -> SensingSummary:
        c = self.counts
        lat_ms = np.asarray(self.reaction_latencies_s, dtype=float) * 1e3
        return SensingSummary(
            min_person_m=round(self.min_person_m, 3) if math.isfinite(self.min_person_m) else None,
            min_unmapped_m=round(self.min_unmapped_m, 3) if math.isfinite(self.min_unmapped_m) else None,
            holds=c["hold"], slows=c["slow"], creeps=c["creep"], retreats=c["retreat"], replans=c["replan"],
            scans=self.scans, forwarded=self.forwarded, reactions_timed=len(lat_ms),
            reaction_latency_ms_p50=round(float(np.median(lat_ms)), 2) if len(lat_ms) else None,
            reaction_latency_ms_max=round(float(np.max(lat_ms)), 2) if len(lat_ms) else None)

    def csv(self) -> str:
        """The per-tick flight log ``sensing.csv`` (distances in m, empty when nothing was seen)."""
        rows = ["time_s,x_m,y_m,z_m,action,reason,speed_limit_m_s,nearest_person_m,nearest_unmapped_m,tracks"]
        for s in self.samples:
            rows.append(",".join([f"{s.time_s:.3f}", *(f"{c:.3f}" for c in s.position_m), s.action, s.reason,
                                  _num(s.speed_limit_m_s), _num(s.nearest_person_m), _num(s.nearest_unmapped_m),
                                  str(s.tracks)]))
        return "\n".join(rows) + "\n"

    def add(self, s: SenseSample) -> None:
        self.samples.append(s)
        if s.nearest_person_m is not None:
            self.min_person_m = min(self.min_person_m, s.nearest_person_m)
        if s.nearest_unmapped_m is not None:
            self.min_unmapped_m = min(self.min_unmapped_m, s.nearest_unmapped_m)


class SensingRuntime:
    """Perception for the executor (see the module text)."""

    def __init__(self, settings: SensingSettings, profile: SafetyProfile, events: EventLog,
                 room_map: Callable[[], RoomMap], wall: Callable[[], float] = time.perf_counter):
        self.settings = settings
        self.profile = profile
        self.events = events
        self._room_map = room_map
        self._lock = threading.Lock()
        self.perception: Perception | None = None
        self.record = SenseRecord()
        self.last: Decision | None = None
        self._forward: Callable[[Any], object] | None = None
        self._added: list[tuple[float, float]] = []
        # the reaction latency is a wall-clock fact (compute and the tick's wait), whatever clock the flight
        # runs on: the arrival of the latest scan, read on ``wall``
        self._wall = wall
        self._scan_wall_s: float | None = None
        self.scan_arrived = threading.Event()  # set by every usable scan: wakes the mission thread's tick

    # ---- input (link threads)

    def on_message(self, msg: Any, now_s: float) -> None:
        """Every message from the autopilot link (any component of the vehicle's system)."""
        with self._lock:
            if self.perception is not None and self.perception.on_message(msg, now_s) is not None:
                self.record.scans += 1
                self._scan_wall_s = self._wall()
                self.scan_arrived.set()

    def on_input_message(self, msg: Any, now_s: float) -> None:
        """Every message from the extra sensor input: used, and sensor messages forwarded to the FC."""
        if msg.get_type() not in SENSOR_MESSAGES:
            return
        self.on_message(msg, now_s)
        forward = self._forward
        if forward is not None and self.settings.forward:
            forward(msg)
            self.record.forwarded += 1

    def forward_to(self, send: Callable[[Any], object]) -> None:
        """Where sensor messages of the extra input go (the autopilot link's ``send``)."""
        self._forward = send

    # ---- per flight (mission thread)

    def start_flight(self, alignment: FrameAlignment) -> None:
        with self._lock:
            self.perception = Perception(self._room_map(), self.settings.perception, self.profile, alignment,
                                         scan_clock=self.settings.scan_clock)
            self.record = SenseRecord()
            self.last = None
            self._added = []

    def write_log(self, log_dir: str | Path | None) -> None:
        """This flight's ``sensing.csv`` in the flight's log folder (an error event if it cannot be written)."""
        if log_dir is None:
            return
        try:
            (Path(log_dir) / "sensing.csv").write_text(self.record.csv())
        except OSError as exc:
            self.events.emit("error", f"cannot write sensing.csv: {exc.strerror}")

    def reset_reaction(self) -> None:
        """Forget the hold/blocked history (the course changed: e.g. returning to the dock after a block)."""
        from companion.perception import ReactionState

        with self._lock:
            if self.perception is not None:
                self.perception.state = ReactionState()

    def has_scan(self) -> bool:
        with self._lock:
            return self.perception is not None and self.perception.last_scan_s is not None

    def react(self, now_s: float, position_m: Vec3, velocity_m_s: Vec3, path_ahead_m: np.ndarray | None,
              cruise_m_s: float, *, in_flight: bool, return_feasible: bool) -> Decision | None:
        """One decision (None before :meth:`start_flight`); a changed decision is logged as an event."""
        with self._lock:
            p = self.perception
            if p is None:
                return None
            d = p.react(now_s, position_m, velocity_m_s, path_ahead_m, cruise_m_s, in_flight=in_flight,
                        return_feasible=return_feasible)
            unmapped = p.nearest_unexplained_m(position_m)
            n_tracks = len(p.tracks)
            scan_wall_s = self._scan_wall_s
        prev = self.last
        self.last = d
        latency_s = None
        if (d.action in BRAKING and d.reason in SEEN and (prev is None or prev.action is Reaction.GO)
                and scan_wall_s is not None):
            latency_s = self._wall() - scan_wall_s  # the scan this onset was decided on, to the decision
            self.record.reaction_latencies_s.append(latency_s)
        self.record.add(SenseSample(now_s, position_m, d.action.value, d.reason.value,
                                    d.speed_m_s, d.nearest_person_m,
                                    unmapped if math.isfinite(unmapped) else None, n_tracks))
        if prev is None or prev.action is not d.action or prev.reason is not d.reason:
            if d.action.value in self.record.counts:
                self.record.counts[d.action.value] += 1
            extra = {} if latency_s is None else {"latency_ms": round(latency_s * 1e3, 2)}
            self.events.emit("sensing", f"{d.reason.value}: {d.detail}", action=d.action.value,
                             reason=d.reason.value, speed_m_s=_finite(d.speed_m_s),
                             nearest_person_m=d.nearest_person_m, position_m=list(position_m), **extra)
        return d

    def tracks(self) -> tuple[Track, ...]:
        with self._lock:
            return () if self.perception is None else self.perception.tracks

    def returns_m(self) -> np.ndarray:
        """The last scan's returns (K, 2), room frame (for the top view)."""
        with self._lock:
            last = None if self.perception is None else self.perception.last
        if last is None:
            return np.zeros((0, 2))
        return np.vstack([last.explained_m[:, :2], last.unexplained_m[:, :2]])

    def new_obstacles(self, obstacles: tuple[Cylinder, ...]) -> list[dict[str, object]]:
        """The map_update list for the cylinders not added yet in this flight."""
        fresh = [o for o in obstacles
                 if all(math.dist(o.center_xy_m, c) > SAME_OBSTACLE_M for c in self._added)]
        self._added.extend(o.center_xy_m for o in fresh)
        return as_map_update(tuple(fresh))


def _num(x: float | None) -> str:
    return "" if x is None or not math.isfinite(x) else f"{x:.3f}"


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None
