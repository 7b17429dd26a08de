"""Physical parameters of the simulated quadrotor (SI units), built from the one vehicle model.

Every number comes from :class:`mission.vehicle.Vehicle` (``config/vehicle.yaml``, derivation in
docs/vehicle-model.md): :meth:`QuadrotorParams.from_vehicle`; :func:`default_params` is the project's own
vehicle. Only two values are the SITL's own, not the vehicle's: the ESC speed loop (a closed-loop rotor
time constant, ``speed_loop_time_constant_s``) and the collision geometry.

Frame and numbering ('+' configuration, body frame FLU: x forward, y left, z up):

====== ========== =================== ==========================================
rotor  arm         spin (seen from up)  yaw reaction torque on the body
====== ========== =================== ==========================================
1      front +x    clockwise            +d w1^2
2      right -y    counter-clockwise    -d w2^2
3      back  -x    clockwise            +d w3^2
4      left  +y    counter-clockwise    -d w4^2
====== ========== =================== ==========================================

so that roll torque = l b (w4^2 - w2^2), pitch torque = l b (w3^2 - w1^2), yaw torque =
d (w1^2 - w2^2 + w3^2 - w4^2) and Omega_r = w1 - w2 + w3 - w4.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from mission.vehicle import GRAVITY_M_S2, Vehicle, default_vehicle

SPEED_LOOP_TIME_CONSTANT_S = 0.006  # the ESC's closed-loop rotor time constant


@dataclass(frozen=True)
class MotorParams:
    """Brushless motor + ESC of one rotor, direct drive: ``Jr w' = Kt (V - Ke w) / R - Cs - d w^2``.

    ``friction_torque_n_m`` (Cs) is the no-load current times Kt. ``speed_feedback_v_s_rad`` is the ESC
    speed loop's proportional gain on top of the inverse steady-state model (volts per rad/s of error),
    ``esc_efficiency`` the share of the pack power that reaches the motor.
    """

    resistance_ohm: float
    kt_n_m_a: float
    ke_v_s_rad: float
    friction_torque_n_m: float
    esc_efficiency: float
    max_current_a: float  # the ESC's current limit
    speed_feedback_v_s_rad: float
    idle_voltage_v: float  # armed on the ground with nothing to do: rotors spin slowly


@dataclass(frozen=True)
class BatteryParams:
    """LiPo pack: open-circuit voltage vs state of charge per cell, internal resistance, capacity."""

    cells: int
    capacity_mah: float
    internal_resistance_ohm: float  # whole pack
    soc_breakpoints: tuple[float, ...]
    cell_ocv_v: tuple[float, ...]
    initial_remaining: float = 1.0

    @property
    def full_voltage_v(self) -> float:
        return self.cells * self.cell_ocv_v[-1]


@dataclass(frozen=True)
class QuadrotorParams:
    """Airframe, rotors, motors, battery (all from the vehicle model) and the collision geometry."""

    mass_kg: float
    arm_length_m: float
    lift_coefficient_n_s2: float  # "b": thrust = b w^2
    drag_coefficient_n_m_s2: float  # "d": rotor drag torque = d w^2
    rotor_inertia_kg_m2: float  # Jr
    inertia_kg_m2: tuple[float, float, float]  # Ix, Iy, Iz
    aero_friction_n_m_s: tuple[float, float, float]  # Kfax, Kfay, Kfaz
    translational_drag_n_s_m: tuple[float, float, float]  # Kftx, Kfty, Kftz
    motor: MotorParams
    battery: BatteryParams
    avionics_power_w: float  # drawn from the pack whenever it is connected
    gravity_m_s2: float = GRAVITY_M_S2
    radius_m: float = 0.25  # collision sphere around the centre of mass (walls, ceiling, obstacles)
    hard_landing_speed_m_s: float = 1.0  # floor contact faster than this is recorded as a collision

    @classmethod
    def from_vehicle(cls, vehicle: Vehicle, initial_remaining: float = 1.0) -> QuadrotorParams:
        """The SITL's parameters for ``vehicle``, the pack starting at ``initial_remaining`` (0..1)."""
        if not 0.0 < initial_remaining <= 1.0:
            raise ValueError(f"initial_remaining must be in (0, 1], got {initial_remaining}")
        a, r, m, b = vehicle.airframe, vehicle.rotors, vehicle.motors, vehicle.battery
        # open-loop rotor pole at hover (back-EMF and drag damping), the ESC loop adds the rest
        w_h = vehicle.hover_rotor_speed_rad_s
        open_loop_1_s = (m.kt_n_m_a * m.ke_v_s_rad / m.resistance_ohm
                         + 2.0 * r.torque_coefficient_n_m_s2 * w_h) / r.inertia_kg_m2
        b_v = m.kt_n_m_a / (r.inertia_kg_m2 * m.resistance_ohm)
        feedback = max(1.0 / SPEED_LOOP_TIME_CONSTANT_S - open_loop_1_s, 0.0) / b_v
        motor = MotorParams(resistance_ohm=m.resistance_ohm, kt_n_m_a=m.kt_n_m_a, ke_v_s_rad=m.ke_v_s_rad,
                            friction_torque_n_m=m.friction_torque_n_m, esc_efficiency=m.esc_efficiency,
                            max_current_a=m.max_current_a, speed_feedback_v_s_rad=feedback,
                            idle_voltage_v=vehicle.idle_voltage_v)
        battery = BatteryParams(cells=b.cells, capacity_mah=b.capacity_mah,
                                internal_resistance_ohm=b.internal_resistance_ohm,
                                soc_breakpoints=b.soc_breakpoints, cell_ocv_v=b.cell_ocv_v,
                                initial_remaining=initial_remaining)
        return cls(mass_kg=a.mass_kg, arm_length_m=a.arm_length_m,
                   lift_coefficient_n_s2=r.thrust_coefficient_n_s2,
                   drag_coefficient_n_m_s2=r.torque_coefficient_n_m_s2, rotor_inertia_kg_m2=r.inertia_kg_m2,
                   inertia_kg_m2=a.inertia_kg_m2, aero_friction_n_m_s=a.rotational_drag_n_m_s,
                   translational_drag_n_s_m=a.translational_drag_n_s_m, motor=motor, battery=battery,
                   avionics_power_w=vehicle.avionics_power_w)

    # -- derived rotor-model coefficients: w' = b_v V - beta0 - beta1 w - beta2 w^2 -------------------
    @property
    def b_v(self) -> float:
        """Input gain of the rotor model, rad/s^2 per volt: Kt / (Jr R)."""
        return self.motor.kt_n_m_a / (self.rotor_inertia_kg_m2 * self.motor.resistance_ohm)

    @property
    def beta0(self) -> float:
        """Dry friction term Cs / Jr, rad/s^2."""
        return self.motor.friction_torque_n_m / self.rotor_inertia_kg_m2

    @property
    def beta1(self) -> float:
        """Back-EMF damping Kt Ke / (Jr R), 1/s."""
        m = self.motor
        return m.kt_n_m_a * m.ke_v_s_rad / (self.rotor_inertia_kg_m2 * m.resistance_ohm)

    @property
    def beta2(self) -> float:
        """Aerodynamic rotor drag d / Jr, 1/rad."""
        return self.drag_coefficient_n_m_s2 / self.rotor_inertia_kg_m2

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        """sqrt(m g / (4 b))."""
        return math.sqrt(self.mass_kg * self.gravity_m_s2 / (4.0 * self.lift_coefficient_n_s2))

    def steady_voltage_v(self, rotor_speed_rad_s: float) -> float:
        """Voltage that holds a rotor at ``rotor_speed_rad_s`` in steady state (inverse rotor model)."""
        w = rotor_speed_rad_s
        return (self.beta0 + self.beta1 * w + self.beta2 * w * w) / self.b_v

    def steady_speed_rad_s(self, voltage_v: float) -> float:
        """Steady rotor speed at a constant ``voltage_v`` (positive root of the rotor model), rad/s."""
        c = self.b_v * voltage_v - self.beta0
        if c <= 0.0:
            return 0.0
        return (-self.beta1 + math.sqrt(self.beta1**2 + 4.0 * self.beta2 * c)) / (2.0 * self.beta2)

    def thrust_to_weight(self, voltage_v: float) -> float:
        w = self.steady_speed_rad_s(voltage_v)
        return 4.0 * self.lift_coefficient_n_s2 * w * w / (self.mass_kg * self.gravity_m_s2)


@functools.cache
def default_params() -> QuadrotorParams:
    """The SITL parameters of the project's vehicle (config/vehicle.yaml), full pack."""
    return QuadrotorParams.from_vehicle(default_vehicle())
