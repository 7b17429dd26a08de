"""Speeds and limits the commander reads from each dialect's parameters (pure).

PX4 keeps them in m/s (MPC_*), ArduPilot Copter in cm/s (LAND_SPEED, WPNAV_*); the commander asks here
so that the unit and name differences live in one place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .modes import Dialect
from .params import ParamStore
from .types import Setpoint


def land_speed_m_s(params: ParamStore, dialect: Dialect) -> float:
    return params.get("MPC_LAND_SPEED") if dialect.is_px4 else params.get("LAND_SPEED") / 100.0


def climb_speed_m_s(params: ParamStore, dialect: Dialect) -> float:
    return params.get("MPC_TKO_SPEED") if dialect.is_px4 else params.get("WPNAV_SPEED_UP") / 100.0


def cruise_speed_m_s(params: ParamStore, dialect: Dialect) -> float:
    return params.get("MPC_XY_CRUISE") if dialect.is_px4 else params.get("WPNAV_SPEED") / 100.0


def limit_velocity(sp: Setpoint, params: ParamStore, dialect: Dialect) -> Setpoint:
    """PX4 clamps an offboard velocity to MPC_XY_VEL_MAX (horizontal, m/s) and MPC_Z_VEL_MAX_UP / _DN
    (room frame: z up); ArduPilot's GUIDED targets pass unchanged here."""
    if sp.velocity_m_s is None or not dialect.is_px4:
        return sp
    v = np.array(sp.velocity_m_s, dtype=float)
    vxy_max = params.get("MPC_XY_VEL_MAX")
    n = float(np.hypot(v[0], v[1]))
    if n > vxy_max:
        v[:2] *= vxy_max / n
    v[2] = min(max(v[2], -params.get("MPC_Z_VEL_MAX_DN")), params.get("MPC_Z_VEL_MAX_UP"))
    return Setpoint(sp.position_m, v, sp.acceleration_m_s2, sp.yaw_rad, sp.yaw_rate_rad_s)


@dataclass(frozen=True)
class DisarmDelays:
    """Auto-disarm: ``after_land_s`` after a landing (if ``enabled``), ``preflight_s`` without a takeoff
    (0 = never)."""

    after_land_s: float
    preflight_s: float
    enabled: bool


def disarm_delays(params: ParamStore, dialect: Dialect, in_land_mode: bool) -> DisarmDelays:
    """PX4: COM_DISARM_LAND > 0 disarms that long after any landing (any mode), COM_DISARM_PRFLT before a
    takeoff. ArduPilot: at once in LAND, after DISARM_DELAY otherwise and before a takeoff."""
    if dialect.is_px4:
        after = params.get("COM_DISARM_LAND")
        return DisarmDelays(after, params.get("COM_DISARM_PRFLT"), after > 0)
    after = 0.0 if in_land_mode else params.get("DISARM_DELAY")
    return DisarmDelays(after, params.get("DISARM_DELAY"), in_land_mode or after > 0)
