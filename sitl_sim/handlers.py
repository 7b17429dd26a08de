"""MAVLink message and command dispatch for the :class:`~sitl_sim.commander.Commander` (pure).

The layer above the commander: the endpoint hands each decoded message to :func:`handle_message`, which
calls the commander's state machine and returns the replies.

COMMAND_LONG and COMMAND_INT share one table; every command gets exactly one COMMAND_ACK addressed to
the sender (UNSUPPORTED for what is not emulated). Messages for another system or component are dropped
and counted.
"""

from __future__ import annotations

import math
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from . import telemetry as tm
from .commander import Commander
from .modes import Mode, px4_split
from .offboard import LocalNedTarget
from .protocol import (
    ACCEPTED,
    CMD_ARM_DISARM,
    CMD_DO_SET_MODE,
    CMD_GET_HOME_POSITION,
    CMD_INJECT_FAILURE,
    CMD_NAV_LAND,
    CMD_NAV_RTL,
    CMD_NAV_TAKEOFF,
    CMD_REQUEST_CAPABILITIES,
    CMD_REQUEST_MESSAGE,
    CMD_SET_MESSAGE_INTERVAL,
    DENIED,
    FAILED,
    FORCE_MAGIC,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    UNSUPPORTED,
    LinkSession,
)

Msg: TypeAlias = Any  # decoded pymavlink messages carry their fields as dynamic attributes
MAV_TYPE_GCS = 6
MAX_TAKEOFF_ALT_M = 100.0  # NAV_TAKEOFF param7 beyond this is absurd for an indoor vehicle: DENIED
_REQUESTABLE = tm.STREAMABLE | {mavlink.MAVLINK_MSG_ID_HOME_POSITION}


def _for_us(c: Commander, msg: Msg) -> bool:
    ts = getattr(msg, "target_system", 0)
    tc = getattr(msg, "target_component", 0)
    ok = ts in (0, c.config.system_id) and tc in (0, c.config.component_id)
    if not ok:
        c.counters.foreign_target += 1
    return ok


def handle_message(c: Commander, msg: Msg, now_s: float, link: LinkSession) -> list[Msg]:
    """React to one decoded message (simulated time ``now_s``); return the replies for its link."""
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        if msg.get_srcSystem() != c.config.system_id or msg.type == MAV_TYPE_GCS:
            c.note_gcs_heartbeat(now_s, link)
        return []
    if kind in ("OBSTACLE_DISTANCE", "DISTANCE_SENSOR"):
        c.counters.proximity_received += 1  # PX4 / ArduPilot would feed their avoidance; counted here
        return []
    if kind == "TIMESYNC":
        if msg.tc1 == 0:
            return [mavlink.MAVLink_timesync_message(int(now_s * 1e9), msg.ts1)]
        return []
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        if not _for_us(c, msg):
            return []
        return _command(c, msg, now_s, link)
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        if _for_us(c, msg):
            c.position_target(LocalNedTarget.from_message(msg), now_s)
        return []
    if kind == "SET_MODE":
        if msg.target_system not in (0, c.config.system_id):
            c.counters.foreign_target += 1
            return []
        main, sub = _split_custom_mode(c, msg.custom_mode)
        mode = c.dialect.mode_from_request(main, sub)
        if mode is not None:
            c.set_mode(mode, now_s, main if not c.dialect.is_px4 else None)
        return []
    if kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
        if not _for_us(c, msg):
            return []
        return _params(c, msg)
    if kind == "REQUEST_DATA_STREAM":
        if _for_us(c, msg):
            _data_stream(c, msg, link)
        return []
    return []


def _split_custom_mode(c: Commander, custom_mode: int) -> tuple[int, int]:
    return px4_split(custom_mode) if c.dialect.is_px4 else (custom_mode, 0)


def _ack(msg: Msg, command: int, result: int) -> Msg:
    return mavlink.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(),
                                               msg.get_srcComponent())


def _command_params(msg: Msg) -> list[float]:
    if msg.get_type() == "COMMAND_INT":
        return [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]
    return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]


def _command(c: Commander, msg: Msg, now_s: float, link: LinkSession) -> list[Msg]:
    cmd = int(msg.command)
    p = _command_params(msg)
    extra: list[Msg] = []
    result = UNSUPPORTED
    if cmd == CMD_ARM_DISARM:
        result = _arm_disarm(c, p, now_s)
    elif cmd == CMD_NAV_TAKEOFF:
        result = _takeoff(c, p[6], now_s)
    elif cmd == CMD_NAV_LAND:
        result = c.set_mode(Mode.LAND, now_s)
    elif cmd == CMD_NAV_RTL:
        result = c.set_mode(Mode.RTL, now_s)
    elif cmd == CMD_DO_SET_MODE:
        result = _do_set_mode(c, p, now_s)
    elif cmd in (CMD_REQUEST_MESSAGE, CMD_REQUEST_CAPABILITIES, CMD_GET_HOME_POSITION):
        if cmd == CMD_REQUEST_MESSAGE:
            msg_id = int(p[0]) if math.isfinite(p[0]) else -1
        elif cmd == CMD_REQUEST_CAPABILITIES:
            msg_id = tm.AUTOPILOT_VERSION if p[0] == 1 else -1
        else:
            msg_id = tm.HOME_POSITION
        reply = None
        if msg_id in _REQUESTABLE:
            reply = tm.build(msg_id, now_s, c.vehicle.state, c.status(now_s))
        result = ACCEPTED if reply is not None else DENIED
        if reply is None:
            c.counters.bad_commands += 0 if msg_id in _REQUESTABLE else 1
        else:
            extra.append(reply)
    elif cmd == CMD_INJECT_FAILURE and c.dialect.is_px4:
        if not all(math.isfinite(v) for v in p[:3]):
            c.counters.bad_commands += 1
            result = DENIED
        elif c.params.get("SYS_FAILURE_EN") != 1:
            result = DENIED
        else:
            result = ACCEPTED if _inject_failure(c, int(p[0]), int(p[1]), int(p[2])) else UNSUPPORTED
    elif cmd == CMD_SET_MESSAGE_INTERVAL:
        ok = math.isfinite(p[0]) and math.isfinite(p[1]) and link.scheduler.set_interval_us(int(p[0]), p[1])
        result = ACCEPTED if ok else DENIED
        if not ok:
            c.counters.bad_commands += 1
    else:
        c.counters.unsupported_commands += 1
    return [_ack(msg, cmd, result), *extra]


def _inject_failure(c: Commander, unit: int, failure_type: int, instance: int) -> bool:
    """MAV_CMD_INJECT_FAILURE: motors (unit 101) and the position estimate (GPS 4 / VIO 6); type 0
    restores, type 1 (OFF) fails. Returns False for what is not emulated."""
    if failure_type not in (0, 1):
        return False
    off = failure_type == 1
    if unit == 101:
        motors = set(range(4)) if instance == 0 else {instance - 1} if 1 <= instance <= 4 else None
        if motors is None:
            return False
        c.motors_off = c.motors_off | motors if off else c.motors_off - motors
    elif unit in (4, 6):
        c.position_lost = off
        if not off and c.failsafe == "position lost":
            c.failsafe = None
    else:
        return False
    what = {101: f"motor {instance or 'all'}", 4: "position (GPS)", 6: "position (VIO)"}[unit]
    c.announce(SEV_WARNING, f"fault: {what} {'off' if off else 'restored'} (injected)")
    return True


def _arm_disarm(c: Commander, p: list[float], now_s: float) -> int:
    if p[0] not in (0.0, 1.0):
        c.counters.bad_commands += 1
        return DENIED
    forced = p[1] == FORCE_MAGIC
    if p[0] == 1.0:
        if c.armed:
            return ACCEPTED
        if not forced:
            if not c.on_ground():
                c.announce(SEV_WARNING, "Arming denied: not landed")
                return DENIED
            reason = c.arming_denial(now_s)
            if reason is not None:
                c.announce(SEV_WARNING, f"Arming denied: {reason}")
                return TEMPORARILY_REJECTED
        c.arm(now_s)
        return ACCEPTED
    if not c.armed:
        return ACCEPTED
    if not forced and not c.on_ground():
        c.announce(SEV_WARNING, "Disarming denied: not landed")
        return DENIED
    c.disarm("forced" if forced else "external command")
    return ACCEPTED


def _takeoff(c: Commander, altitude_m: float, now_s: float) -> int:
    if not c.position_valid(now_s):
        if c.dialect.is_px4:
            return TEMPORARILY_REJECTED
        if c.armed:
            c.disarm("takeoff failed: no position")
        return FAILED
    if not math.isfinite(altitude_m):
        altitude_m = math.nan
    elif not -10.0 <= altitude_m <= MAX_TAKEOFF_ALT_M:
        c.counters.bad_commands += 1
        return DENIED
    if c.dialect.is_px4:
        if c.armed and not c.on_ground():
            return DENIED
        result = c.set_mode(Mode.TAKEOFF, now_s)
        if result == ACCEPTED and c.armed:
            c._start_takeoff(now_s, altitude_m if math.isfinite(altitude_m) else None)
        elif result == ACCEPTED:
            c.pending_takeoff_alt_m = altitude_m
        return result
    # ArduPilot: GUIDED, armed, on the ground; param7 is the altitude above home
    if not c.armed or c.mode != Mode.OFFBOARD or not c.on_ground() or not math.isfinite(altitude_m):
        return FAILED
    c._start_takeoff(now_s, float(c.home_m[2]) + altitude_m)
    return ACCEPTED


def _do_set_mode(c: Commander, p: list[float], now_s: float) -> int:
    if not all(math.isfinite(v) for v in p[:3]):
        c.counters.bad_commands += 1
        return DENIED
    base = int(p[0])
    if not base & 1:
        return UNSUPPORTED  # only custom modes are emulated
    mode = c.dialect.mode_from_request(int(p[1]), int(p[2]))
    if mode is None:
        c.counters.bad_commands += 1
        return DENIED
    return c.set_mode(mode, now_s, int(p[1]) if not c.dialect.is_px4 else None)


def _param_value(c: Commander, name: str) -> Msg:
    value, type_id = c.params.wire_value(name)
    return mavlink.MAVLink_param_value_message(name.encode(), value, type_id, len(c.params),
                                               c.params.index(name))


def _params(c: Commander, msg: Msg) -> list[Msg]:
    kind = msg.get_type()
    if kind == "PARAM_REQUEST_LIST":
        return [_param_value(c, n) for n in c.params.names()]
    name = _param_name(msg.param_id)
    if kind == "PARAM_REQUEST_READ":
        if msg.param_index >= 0:
            by_index = c.params.name_at(int(msg.param_index))
            name = by_index or ""
        return [_param_value(c, name)] if name in c.params else []
    if name not in c.params:
        c.params.rejected += 1
        return []
    c.params.set_from_wire(name, float(msg.param_value), int(msg.param_type))
    return [_param_value(c, name)]  # echo: the new value, or the unchanged one if refused


def _param_name(raw: object) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def _data_stream(c: Commander, msg: Msg, link: LinkSession) -> None:
    """ArduPilot's REQUEST_DATA_STREAM (PX4 ignores it)."""
    if c.dialect.is_px4:
        return
    groups = tm.DATA_STREAM_GROUPS if msg.req_stream_id == 0 else {
        msg.req_stream_id: tm.DATA_STREAM_GROUPS.get(msg.req_stream_id, ())}
    rate = float(msg.req_message_rate) if msg.start_stop else 0.0
    for ids in groups.values():
        for msg_id in ids:
            link.scheduler.set_rate_hz(msg_id, rate)
