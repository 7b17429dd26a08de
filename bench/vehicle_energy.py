"""The vehicle model's hover-power derivation next to what the SITL physics measures (docs/vehicle-model.md).

Usage::

    python bench/vehicle_energy.py [--vehicle config/vehicle.yaml]

Prints (1) the momentum-theory chain of config/vehicle.yaml: ideal induced power, figure of merit, shaft
power, motor and ESC losses, avionics, pack power, hover voltage, thrust-to-weight, hover time; (2) the
pure SITL vehicle (``sitl_sim.physics``, no sockets) hovering 20 s of simulated time: its pack energy per
second against the derivation; (3) a short mission flown by the SITL (take off 1 m, hover, two legs,
land), phase by phase: the pack's energy against the companion's EnergyMeter fed the vehicle state at
30 Hz, and the planner's energy (mission.energy) of the same legs as straight trajectories; (4) the
mechanical work on the centre of mass of the legs (kinetic energy gained plus drag work), the kind of
number the seed paper's 2.1 J is. Simulated time only: the numbers do not depend on the machine.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.energy_meter import EnergyMeter  # noqa: E402
from companion.telemetry import Snapshot  # noqa: E402
from mission.energy import flight_energy_j  # noqa: E402
from mission.trajectory import time_path  # noqa: E402
from mission.vehicle import DEFAULT_VEHICLE_FILE, Vehicle, load_vehicle  # noqa: E402
from sitl_sim.physics.params import QuadrotorParams  # noqa: E402
from sitl_sim.physics.vehicle import QuadrotorVehicle  # noqa: E402
from sitl_sim.types import Setpoint, VehicleState  # noqa: E402

FRAME_S = 1.0 / 30.0


def derivation(v: Vehicle) -> None:
    print(f"vehicle {v.source}: {v.airframe.mass_kg} kg, {v.rotors.diameter_m / 0.0254:.1f} in rotors, "
          f"FM {v.rotors.figure_of_merit}, {v.motors.kv_rpm_per_v:g} KV, {v.battery.cells}S "
          f"{v.battery.capacity_mah:g} mAh")
    motor_w = v.hover_motor_power_w
    print(f"  ideal induced power (momentum theory)  {v.ideal_hover_power_w:7.2f} W")
    print(f"  shaft power = ideal / FM               {v.hover_shaft_power_w:7.2f} W")
    print(f"  motor electrical power                 {motor_w:7.2f} W (motor efficiency "
          f"{v.hover_shaft_power_w / motor_w:.3f})")
    print(f"  pack power = motor / ESC + avionics    {v.hover_power_w:7.2f} W "
          f"(ESC {v.motors.esc_efficiency}, avionics {v.avionics_power_w} W)")
    amps = float(v.motor_point(v.hover_rotor_speed_rad_s)[1])
    print(f"  hover: {v.hover_rotor_speed_rad_s:.0f} rad/s ({v.hover_rotor_speed_rad_s * 30 / math.pi:.0f} rpm), "
          f"{v.hover_voltage_v:.2f} V x {amps:.2f} A per motor")
    nominal_v = 3.7 * v.battery.cells
    print(f"  hover throttle {v.hover_voltage_v / nominal_v:.2f} of {nominal_v:.1f} V; thrust/weight "
          f"{v.thrust_to_weight(nominal_v):.2f} at {nominal_v:.1f} V, "
          f"{v.thrust_to_weight(v.battery.full_voltage_v):.2f} at {v.battery.full_voltage_v:.1f} V")
    print(f"  pack {v.battery.energy_j / 3600:.2f} Wh; hover to the {v.battery.reserve_pct:g} % reserve "
          f"{v.hover_time_s() / 60:.1f} min; idle on the ground {v.idle_power_w:.1f} W")


def snapshot(st: VehicleState) -> Snapshot:
    return Snapshot(time_s=st.time_s, armed=st.armed, landed_state="ON_GROUND" if st.landed else "IN_AIR",
                    velocity_m_s=(float(st.velocity_m_s[0]), float(st.velocity_m_s[1]), float(st.velocity_m_s[2])))


def measured_hover(v: Vehicle) -> None:
    sim = QuadrotorVehicle(QuadrotorParams.from_vehicle(v), start_position_m=(0.0, 0.0, 1.0))
    sim.arm()
    sim.set_setpoint(Setpoint(position_m=np.array([0.0, 0.0, 1.0])))
    sim.step(5.0)
    e0, t0 = sim.state.battery.energy_used_j, sim.state.time_s
    st = sim.step(20.0)
    w = (st.battery.energy_used_j - e0) / (st.time_s - t0)
    print(f"SITL hover, 20 s: {w:.2f} W from the pack (derived {v.hover_power_w:.2f} W, "
          f"ratio {w / v.hover_power_w:.4f}); motors at {st.motor_voltages_v.mean():.2f} V")


def mission(v: Vehicle) -> None:
    sim = QuadrotorVehicle(QuadrotorParams.from_vehicle(v), start_position_m=(2.0, 2.0, 0.0))
    meter = EnergyMeter(v)
    meter.update(snapshot(sim.state))
    nan = math.nan
    phases = [("armed idle", None, 1.0), ("take off", Setpoint(position_m=np.array([2.0, 2.0, 1.0])), 4.0),
              ("hover", Setpoint(position_m=np.array([2.0, 2.0, 1.0])), 5.0),
              ("leg 3 m", Setpoint(position_m=np.array([5.0, 2.0, 1.0])), 5.0),
              ("leg 3 m + 0.5 m up", Setpoint(position_m=np.array([5.0, 5.0, 1.5])), 5.0),
              ("land", Setpoint(position_m=np.array([5.0, 5.0, nan]), velocity_m_s=np.array([nan, nan, -0.5])), 5.0)]
    sim.arm()
    print("SITL mission (pure physics, meter fed at 30 Hz):")
    print(f"  {'phase':20s} {'pack J':>8s} {'meter J':>8s}")
    for name, sp, seconds in phases:
        e0, m0 = sim.state.battery.energy_used_j, meter.energy_j
        for _ in range(int(round(seconds / FRAME_S))):
            if sp is not None:
                sim.set_setpoint(sp)
            meter.update(snapshot(sim.step(FRAME_S)))
        print(f"  {name:20s} {sim.state.battery.energy_used_j - e0:8.1f} {meter.energy_j - m0:8.1f}")
    sim.disarm()
    total, model = sim.state.battery.energy_used_j, meter.energy_j
    print(f"  {'total':20s} {total:8.1f} {model:8.1f}  (meter / pack {model / total:.4f})")


def legs(v: Vehicle) -> None:
    m = v.airframe.mass_kg
    k = np.asarray(v.airframe.translational_drag_n_s_m)
    for length_m, speed in ((3.0, 1.0), (8.0, 1.0), (35.0, 1.5)):
        traj = time_path(np.array([[1.0, 1.0, 1.0], [1.0 + length_m, 1.0, 1.0]]), speed, 1.0, 25.0)
        t = np.linspace(0.0, traj.duration_s, 2001)
        _, vel, acc, _ = traj.sample_many(t)
        # work of the non-gravity force on the centre of mass while it is positive (braking not recovered)
        p = np.sum((m * acc + k * vel) * vel, axis=1)
        work_j = float(np.sum(0.5 * (np.maximum(p[1:], 0) + np.maximum(p[:-1], 0)) * np.diff(t)))
        print(f"  straight {length_m:4.0f} m at {speed} m/s: {traj.duration_s:5.1f} s, electrical "
              f"{flight_energy_j(traj, v):7.0f} J, mechanical work on the centre of mass {work_j:5.2f} J")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--vehicle", default=str(DEFAULT_VEHICLE_FILE))
    args = ap.parse_args()
    v = load_vehicle(args.vehicle)
    derivation(v)
    measured_hover(v)
    mission(v)
    print("planner energy vs mechanical work of straight legs (1 m/s^2):")
    legs(v)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
