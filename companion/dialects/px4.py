"""PX4 adapter: OFFBOARD for flying, AUTO.LOITER as the neutral/hold mode, AUTO.LAND to land.

Observed on real PX4 (docs/px4-sih.md): the setpoint stream must run about 1 s before switching to OFFBOARD
(else TEMPORARILY_REJECTED); after a disarm PX4 may drop back into OFFBOARD and refuse the next arm, so
arm in AUTO.LOITER and switch to OFFBOARD once armed. Mode numbers come from :mod:`companion.dialects.modes`
(pymavlink's tables).
"""

from __future__ import annotations

import threading

from pymavlink.dialects.v20 import common as mavlink

from companion.dialects.base import MASK_POS_VEL_ACC_YAW, Dialect, ParamReport
from companion.dialects.modes import px4_custom_mode, px4_mode_name, px4_mode_numbers
from companion.interfaces import Link, TelemetrySource

# COM_OBL_RC_ACT values that are dangerous indoors (6 Terminate, 7 Disarm) or leave the room (3 Return).
_OBL_NAMES = {0: "Position", 1: "Altitude", 2: "Stabilized", 3: "Return", 4: "Land", 5: "Hold", 6: "Terminate",
              7: "Disarm"}


class Px4Dialect(Dialect):
    name = "px4"
    autopilot_id = mavlink.MAV_AUTOPILOT_PX4
    failsafe_params = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT")
    setpoint_type_mask = MASK_POS_VEL_ACC_YAW  # 2048: position + velocity + acceleration + yaw
    takeoff_with_setpoints = True
    control_mode = "OFFBOARD"
    hold_mode = "AUTO.LOITER"
    land_mode = "AUTO.LAND"
    fc_failsafe_modes = frozenset({"AUTO.RTL", "AUTO.LAND", "AUTO.PRECLAND"})

    def mode_name(self, base_mode: int, custom_mode: int) -> str:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return "UNKNOWN"
        return px4_mode_name(custom_mode)

    def command_mode(self, link: Link, mode: str) -> int:
        main, sub = px4_mode_numbers(mode)
        return int(link.command_long(mavlink.MAV_CMD_DO_SET_MODE,
                                     float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(main), float(sub)))

    def prepare_arm(self, link: Link, telemetry: TelemetrySource,
                    deadline_s: float,
                    stop: threading.Event | None = None) -> None:
        self.set_mode(link, telemetry, "AUTO.LOITER", deadline_s, stop)

    def check_params(self, values: dict[str, float | None]) -> list[ParamReport]:
        out = []
        loss_t = values.get("COM_OF_LOSS_T")
        if loss_t is None:
            out.append(ParamReport("COM_OF_LOSS_T", None, True, "not reported"))
        else:
            ok = 0.0 < loss_t <= 5.0
            out.append(ParamReport("COM_OF_LOSS_T", loss_t, ok,
                                   f"setpoint loss declared after {loss_t:g} s" + ("" if ok else " (want 0-5 s)")))
        act = values.get("COM_OBL_RC_ACT")
        if act is None:
            out.append(ParamReport("COM_OBL_RC_ACT", None, True, "not reported"))
        else:
            name = _OBL_NAMES.get(int(act), f"unknown {act:g}")
            ok = int(act) not in (6, 7)
            out.append(ParamReport("COM_OBL_RC_ACT", act, ok, f"on setpoint loss: {name}"
                                   + ("" if ok else " (would drop the vehicle indoors)")))
        return out


__all__ = ["Px4Dialect", "px4_custom_mode"]
