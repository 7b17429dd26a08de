"""The mission status that the daemon publishes and the console draws.

One frozen value, built by the executor from its telemetry snapshot and mission state, sent as JSON over
the control socket (``{"cmd": "status"}``) and in the event stream. Vectors are in the room frame (ENU,
metres); angles for humans are in degrees and say so in their names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class LinkStatus:
    connected: bool = False
    url: str = ""
    dialect: str = ""  # "px4" | "ardupilot"
    loss_pct: float = 0.0
    latency_ms: float | None = None
    signing: bool = False
    heartbeat_age_s: float | None = None


@dataclass(frozen=True)
class VehicleStatus:
    mode: str = "UNKNOWN"
    armed: bool = False
    landed_state: str = "UNKNOWN"  # ON_GROUND | TAKEOFF | IN_AIR | LANDING | UNKNOWN
    battery_pct: float | None = None
    battery_v: float | None = None
    position_m: tuple[float, float, float] | None = None
    velocity_m_s: tuple[float, float, float] | None = None
    attitude_deg: tuple[float, float, float] | None = None  # roll, pitch, yaw (ENU yaw from east, CCW)
    telemetry_age_s: float | None = None


@dataclass(frozen=True)
class FailsafeStatus:
    reason: str | None = None  # a companion.failsafe Reason name, None when all is well
    action: str | None = None  # "hold" | "replan" | "land" | "yield" | "disarm"
    detail: str = ""
    countdown_s: float | None = None  # time left before the action escalates, if any


@dataclass(frozen=True)
class MissionStatus:
    time_s: float = 0.0
    state: str = "idle"  # idle, connecting, preflight, waiting_armable, arming, takeoff, outbound,
    #                      hover, return, landing, holding, completed, aborted, failed
    target: str | None = None
    progress: float = 0.0  # 0..1 along the current leg
    leg: str = ""  # "outbound" | "return" | ""
    map_name: str = ""
    map_path: str = ""
    places: tuple[str, ...] = ()  # the map's place names now (a taught place appears here at once)
    link: LinkStatus = field(default_factory=LinkStatus)
    vehicle: VehicleStatus = field(default_factory=VehicleStatus)
    setpoint_age_s: float | None = None
    setpoint_position_m: tuple[float, float, float] | None = None
    tracking_error_m: float | None = None
    clearance_m: float | None = None
    failsafe: FailsafeStatus = field(default_factory=FailsafeStatus)
    message: str = ""
    sensing: str = ""  # the last sensing decision, "reason: detail" ("" when sensing is off)
    sensing_action: str = ""  # that decision's action (companion.perception.Reaction value: go, hold, ...)
    sensor_returns_m: tuple[tuple[float, float], ...] = ()  # the last scan's returns (x, y), room frame
    people_m: tuple[tuple[float, float, float], ...] = ()  # tracked person-like obstacles (x, y, radius)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(data: dict[str, Any]) -> MissionStatus:
        """Inverse of :meth:`to_dict`; unknown keys are ignored so old consoles read new daemons."""

        def pick(cls, raw):  # type: ignore[no-untyped-def]
            raw = raw or {}
            names = cls.__dataclass_fields__
            values = {}
            for k, v in raw.items():
                if k in names:
                    values[k] = tuple(v) if isinstance(v, list) else v
            return cls(**values)

        top = {k: v for k, v in data.items() if k not in ("link", "vehicle", "failsafe")}
        status = pick(MissionStatus, top)
        return MissionStatus(
            **{**{f: getattr(status, f) for f in MissionStatus.__dataclass_fields__},
               "link": pick(LinkStatus, data.get("link")),
               "vehicle": pick(VehicleStatus, data.get("vehicle")),
               "failsafe": pick(FailsafeStatus, data.get("failsafe"))}
        )
