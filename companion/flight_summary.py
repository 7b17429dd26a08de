"""One mission's outcome in numbers: the :class:`FlightSummary` value behind ``summary.json``.

Built by :class:`companion.recorder.FlightRecorder` at the end of every mission, written as JSON by the
CLI, read back by ``companion report`` (:mod:`companion.summary_table`). :meth:`FlightSummary.to_dict`
is the file layout; :meth:`FlightSummary.from_dict` reads it back (unknown keys ignored, missing ones
take their defaults).
"""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field, fields
from typing import Any

Vec3 = tuple[float, float, float]


class MissionResult(enum.StrEnum):
    COMPLETED = "completed"
    ABORTED = "aborted"  # a failsafe, the operator, or an error after arming
    REFUSED = "refused"  # before arming: bad input, preflight, planning


@dataclass(frozen=True)
class FailsafeParam:
    name: str
    value: float | None
    ok: bool
    note: str


@dataclass(frozen=True)
class SetpointSummary:
    rate_hz: float = 0.0
    sent: int = 0
    interval_error_p50_ms: float | None = None  # |interval - period| percentiles, milliseconds
    interval_error_p99_ms: float | None = None
    stalls: int = 0  # the stream fell silent longer than 2.5 periods and the trajectory waited (in all)
    stalled_s: float = 0.0
    keepalives: int = 0  # the last setpoint sent again while the autopilot's clock stood still (Streamer)


@dataclass(frozen=True)
class LinkSummary:
    loss_pct: float = 0.0
    errors: int = 0
    signing: bool = False


@dataclass(frozen=True)
class SensingSummary:
    """Sensing over one flight: closest distances (m) and how often each reaction was entered."""

    min_person_m: float | None = None  # vehicle centre to the nearest person-like surface, None: none seen
    min_unmapped_m: float | None = None  # vehicle centre to the nearest unexplained return, None: none
    holds: int = 0
    slows: int = 0
    creeps: int = 0
    retreats: int = 0
    replans: int = 0
    scans: int = 0
    forwarded: int = 0  # sensor messages of sensing.connect sent on to the flight controller
    # braking onsets for something seen (GO -> slow/hold/retreat): wall ms from the arrival of the scan they
    # were decided on to the decision (the setpoint follows at the stream's next tick)
    reactions_timed: int = 0
    reaction_latency_ms_p50: float | None = None
    reaction_latency_ms_max: float | None = None


@dataclass(frozen=True)
class FlightSummary:
    result: MissionResult
    exit_reason: str
    exit_code: int
    map: str = ""
    map_path: str = ""
    place: str | None = None
    dialect: str = ""
    frame_origin_m: Vec3 | None = None
    frame_yaw_deg: float | None = None
    planned_length_m: float | None = None  # outbound + return as planned
    planned_energy_j: float | None = None  # the planner's estimate for the two legs (no takeoff, hover, landing)
    flown_length_m: float = 0.0  # along the legs, from telemetry
    max_tracking_error_m: float = 0.0
    min_clearance_m: float | None = None  # None: never measured on a leg
    duration_s: float = 0.0
    energy_j: float | None = None  # the whole flight from the vehicle model (the energy source's figure)
    energy_source: str = "model"
    battery_energy_used_j: float | None = None  # the autopilot's own count, None if it reports none
    battery_pct_end: float | None = None
    arrived: bool = False
    landed_position_m: Vec3 | None = None
    replans: int = 0
    replan_times_s: tuple[float, ...] = ()
    failsafes: tuple[str, ...] = ()  # failsafe reason values in the order they tripped
    failsafe_params: tuple[FailsafeParam, ...] = ()
    setpoints: SetpointSummary = field(default_factory=SetpointSummary)
    link: LinkSummary = field(default_factory=LinkSummary)
    final_state: str = ""
    sensing: SensingSummary | None = None  # None: sensing off

    def to_dict(self) -> dict[str, Any]:
        """The ``summary.json`` object (keys as the flight log has always had them, plus the new ones)."""
        return {
            "result": self.result.value,
            "exit_reason": self.exit_reason,
            "exit_code": self.exit_code,
            "map": self.map,
            "map_path": self.map_path,
            "place": self.place,
            "dialect": self.dialect,
            "frame": {"origin_m": None if self.frame_origin_m is None else list(self.frame_origin_m),
                      "yaw_deg": self.frame_yaw_deg},
            "planned_length_m": self.planned_length_m,
            "flown_length_m": self.flown_length_m,
            "max_tracking_error_m": self.max_tracking_error_m,
            "min_clearance_m": self.min_clearance_m,
            "duration_s": self.duration_s,
            "energy_j": self.energy_j,
            "planned_energy_j": self.planned_energy_j,
            "energy_source": self.energy_source,
            "battery_energy_used_j": self.battery_energy_used_j,
            "battery_pct_end": self.battery_pct_end,
            "arrived": self.arrived,
            "landed_position_m": None if self.landed_position_m is None else list(self.landed_position_m),
            "replans": self.replans,
            "replan_times_s": list(self.replan_times_s),
            "failsafes": list(self.failsafes),
            "failsafe_params": [{"name": p.name, "value": p.value, "ok": p.ok, "note": p.note}
                                for p in self.failsafe_params],
            "setpoints": {"rate_hz": self.setpoints.rate_hz, "sent": self.setpoints.sent,
                          "interval_error_p50_ms": self.setpoints.interval_error_p50_ms,
                          "interval_error_p99_ms": self.setpoints.interval_error_p99_ms,
                          "stalls": self.setpoints.stalls, "stalled_s": self.setpoints.stalled_s,
                          "keepalives": self.setpoints.keepalives},
            "link": {"loss_pct": self.link.loss_pct, "errors": self.link.errors, "signing": self.link.signing},
            "final_state": self.final_state,
            "sensing": None if self.sensing is None else asdict(self.sensing),
        }

    @staticmethod
    def from_dict(data: dict[str, Any]) -> FlightSummary:
        """Inverse of :meth:`to_dict`; raises ValueError for a ``result`` that is not a MissionResult."""
        names = {f.name for f in fields(FlightSummary)}
        plain = {k: v for k, v in data.items() if k in names and k not in (
            "result", "landed_position_m", "replan_times_s", "failsafes", "failsafe_params", "setpoints", "link",
            "sensing")}
        frame = data.get("frame") or {}
        origin = frame.get("origin_m")
        landed = data.get("landed_position_m")
        sp = data.get("setpoints") or {}
        ln = data.get("link") or {}
        sensing = data.get("sensing")
        return FlightSummary(
            result=MissionResult(data["result"]),
            **{"exit_reason": "", "exit_code": 0, **plain},
            frame_origin_m=None if origin is None else _vec3(origin),
            frame_yaw_deg=frame.get("yaw_deg"),
            landed_position_m=None if landed is None else _vec3(landed),
            replan_times_s=tuple(data.get("replan_times_s") or ()),
            failsafes=tuple(str(f) for f in data.get("failsafes") or ()),
            failsafe_params=tuple(FailsafeParam(p["name"], p.get("value"), bool(p.get("ok")), p.get("note", ""))
                                  for p in data.get("failsafe_params") or ()),
            setpoints=SetpointSummary(**{k: v for k, v in sp.items()
                                         if k in SetpointSummary.__dataclass_fields__}),
            link=LinkSummary(**{k: v for k, v in ln.items() if k in LinkSummary.__dataclass_fields__}),
            sensing=None if not isinstance(sensing, dict) else SensingSummary(
                **{k: v for k, v in sensing.items() if k in SensingSummary.__dataclass_fields__}),
        )


def _vec3(p: Any) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]))
