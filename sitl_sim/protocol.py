"""What the commander, its message handlers and the links share (pure, no behaviour).

The MAVLink result and command numbers the commander emulates, its configuration, its counters and the
per-link session. It sits below both :mod:`sitl_sim.commander` (the state machine) and
:mod:`sitl_sim.handlers` (the message dispatch above it), so neither imports the other backwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from . import telemetry as tm
from .modes import PX4, Dialect

ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
DENIED = mavlink.MAV_RESULT_DENIED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
FAILED = mavlink.MAV_RESULT_FAILED
FORCE_MAGIC = 21196  # MAV_CMD_COMPONENT_ARM_DISARM param2: arm/disarm without checks
SEV_CRITICAL = mavlink.MAV_SEVERITY_CRITICAL
SEV_WARNING = mavlink.MAV_SEVERITY_WARNING
SEV_NOTICE = mavlink.MAV_SEVERITY_NOTICE
SEV_INFO = mavlink.MAV_SEVERITY_INFO

CMD_NAV_RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
CMD_NAV_LAND = mavlink.MAV_CMD_NAV_LAND
CMD_NAV_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
CMD_DO_SET_MODE = mavlink.MAV_CMD_DO_SET_MODE
CMD_DO_REPOSITION = mavlink.MAV_CMD_DO_REPOSITION
CMD_GET_HOME_POSITION = mavlink.MAV_CMD_GET_HOME_POSITION
CMD_ARM_DISARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
CMD_INJECT_FAILURE = mavlink.MAV_CMD_INJECT_FAILURE
CMD_SET_MESSAGE_INTERVAL = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
CMD_REQUEST_MESSAGE = mavlink.MAV_CMD_REQUEST_MESSAGE
CMD_REQUEST_CAPABILITIES = mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES


@dataclass(frozen=True)
class CommanderConfig:
    """The emulated autopilot: dialect, estimator start-up time (simulated s) and MAVLink identity."""

    dialect: Dialect = PX4
    estimator_init_s: float = 2.0  # the position estimate is valid this long after boot
    system_id: int = 1  # PX4 SITL instance N: N + 1
    component_id: int = 1


@dataclass
class LinkSession:
    """Per-link state the commander keeps: stream rates and who is on the other side."""

    name: str
    scheduler: tm.StreamScheduler
    last_gcs_heartbeat_s: float | None = None


@dataclass
class Counters:
    foreign_target: int = 0  # messages for another system/component
    bad_setpoints: int = 0  # rejected SET_POSITION_TARGET_LOCAL_NED
    bad_commands: int = 0  # absurd command parameters (NaN, out of range)
    unsupported_commands: int = 0
    proximity_received: int = 0  # OBSTACLE_DISTANCE / DISTANCE_SENSOR received (a companion forwarding its sensor)
    by_reason: dict[str, int] = field(default_factory=dict)
