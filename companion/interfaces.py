"""The core interfaces as Protocols: what the mission needs from a link, telemetry, a planner and a plan.

The concrete types are :class:`companion.link.MavLink`, :class:`companion.telemetry.Telemetry`,
:func:`companion.planning.plan_leg` (or any callable with its signature) and ``mission.planner``'s
``PlanResult``; tests pass fakes that satisfy the same Protocols. The clock Protocol lives in
:mod:`companion.clock`; the dialect interface in :mod:`companion.dialects.base`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from companion.clock import Clock

if TYPE_CHECKING:
    from companion.config import PlannerSettings
    from companion.link import LinkStats
    from companion.setpoints import Trajectory
    from companion.telemetry import Snapshot
    from mission.frames import FrameAlignment
    from mission.roommap import RoomMap
    from mission.safety import SafetyProfile

Vec3 = tuple[float, float, float]


class Link(Protocol):
    """A MAVLink connection to one flight controller (``companion.link.MavLink``)."""

    url: str
    clock: Clock
    target_system: int | None

    def stats(self) -> LinkStats: ...

    def send(self, msg: Any) -> bool:
        """Pack and send one pymavlink message; False if the transport failed."""
        ...

    def command_long(self, command: int, *params: float, timeout_s: float = 0.5, retries: int = 3) -> int:
        """COMMAND_LONG with ACK matching; returns MAV_RESULT, raises CommandError without an ACK."""
        ...

    def read_param(self, name: str, timeout_s: float = 1.0, retries: int = 2) -> float | None: ...


class TelemetrySource(Protocol):
    """The latest telemetry frozen into a Snapshot (``companion.telemetry.Telemetry``)."""

    alignment: FrameAlignment

    def snapshot(self, now: float | None = None) -> Snapshot: ...


class Plan(Protocol):
    """A feasible path (``mission.planner.PlanResult`` or ``companion.planning.StraightPlan``)."""

    @property
    def path(self) -> np.ndarray:
        """(N, 3) room-frame waypoints, metres."""
        ...

    @property
    def trajectory(self) -> Trajectory: ...

    @property
    def length_m(self) -> float: ...

    @property
    def energy_j(self) -> float: ...

    @property
    def elapsed_s(self) -> float: ...

    @property
    def min_clearance_m(self) -> float: ...

    def to_json_dict(self) -> dict[str, Any]: ...


class Planner(Protocol):
    """Plans one leg; raises ``companion.planning.PlanningError`` when there is no feasible path."""

    def __call__(self, room_map: RoomMap, start_m: Vec3, goal_m: Vec3, settings: PlannerSettings,
                 profile: SafetyProfile, *, replan: bool = False) -> Plan: ...
