"""The interface every autopilot adapter implements, plus the retry helpers they share.

An adapter knows the autopilot's mode numbers, how to enter the companion-controlled mode (PX4 OFFBOARD,
ArduPilot GUIDED), its hold and land modes, how to arm and take off, which telemetry to ask for and which
failsafe parameters matter. It talks to a :class:`companion.interfaces.Link` and never opens sockets.
The dialects are the only place (with :mod:`companion.link` itself) that builds raw MAVLink commands;
the mission reaches them through :class:`companion.actions.VehicleActions`.
"""

from __future__ import annotations

import logging
import threading
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

from companion.clock import Clock
from companion.interfaces import Link, TelemetrySource
from companion.link import CommandError
from companion.telemetry import WANTED_STREAMS, Snapshot

log = logging.getLogger(__name__)

# type_mask ignore bits of SET_POSITION_TARGET_LOCAL_NED
IGNORE_POS = 1 | 2 | 4
IGNORE_VEL = 8 | 16 | 32
IGNORE_ACC = 64 | 128 | 256
IGNORE_YAW = 1024
IGNORE_YAW_RATE = 2048
MASK_POS_VEL_ACC_YAW = IGNORE_YAW_RATE  # 2048
MASK_POS_VEL_YAW = IGNORE_ACC | IGNORE_YAW_RATE  # 2496, what MAVSDK sends


class DialectError(Exception):
    """The autopilot refused or never did what the adapter asked (one-line ``str``)."""


@dataclass(frozen=True)
class ParamReport:
    """A failsafe parameter as read from the flight controller, with our verdict."""

    name: str
    value: float | None
    ok: bool
    note: str


def retry_until(action: Callable[[], bool], clock: Clock, deadline_s: float, period_s: float, what: str,
                stop: threading.Event | None = None) -> None:
    """Call ``action`` every ``period_s`` until it returns True or ``deadline_s`` (clock time) passes."""
    last_error = ""
    while True:
        started = clock.now()
        try:
            if action():
                return
        except CommandError as exc:
            last_error = f": {exc}"
        if stop is not None and stop.is_set():
            raise DialectError(f"{what}: interrupted")
        if clock.now() >= deadline_s:
            raise DialectError(f"{what}: gave up at the deadline{last_error}")
        clock.sleep_until(min(deadline_s, started + period_s), stop)


class Dialect(ABC):
    name: str = ""
    autopilot_id: int = 0
    failsafe_params: tuple[str, ...] = ()
    setpoint_type_mask: int = MASK_POS_VEL_ACC_YAW
    takeoff_with_setpoints: bool = True  # PX4: offboard climb; ArduPilot: NAV_TAKEOFF in GUIDED
    control_mode: str = ""  # the mode name in which the companion flies
    hold_mode: str = ""
    land_mode: str = ""
    fc_failsafe_modes: frozenset[str] = frozenset()

    @abstractmethod
    def mode_name(self, base_mode: int, custom_mode: int) -> str: ...

    @abstractmethod
    def command_mode(self, link: Link, mode: str) -> int:
        """Send the mode command once (no waiting for the HEARTBEAT to show it); return MAV_RESULT."""

    def request_disarm(self, link: Link) -> int:
        """Send one disarm command (no waiting); return MAV_RESULT. Raises CommandError without an ACK."""
        return int(link.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0))

    def request_streams(self, link: Link) -> list[str]:
        """Ask for every stream the companion needs on this link; return the ones refused."""
        refused = []
        for msg_id, rate_hz in WANTED_STREAMS:
            try:
                result = link.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id),
                                           float(int(1e6 / rate_hz)), timeout_s=0.3, retries=1)
                if result != mavlink.MAV_RESULT_ACCEPTED:
                    refused.append(f"{msg_id}:{result}")
            except CommandError:
                refused.append(f"{msg_id}:no ack")
        return refused

    def is_control_mode(self, snap: Snapshot) -> bool:
        return snap.mode == self.control_mode

    def is_fc_failsafe(self, snap: Snapshot) -> bool:
        """The flight controller switched to its own failsafe (mode or system_status CRITICAL/EMERGENCY)."""
        return snap.mode in self.fc_failsafe_modes or snap.system_status in (
            mavlink.MAV_STATE_CRITICAL, mavlink.MAV_STATE_EMERGENCY)

    def set_mode(self, link: Link, telemetry: TelemetrySource,
                 mode: str, deadline_s: float, stop: threading.Event | None = None) -> None:
        """Command ``mode`` and wait until the HEARTBEAT shows it, retrying until ``deadline_s``."""

        def attempt() -> bool:
            if telemetry.snapshot().mode == mode:
                return True
            result = self.command_mode(link, mode)
            if result not in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS):
                log.info("%s: mode %s refused (result %d)", self.name, mode, result)
                return False
            return _wait_for(lambda: telemetry.snapshot().mode == mode, link.clock, 1.5, stop)

        retry_until(attempt, link.clock, deadline_s, 0.5, f"switch to {mode}", stop)

    def arm(self, link: Link, telemetry: TelemetrySource,
            deadline_s: float, stop: threading.Event | None = None) -> None:
        def attempt() -> bool:
            if telemetry.snapshot().armed:
                return True
            result = link.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            if result != mavlink.MAV_RESULT_ACCEPTED:
                log.info("%s: arm refused (result %d)", self.name, result)
                return False
            return _wait_for(lambda: telemetry.snapshot().armed, link.clock, 1.5, stop)

        retry_until(attempt, link.clock, deadline_s, 1.0, "arm", stop)

    def disarm(self, link: Link, telemetry: TelemetrySource,
               deadline_s: float, stop: threading.Event | None = None) -> None:
        def attempt() -> bool:
            if not telemetry.snapshot().armed:
                return True
            self.request_disarm(link)
            return _wait_for(lambda: not telemetry.snapshot().armed, link.clock, 1.5, stop)

        retry_until(attempt, link.clock, deadline_s, 0.5, "disarm", stop)

    def prepare_arm(self, link: Link, telemetry: TelemetrySource,
                    deadline_s: float, stop: threading.Event | None = None) -> None:
        """Put the vehicle into the mode it should be armed in (default: leave the mode as it is)."""
        return None

    def takeoff(self, link: Link, telemetry: TelemetrySource,
                altitude_m: float, deadline_s: float, stop: threading.Event | None = None) -> None:
        """Autopilot-driven takeoff (only for dialects with ``takeoff_with_setpoints = False``)."""
        raise DialectError(f"{self.name}: takeoff is flown with setpoints")

    def check_params(self, values: dict[str, float | None]) -> list[ParamReport]:
        return [ParamReport(n, values.get(n), True, "") for n in self.failsafe_params]

    def read_failsafe_params(self, link: Link) -> list[ParamReport]:
        values = {name: link.read_param(name, timeout_s=0.7) for name in self.failsafe_params}
        return self.check_params(values)


def _wait_for(cond: Callable[[], bool], clock: Clock, timeout_s: float,
              stop: threading.Event | None = None) -> bool:
    deadline = clock.now() + timeout_s
    while not cond():
        if clock.now() >= deadline or (stop is not None and stop.is_set()):
            return False
        clock.sleep_until(min(deadline, clock.now() + 0.05), stop)
    return True
