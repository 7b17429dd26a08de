"""Energy of a flight, two ways (pure): the vehicle model on the flown telemetry, and the pack's own count.

:class:`EnergyMeter` is fed telemetry snapshots (:class:`companion.telemetry.Snapshot`, room frame ENU)
in time order. ``energy_j`` integrates the vehicle model's pack power (:mod:`mission.vehicle`) over the
flight: in the air the thrust ``m (a + g e_z) + K_ft v`` from the velocity and its finite difference,
armed on the ground the idle power, disarmed the avionics. ``battery_energy_used_j`` is what the flight
controller counted over the same span: BATTERY_STATUS ``energy_consumed`` when it reports it, otherwise
the integral of voltage x current. The two agreeing (docs/vehicle-model.md) says the model is right.

No clock of its own: time is the snapshots' ``time_s``.
"""

from __future__ import annotations

import math

import numpy as np

from mission.energy import thrust_n
from mission.vehicle import Vehicle

from .telemetry import Snapshot


class EnergyMeter:
    """Accumulates the model's and the battery's energy (J) from telemetry snapshots.

    ``name`` ("model") is what the flight summary records as ``energy_source``.

    ``sample_s`` is the shortest interval between two samples the model integrates (the acceleration is
    the velocity difference over it; shorter snapshot gaps are merged). A gap longer than ``max_gap_s``
    (telemetry lost) is bridged at the power of its start.
    """

    name = "model"

    def __init__(self, vehicle: Vehicle, sample_s: float = 0.1, max_gap_s: float = 2.0):
        if not sample_s > 0.0 or not max_gap_s > sample_s:
            raise ValueError(f"need 0 < sample_s < max_gap_s, got {sample_s}, {max_gap_s}")
        self.vehicle = vehicle
        self.sample_s = sample_s
        self.max_gap_s = max_gap_s
        self._energy_j = 0.0
        self._last: Snapshot | None = None  # last sample integrated
        self._last_power_w: float | None = None
        self._start_time_s: float | None = None
        self._first_reported_j: float | None = None
        self._last_reported_j: float | None = None
        self._vi_j = 0.0
        self._vi_last: tuple[float, float] | None = None  # (time_s, power_w)
        self._vi_samples = 0

    # -- results --------------------------------------------------------------------------------------
    @property
    def energy_j(self) -> float:
        """Pack energy (J) from the vehicle model since the first snapshot."""
        return self._energy_j

    @property
    def battery_energy_used_j(self) -> float | None:
        """Energy (J) the flight controller counted since the first snapshot, None if it reports nothing."""
        if self._first_reported_j is not None and self._last_reported_j is not None:
            return self._last_reported_j - self._first_reported_j
        if self._vi_samples >= 2:
            return self._vi_j
        return None

    @property
    def duration_s(self) -> float:
        if self._start_time_s is None or self._last is None:
            return 0.0
        return self._last.time_s - self._start_time_s

    # -- input ----------------------------------------------------------------------------------------
    def power_w(self, s: Snapshot, acceleration_m_s2: tuple[float, float, float]) -> float:
        """Model pack power (W) in the state of ``s`` with the given room-frame acceleration."""
        v = self.vehicle
        if not s.armed:
            return v.avionics_power_w
        if not s.in_air or s.velocity_m_s is None:
            return v.idle_power_w
        thrust = thrust_n(v, np.array(s.velocity_m_s), np.array(acceleration_m_s2))
        return float(v.pack_power_w(thrust))

    def update(self, s: Snapshot) -> None:
        """Add one snapshot (``time_s`` not before the previous one's)."""
        self._update_battery(s)
        last = self._last
        if last is None:
            self._start_time_s = s.time_s
            self._last = s
            return
        dt = s.time_s - last.time_s
        if dt < self.sample_s:
            return
        acc = (0.0, 0.0, 0.0)
        if last.velocity_m_s is not None and s.velocity_m_s is not None and dt <= self.max_gap_s:
            acc = tuple((b - a) / dt for a, b in zip(last.velocity_m_s, s.velocity_m_s, strict=True))  # type: ignore[assignment]
        power = self.power_w(s, acc)
        before = self._last_power_w if self._last_power_w is not None else power
        if dt > self.max_gap_s:
            self._energy_j += before * dt
        else:
            self._energy_j += 0.5 * (before + power) * dt
        self._last_power_w = power
        self._last = s

    def _update_battery(self, s: Snapshot) -> None:
        if s.battery_energy_used_j is not None:
            if self._first_reported_j is None:
                self._first_reported_j = s.battery_energy_used_j
            self._last_reported_j = s.battery_energy_used_j
        if s.battery_v is None or s.battery_current_a is None:
            return
        p = s.battery_v * s.battery_current_a
        if not math.isfinite(p):
            return
        if self._vi_last is not None:
            t0, p0 = self._vi_last
            dt = s.time_s - t0
            if dt <= 0.0:
                return
            self._vi_j += 0.5 * (p0 + p) * dt if dt <= self.max_gap_s else p0 * dt
        self._vi_last = (s.time_s, p)
        self._vi_samples += 1
