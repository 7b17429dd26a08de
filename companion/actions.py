"""Vehicle actions: the one facade the mission uses to command the flight controller.

Like MAVSDK's Action plugin (arm, takeoff, hold, land, disarm) plus the mode switch into the companion's
control mode (PX4 OFFBOARD, ArduPilot GUIDED). Each call goes through the autopilot's dialect
(:mod:`companion.dialects`); no other part of the mission builds a MAVLink command. Timeouts are
relative seconds; the blocking calls give up early when ``stop`` is set and raise
:class:`~companion.dialects.base.DialectError` (one line) when the autopilot never did it.
"""

from __future__ import annotations

import threading

from companion.clock import Clock
from companion.dialects.base import Dialect, ParamReport
from companion.interfaces import Link, TelemetrySource


class VehicleActions:
    def __init__(self, link: Link, telemetry: TelemetrySource, dialect: Dialect, clock: Clock,
                 stop: threading.Event):
        self.link = link
        self.telemetry = telemetry
        self.dialect = dialect
        self.clock = clock
        self.stop = stop

    # ------------------------------------------------------------------ what the autopilot is

    @property
    def name(self) -> str:
        return self.dialect.name

    @property
    def control_mode(self) -> str:
        """The mode in which the companion's setpoints fly the vehicle."""
        return self.dialect.control_mode

    @property
    def land_mode(self) -> str:
        return self.dialect.land_mode

    @property
    def fc_failsafe_modes(self) -> frozenset[str]:
        return self.dialect.fc_failsafe_modes

    @property
    def takeoff_with_setpoints(self) -> bool:
        """True: the climb is flown with setpoints (PX4); False: the autopilot's own takeoff (ArduPilot)."""
        return self.dialect.takeoff_with_setpoints

    # ------------------------------------------------------------------ set-up

    def request_streams(self) -> list[str]:
        """Ask for the telemetry the companion needs; returns the streams refused."""
        return self.dialect.request_streams(self.link)

    def read_failsafe_params(self) -> list[ParamReport]:
        return self.dialect.read_failsafe_params(self.link)

    # ------------------------------------------------------------------ blocking actions

    def _deadline(self, timeout_s: float) -> float:
        return self.clock.now() + timeout_s

    def prepare_arm(self, timeout_s: float) -> None:
        """Enter the mode the dialect arms in (PX4 AUTO.LOITER, ArduPilot GUIDED)."""
        self.dialect.prepare_arm(self.link, self.telemetry, self._deadline(timeout_s), self.stop)

    def arm(self, timeout_s: float) -> None:
        self.dialect.arm(self.link, self.telemetry, self._deadline(timeout_s), self.stop)

    def start_control(self, timeout_s: float) -> None:
        """Switch to the companion's control mode (PX4 OFFBOARD, ArduPilot GUIDED) and see it confirmed."""
        self.dialect.set_mode(self.link, self.telemetry, self.control_mode, self._deadline(timeout_s), self.stop)

    def takeoff(self, altitude_m: float, timeout_s: float) -> None:
        """Autopilot-driven takeoff to ``altitude_m`` above the ground (dialects without setpoint climbs)."""
        self.dialect.takeoff(self.link, self.telemetry, altitude_m, self._deadline(timeout_s), self.stop)

    def hold(self, timeout_s: float) -> None:
        """The autopilot's own hold mode (PX4 AUTO.LOITER, ArduPilot BRAKE)."""
        self.dialect.set_mode(self.link, self.telemetry, self.dialect.hold_mode, self._deadline(timeout_s),
                              self.stop)

    def land(self, timeout_s: float) -> None:
        """Command the land mode and wait until the HEARTBEAT shows it (does not wait for touchdown)."""
        self.dialect.set_mode(self.link, self.telemetry, self.land_mode, self._deadline(timeout_s))

    def disarm(self, timeout_s: float) -> None:
        self.dialect.disarm(self.link, self.telemetry, self._deadline(timeout_s), self.stop)

    # ------------------------------------------------------------------ one-shot requests (no waiting)

    def request_land(self) -> int:
        """Send the land-mode command once; returns MAV_RESULT, raises CommandError without an ACK."""
        return self.dialect.command_mode(self.link, self.land_mode)

    def request_disarm(self) -> int:
        """Send one disarm command; returns MAV_RESULT, raises CommandError without an ACK."""
        return self.dialect.request_disarm(self.link)
