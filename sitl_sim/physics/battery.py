"""LiPo battery: open-circuit voltage vs state of charge, internal-resistance sag, coulomb counting.

The pack feeds a constant power ``P`` (the motors' power through the ESCs plus the avionics). Terminal voltage and
current then satisfy ``V = OCV(soc) - sag - R I`` and ``I = P / V``, i.e.
``V = (E + sqrt(E^2 - 4 R P)) / 2`` with ``E = OCV - sag`` (the pack's maximum power ``E^2 / 4R`` caps P).
"""

from __future__ import annotations

import bisect
import math

from sitl_sim.types import BatteryState

from .params import BatteryParams


def open_circuit_voltage_v(params: BatteryParams, remaining: float) -> float:
    """Pack open-circuit voltage at state of charge ``remaining`` (0..1), linear between breakpoints."""
    soc = params.soc_breakpoints
    ocv = params.cell_ocv_v
    x = min(max(remaining, soc[0]), soc[-1])
    i = min(max(bisect.bisect_right(soc, x) - 1, 0), len(soc) - 2)
    t = (x - soc[i]) / (soc[i + 1] - soc[i])
    return params.cells * (ocv[i] + t * (ocv[i + 1] - ocv[i]))


def terminal_voltage_v(open_circuit_v: float, power_w: float, resistance_ohm: float) -> tuple[float, float]:
    """Terminal voltage and current (V, A) of a source ``open_circuit_v`` behind ``resistance_ohm``
    delivering ``power_w`` (clamped to the source's maximum power)."""
    e = max(open_circuit_v, 0.0)
    p = max(power_w, 0.0)
    disc = e * e - 4.0 * resistance_ohm * p
    if disc < 0.0:
        disc = 0.0
    v = 0.5 * (e + math.sqrt(disc))
    return v, (p / v if v > 1e-9 else 0.0)


class Battery:
    """Mutable battery state advanced by :meth:`step` (simulated time only)."""

    def __init__(self, params: BatteryParams):
        self.params = params
        self.capacity_c = params.capacity_mah * 3.6  # coulombs
        self.consumed_c = (1.0 - params.initial_remaining) * self.capacity_c
        self.energy_used_j = 0.0
        self.current_a = 0.0
        self.sag_v = 0.0
        self.voltage_v = open_circuit_voltage_v(params, params.initial_remaining)
        self._ocv_cache_key = -1.0
        self._ocv_cache_v = self.voltage_v

    @property
    def remaining(self) -> float:
        return min(max(1.0 - self.consumed_c / self.capacity_c, 0.0), 1.0)

    def open_circuit_v(self) -> float:
        # the OCV changes slowly: recompute only when the state of charge moved by 1e-4
        r = self.remaining
        if abs(r - self._ocv_cache_key) > 1e-4:
            self._ocv_cache_key = r
            self._ocv_cache_v = open_circuit_voltage_v(self.params, r)
        return self._ocv_cache_v

    def step(self, load_power_w: float, dt_s: float) -> float:
        """Draw ``load_power_w`` (W, the whole load) for ``dt_s``; return the terminal voltage."""
        v, i = terminal_voltage_v(self.open_circuit_v() - self.sag_v, load_power_w,
                                  self.params.internal_resistance_ohm)
        self.voltage_v = v
        self.current_a = i
        self.consumed_c += i * dt_s
        self.energy_used_j += v * i * dt_s
        return v

    def snapshot(self) -> BatteryState:
        return BatteryState(voltage_v=self.voltage_v, current_a=self.current_a, remaining=self.remaining,
                            consumed_mah=self.consumed_c / 3.6, energy_used_j=self.energy_used_j)
