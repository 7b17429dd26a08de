"""The one vehicle model (``config/vehicle.yaml``): airframe, rotors, motors, battery, avionics.

The planner's energy (:mod:`mission.energy`), the SITL's physics and battery (``sitl_sim.physics``) and
the companion's preflight budget and energy meter all build on :class:`Vehicle`; no physical constant is
written anywhere else. The derivation of the numbers is in docs/vehicle-model.md.

Rotor model: thrust ``T = b w^2`` per rotor, shaft torque ``Q = d w^2``. Momentum theory gives the ideal
induced power ``P_i = T^1.5 / sqrt(2 rho A)``; with the figure of merit ``FM = P_i / (Q w)`` this fixes
``d = b^1.5 / (FM sqrt(2 rho A))`` (the file states FM, the torque coefficient follows from it).
Motor: brushless DC with back-EMF constant ``Ke = 60 / (2 pi KV)`` (V s/rad), torque constant ``Kt = Ke``,
winding resistance ``R``, no-load current ``i0`` (a constant friction torque ``Kt i0``). In steady state
``i = Q / Kt + i0`` and ``V = R i + Ke w``; the pack delivers ``4 V i / eta_esc`` plus the avionics.

:func:`load_vehicle` validates every key and raises :class:`VehicleError` with one line naming the file,
the key and the value.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import MapError
from .geometry import FloatArray
from .trajectory import GRAVITY_M_S2

__all__ = ["GRAVITY_M_S2", "Airframe", "Battery", "Motors", "Rotors", "Vehicle", "VehicleError", "default_vehicle",
           "load_vehicle", "parse_vehicle", "DEFAULT_VEHICLE_FILE"]

DEFAULT_VEHICLE_FILE = Path(__file__).resolve().parents[1] / "config" / "vehicle.yaml"


class VehicleError(MapError):
    """A vehicle file is unreadable or invalid; ``str(err)`` is one line: ``file: key: message (got v)``."""


@dataclass(frozen=True)
class Airframe:
    mass_kg: float  # take-off mass, battery included
    inertia_kg_m2: tuple[float, float, float]  # Ix, Iy, Iz (body FLU)
    arm_length_m: float  # centre of mass to rotor axis
    translational_drag_n_s_m: tuple[float, float, float]  # linear drag per axis, N per m/s
    rotational_drag_n_m_s: tuple[float, float, float]  # linear aerodynamic friction of the body rates


@dataclass(frozen=True)
class Rotors:
    diameter_m: float
    thrust_coefficient_n_s2: float  # b: thrust of one rotor = b w^2 (w in rad/s)
    figure_of_merit: float  # ideal induced power / shaft power in hover
    inertia_kg_m2: float  # rotor + motor bell about the shaft
    air_density_kg_m3: float

    @property
    def disk_area_m2(self) -> float:
        return math.pi * 0.25 * self.diameter_m**2

    @property
    def torque_coefficient_n_m_s2(self) -> float:
        """d: shaft torque of one rotor = d w^2, from b, the disk area and the figure of merit."""
        return self.thrust_coefficient_n_s2**1.5 / (
            self.figure_of_merit * math.sqrt(2.0 * self.air_density_kg_m3 * self.disk_area_m2))


@dataclass(frozen=True)
class Motors:
    kv_rpm_per_v: float
    resistance_ohm: float  # winding (+ ESC FETs), per motor
    no_load_current_a: float
    esc_efficiency: float  # motor electrical power / pack power
    max_voltage_v: float  # the motors' and ESCs' rating
    max_current_a: float  # the ESC's current limit per motor
    idle_throttle: float  # armed on the ground: this fraction of the full-pack voltage

    @property
    def ke_v_s_rad(self) -> float:
        """Back-EMF constant, V per rad/s (= torque constant in N m/A)."""
        return 60.0 / (2.0 * math.pi * self.kv_rpm_per_v)

    @property
    def kt_n_m_a(self) -> float:
        return self.ke_v_s_rad

    @property
    def friction_torque_n_m(self) -> float:
        """The no-load current as a constant friction torque, N m."""
        return self.kt_n_m_a * self.no_load_current_a


@dataclass(frozen=True)
class Battery:
    cells: int  # in series
    capacity_mah: float
    internal_resistance_ohm: float  # whole pack
    soc_breakpoints: tuple[float, ...]  # state of charge 0..1, increasing
    cell_ocv_v: tuple[float, ...]  # open-circuit cell voltage at each breakpoint
    reserve_pct: float  # must remain after a mission (preflight)

    @property
    def capacity_c(self) -> float:
        return self.capacity_mah * 3.6

    @property
    def full_voltage_v(self) -> float:
        return self.cells * self.cell_ocv_v[-1]

    def open_circuit_voltage_v(self, soc: float) -> float:
        """Pack open-circuit voltage at state of charge ``soc`` (0..1), linear between breakpoints."""
        return float(self.cells * np.interp(min(max(soc, 0.0), 1.0), self.soc_breakpoints, self.cell_ocv_v))

    def energy_between_j(self, soc_low: float, soc_high: float) -> float:
        """Open-circuit energy (J) the pack holds between two states of charge (integral of OCV dQ)."""
        lo, hi = (min(max(s, 0.0), 1.0) for s in (soc_low, soc_high))
        if hi <= lo:
            return 0.0
        x = np.unique(np.concatenate([[lo, hi], [s for s in self.soc_breakpoints if lo < s < hi]]))
        v = np.interp(x, self.soc_breakpoints, self.cell_ocv_v)
        return float(self.cells * self.capacity_c * np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(x)))

    @property
    def energy_j(self) -> float:
        """Open-circuit energy of the full pack, J."""
        return self.energy_between_j(0.0, 1.0)


@dataclass(frozen=True)
class Vehicle:
    """The vehicle model; every method is pure (units in the names, thrust of all four rotors)."""

    airframe: Airframe
    rotors: Rotors
    motors: Motors
    battery: Battery
    avionics_power_w: float  # flight controller, companion computer, sensors
    source: str = "<memory>"

    n_rotors = 4

    @property
    def weight_n(self) -> float:
        return self.airframe.mass_kg * GRAVITY_M_S2

    # -- rotors and motors in steady state ---------------------------------------------------------------
    def rotor_speed_rad_s(self, total_thrust_n: FloatArray | float) -> FloatArray:
        """Rotor speed (rad/s) for a total thrust shared equally by the rotors."""
        t = np.maximum(np.asarray(total_thrust_n, dtype=float), 0.0)
        return np.sqrt(t / (self.n_rotors * self.rotors.thrust_coefficient_n_s2))

    def motor_point(self, rotor_speed_rad_s: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """Steady motor voltage (V) and current (A) that hold a rotor at ``rotor_speed_rad_s``."""
        w = np.asarray(rotor_speed_rad_s, dtype=float)
        m = self.motors
        current = self.rotors.torque_coefficient_n_m_s2 * w * w / m.kt_n_m_a + m.no_load_current_a
        return m.resistance_ohm * current + m.ke_v_s_rad * w, current

    def pack_power_w(self, total_thrust_n: FloatArray | float) -> FloatArray:
        """Power (W) the pack delivers for ``total_thrust_n``: motors through the ESCs plus avionics."""
        volts, amps = self.motor_point(self.rotor_speed_rad_s(total_thrust_n))
        return self.n_rotors * volts * amps / self.motors.esc_efficiency + self.avionics_power_w

    def steady_rotor_speed_rad_s(self, motor_voltage_v: float) -> float:
        """Steady rotor speed at a constant motor voltage: ``R (d w^2 / Kt + i0) + Ke w = V``."""
        m = self.motors
        a = m.resistance_ohm * self.rotors.torque_coefficient_n_m_s2 / m.kt_n_m_a
        c = m.resistance_ohm * m.no_load_current_a - motor_voltage_v
        if c >= 0.0:
            return 0.0
        return (-m.ke_v_s_rad + math.sqrt(m.ke_v_s_rad**2 - 4.0 * a * c)) / (2.0 * a)

    # -- hover figures (docs/vehicle-model.md) -----------------------------------------------------------
    @property
    def ideal_hover_power_w(self) -> float:
        """Momentum theory: ``n (T/n)^1.5 / sqrt(2 rho A)`` for the weight shared by the rotors."""
        t = self.weight_n / self.n_rotors
        r = self.rotors
        return self.n_rotors * t**1.5 / math.sqrt(2.0 * r.air_density_kg_m3 * r.disk_area_m2)

    @property
    def hover_shaft_power_w(self) -> float:
        return self.ideal_hover_power_w / self.rotors.figure_of_merit

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        return float(self.rotor_speed_rad_s(self.weight_n))

    @property
    def hover_motor_power_w(self) -> float:
        """Electrical power into the four motors in hover, W."""
        volts, amps = self.motor_point(self.hover_rotor_speed_rad_s)
        return float(self.n_rotors * volts * amps)

    @property
    def hover_power_w(self) -> float:
        """Pack power in hover (motors / ESC efficiency + avionics), W."""
        return float(self.pack_power_w(self.weight_n))

    @property
    def hover_voltage_v(self) -> float:
        return float(self.motor_point(self.hover_rotor_speed_rad_s)[0])

    def thrust_to_weight(self, motor_voltage_v: float) -> float:
        w = self.steady_rotor_speed_rad_s(motor_voltage_v)
        return self.n_rotors * self.rotors.thrust_coefficient_n_s2 * w * w / self.weight_n

    @property
    def idle_voltage_v(self) -> float:
        return self.motors.idle_throttle * self.battery.full_voltage_v

    @property
    def idle_power_w(self) -> float:
        """Pack power (W) armed on the ground: the motors at the idle voltage, plus the avionics."""
        volts = self.idle_voltage_v
        w = self.steady_rotor_speed_rad_s(volts)
        amps = (volts - self.motors.ke_v_s_rad * w) / self.motors.resistance_ohm
        return self.n_rotors * volts * amps / self.motors.esc_efficiency + self.avionics_power_w

    def hover_time_s(self, soc_from: float = 1.0) -> float:
        """Hover time (s) from ``soc_from`` down to the reserve, at the open-circuit energy."""
        usable = self.battery.energy_between_j(self.battery.reserve_pct / 100.0, soc_from)
        return usable / self.hover_power_w


# -- loading --------------------------------------------------------------------------------------------
_SECTIONS = ("airframe", "rotors", "motors", "battery", "avionics")


class _Reader:
    def __init__(self, source: str, section: str, raw: Any):
        self.source = source
        self.section = section
        if not isinstance(raw, dict):
            self.fail("", "must be a mapping", raw)
        self.raw: dict[str, Any] = raw

    def fail(self, key: str, message: str, value: object) -> None:
        where = f"{self.section}.{key}" if key else self.section
        raise VehicleError(self.source, where, message, value)

    def get(self, key: str) -> Any:
        if key not in self.raw:
            raise VehicleError(self.source, f"{self.section}.{key}", "missing", has_value=False)
        return self.raw[key]

    def number(self, key: str, lo: float, hi: float, *, lo_open: bool = True) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            self.fail(key, "must be a finite number", value)
        v = float(value)
        if (v <= lo if lo_open else v < lo) or v > hi:
            self.fail(key, f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}]", value)
        return v

    def triple(self, key: str, lo: float, hi: float) -> tuple[float, float, float]:
        value = self.get(key)
        if not isinstance(value, list) or len(value) != 3:
            self.fail(key, "must be a list of 3 numbers", value)
        out = []
        for v in value:
            if isinstance(v, bool) or not isinstance(v, int | float) or not lo < float(v) <= hi:
                self.fail(key, f"every entry must be a number in ({lo:g}, {hi:g}]", value)
            out.append(float(v))
        return out[0], out[1], out[2]



def _section(source: str, name: str, raw: Any, keys: tuple[str, ...]) -> _Reader:
    """A reader of one section that accepts exactly ``keys`` (all required)."""
    r = _Reader(source, name, raw)
    unknown = sorted(str(k) for k in r.raw if k not in keys)
    if unknown:
        r.fail(unknown[0], f"unknown key (expected one of {', '.join(keys)})", r.raw[unknown[0]])
    return r


def parse_vehicle(data: Any, source: str = "<memory>") -> Vehicle:
    """Validate a parsed vehicle document (see config/vehicle.yaml) into a :class:`Vehicle`."""
    if not isinstance(data, dict):
        raise VehicleError(source, "", "top level must be a mapping", data)
    for key in data:
        if key not in _SECTIONS:
            raise VehicleError(source, str(key), f"unknown section (expected {', '.join(_SECTIONS)})", key)
    for key in _SECTIONS:
        if key not in data:
            raise VehicleError(source, key, "missing section", has_value=False)
    a = _section(source, "airframe", data["airframe"], ("mass_kg", "inertia_kg_m2", "arm_length_m",
                                                         "translational_drag_n_s_m", "rotational_drag_n_m_s"))
    airframe = Airframe(mass_kg=a.number("mass_kg", 0.0, 50.0), inertia_kg_m2=a.triple("inertia_kg_m2", 0.0, 10.0),
                        arm_length_m=a.number("arm_length_m", 0.0, 2.0),
                        translational_drag_n_s_m=a.triple("translational_drag_n_s_m", 0.0, 100.0),
                        rotational_drag_n_m_s=a.triple("rotational_drag_n_m_s", 0.0, 10.0))
    r = _section(source, "rotors", data["rotors"], ("diameter_m", "thrust_coefficient_n_s2", "figure_of_merit",
                                                     "inertia_kg_m2", "air_density_kg_m3"))
    rotors = Rotors(diameter_m=r.number("diameter_m", 0.0, 2.0),
                    thrust_coefficient_n_s2=r.number("thrust_coefficient_n_s2", 0.0, 1.0),
                    figure_of_merit=r.number("figure_of_merit", 0.2, 0.85),
                    inertia_kg_m2=r.number("inertia_kg_m2", 0.0, 1.0),
                    air_density_kg_m3=r.number("air_density_kg_m3", 0.5, 1.5))
    if rotors.diameter_m > 2.0 * airframe.arm_length_m * math.sqrt(2.0):
        r.fail("diameter_m", f"neighbouring rotors overlap on {airframe.arm_length_m:g} m arms",
               r.raw["diameter_m"])
    m = _section(source, "motors", data["motors"], ("kv_rpm_per_v", "resistance_ohm", "no_load_current_a",
                                                     "esc_efficiency", "max_voltage_v", "max_current_a",
                                                     "idle_throttle"))
    motors = Motors(kv_rpm_per_v=m.number("kv_rpm_per_v", 0.0, 1e5),
                    resistance_ohm=m.number("resistance_ohm", 0.0, 10.0),
                    no_load_current_a=m.number("no_load_current_a", 0.0, 100.0, lo_open=False),
                    esc_efficiency=m.number("esc_efficiency", 0.5, 1.0),
                    max_voltage_v=m.number("max_voltage_v", 0.0, 100.0),
                    max_current_a=m.number("max_current_a", 0.0, 500.0),
                    idle_throttle=m.number("idle_throttle", 0.0, 0.5, lo_open=False))
    battery = _battery(source, data["battery"])
    if battery.full_voltage_v > motors.max_voltage_v:
        m.fail("max_voltage_v", f"is below the full pack's {battery.full_voltage_v:g} V", m.raw["max_voltage_v"])
    av = _section(source, "avionics", data["avionics"], ("power_w",))
    vehicle = Vehicle(airframe, rotors, motors, battery, av.number("power_w", 0.0, 1000.0, lo_open=False), source)
    ttw = vehicle.thrust_to_weight(battery.cells * battery.cell_ocv_v[-1])
    if ttw < 1.3:
        raise VehicleError(source, "rotors.thrust_coefficient_n_s2",
                           f"the full pack lifts only {ttw:.2f} x the weight (need >= 1.3)",
                           rotors.thrust_coefficient_n_s2)
    return vehicle


def _battery(source: str, raw: Any) -> Battery:
    b = _section(source, "battery", raw, ("cells", "capacity_mah", "internal_resistance_ohm", "voltage_curve",
                                          "reserve_pct"))
    cells = b.get("cells")
    if isinstance(cells, bool) or not isinstance(cells, int) or not 1 <= cells <= 14:
        b.fail("cells", "must be an integer 1..14", cells)
    curve = b.get("voltage_curve")
    if not isinstance(curve, list) or len(curve) < 2:
        b.fail("voltage_curve", "must be a list of at least two [state of charge, cell volts] pairs", curve)
    soc: list[float] = []
    ocv: list[float] = []
    for i, pair in enumerate(curve):
        ok = (isinstance(pair, list) and len(pair) == 2
              and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair))
        if not ok or not 0.0 <= pair[0] <= 1.0 or not 2.0 <= pair[1] <= 4.5:
            b.fail(f"voltage_curve[{i}]", "must be [state of charge 0..1, cell volts 2..4.5]", pair)
        if soc and (pair[0] <= soc[-1] or pair[1] < ocv[-1]):
            b.fail(f"voltage_curve[{i}]", "state of charge must increase and voltage must not fall", pair)
        soc.append(float(pair[0]))
        ocv.append(float(pair[1]))
    if soc[0] != 0.0 or soc[-1] != 1.0:
        b.fail("voltage_curve", "must run from state of charge 0 to 1", curve)
    return Battery(cells=int(cells), capacity_mah=b.number("capacity_mah", 0.0, 1e6),
                   internal_resistance_ohm=b.number("internal_resistance_ohm", 0.0, 10.0),
                   soc_breakpoints=tuple(soc), cell_ocv_v=tuple(ocv),
                   reserve_pct=b.number("reserve_pct", 0.0, 90.0, lo_open=False))


def load_vehicle(path: str | Path) -> Vehicle:
    """Read and validate a vehicle file; :class:`VehicleError` (one line) on any problem."""
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise VehicleError(source, "", f"cannot read: {exc.strerror or exc}", has_value=False) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise VehicleError(source, "", f"not valid YAML{where}", has_value=False) from None
    return parse_vehicle(data, source)


@functools.cache
def default_vehicle() -> Vehicle:
    """The model of the project's own quadrotor, config/vehicle.yaml (read once)."""
    return load_vehicle(DEFAULT_VEHICLE_FILE)
