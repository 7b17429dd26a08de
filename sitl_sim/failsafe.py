"""Failsafe predicates and the parameter values that select their actions (pure, table-driven)."""

from __future__ import annotations

import enum

from .modes import Dialect
from .params import ParamStore


class FailsafeAction(enum.Enum):
    WARN = "warn"
    HOLD = "hold"
    POSITION = "position"
    ALTITUDE = "altitude"
    STABILIZED = "stabilized"
    RTL = "return"
    LAND = "land"
    TERMINATE = "terminate"
    DISARM = "disarm"


# PX4 COM_OBL_RC_ACT: 0 Position, 1 Altitude, 2 Stabilized, 3 Return, 4 Land, 5 Hold, 6 Terminate, 7 Disarm
_OBL_ACTIONS = {
    0: FailsafeAction.POSITION, 1: FailsafeAction.ALTITUDE, 2: FailsafeAction.STABILIZED,
    3: FailsafeAction.RTL, 4: FailsafeAction.LAND, 5: FailsafeAction.HOLD,
    6: FailsafeAction.TERMINATE, 7: FailsafeAction.DISARM,
}
# PX4 NAV_DLL_ACT: 0 Disabled, 1 Hold, 2 Return, 3 Land, 5 Terminate, 6 Disarm (lockdown)
_DLL_ACTIONS = {1: FailsafeAction.HOLD, 2: FailsafeAction.RTL, 3: FailsafeAction.LAND,
                5: FailsafeAction.TERMINATE, 6: FailsafeAction.DISARM}
# ArduPilot FS_GCS_ENABLE: 0 Disabled, 1 RTL, 2 continue mission (RTL here), 3 SmartRTL or RTL, 5 Land
_AP_GCS_ACTIONS = {1: FailsafeAction.RTL, 2: FailsafeAction.RTL, 3: FailsafeAction.RTL,
                   4: FailsafeAction.RTL, 5: FailsafeAction.LAND, 6: FailsafeAction.LAND}


def obl_action(value: int) -> FailsafeAction:
    """Action after offboard loss (COM_OBL_RC_ACT); unknown values fall back to Position (PX4's 0)."""
    return _OBL_ACTIONS.get(value, FailsafeAction.POSITION)


def dll_action(value: int) -> FailsafeAction | None:
    return _DLL_ACTIONS.get(value)


def ap_gcs_action(value: int) -> FailsafeAction | None:
    return _AP_GCS_ACTIONS.get(value)


def datalink_failsafe(params: ParamStore, dialect: Dialect) -> tuple[FailsafeAction | None, float]:
    """The data-link-loss action (None: disabled) and its timeout (s): PX4 NAV_DLL_ACT / COM_DL_LOSS_T,
    ArduPilot FS_GCS_ENABLE / FS_GCS_TIMEOUT."""
    if dialect.is_px4:
        return dll_action(int(params.get("NAV_DLL_ACT"))), params.get("COM_DL_LOSS_T")
    return ap_gcs_action(int(params.get("FS_GCS_ENABLE"))), params.get("FS_GCS_TIMEOUT")


def battery_level(remaining: float, params: ParamStore, dialect: Dialect, voltage_v: float) -> int:
    """0 ok, 1 low, 2 critical, 3 emergency (PX4 BAT_*_THR on the remaining fraction; ArduPilot volts)."""
    if dialect.is_px4:
        if remaining <= params.get("BAT_EMERGEN_THR"):
            return 3
        if remaining <= params.get("BAT_CRIT_THR"):
            return 2
        if remaining <= params.get("BAT_LOW_THR"):
            return 1
        return 0
    crit, low = params.get("BATT_CRT_VOLT"), params.get("BATT_LOW_VOLT")
    if crit > 0 and voltage_v <= crit:
        return 2
    if low > 0 and voltage_v <= low:
        return 1
    return 0
