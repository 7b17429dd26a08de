"""The flight recorder: what one mission did, accumulated tick by tick, into a :class:`FlightSummary`.

Pure bookkeeping (no sockets, no clock: times come in as arguments). The energy figures come from a small
replaceable :class:`EnergySource`: the daemon uses :class:`companion.energy_meter.EnergyMeter` (the vehicle
model's energy of the whole flight, and the autopilot's own battery count). Anything with
``update(snapshot)``, ``energy_j`` and ``battery_energy_used_j`` (and a ``name``) can take its place. The
planner's estimate for the two legs is kept apart, as ``planned_energy_j``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from companion.dialects.base import ParamReport
from companion.flight_summary import FailsafeParam, FlightSummary, LinkSummary, MissionResult, SetpointSummary
from companion.telemetry import Snapshot

Vec3 = tuple[float, float, float]


class EnergySource(Protocol):
    """Where the summary's energy figures come from (a ``name`` attribute, if any, is recorded too)."""

    def update(self, snapshot: Snapshot) -> None: ...

    @property
    def energy_j(self) -> float | None: ...

    @property
    def battery_energy_used_j(self) -> float | None: ...


@dataclass(frozen=True)
class Ending:
    """How the mission ended, and the figures only the shell knows (link, stream, frame)."""

    result: MissionResult
    exit_code: int
    reason: str
    final_state: str
    duration_s: float
    battery_pct_end: float | None
    frame_origin_m: Vec3 | None
    frame_yaw_deg: float | None
    setpoints: SetpointSummary
    link: LinkSummary


class FlightRecorder:
    """Flown length along the legs, worst tracking error and clearance, replans, failsafes, the track."""

    def __init__(self, energy: EnergySource, track_points: int = 2000):
        self.energy = energy
        self.track: deque[Vec3] = deque(maxlen=track_points)
        self.reset()

    def reset(self) -> None:
        self.flown_m = 0.0
        self.max_err_m = 0.0
        self.min_clear_m = math.inf
        self.replans = 0
        self.replan_times_s: list[float] = []
        self.failsafes: list[str] = []
        self.planned_length_m: float | None = None
        self.planned_energy_j: float | None = None
        self.arrived = False
        self.landed_position_m: Vec3 | None = None
        self.param_reports: list[ParamReport] = []
        self.track.clear()

    def plan(self, lengths_m: Sequence[float], energies_j: Sequence[float]) -> None:
        """The two legs as planned before arming."""
        self.planned_length_m = sum(float(x) for x in lengths_m)
        self.planned_energy_j = sum(float(e) for e in energies_j)

    def sample(self, snap: Snapshot, *, in_flight: bool, on_leg: bool, measure: bool,
               setpoint_m: Vec3 | None, clearance_m: float | None) -> None:
        """One telemetry sample. ``on_leg``: count flown length; ``measure``: tracking error and clearance."""
        self.energy.update(snap)
        p = snap.position_m
        if p is None:
            return
        if in_flight:
            if self.track and on_leg:
                self.flown_m += float(np.linalg.norm(np.subtract(p, self.track[-1])))
            self.track.append(p)
        if measure:
            if setpoint_m is not None:
                self.max_err_m = max(self.max_err_m, float(np.linalg.norm(np.subtract(p, setpoint_m))))
            if clearance_m is not None:
                self.min_clear_m = min(self.min_clear_m, clearance_m)

    def replanned(self, took_s: float) -> None:
        self.replan_times_s.append(took_s)

    def summary(self, end: Ending, *, map_name: str, map_path: str, place: str | None,
                dialect: str) -> FlightSummary:
        return FlightSummary(
            result=end.result, exit_reason=end.reason, exit_code=end.exit_code, map=map_name, map_path=map_path,
            place=place, dialect=dialect, frame_origin_m=end.frame_origin_m, frame_yaw_deg=end.frame_yaw_deg,
            planned_length_m=self.planned_length_m, planned_energy_j=self.planned_energy_j,
            flown_length_m=round(self.flown_m, 3),
            max_tracking_error_m=round(self.max_err_m, 3),
            min_clearance_m=None if not math.isfinite(self.min_clear_m) else round(self.min_clear_m, 3),
            duration_s=round(end.duration_s, 2), energy_j=self.energy.energy_j,
            energy_source=getattr(self.energy, "name", type(self.energy).__name__),
            battery_energy_used_j=self.energy.battery_energy_used_j, battery_pct_end=end.battery_pct_end,
            arrived=self.arrived, landed_position_m=self.landed_position_m, replans=self.replans,
            replan_times_s=tuple(round(t, 3) for t in self.replan_times_s), failsafes=tuple(self.failsafes),
            failsafe_params=tuple(FailsafeParam(r.name, r.value, r.ok, r.note) for r in self.param_reports),
            setpoints=end.setpoints, link=end.link, final_state=end.final_state)
