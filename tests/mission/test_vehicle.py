"""The vehicle model (config/vehicle.yaml, mission/vehicle.py): loader errors, derived figures, energy.

Expected values are computed here from the file as written (plain YAML) and the textbook formulas of
docs/vehicle-model.md, not with the model's own helpers.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from mission.energy import flight_energy_j, vertical_energy_j
from mission.trajectory import time_path
from mission.vehicle import DEFAULT_VEHICLE_FILE, VehicleError, default_vehicle, load_vehicle, parse_vehicle

RAW = yaml.safe_load(DEFAULT_VEHICLE_FILE.read_text())
G = 9.81


def edited(path: str, value: Any) -> dict[str, Any]:
    """A copy of the vehicle file with ``section.key`` set to ``value`` (``...`` deletes it)."""
    data = copy.deepcopy(RAW)
    section, key = path.split(".")
    if value is ...:
        del data[section][key]
    else:
        data[section][key] = value
    return data


# -- loader ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize(("path", "value", "message"), [
    ("airframe.mass_kg", -0.5, "airframe.mass_kg: must be in (0, 50] (got -0.5)"),
    ("airframe.mass_kg", "heavy", "airframe.mass_kg: must be a finite number (got 'heavy')"),
    ("airframe.mass_kg", ..., "airframe.mass_kg: missing"),
    ("airframe.inertia_kg_m2", [1e-3, 1e-3], "airframe.inertia_kg_m2: must be a list of 3 numbers"),
    ("rotors.figure_of_merit", 0.95, "rotors.figure_of_merit: must be in (0.2, 0.85] (got 0.95)"),
    ("rotors.diameter_m", 0.8, "rotors.diameter_m: neighbouring rotors overlap on 0.25 m arms (got 0.8)"),
    ("rotors.thrust_coefficient_n_s2", 4e-7, "rotors.thrust_coefficient_n_s2: the full pack lifts only"),
    ("rotors.blades", 2, "rotors.blades: unknown key"),
    ("motors.esc_efficiency", 1.2, "motors.esc_efficiency: must be in (0.5, 1] (got 1.2)"),
    ("motors.max_voltage_v", 8.4, "motors.max_voltage_v: is below the full pack's 12.6 V (got 8.4)"),
    ("battery.cells", 3.5, "battery.cells: must be an integer 1..14 (got 3.5)"),
    ("battery.voltage_curve", [[0.0, 3.3], [0.5, 3.2], [1.0, 4.2]],
     "battery.voltage_curve[1]: state of charge must increase and voltage must not fall (got [0.5, 3.2])"),
    ("battery.voltage_curve", [[0.1, 3.3], [1.0, 4.2]], "battery.voltage_curve: must run from state of charge 0"),
    ("battery.reserve_pct", 95, "battery.reserve_pct: must be in [0, 90] (got 95)"),
])
def test_bad_values_are_one_line_errors_naming_file_key_and_value(path, value, message):
    with pytest.raises(VehicleError) as err:
        parse_vehicle(edited(path, value), "v.yaml")
    text = str(err.value)
    assert text.startswith("v.yaml: " + message)
    assert "\n" not in text


def test_unreadable_and_malformed_files(tmp_path: Path):
    with pytest.raises(VehicleError, match=r"^.*nope.yaml: cannot read"):
        load_vehicle(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("airframe: [1, 2\n")
    with pytest.raises(VehicleError, match=r"bad.yaml: not valid YAML at line"):
        load_vehicle(bad)
    bad.write_text("airframe: {}\n")
    with pytest.raises(VehicleError, match=r"bad.yaml: rotors: missing section"):
        load_vehicle(bad)
    bad.write_text(yaml.safe_dump({**RAW, "wings": {}}))
    with pytest.raises(VehicleError, match=r"bad.yaml: wings: unknown section"):
        load_vehicle(bad)


def test_the_file_loads_into_a_frozen_model():
    v = load_vehicle(DEFAULT_VEHICLE_FILE)
    assert v == default_vehicle()
    assert v.airframe.mass_kg == RAW["airframe"]["mass_kg"]
    with pytest.raises(AttributeError):
        v.airframe.mass_kg = 1.0  # type: ignore[misc]


# -- derived figures ----------------------------------------------------------------------------------------

def test_hover_power_is_momentum_theory_over_figure_of_merit_motor_and_esc():
    v = default_vehicle()
    a, r, m = RAW["airframe"], RAW["rotors"], RAW["motors"]
    t = a["mass_kg"] * G / 4.0
    area = math.pi * r["diameter_m"] ** 2 / 4.0
    ideal_w = 4.0 * t**1.5 / math.sqrt(2.0 * r["air_density_kg_m3"] * area)
    assert v.ideal_hover_power_w == pytest.approx(ideal_w, rel=1e-12)
    # shaft power d w^3 with the torque coefficient the figure of merit implies
    w = math.sqrt(t / r["thrust_coefficient_n_s2"])
    assert 4.0 * v.rotors.torque_coefficient_n_m_s2 * w**3 == pytest.approx(ideal_w / r["figure_of_merit"])
    ke = 60.0 / (2.0 * math.pi * m["kv_rpm_per_v"])
    amps = (ideal_w / r["figure_of_merit"] / 4.0) / w / ke + m["no_load_current_a"]
    volts = m["resistance_ohm"] * amps + ke * w
    pack_w = 4.0 * volts * amps / m["esc_efficiency"] + RAW["avionics"]["power_w"]
    assert v.hover_power_w == pytest.approx(pack_w, rel=1e-12)
    assert v.hover_voltage_v == pytest.approx(volts, rel=1e-12)
    assert 40.0 < v.hover_power_w < 90.0  # tens of watts for 0.486 kg, not 10.8 W


def test_hover_throttle_thrust_to_weight_and_hover_time_are_plausible():
    v = default_vehicle()
    nominal_v = 3.7 * RAW["battery"]["cells"]
    assert 0.4 < v.hover_voltage_v / nominal_v < 0.75
    assert 2.0 <= v.thrust_to_weight(nominal_v) <= 3.0
    # steady speed at the hover voltage is the hover speed (inverse of the motor point)
    assert v.steady_rotor_speed_rad_s(v.hover_voltage_v) == pytest.approx(v.hover_rotor_speed_rad_s, rel=1e-9)
    assert 5 * 60 < v.hover_time_s() < 15 * 60  # minutes, indoors


def test_pack_energy_is_the_integral_of_the_voltage_curve():
    b = default_vehicle().battery
    curve = np.array(RAW["battery"]["voltage_curve"])
    expected = RAW["battery"]["cells"] * RAW["battery"]["capacity_mah"] * 3.6 * np.trapezoid(curve[:, 1], curve[:, 0])
    assert b.energy_j == pytest.approx(expected, rel=1e-12)
    assert b.energy_between_j(0.2, 0.6) + b.energy_between_j(0.6, 1.0) == pytest.approx(b.energy_between_j(0.2, 1.0))
    assert b.energy_between_j(0.5, 0.5) == 0.0 and b.energy_between_j(0.7, 0.3) == 0.0


# -- energy of a flight -----------------------------------------------------------------------------------

def test_energy_grows_with_distance_and_is_near_hover_power_times_duration():
    v = default_vehicle()
    short = time_path(np.array([[1, 1, 1.0], [3, 1, 1.0]]), 1.0, 1.0, 25)
    long = time_path(np.array([[1, 1, 1.0], [9, 1, 1.0]]), 1.0, 1.0, 25)
    e_short, e_long = flight_energy_j(short, v), flight_energy_j(long, v)
    assert e_long > e_short > 0
    assert e_long == pytest.approx(v.hover_power_w * long.duration_s, rel=0.05)


def test_a_heavier_vehicle_needs_more_energy_for_the_same_path():
    light = default_vehicle()
    heavy = parse_vehicle(edited("airframe.mass_kg", 0.6))
    traj = time_path(np.array([[1, 1, 1.0], [5, 2, 1.2]]), 1.0, 1.0, 25)
    ratio = flight_energy_j(traj, heavy) / flight_energy_j(traj, light)
    # induced power ~ weight^1.5 dominates; the avionics share does not grow
    assert 1.2 < ratio < (0.6 / 0.486) ** 1.5


def test_climbing_costs_more_than_descending():
    v = default_vehicle()
    up, down = vertical_energy_j(v, 1.0, 0.5), vertical_energy_j(v, 1.0, -0.5)
    assert up > down > 0.0
    assert up == pytest.approx(v.hover_power_w * 2.0, rel=0.03)
    assert vertical_energy_j(v, 0.0, 0.5) == 0.0

