"""Telemetry messages built from the vehicle state, and per-link stream scheduling (pure: no clock).

Every builder takes simulated time (``now_s``) and values; every vector is converted from the room frame
(ENU, body FLU) to MAVLink's LOCAL_NED / body FRD here, with :mod:`mission.frames` (identity alignment).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.frames import FrameAlignment, quaternion_enu_flu_to_ned_frd

from .types import Setpoint, VehicleState

_IDENTITY = FrameAlignment()

MAV_TYPE_QUADROTOR = 2
MAV_STATE_STANDBY, MAV_STATE_ACTIVE, MAV_STATE_CRITICAL = 3, 4, 5
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MAV_MODE_FLAG_SAFETY_ARMED = 1, 128
LANDED_UNDEFINED, LANDED_ON_GROUND, LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING = 0, 1, 2, 3, 4

SENSOR_GYRO, SENSOR_ACCEL, SENSOR_MAG, SENSOR_BARO = 1, 2, 4, 8
SENSOR_VISION_POSITION = 128
SENSOR_RATE_CONTROL, SENSOR_ATTITUDE, SENSOR_YAW, SENSOR_Z_CONTROL, SENSOR_XY_CONTROL = (
    1024, 2048, 4096, 8192, 16384)
SENSOR_MOTORS, SENSOR_BATTERY = 32768, 33554432
SENSOR_GEOFENCE = 0x100000  # not present; reported healthy so ground stations do not show a breach
PREARM_CHECK = 0x10000000

CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
PX4_FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255  # v1.15.0 release
AP_FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | 255  # Copter 4.5.0 release

# Message ids the scheduler knows how to build.
HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
SYS_STATUS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
BATTERY_STATUS = mavlink.MAVLINK_MSG_ID_BATTERY_STATUS
LOCAL_POSITION_NED = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
ATTITUDE_QUATERNION = mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
HOME_POSITION = mavlink.MAVLINK_MSG_ID_HOME_POSITION
EXTENDED_SYS_STATE = mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE
ALTITUDE = mavlink.MAVLINK_MSG_ID_ALTITUDE
AUTOPILOT_VERSION = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
NAMED_VALUE_INT = mavlink.MAVLINK_MSG_ID_NAMED_VALUE_INT  # "RX_DROP": inputs dropped so far (endpoint)
POSITION_TARGET_LOCAL_NED = mavlink.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED  # the position controller's target

# Default stream rates in Hz of simulated time, after PX4's mavlink "onboard" and "normal" modes
# (ATTITUDE lowered from 100 to 50 Hz to keep the Python endpoint cheap).
ONBOARD_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 1.0, SYS_STATUS: 5.0, EXTENDED_SYS_STATE: 5.0, LOCAL_POSITION_NED: 30.0, ATTITUDE: 50.0,
    ATTITUDE_QUATERNION: 50.0, HOME_POSITION: 0.5, BATTERY_STATUS: 0.5, ALTITUDE: 10.0, NAMED_VALUE_INT: 1.0,
    POSITION_TARGET_LOCAL_NED: 10.0,
}
NORMAL_RATES_HZ: dict[int, float] = {
    HEARTBEAT: 1.0, SYS_STATUS: 1.0, EXTENDED_SYS_STATE: 1.0, LOCAL_POSITION_NED: 1.0, ATTITUDE: 15.0,
    ATTITUDE_QUATERNION: 10.0, HOME_POSITION: 0.5, BATTERY_STATUS: 0.5, ALTITUDE: 1.0, NAMED_VALUE_INT: 1.0,
    POSITION_TARGET_LOCAL_NED: 1.5,
}
ARDUPILOT_RATES_HZ: dict[int, float] = {HEARTBEAT: 1.0}
# ArduPilot REQUEST_DATA_STREAM groups (MAV_DATA_STREAM_*) -> messages we can stream.
DATA_STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    1: (),  # RAW_SENSORS
    2: (SYS_STATUS, EXTENDED_SYS_STATE),  # EXTENDED_STATUS
    6: (LOCAL_POSITION_NED, HOME_POSITION),  # POSITION
    10: (ATTITUDE,),  # EXTRA1
    11: (ALTITUDE,),  # EXTRA2
    12: (BATTERY_STATUS, ATTITUDE_QUATERNION),  # EXTRA3
}


@dataclass(frozen=True)
class FlightStatus:
    """What the commander says about itself, for HEARTBEAT, SYS_STATUS and friends."""

    autopilot_id: int
    custom_mode: int
    armed: bool
    system_status: int  # MAV_STATE_*
    armable: bool
    position_valid: bool
    landed_state: int  # MAV_LANDED_STATE_*
    home_ned_m: tuple[float, float, float] | None
    battery_charge_state: int = 1  # MAV_BATTERY_CHARGE_STATE: 1 OK, 2 LOW, 3 CRITICAL
    drop_rate_comm: int = 0  # centi-percent
    target: Setpoint | None = None  # what the position controller tracks now (room frame), None when idle


def time_boot_ms(now_s: float) -> int:
    return int(now_s * 1000.0) & 0xFFFFFFFF


def heartbeat(status: FlightStatus) -> mavlink.MAVLink_message:
    base = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if status.armed else 0)
    return mavlink.MAVLink_heartbeat_message(MAV_TYPE_QUADROTOR, status.autopilot_id, base,
                                             status.custom_mode, status.system_status, 3)


def sys_status(state: VehicleState, status: FlightStatus) -> mavlink.MAVLink_message:
    sensors = (SENSOR_GYRO | SENSOR_ACCEL | SENSOR_MAG | SENSOR_BARO | SENSOR_VISION_POSITION
               | SENSOR_RATE_CONTROL | SENSOR_ATTITUDE | SENSOR_YAW | SENSOR_Z_CONTROL | SENSOR_XY_CONTROL
               | SENSOR_MOTORS | SENSOR_BATTERY)
    present = sensors | PREARM_CHECK
    health = (sensors | SENSOR_GEOFENCE) & ~(0 if status.position_valid else SENSOR_VISION_POSITION)
    if status.battery_charge_state >= 3:
        health &= ~SENSOR_BATTERY
    if status.armable:
        health |= PREARM_CHECK
    b = state.battery
    return mavlink.MAVLink_sys_status_message(
        present, present, health, 250, _clamp_u16(b.voltage_v * 1000.0), _clamp_i16(b.current_a * 100.0),
        _percent(b.remaining), status.drop_rate_comm, 0, 0, 0, 0, 0)


def battery_status(state: VehicleState, status: FlightStatus) -> mavlink.MAVLink_message:
    b = state.battery
    voltages = [_clamp_u16(b.voltage_v * 1000.0)] + [65535] * 9
    return mavlink.MAVLink_battery_status_message(
        0, 1, 1, 32767, voltages, _clamp_i16(b.current_a * 100.0), int(b.consumed_mah),
        int(b.energy_used_j / 100.0), _percent(b.remaining), 0, status.battery_charge_state)


def local_position_ned(now_s: float, position_m: np.ndarray, velocity_m_s: np.ndarray
                       ) -> mavlink.MAVLink_message:
    """LOCAL_POSITION_NED from a room-frame position and velocity (the estimate, noise already added)."""
    p = _IDENTITY.room_to_local_ned(position_m)
    v = _IDENTITY.room_vector_to_ned(velocity_m_s)
    return mavlink.MAVLink_local_position_ned_message(time_boot_ms(now_s), *(float(c) for c in p),
                                                      *(float(c) for c in v))


def _ned_quaternion_and_rates(state: VehicleState) -> tuple[np.ndarray, tuple[float, float, float]]:
    q = quaternion_enu_flu_to_ned_frd(state.quaternion_wxyz)
    p, q_rate, r = (float(c) for c in state.body_rates_rad_s)
    return q, (p, -q_rate, -r)  # FLU -> FRD rates


def euler_from_quaternion(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (ZYX, rad) of a body -> world quaternion."""
    w, x, y, z = (float(c) for c in q_wxyz)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def attitude(now_s: float, state: VehicleState) -> mavlink.MAVLink_message:
    q, rates = _ned_quaternion_and_rates(state)
    return mavlink.MAVLink_attitude_message(time_boot_ms(now_s), *euler_from_quaternion(q), *rates)


def attitude_quaternion(now_s: float, state: VehicleState) -> mavlink.MAVLink_message:
    q, rates = _ned_quaternion_and_rates(state)
    return mavlink.MAVLink_attitude_quaternion_message(time_boot_ms(now_s), *(float(c) for c in q), *rates)


def home_position(now_s: float, home_ned_m: tuple[float, float, float]) -> mavlink.MAVLink_message:
    """HOME_POSITION in LOCAL_NED; no GPS indoors, so latitude/longitude/altitude are 0."""
    x, y, z = home_ned_m
    return mavlink.MAVLink_home_position_message(0, 0, int(-z * 1000.0), x, y, z, [1.0, 0.0, 0.0, 0.0],
                                                 0.0, 0.0, 0.0, int(now_s * 1e6))


def extended_sys_state(status: FlightStatus) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_extended_sys_state_message(0, status.landed_state)


def altitude(now_s: float, position_m: np.ndarray, home_ned_m: tuple[float, float, float] | None
             ) -> mavlink.MAVLink_message:
    up = float(position_m[2])
    home_up = -home_ned_m[2] if home_ned_m is not None else 0.0
    return mavlink.MAVLink_altitude_message(int(now_s * 1e6), up, up, up, up - home_up, math.nan, up)


# POSITION_TARGET_TYPEMASK bits: x y z, vx vy vz, ax ay az, (force), yaw, yaw rate
_IGNORE_POSITION, _IGNORE_VELOCITY, _IGNORE_ACCEL = 0x7, 0x38, 0x1C0
_IGNORE_YAW, _IGNORE_YAW_RATE = 0x400, 0x800


def position_target_local_ned(now_s: float, target: Setpoint) -> mavlink.MAVLink_message:
    """POSITION_TARGET_LOCAL_NED of the position controller's target, as PX4 streams its
    vehicle_local_position_setpoint: uncontrolled fields NaN and flagged ignored in the type mask."""
    mask = 0
    parts: list[float] = []
    for vec, bits, convert in ((target.position_m, _IGNORE_POSITION, _IDENTITY.room_to_local_ned),
                               (target.velocity_m_s, _IGNORE_VELOCITY, _IDENTITY.room_vector_to_ned),
                               (target.acceleration_m_s2, _IGNORE_ACCEL, _IDENTITY.room_vector_to_ned)):
        if vec is None:
            mask |= bits
            parts += [math.nan] * 3
        else:
            parts += [float(c) for c in convert(np.asarray(vec, dtype=float))]
    yaw = math.nan
    if target.yaw_rad is None:
        mask |= _IGNORE_YAW
    else:
        yaw = _IDENTITY.room_yaw_to_ned(target.yaw_rad)
    yaw_rate = math.nan
    if target.yaw_rate_rad_s is None:
        mask |= _IGNORE_YAW_RATE
    else:
        yaw_rate = -float(target.yaw_rate_rad_s)  # ENU counter-clockwise -> NED clockwise
    return mavlink.MAVLink_position_target_local_ned_message(time_boot_ms(now_s), mavlink.MAV_FRAME_LOCAL_NED,
                                                             mask, *parts, yaw, yaw_rate)


def statustext(severity: int, text: str) -> mavlink.MAVLink_message:
    """STATUSTEXT (severity MAV_SEVERITY_*, text truncated to 50 bytes)."""
    return mavlink.MAVLink_statustext_message(severity, text.encode("utf-8", "replace")[:50])


def proximity_counter(now_s: float, received: int) -> mavlink.MAVLink_message:
    """NAMED_VALUE_INT "PRX_RX": OBSTACLE_DISTANCE and DISTANCE_SENSOR messages received so far."""
    return mavlink.MAVLink_named_value_int_message(time_boot_ms(now_s), b"PRX_RX", int(received) & 0x7FFFFFFF)


def rx_drop_counter(now_s: float, dropped: int) -> mavlink.MAVLink_message:
    """NAMED_VALUE_INT "RX_DROP": malformed, truncated, unsigned, foreign and rejected inputs so far."""
    return mavlink.MAVLink_named_value_int_message(time_boot_ms(now_s), b"RX_DROP", int(dropped) & 0x7FFFFFFF)


def autopilot_version(autopilot_id: int) -> mavlink.MAVLink_message:
    px4 = autopilot_id == 12
    caps = CAPABILITIES | (mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE if px4
                           else mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)
    version = PX4_FLIGHT_SW_VERSION if px4 else AP_FLIGHT_SW_VERSION
    return mavlink.MAVLink_autopilot_version_message(caps, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                     0, 0, 0x5349544C53494D31)  # uid "SITLSIM1"


def build(msg_id: int, now_s: float, state: VehicleState, status: FlightStatus,
          reported_position_m: np.ndarray | None = None) -> mavlink.MAVLink_message | None:
    """Build a streamed message by id, or None if it cannot be sent now (e.g. no position yet)."""
    pos = state.position_m if reported_position_m is None else reported_position_m
    if msg_id == HEARTBEAT:
        return heartbeat(status)
    if msg_id == SYS_STATUS:
        return sys_status(state, status)
    if msg_id == BATTERY_STATUS:
        return battery_status(state, status)
    if msg_id == LOCAL_POSITION_NED:
        return local_position_ned(now_s, pos, state.velocity_m_s) if status.position_valid else None
    if msg_id == ATTITUDE:
        return attitude(now_s, state)
    if msg_id == ATTITUDE_QUATERNION:
        return attitude_quaternion(now_s, state)
    if msg_id == HOME_POSITION:
        return home_position(now_s, status.home_ned_m) if status.home_ned_m is not None else None
    if msg_id == EXTENDED_SYS_STATE:
        return extended_sys_state(status)
    if msg_id == ALTITUDE:
        return altitude(now_s, pos, status.home_ned_m) if status.position_valid else None
    if msg_id == AUTOPILOT_VERSION:
        return autopilot_version(status.autopilot_id)
    if msg_id == POSITION_TARGET_LOCAL_NED:
        return position_target_local_ned(now_s, status.target) if status.target is not None else None
    return None


STREAMABLE = frozenset(ONBOARD_RATES_HZ) | {AUTOPILOT_VERSION}


MIN_INTERVAL_S = 0.005  # at most 200 Hz per message (PX4 caps rates by link bandwidth)


class StreamScheduler:
    """Which streamed messages are due on one link, in simulated time."""

    def __init__(self, rates_hz: dict[int, float]) -> None:
        self._defaults = dict(rates_hz)
        self._interval_s: dict[int, float] = {m: 1.0 / r for m, r in rates_hz.items() if r > 0}
        self._next_s: dict[int, float] = {}

    def interval_s(self, msg_id: int) -> float | None:
        return self._interval_s.get(msg_id)

    def set_interval_us(self, msg_id: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 stops, 0 restores the default, > 0 sets the interval."""
        if msg_id not in STREAMABLE or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            self._interval_s.pop(msg_id, None)
        elif interval_us == 0:
            rate = self._defaults.get(msg_id, 0.0)
            if rate > 0:
                self._interval_s[msg_id] = 1.0 / rate
            else:
                self._interval_s.pop(msg_id, None)
        else:
            self._interval_s[msg_id] = max(interval_us * 1e-6, MIN_INTERVAL_S)
        self._next_s.pop(msg_id, None)
        return True

    def set_rate_hz(self, msg_id: int, rate_hz: float) -> None:
        if rate_hz <= 0:
            self._interval_s.pop(msg_id, None)
        else:
            self._interval_s[msg_id] = 1.0 / rate_hz
        self._next_s.pop(msg_id, None)

    def due(self, now_s: float) -> list[int]:
        """Messages due at ``now_s``; each is rescheduled one interval later (without bursts)."""
        out = []
        for msg_id, interval in self._interval_s.items():
            nxt = self._next_s.get(msg_id, now_s)
            if now_s >= nxt:
                out.append(msg_id)
                nxt += interval
                self._next_s[msg_id] = nxt if nxt > now_s else now_s + interval
        return out


def _clamp_u16(v: float) -> int:
    return int(min(max(v, 0.0), 65534.0)) if math.isfinite(v) else 65535


def _clamp_i16(v: float) -> int:
    return int(min(max(v, -32767.0), 32767.0)) if math.isfinite(v) else -1


def _percent(fraction: float) -> int:
    return int(round(min(max(fraction, 0.0), 1.0) * 100.0)) if math.isfinite(fraction) else -1
