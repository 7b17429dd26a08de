"""ArduPilot Copter adapter: GUIDED for flying, BRAKE to hold, LAND to land, NAV_TAKEOFF in GUIDED.

Observed on ArduPilot SITL: it streams only what a link asks for (REQUEST_DATA_STREAM or
SET_MESSAGE_INTERVAL to component 1); LOCAL_POSITION_NED appears once the EKF has a position (about 40 s
after boot); it accepts ARM before that but NAV_TAKEOFF then fails and it disarms: wait for the local
position first and retry arm + takeoff within a deadline. Velocity/acceleration targets time out after
GUID_TIMEOUT; our stream never pauses that long in GUIDED.
"""

from __future__ import annotations

import threading

from pymavlink.dialects.v20 import common as mavlink

from companion.dialects.base import MASK_POS_VEL_ACC_YAW, Dialect, ParamReport, _wait_for, retry_until
from companion.dialects.modes import ardupilot_mode_name, ardupilot_mode_number
from companion.interfaces import Link, TelemetrySource
from companion.link import CommandError

# MAV_DATA_STREAM ids and rates (Hz) for REQUEST_DATA_STREAM
_DATA_STREAMS = ((mavlink.MAV_DATA_STREAM_EXTENDED_STATUS, 2), (mavlink.MAV_DATA_STREAM_POSITION, 20),
                 (mavlink.MAV_DATA_STREAM_EXTRA1, 20), (mavlink.MAV_DATA_STREAM_EXTRA3, 2))


class ArduPilotDialect(Dialect):
    name = "ardupilot"
    autopilot_id = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    failsafe_params = ("GUID_TIMEOUT", "FS_GCS_ENABLE")
    setpoint_type_mask = MASK_POS_VEL_ACC_YAW  # 2048: a finite yaw, so it does not auto-yaw
    takeoff_with_setpoints = False
    control_mode = "GUIDED"
    hold_mode = "BRAKE"
    land_mode = "LAND"
    fc_failsafe_modes = frozenset({"RTL", "SMART_RTL", "LAND"})

    def mode_name(self, base_mode: int, custom_mode: int) -> str:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return "UNKNOWN"
        return ardupilot_mode_name(custom_mode)

    def command_mode(self, link: Link, mode: str) -> int:
        number = float(ardupilot_mode_number(mode))
        return int(link.command_long(mavlink.MAV_CMD_DO_SET_MODE, float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                                     number))

    def request_streams(self, link: Link) -> list[str]:
        sysid = link.target_system or 1
        for stream_id, rate in _DATA_STREAMS:
            link.send(mavlink.MAVLink_request_data_stream_message(sysid, 1, stream_id, rate, 1))
        return super().request_streams(link)

    def prepare_arm(self, link: Link, telemetry: TelemetrySource,
                    deadline_s: float, stop: threading.Event | None = None) -> None:
        self.set_mode(link, telemetry, "GUIDED", deadline_s, stop)

    def takeoff(self, link: Link, telemetry: TelemetrySource,
                altitude_m: float, deadline_s: float, stop: threading.Event | None = None) -> None:
        """NAV_TAKEOFF to ``altitude_m`` above home; re-arm and retry if it failed and disarmed."""
        def attempt() -> bool:
            snap = telemetry.snapshot()
            if not snap.armed:
                self.arm(link, telemetry, min(deadline_s, link.clock.now() + 5.0), stop)
            try:
                result = link.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, float(altitude_m))
            except CommandError:
                return False
            if result != mavlink.MAV_RESULT_ACCEPTED:
                return False
            # climbing: leave the remaining altitude check to the caller
            return _wait_for(lambda: telemetry.snapshot().armed, link.clock, 0.5, stop)

        retry_until(attempt, link.clock, deadline_s, 1.0, "takeoff", stop)

    def check_params(self, values: dict[str, float | None]) -> list[ParamReport]:
        out = []
        gt = values.get("GUID_TIMEOUT")
        out.append(ParamReport("GUID_TIMEOUT", gt, True,
                               "not reported" if gt is None else f"guided targets time out after {gt:g} s"))
        fs = values.get("FS_GCS_ENABLE")
        note = "not reported" if fs is None else (
            "GCS failsafe disabled: the companion's own failsafes are the only link-loss protection"
            if int(fs) == 0 else f"GCS failsafe action {fs:g}")
        out.append(ParamReport("FS_GCS_ENABLE", fs, True, note))
        return out
