"""Preflight checks (pure): telemetry fresh, plans feasible, battery enough, failsafe parameters sane.

Each check is a :class:`Check` with a verdict and a one-line detail; the executor refuses to arm unless
all pass and logs every one of them (``kind: "preflight"``).

The battery budget comes from the vehicle model (config/vehicle.yaml, :mod:`mission.vehicle`):
:func:`mission_budget` adds the planned legs' energies, the hover at the place, the climb and the descent
and the time armed on the ground, and :func:`check_battery_budget` compares that with the energy the pack
holds between its present state of charge and the reserve.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from companion.dialects.base import ParamReport
from companion.telemetry import Snapshot
from mission.energy import vertical_energy_j
from mission.vehicle import Vehicle


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str


@dataclass(frozen=True)
class EnergyBudget:
    """Pack energy (J) of each phase of a planned mission."""

    legs_j: float  # the planned legs (mission.energy.flight_energy_j of each)
    hover_j: float  # hovering at the place
    takeoff_j: float  # climbing from the floor to the dock height
    landing_j: float  # descending from the dock height to the floor
    ground_j: float  # armed on the ground (motors idling) and the avionics meanwhile

    @property
    def total_j(self) -> float:
        return self.legs_j + self.hover_j + self.takeoff_j + self.landing_j + self.ground_j


def mission_budget(vehicle: Vehicle, leg_energies_j: Sequence[float], hover_s: float, height_m: float,
                   takeoff_speed_m_s: float, land_speed_m_s: float, ground_s: float = 0.0) -> EnergyBudget:
    """The energy of a mission from the vehicle model: legs, ``hover_s`` at the place, a climb to
    ``height_m`` at ``takeoff_speed_m_s`` and a descent at ``land_speed_m_s`` (m/s, > 0), and ``ground_s``
    armed on the ground."""
    return EnergyBudget(legs_j=float(sum(leg_energies_j)), hover_j=vehicle.hover_power_w * max(hover_s, 0.0),
                        takeoff_j=vertical_energy_j(vehicle, height_m, takeoff_speed_m_s),
                        landing_j=vertical_energy_j(vehicle, height_m, -land_speed_m_s),
                        ground_j=vehicle.idle_power_w * max(ground_s, 0.0))


def check_battery_budget(s: Snapshot, budget: EnergyBudget, vehicle: Vehicle) -> Check:
    """Enough energy between the reported state of charge and the vehicle's reserve for ``budget``?"""
    if s.battery_pct is None:
        return Check("battery", False, "battery level not reported by the flight controller")
    battery = vehicle.battery
    soc = min(max(s.battery_pct / 100.0, 0.0), 1.0)
    available_j = battery.energy_between_j(battery.reserve_pct / 100.0, soc)
    needed_j = budget.total_j
    ok = needed_j <= available_j
    return Check("battery", ok, f"{s.battery_pct:.0f} % now, mission needs {needed_j:.0f} J "
                 f"(legs {budget.legs_j:.0f}, hover {budget.hover_j:.0f}, takeoff {budget.takeoff_j:.0f}, "
                 f"landing {budget.landing_j:.0f}, ground {budget.ground_j:.0f}), {available_j:.0f} J above "
                 f"the {battery.reserve_pct:.0f} % reserve")


def check_telemetry(s: Snapshot, timeout_s: float) -> Check:
    stale = [name for name in ("HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE") if s.age_s(name) > timeout_s]
    if stale:
        return Check("telemetry", False, "not fresh: " + ", ".join(stale))
    return Check("telemetry", True, f"fresh (loss {s.loss_pct:.1f} %)")


def check_plans(plans: dict[str, Any]) -> Check:
    bad = [leg for leg, p in plans.items() if p is None or not p.feasible]
    if bad:
        return Check("plan", False, "no feasible plan for " + ", ".join(bad))
    return Check("plan", True, ", ".join(f"{leg} {p.length_m:.2f} m (clearance {p.min_clearance_m:.2f} m)"
                                          for leg, p in plans.items()))


def check_params(reports: Sequence[ParamReport]) -> Check:
    bad = [r for r in reports if not r.ok]
    text = "; ".join(f"{r.name}={r.value if r.value is not None else '?'} {r.note}".strip() for r in reports)
    return Check("failsafe_params", not bad, text or "none to check")


def check_armable(s: Snapshot) -> Check:
    if s.armed:
        return Check("armable", False, "already armed")
    if s.position_m is None:
        return Check("armable", False, "no local position yet")
    if s.prearm_ok is False:
        return Check("armable", False, "flight controller pre-arm checks failing")
    if s.landed_state not in ("ON_GROUND", "UNKNOWN"):
        return Check("armable", False, f"not on the ground ({s.landed_state})")
    return Check("armable", True, "ready")
