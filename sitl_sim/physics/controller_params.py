"""The cascaded controller's gains and limits, and the attitude helpers it shares with the vehicle."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ControllerParams:
    """Gains and limits. Position gains in 1/s, velocity gains in (m/s^2)/(m/s), rate gains in
    (rad/s^2)/(rad/s), attitude gains in (rad/s)/rad."""

    pos_p_xy: float = 1.2
    pos_p_z: float = 2.0
    vel_p_xy: float = 3.0
    vel_i_xy: float = 1.0
    vel_d_xy: float = 0.1
    vel_p_z: float = 8.0
    vel_i_z: float = 2.0
    vel_d_z: float = 0.0
    vel_int_max_m_s2: float = 3.0
    vel_int_band_m_s: float = 0.15  # conditional integration: only while |velocity error| is below this
    vel_max_xy_m_s: float = 3.0
    vel_max_up_m_s: float = 2.0
    vel_max_down_m_s: float = 1.5
    acc_max_xy_m_s2: float = 8.0
    tilt_max_rad: float = math.radians(35.0)
    thrust_min_fraction: float = 0.12  # of hover thrust: never command less while flying
    thrust_max_fraction: float = 0.9  # of the thrust available at the present battery voltage
    drag_feedforward: bool = True
    att_p_rp: float = 9.0
    att_p_yaw: float = 2.8
    rate_max_rp_rad_s: float = math.radians(220.0)
    rate_max_yaw_rad_s: float = math.radians(200.0)
    rate_p_rp: float = 40.0
    rate_i_rp: float = 10.0
    rate_d_rp: float = 0.0  # on the measured angular acceleration, (rad/s^2)/(rad/s^2)
    rate_p_yaw: float = 12.0
    rate_i_yaw: float = 4.0
    rate_int_max_rad_s2: float = 20.0
    outer_decimation: int = 4


def quat_from_rotation(r11: float, r12: float, r13: float, r21: float, r22: float, r23: float,
                       r31: float, r32: float, r33: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = r11 + r22 + r33
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return 0.25 * s, (r32 - r23) / s, (r13 - r31) / s, (r21 - r12) / s
    if r11 > r22 and r11 > r33:
        s = 2.0 * math.sqrt(1.0 + r11 - r22 - r33)
        return (r32 - r23) / s, 0.25 * s, (r12 + r21) / s, (r13 + r31) / s
    if r22 > r33:
        s = 2.0 * math.sqrt(1.0 + r22 - r11 - r33)
        return (r13 - r31) / s, (r12 + r21) / s, 0.25 * s, (r23 + r32) / s
    s = 2.0 * math.sqrt(1.0 + r33 - r11 - r22)
    return (r21 - r12) / s, (r13 + r31) / s, (r23 + r32) / s, 0.25 * s


def yaw_of(qw: float, qx: float, qy: float, qz: float) -> float:
    return math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
