"""Physics validation of the pure SITL vehicle model (simulated time only, no sockets).

Expected values are computed here from config/vehicle.yaml as written (read with plain YAML) and the
documented model equations, not taken from the model's own helper functions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as hst

from mission.roommap import parse_map
from mission.vehicle import DEFAULT_VEHICLE_FILE, default_vehicle
from sitl_sim.physics.battery import Battery, open_circuit_voltage_v, terminal_voltage_v
from sitl_sim.physics.dynamics import make_derivative
from sitl_sim.physics.params import BatteryParams, default_params
from sitl_sim.physics.vehicle import QuadrotorVehicle
from sitl_sim.types import Setpoint

P = default_params()
RAW = yaml.safe_load(DEFAULT_VEHICLE_FILE.read_text())  # config/vehicle.yaml as written
M, G, B = RAW["airframe"]["mass_kg"], 9.81, RAW["rotors"]["thrust_coefficient_n_s2"]
DQ = P.drag_coefficient_n_m_s2  # derived from the figure of merit (tests/mission/test_vehicle.py)


def hovering(z: float = 1.0, **kwargs) -> QuadrotorVehicle:
    v = QuadrotorVehicle(start_position_m=(0.0, 0.0, z), **kwargs)
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([0.0, 0.0, z])))
    v.step(4.0)
    return v


def room(obstacles: list[dict] | None = None, size=(6.0, 5.0, 2.6)):
    return parse_map({"name": "test", "room": {"size": list(size)}, "obstacles": obstacles or []})


# -- equations ------------------------------------------------------------------------------------------

def test_the_vehicle_file_values_are_the_defaults():
    a, r, m, b = RAW["airframe"], RAW["rotors"], RAW["motors"], RAW["battery"]
    assert (P.mass_kg, P.arm_length_m, P.lift_coefficient_n_s2) == (a["mass_kg"], a["arm_length_m"], B)
    assert P.rotor_inertia_kg_m2 == r["inertia_kg_m2"]
    assert P.inertia_kg_m2 == tuple(a["inertia_kg_m2"])
    assert P.aero_friction_n_m_s == tuple(a["rotational_drag_n_m_s"])
    assert P.translational_drag_n_s_m == tuple(a["translational_drag_n_s_m"])
    assert P.motor.ke_v_s_rad == pytest.approx(60.0 / (2.0 * math.pi * m["kv_rpm_per_v"]), rel=1e-12)
    assert P.motor.friction_torque_n_m == pytest.approx(P.motor.kt_n_m_a * m["no_load_current_a"], rel=1e-12)
    assert (P.motor.resistance_ohm, P.motor.esc_efficiency) == (m["resistance_ohm"], m["esc_efficiency"])
    assert (P.battery.cells, P.battery.capacity_mah) == (b["cells"], b["capacity_mah"])
    assert P.battery.cell_ocv_v == tuple(v for _, v in b["voltage_curve"])
    assert P.avionics_power_w == RAW["avionics"]["power_w"]


def test_derivative_matches_the_model_equations():
    f = make_derivative(P)
    w = (210.0, 190.0, 205.0, 220.0)
    rates = (0.3, -0.2, 0.1)
    s = [0, 0, 1, 0.5, -0.2, 0.1, 1, 0, 0, 0, *rates, *w]
    volts = (7.0, 6.5, 6.9, 7.2)
    d = f(s, volts, (1, 1, 1, 1), (1.0, 0.0, 0.0))
    arm, dq, jr = RAW["airframe"]["arm_length_m"], DQ, RAW["rotors"]["inertia_kg_m2"]
    ix, iy, iz = RAW["airframe"]["inertia_kg_m2"]
    (ktx, _, ktz), (fax, _, faz) = RAW["airframe"]["translational_drag_n_s_m"], RAW["airframe"]["rotational_drag_n_m_s"]
    p, q, r = rates
    om = w[0] - w[1] + w[2] - w[3]
    thrust = B * sum(x * x for x in w)
    assert d[0:3] == pytest.approx((0.5, -0.2, 0.1))
    assert d[3] == pytest.approx(-ktx * (0.5 - 1.0) / M)
    assert d[5] == pytest.approx(thrust / M - ktz * 0.1 / M - G)
    assert d[10] == pytest.approx(((iy - iz) * q * r - fax * p + jr * q * om
                                   + arm * B * (w[3] ** 2 - w[1] ** 2)) / ix)
    assert d[11] == pytest.approx(((iz - ix) * p * r - fax * q - jr * p * om
                                   + arm * B * (w[2] ** 2 - w[0] ** 2)) / iy)
    assert d[12] == pytest.approx((-faz * r + dq * (w[0] ** 2 - w[1] ** 2 + w[2] ** 2 - w[3] ** 2)) / iz)
    # rotor (direct drive): Jr w' = Kt (V - Ke w) / R - Cs - d w^2
    m = P.motor
    for k in range(4):
        torque = m.kt_n_m_a * (volts[k] - m.ke_v_s_rad * w[k]) / m.resistance_ohm
        assert d[13 + k] == pytest.approx((torque - m.friction_torque_n_m - dq * w[k] ** 2) / jr)


def test_motor_constants_give_a_sensible_hover_voltage_and_thrust_to_weight():
    v_hover = P.steady_voltage_v(math.sqrt(M * G / (4 * B)))
    assert 0.3 * 11.1 < v_hover < 0.8 * 11.1
    assert 2.0 <= P.thrust_to_weight(11.1) <= 3.0


# -- hover, free fall, power ------------------------------------------------------------------------------

def test_hover_rotor_speed_is_sqrt_mg_over_4b():
    v = hovering()
    expected = math.sqrt(M * G / (4.0 * B))
    speeds = v.state.rotor_speeds_rad_s
    assert speeds == pytest.approx(np.full(4, expected), rel=0.01)
    assert abs(v.state.position_m[2] - 1.0) < 0.02


def test_free_fall_matches_g():
    z0 = 3.0
    v = QuadrotorVehicle(start_position_m=(0.0, 0.0, z0))
    st = v.step(0.001)
    assert st.acceleration_m_s2[2] == pytest.approx(-G, rel=0.01)
    ts, zs = [], []
    for _ in range(300):
        st = v.step(0.001)
        ts.append(st.time_s)
        zs.append(st.position_m[2])
    t, z = np.array(ts), np.array(zs)
    # fit g in the drag-corrected fall z0 - (g/k)(t - (1 - exp(-k t))/k), k = Kftz/m
    k = RAW["airframe"]["translational_drag_n_s_m"][2] / M
    shape = (t - (1.0 - np.exp(-k * t)) / k) / k
    g_fit = float(np.dot(z0 - z, shape) / np.dot(shape, shape))
    assert g_fit == pytest.approx(G, rel=0.01)
    assert z0 - z[-1] == pytest.approx(0.5 * G * 0.3**2, rel=0.02)  # drag is small
    assert not st.landed


def test_hover_electrical_power_matches_motor_model():
    v = hovering()
    m = P.motor
    w = math.sqrt(M * G / (4.0 * B))
    # steady rotor: Kt (V - Ke w) / R = Cs + d w^2; the pack also feeds the ESC losses and the avionics
    i = (m.friction_torque_n_m + DQ * w * w) / m.kt_n_m_a
    volts = m.ke_v_s_rad * w + i * m.resistance_ohm
    assert v.state.motor_voltages_v == pytest.approx(np.full(4, volts), rel=0.01)
    pack_w = 4.0 * volts * i / m.esc_efficiency + P.avionics_power_w
    assert v.state.electrical_power_w == pytest.approx(pack_w, rel=0.01)


def test_measured_hover_power_matches_the_momentum_theory_derivation():
    """Over 10 s of hover the SITL's pack energy gives the power docs/vehicle-model.md derives from
    momentum theory: ideal induced power / figure of merit / motor efficiency / ESC efficiency + avionics."""
    vehicle = default_vehicle()
    v = hovering()
    e0, t0 = v.state.battery.energy_used_j, v.state.time_s
    st = v.step(10.0)
    measured_w = (st.battery.energy_used_j - e0) / (st.time_s - t0)
    r = RAW["rotors"]
    area = math.pi * (r["diameter_m"] / 2.0) ** 2
    ideal_w = 4.0 * (M * G / 4.0) ** 1.5 / math.sqrt(2.0 * r["air_density_kg_m3"] * area)
    shaft_w = ideal_w / r["figure_of_merit"]
    # motor: torque Q = shaft power / w, i = Q / Kt + i0, V = R i + Ke w (Kt = Ke = 60 / (2 pi KV))
    m = RAW["motors"]
    w = math.sqrt(M * G / (4.0 * B))
    ke = 60.0 / (2.0 * math.pi * m["kv_rpm_per_v"])
    i = shaft_w / 4.0 / w / ke + m["no_load_current_a"]
    motor_w = 4.0 * (m["resistance_ohm"] * i + ke * w) * i
    assert 0.6 < shaft_w / motor_w < 0.9  # motor efficiency
    derived_w = motor_w / m["esc_efficiency"] + RAW["avionics"]["power_w"]
    assert derived_w == pytest.approx(vehicle.hover_power_w, rel=1e-9)
    assert measured_w == pytest.approx(derived_w, rel=0.01)
    assert 40.0 < measured_w < 90.0  # a 0.5 kg quadrotor on 6 in props: tens of watts


# -- ground contact ----------------------------------------------------------------------------------------

def test_disarmed_vehicle_drops_and_rests_on_the_floor_without_sinking():
    v = QuadrotorVehicle(start_position_m=(1.0, 2.0, 1.0))
    lowest = math.inf
    for _ in range(150):
        st = v.step(0.01)
        lowest = min(lowest, st.position_m[2])
    assert lowest >= 0.0
    assert st.landed and not st.armed
    assert st.position_m == pytest.approx([1.0, 2.0, 0.0])
    assert np.all(st.velocity_m_s == 0.0)
    assert [e.what for e in v.collision_events] == ["floor"]  # 4.4 m/s impact counts as a crash
    assert st.collisions == 1


def test_armed_on_the_ground_without_a_setpoint_idles_and_stays_landed():
    v = QuadrotorVehicle()
    v.arm()
    st = v.step(2.0)
    assert st.landed and st.armed
    assert st.position_m[2] == 0.0
    assert np.all(st.rotor_speeds_rad_s > 10.0)
    assert B * np.sum(st.rotor_speeds_rad_s**2) < 0.5 * M * G
    assert v.collision_events == []


def test_resting_vehicle_does_not_slide_in_wind():
    v = QuadrotorVehicle(start_position_m=(1.0, 1.0, 0.0))
    v.disturbances.wind_m_s = np.array([4.0, 0.0, 0.0])
    st = v.step(3.0)
    assert st.position_m == pytest.approx([1.0, 1.0, 0.0])


def test_step_is_made_of_whole_physics_steps_and_carries_the_remainder():
    v = QuadrotorVehicle()
    assert v.physics_dt_s == pytest.approx(0.001)
    for _ in range(10):
        v.step(0.0025)
    assert v.state.time_s == pytest.approx(0.025)
    with pytest.raises(ValueError):
        QuadrotorVehicle(physics_hz=100.0)


# -- collisions ---------------------------------------------------------------------------------------------

def fly_velocity(v: QuadrotorVehicle, velocity, seconds: float, z: float = 1.0):
    states = []
    for _ in range(int(seconds / 0.01)):
        v.set_setpoint(Setpoint(position_m=np.array([math.nan, math.nan, z]),
                                velocity_m_s=np.array([velocity[0], velocity[1], math.nan])))
        states.append(v.step(0.01))
    return states


def test_flying_into_a_box_stops_at_its_surface_and_records_one_collision():
    m = room([{"shape": "box", "center": [3.0, 2.5], "size": [1.0, 1.0], "height": 1.5}])
    v = QuadrotorVehicle(room_map=m, start_position_m=(1.0, 2.5, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([1.0, 2.5, 1.0])))
    v.step(4.0)
    states = fly_velocity(v, (1.5, 0.0), 4.0)
    d = m.obstacle_distance(np.array([s.position_m for s in states]))
    assert d.min() >= 0.25 - 1e-6  # the collision sphere never enters the box
    assert [e.what for e in v.collision_events] == ["obstacles[0] (box)"]
    assert v.collision_events[0].speed_m_s > 0.5
    assert states[-1].collisions == 1
    assert states[-1].position_m[0] == pytest.approx(3.0 - 0.5 - 0.25, abs=0.01)
    assert abs(states[-1].velocity_m_s[0]) < 0.05


def test_flying_into_a_wall_and_the_ceiling_never_leaves_the_room():
    m = room()
    v = QuadrotorVehicle(room_map=m, start_position_m=(3.0, 2.5, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([3.0, 2.5, 1.0])))
    v.step(4.0)
    states = fly_velocity(v, (2.0, 0.0), 3.0)
    x = np.array([s.position_m[0] for s in states])
    assert x.max() <= 6.0 - 0.25 + 1e-9
    assert "wall x=6" in [e.what for e in v.collision_events]
    for _ in range(300):
        v.set_setpoint(Setpoint(velocity_m_s=np.array([0.0, 0.0, 1.5])))
        st = v.step(0.01)
        assert st.position_m[2] <= 2.6 - 0.25 + 1e-9
    assert [e.what for e in v.collision_events] == ["wall x=6", "ceiling"]


def test_far_from_everything_no_collision_is_recorded():
    m = room([{"shape": "cylinder", "center": [5.0, 4.0], "radius": 0.2, "height": 2.0}])
    v = QuadrotorVehicle(room_map=m, start_position_m=(2.0, 2.0, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([2.5, 2.0, 1.2])))
    st = v.step(6.0)
    assert st.collisions == 0 and v.collision_events == []
    assert st.position_m == pytest.approx([2.5, 2.0, 1.2], abs=0.05)


# -- faults ---------------------------------------------------------------------------------------------------

def test_motor_failure_loses_altitude_or_attitude():
    v = hovering()
    v.disturbances.motor_efficiency = np.array([1.0, 0.0, 1.0, 1.0])
    worst_tilt, lowest = 0.0, math.inf
    for _ in range(150):
        st = v.step(0.01)
        worst_tilt = max(worst_tilt, abs(st.euler_rad[0]), abs(st.euler_rad[1]))
        lowest = min(lowest, st.position_m[2])
    assert st.rotor_speeds_rad_s[1] < 0.5 * st.rotor_speeds_rad_s[0] + 1.0  # the failed rotor coasts down
    assert lowest < 0.7 or worst_tilt > math.radians(45.0)


def test_degraded_motor_is_compensated_but_costs_voltage():
    v = hovering()
    v.disturbances.motor_efficiency = np.array([0.8, 1.0, 1.0, 1.0])
    st = v.step(3.0)
    assert abs(st.position_m[2] - 1.0) < 0.05
    assert max(abs(st.euler_rad[0]), abs(st.euler_rad[1])) < math.radians(2.0)
    commanded = v.commanded_motor_voltages_v
    assert commanded[0] > 1.2 * commanded[2]  # the loops push the weak motor harder
    assert st.motor_voltages_v[0] == pytest.approx(0.8 * commanded[0])  # applied = efficiency x command


def test_steady_wind_pushes_and_the_controller_rejects_it():
    v = hovering()
    v.disturbances.wind_m_s = np.array([0.0, 3.0, 0.0])
    ys = [v.step(0.01).position_m[1] for _ in range(1500)]
    assert max(ys) > 0.02  # pushed downwind
    assert abs(ys[-1]) < 0.05  # and brought back by the integrator
    assert abs(v.state.euler_rad[0]) > math.radians(1.0)  # leaning into the wind (negative roll pushes -y)


# -- battery --------------------------------------------------------------------------------------------------

def test_battery_sags_under_load_and_drains():
    v = QuadrotorVehicle()
    full = v.state.battery
    assert full.voltage_v == pytest.approx(3 * 4.20)
    v = hovering()
    st = v.state
    ocv = open_circuit_voltage_v(P.battery, st.battery.remaining)
    assert st.battery.voltage_v < ocv - 0.02
    assert st.battery.current_a == pytest.approx(st.electrical_power_w / st.battery.voltage_v, rel=0.02)
    r0, e0 = st.battery.remaining, st.battery.energy_used_j
    st = v.step(10.0)
    assert st.battery.remaining < r0
    assert st.battery.energy_used_j - e0 == pytest.approx(10.0 * st.electrical_power_w, rel=0.02)
    capacity_mah = RAW["battery"]["capacity_mah"]
    assert st.battery.consumed_mah == pytest.approx(capacity_mah * (1.0 - st.battery.remaining), rel=1e-6)


def test_battery_sag_disturbance_lowers_the_pack_voltage():
    v = hovering()
    before = v.step(0.1).battery.voltage_v
    v.disturbances.battery_sag_v = 1.5
    after = v.step(0.1).battery.voltage_v
    assert before - after == pytest.approx(1.5, abs=0.05)


def test_battery_model_pure_functions():
    bp = BatteryParams(cells=3, capacity_mah=2200.0, internal_resistance_ohm=0.05,
                       soc_breakpoints=(0.0, 0.5, 0.6, 1.0), cell_ocv_v=(3.27, 3.82, 3.87, 4.20))
    assert open_circuit_voltage_v(bp, 1.0) == pytest.approx(12.6)
    assert open_circuit_voltage_v(bp, 0.0) == pytest.approx(3 * 3.27)
    assert open_circuit_voltage_v(bp, 0.55) == pytest.approx(3 * (3.82 + 3.87) / 2)
    v, i = terminal_voltage_v(12.0, 120.0, 0.05)
    assert v == pytest.approx(12.0 - 0.05 * i) and v * i == pytest.approx(120.0)
    b = Battery(bp)
    for _ in range(3600):
        b.step(111.0, 1.0)  # about 10 A for an hour empties a 2.2 Ah pack
    assert b.remaining == 0.0 and b.voltage_v < 10.0


def test_fast_rk4_step_equals_plain_rk4_on_the_model_equations():
    from sitl_sim.physics.dynamics import make_reference_rk4_step, make_step

    rng = np.random.default_rng(3)
    fast, ref = make_step(P), make_reference_rk4_step(P)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        s = [*rng.normal(size=3), *rng.normal(size=3), *q, *rng.normal(scale=2.0, size=3),
             *rng.uniform(100.0, 300.0, size=4)]
        volts = tuple(rng.uniform(0.0, 11.0, size=4))
        drive = tuple(float(d) for d in rng.integers(0, 2, size=4))
        wind = tuple(rng.normal(size=3))
        assert fast(s, volts, drive, wind, 0.001) == pytest.approx(ref(s, volts, drive, wind, 0.001),
                                                                  rel=1e-12, abs=1e-12)


def test_non_finite_disturbances_are_ignored():
    v = hovering()
    v.disturbances.wind_m_s = np.array([math.nan, math.inf, 0.0])
    v.disturbances.motor_efficiency = np.array([math.nan, 1.0, 1.0, 1.0])
    v.disturbances.battery_sag_v = math.nan
    st = v.step(2.0)
    assert np.all(np.isfinite(st.position_m)) and np.isfinite(st.battery.voltage_v)
    assert st.position_m == pytest.approx([0.0, 0.0, 1.0], abs=0.02)


@pytest.mark.parametrize("obstacle,name", [
    ({"shape": "cylinder", "center": [3.0, 2.6], "radius": 0.3, "height": 2.0}, "obstacles[0] (cylinder)"),
    ({"shape": "box", "center": [3.0, 2.2], "size": [0.8, 0.4], "height": 2.0, "yaw_deg": 30},
     "obstacles[0] (box)"),
])
def test_oblique_hits_on_cylinders_and_yawed_boxes_never_penetrate(obstacle, name):
    m = room([obstacle])
    v = QuadrotorVehicle(room_map=m, start_position_m=(1.0, 1.5, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([1.0, 1.5, 1.0])))
    v.step(4.0)
    states = fly_velocity(v, (1.2, 0.6), 4.0)
    d = m.obstacle_distance(np.array([s.position_m for s in states]))
    assert d.min() >= 0.25 - 1e-6
    assert [e.what for e in v.collision_events] == [name]
    assert v.collision_events[0].speed_m_s == pytest.approx(math.hypot(1.2, 0.6), abs=0.15)
    speeds = [np.linalg.norm(s.velocity_m_s) for s in states]
    hit = next(i for i, s in enumerate(states) if s.collisions)
    assert min(speeds[hit:hit + 5]) < 0.9 * speeds[hit - 1]  # the impact took speed out (then it slides)


def test_a_corner_records_both_walls_once():
    m = room()
    v = QuadrotorVehicle(room_map=m, start_position_m=(1.5, 1.5, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([1.5, 1.5, 1.0])))
    v.step(4.0)
    states = fly_velocity(v, (-1.0, -1.0), 4.0)
    xy = np.array([s.position_m[:2] for s in states])
    assert xy.min() >= 0.25 - 1e-9
    assert sorted(e.what for e in v.collision_events) == ["wall x=0", "wall y=0"]
    assert states[-1].position_m[:2] == pytest.approx([0.25, 0.25], abs=0.01)


def test_quadrotor_vehicle_implements_the_vehicle_model_protocol():
    from sitl_sim.types import CollisionEvent, Disturbances, VehicleModel, VehicleState

    model: VehicleModel = QuadrotorVehicle(room_map=room(), start_position_m=(1.0, 1.0, 0.0))
    assert isinstance(model.disturbances, Disturbances)
    assert isinstance(model.state, VehicleState) and model.state.time_s == 0.0
    model.set_setpoint(Setpoint(position_m=np.array([1.0, 1.0, 1.0])))
    model.arm()
    st = model.step(0.5)
    assert isinstance(st, VehicleState) and st is model.state and st.armed
    assert st.quaternion_wxyz.shape == (4,) and st.rotor_speeds_rad_s.shape == (4,)
    assert st.motor_voltages_v.shape == (4,) and st.euler_rad.shape == (3,)
    assert all(isinstance(e, CollisionEvent) for e in model.collision_events)
    model.disarm()
    assert not model.step(0.01).armed


@settings(max_examples=12, deadline=None, derandomize=True)
@given(heading=hst.floats(0.0, 2.0 * math.pi), speed=hst.floats(0.3, 3.0), climb=hst.floats(-0.5, 1.0))
def test_the_collision_sphere_never_enters_obstacles_walls_or_ceiling(heading, speed, climb):
    m = room([{"shape": "box", "center": [1.5, 1.2], "size": [0.6, 0.9], "height": 1.4, "yaw_deg": 15},
              {"shape": "cylinder", "center": [4.3, 3.5], "radius": 0.3, "height": 2.4},
              {"shape": "box", "center": [4.5, 1.0], "size": [1.0, 0.5], "height": 0.8}], size=(6.0, 5.0, 2.4))
    v = QuadrotorVehicle(room_map=m, start_position_m=(3.0, 2.5, 1.2))
    v.arm()
    sp = Setpoint(velocity_m_s=np.array([speed * math.cos(heading), speed * math.sin(heading), climb]))
    points = []
    for _ in range(300):
        v.set_setpoint(sp)
        points.append(v.step(0.01).position_m)
    p = np.array(points)
    assert np.all(np.isfinite(p))
    assert m.obstacle_distance(p).min() >= 0.25 - 1e-6
    assert p[:, 0].min() >= 0.25 - 1e-9 and p[:, 0].max() <= 6.0 - 0.25 + 1e-9
    assert p[:, 1].min() >= 0.25 - 1e-9 and p[:, 1].max() <= 5.0 - 0.25 + 1e-9
    assert p[:, 2].min() >= -1e-9 and p[:, 2].max() <= 2.4 - 0.25 + 1e-9


def test_a_deep_battery_sag_leaves_too_little_voltage_to_hover():
    v = hovering(z=2.0)
    assert P.steady_voltage_v(P.hover_rotor_speed_rad_s) > 6.5  # hover needs about 6.9 V at the motors
    v.disturbances.battery_sag_v = 6.5  # 12.6 V pack -> about 6.0 V, below the hover voltage
    st = v.step(2.0)
    assert st.battery.voltage_v < 6.5
    assert np.all(st.motor_voltages_v <= st.battery.voltage_v + 1e-9)  # voltage limits [0, battery]
    assert st.position_m[2] < 1.5
