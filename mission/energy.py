"""Electrical energy of a flight from the vehicle model (:mod:`mission.vehicle`, config/vehicle.yaml).

At each instant of the timed trajectory the rotors must produce the thrust vector
``F = m (a + g e_z) + K_ft v`` (inertia, gravity and translational drag), shared equally by the four
rotors. :meth:`mission.vehicle.Vehicle.pack_power_w` turns that thrust into the pack's power (rotor
torque, motor current and back-EMF, ESC losses, avionics); the energy is its integral over the flight, in
joules. Rotor acceleration torque and the attitude-control spread between rotors are neglected (the SITL
measures the difference; docs/vehicle-model.md).
"""

from __future__ import annotations

import numpy as np

from .geometry import FloatArray
from .trajectory import Trajectory
from .vehicle import GRAVITY_M_S2, Vehicle, default_vehicle

# The planner's name for "the project's vehicle" (``VehicleModel()`` is the default vehicle file).
VehicleModel = default_vehicle


def thrust_n(vehicle: Vehicle, velocity_m_s: FloatArray, acceleration_m_s2: FloatArray) -> FloatArray:
    """Total thrust magnitude (N) for rows of room-frame velocity and acceleration (shape (N, 3))."""
    a = vehicle.airframe
    force = a.mass_kg * (np.asarray(acceleration_m_s2, dtype=float) + np.array([0.0, 0.0, GRAVITY_M_S2])) + (
        np.asarray(a.translational_drag_n_s_m) * np.asarray(velocity_m_s, dtype=float))
    return np.asarray(np.linalg.norm(force, axis=-1), dtype=float)


def flight_energy_j(trajectory: Trajectory, vehicle: Vehicle | None = None,
                    sample_dt_s: float = 0.02) -> float:
    """Electrical energy (J) the pack delivers to fly ``trajectory`` (start to end, no hover before or
    after)."""
    vehicle = vehicle or default_vehicle()
    duration = trajectory.duration_s
    if duration <= 0.0:
        return 0.0
    t = np.linspace(0.0, duration, max(int(np.ceil(duration / sample_dt_s)), 1) + 1)
    _, vel, acc, _ = trajectory.sample_many(t)
    power = vehicle.pack_power_w(thrust_n(vehicle, vel, acc))
    return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))


def vertical_energy_j(vehicle: Vehicle, height_m: float, speed_m_s: float) -> float:
    """Energy (J) of a steady vertical climb (``speed_m_s`` > 0) or descent (< 0) over ``height_m``:
    thrust = weight + vertical drag, for ``height_m / |speed_m_s|`` seconds (acceleration phases, which
    cancel between start and stop, neglected)."""
    if height_m <= 0.0 or speed_m_s == 0.0:
        return 0.0
    thrust = vehicle.weight_n + vehicle.airframe.translational_drag_n_s_m[2] * speed_m_s
    return float(vehicle.pack_power_w(thrust)) * height_m / abs(speed_m_s)
