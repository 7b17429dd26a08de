"""The companion's side of the vehicle model: the vehicle.file key, the preflight battery budget (table
tests) and the EnergyMeter on synthetic telemetry (the SITL flight is tests/sitl/test_energy.py)."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from companion.config import ConfigError, PlannerSettings, parse_config
from companion.energy_meter import EnergyMeter
from companion.planning import plan_leg
from companion.preflight import EnergyBudget, check_battery_budget, mission_budget
from companion.telemetry import Snapshot
from mission.energy import flight_energy_j
from mission.roommap import load_map
from mission.safety import NORMAL
from mission.vehicle import DEFAULT_VEHICLE_FILE, default_vehicle, parse_vehicle

RAW = yaml.safe_load(DEFAULT_VEHICLE_FILE.read_text())
V = default_vehicle()


def write_vehicle(tmp_path: Path, **edits: float) -> Path:
    data = copy.deepcopy(RAW)
    for path, value in edits.items():
        section, key = path.split("__")
        data[section][key] = value
    p = tmp_path / "vehicle.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


# -- config ---------------------------------------------------------------------------------------------

def test_the_default_config_uses_the_project_vehicle_for_the_old_safety_figures():
    cfg = parse_config({})
    assert cfg.vehicle.file is None and cfg.vehicle_model == V
    assert cfg.safety.hover_power_w == V.hover_power_w
    assert cfg.safety.battery_capacity_wh == pytest.approx(V.battery.energy_j / 3600.0)
    assert cfg.safety.battery_reserve_pct == RAW["battery"]["reserve_pct"]


def test_vehicle_file_key_loads_another_vehicle(tmp_path: Path):
    heavy = write_vehicle(tmp_path, airframe__mass_kg=0.6, battery__reserve_pct=30)
    cfg = parse_config({"vehicle": {"file": str(heavy)}}, "c.yaml")
    assert cfg.vehicle_model.airframe.mass_kg == 0.6
    assert cfg.safety.hover_power_w == cfg.vehicle_model.hover_power_w > V.hover_power_w
    assert cfg.safety.battery_reserve_pct == 30


@pytest.mark.parametrize(("data", "text"), [
    ({"vehicle": {"file": "/nonexistent/v.yaml"}}, "c.yaml: vehicle.file: /nonexistent/v.yaml: cannot read"),
    ({"vehicle": {"path": "x"}}, "c.yaml: vehicle.path: unknown key (expected one of file)"),
    ({"safety": {"hover_power_w": 150}}, "c.yaml: safety.hover_power_w: moved to the vehicle file"),
    ({"safety": {"battery_capacity_wh": 60}}, "c.yaml: safety.battery_capacity_wh: moved to the vehicle file"),
    ({"safety": {"battery_reserve_pct": 20}}, "c.yaml: safety.battery_reserve_pct: moved to the vehicle file "
                                              "(vehicle.file): battery.reserve_pct (got 20)"),
])
def test_config_errors_are_one_line(data, text):
    with pytest.raises(ConfigError) as err:
        parse_config(data, "c.yaml")
    assert str(err.value).startswith(text) and "\n" not in str(err.value)


def test_a_bad_vehicle_file_names_both_files_the_key_and_the_value(tmp_path: Path):
    bad = write_vehicle(tmp_path, motors__esc_efficiency=1.5)
    with pytest.raises(ConfigError) as err:
        parse_config({"vehicle": {"file": str(bad)}}, "c.yaml")
    assert str(err.value) == f"c.yaml: vehicle.file: {bad}: motors.esc_efficiency: must be in (0.5, 1] (got 1.5)"


# -- preflight budget -----------------------------------------------------------------------------------

def test_mission_budget_splits_the_phases():
    b = mission_budget(V, [1000.0, 1200.0], hover_s=3.0, height_m=1.0, takeoff_speed_m_s=0.5,
                       land_speed_m_s=0.4, ground_s=5.0)
    assert b.legs_j == 2200.0
    assert b.hover_j == pytest.approx(3.0 * V.hover_power_w)
    # 2 s climbing and 2.5 s descending at about hover power; climbing costs more per second
    assert b.takeoff_j / 2.0 > V.hover_power_w > b.landing_j / 2.5
    assert b.takeoff_j == pytest.approx(2.0 * V.hover_power_w, rel=0.03)
    assert b.ground_j == pytest.approx(5.0 * V.idle_power_w) and V.idle_power_w < 0.2 * V.hover_power_w
    assert b.total_j == pytest.approx(b.legs_j + b.hover_j + b.takeoff_j + b.landing_j + b.ground_j)


def budget(total_j: float) -> EnergyBudget:
    return EnergyBudget(legs_j=total_j, hover_j=0.0, takeoff_j=0.0, landing_j=0.0, ground_j=0.0)


# The pack holds about 41.5 kJ; 20 % reserve. Energy above the reserve, by the voltage curve:
# from 100 %: ~33.7 kJ, from 50 %: ~12.2 kJ, from 25 %: ~2.0 kJ, from 20 %: nothing.
@pytest.mark.parametrize(("battery_pct", "needed_j", "ok"), [
    (100.0, 5_000.0, True),
    (100.0, 33_000.0, True),
    (100.0, 34_500.0, False),
    (50.0, 11_500.0, True),
    (50.0, 13_000.0, False),
    (25.0, 1_500.0, True),
    (25.0, 2_500.0, False),
    (20.0, 1.0, False),
    (10.0, 1.0, False),
])
def test_battery_budget_table(battery_pct, needed_j, ok):
    check = check_battery_budget(Snapshot(time_s=0.0, battery_pct=battery_pct), budget(needed_j), V)
    assert check.name == "battery" and check.ok is ok
    assert f"{battery_pct:.0f} % now" in check.detail and f"{needed_j:.0f} J" in check.detail


def test_battery_budget_available_energy_follows_the_voltage_curve():
    # independent of the helper: trapezoid of the curve between 20 % and 100 %
    curve = RAW["battery"]["voltage_curve"]
    pts = [(s, v) for s, v in curve if s >= 0.2]
    area = sum(0.5 * (v0 + v1) * (s1 - s0) for (s0, v0), (s1, v1) in zip(pts, pts[1:], strict=False))
    above_reserve_j = RAW["battery"]["cells"] * RAW["battery"]["capacity_mah"] * 3.6 * area
    assert check_battery_budget(Snapshot(time_s=0.0, battery_pct=100.0), budget(above_reserve_j - 1.0), V).ok
    assert not check_battery_budget(Snapshot(time_s=0.0, battery_pct=100.0), budget(above_reserve_j + 1.0), V).ok


def test_no_battery_report_fails_the_check():
    check = check_battery_budget(Snapshot(time_s=0.0), budget(1.0), V)
    assert not check.ok and "not reported" in check.detail


def test_a_realistic_mission_fits_a_full_pack_but_not_a_nearly_empty_one():
    # two 8 m legs of ~15 s each from the planner's model, hover 3 s, 1 m climb and descent
    legs = [15.0 * V.hover_power_w * 1.05] * 2
    b = mission_budget(V, legs, 3.0, 1.0, 0.5, 0.4, ground_s=10.0)
    assert 1_000.0 < b.total_j < 5_000.0
    assert check_battery_budget(Snapshot(time_s=0.0, battery_pct=90.0), b, V).ok
    assert not check_battery_budget(Snapshot(time_s=0.0, battery_pct=23.0), b, V).ok


# -- energy meter on synthetic telemetry ------------------------------------------------------------------

def snaps_hover(seconds: float, rate_hz: float = 30.0, **kw: object) -> list[Snapshot]:
    n = int(seconds * rate_hz) + 1
    return [Snapshot(time_s=i / rate_hz, armed=True, landed_state="IN_AIR", velocity_m_s=(0.0, 0.0, 0.0),
                     **kw) for i in range(n)]  # type: ignore[arg-type]


def test_meter_hover_is_hover_power_times_time():
    m = EnergyMeter(V)
    for s in snaps_hover(10.0):
        m.update(s)
    assert m.duration_s == pytest.approx(10.0, abs=0.1)
    assert m.energy_j == pytest.approx(V.hover_power_w * m.duration_s, rel=1e-6)


def test_meter_ground_phases_use_idle_and_avionics_power():
    m = EnergyMeter(V)
    for i in range(31):
        m.update(Snapshot(time_s=i / 10.0, armed=i <= 20, landed_state="ON_GROUND", velocity_m_s=(0.0, 0.0, 0.0)))
    # 2 s armed on the ground, then 1 s disarmed (the avionics only); one sample straddles the change
    assert 2.0 * V.idle_power_w < m.energy_j < 2.0 * V.idle_power_w + 1.0 * V.idle_power_w
    assert m.energy_j > 2.0 * V.idle_power_w + 0.5 * V.avionics_power_w


def test_meter_climb_costs_more_than_descent_and_acceleration_counts():
    def run(vz: float, accel: float = 0.0) -> float:
        m = EnergyMeter(V)
        for i in range(51):
            t = i / 10.0
            m.update(Snapshot(time_s=t, armed=True, landed_state="IN_AIR", velocity_m_s=(0.0, 0.0, vz + accel * t)))
        return m.energy_j

    assert run(0.5) > run(0.0) > run(-0.5)
    assert run(0.0, accel=1.0) > run(0.0) * 1.1  # accelerating upward at 1 m/s^2 needs ~10 % more thrust


def test_meter_battery_energy_from_energy_consumed_or_volts_times_amps():
    m = EnergyMeter(V)
    for i, s in enumerate(snaps_hover(10.0)):
        m.update(Snapshot(time_s=s.time_s, battery_energy_used_j=500.0 + 100.0 * math.floor(i / 30 * 6.0)))
    assert m.battery_energy_used_j == pytest.approx(6000.0, abs=100.0)
    vi = EnergyMeter(V)
    for s in snaps_hover(10.0):
        vi.update(Snapshot(time_s=s.time_s, battery_v=11.5, battery_current_a=5.0))
    assert vi.battery_energy_used_j == pytest.approx(11.5 * 5.0 * 10.0, rel=1e-6)
    assert EnergyMeter(V).battery_energy_used_j is None


def test_meter_bridges_a_telemetry_gap_at_the_power_before_it():
    m = EnergyMeter(V)
    for s in snaps_hover(2.0):
        m.update(s)
    before, last_sample_s = m.energy_j, m.duration_s  # samples every >= 0.1 s of the 30 Hz stream
    m.update(Snapshot(time_s=7.0, armed=True, landed_state="IN_AIR", velocity_m_s=(0.0, 0.0, 0.0)))
    assert 4.9 < 7.0 - last_sample_s < 5.1
    assert m.energy_j - before == pytest.approx((7.0 - last_sample_s) * V.hover_power_w, rel=1e-6)
    with pytest.raises(ValueError):
        EnergyMeter(V, sample_s=0.0)


def test_the_companion_plans_with_the_vehicle_of_its_vehicle_file() -> None:
    raw = yaml.safe_load(DEFAULT_VEHICLE_FILE.read_text())
    heavier = copy.deepcopy(raw)
    heavier["airframe"]["mass_kg"] = 0.6
    room = load_map(DEFAULT_VEHICLE_FILE.parent / "rooms" / "apartment.yaml")
    settings = PlannerSettings(iterations=20, hs_iterations=5)
    dock, chair = room.places["dock"], room.places["armchair"]
    light = plan_leg(room, dock, chair, settings, NORMAL)
    heavy = plan_leg(room, dock, chair, settings, NORMAL, vehicle=parse_vehicle(heavier))
    assert light.length_m == pytest.approx(heavy.length_m)  # the same path ...
    assert heavy.energy_j > 1.2 * light.energy_j  # ... costs what the configured vehicle needs
    assert light.energy_j == pytest.approx(flight_energy_j(light.trajectory, default_vehicle()))
