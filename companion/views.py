"""What the console (and any other client) sees: the MissionStatus and the plan view, built on request.

Called from the control thread. Reads the telemetry store directly: building a view never counts as
mission progress (only the mission thread's own loop refreshes the liveness that feeds the watchdog).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from companion.interfaces import Link, TelemetrySource
from companion.mission_state import Board
from companion.sensing import SensingRuntime
from companion.status import LinkStatus, MissionStatus, VehicleStatus
from companion.streamer import Streamer
from mission.roommap import RoomMap
from mission.safety import SafetyProfile

MAX_VIEW_POINTS = 500
MAX_RETURNS = 144  # sensor returns in one status (a 72-bin scan, explained and unexplained)


@dataclass(frozen=True)
class ViewSources:
    link: Link
    telemetry: TelemetrySource
    streamer: Streamer
    dialect_name: str
    profile: SafetyProfile


def mission_status(src: ViewSources, board: Board, room_map: RoomMap, map_path: str, now_s: float,
                   t0_s: float) -> MissionStatus:
    snap = src.telemetry.snapshot()
    st = src.link.stats()
    streaming = src.streamer.running
    sp = src.streamer.last_setpoint if streaming else None
    last_sent_s = src.streamer.last_sent_s
    err = None
    if sp is not None and snap.position_m is not None:
        err = float(np.linalg.norm(np.subtract(snap.position_m, sp.position_m)))
    clearance = None
    if snap.position_m is not None:
        clearance = float(room_map.clearance_margin(np.asarray([snap.position_m]), src.profile)[0])
    att = snap.attitude_rad
    return MissionStatus(
        time_s=now_s - t0_s, state=board.state.value, target=board.target, progress=board.progress,
        leg=board.leg.value, map_name=room_map.name, map_path=map_path, places=tuple(room_map.places),
        link=LinkStatus(connected=st.connected, url=src.link.url, dialect=src.dialect_name,
                        loss_pct=st.loss_pct, latency_ms=None if st.latency_s is None else st.latency_s * 1e3,
                        signing=st.signing, heartbeat_age_s=st.heartbeat_age_s),
        vehicle=VehicleStatus(
            mode=snap.mode, armed=snap.armed, landed_state=snap.landed_state, battery_pct=snap.battery_pct,
            battery_v=snap.battery_v, position_m=snap.position_m, velocity_m_s=snap.velocity_m_s,
            attitude_deg=None if att is None or snap.yaw_room_rad is None else (
                math.degrees(att[0]), math.degrees(att[1]), math.degrees(snap.yaw_room_rad)),
            telemetry_age_s=snap.age_s("LOCAL_POSITION_NED") if snap.position_m is not None else None),
        setpoint_age_s=None if last_sent_s is None or not streaming else now_s - last_sent_s,
        setpoint_position_m=None if sp is None else sp.position_m,
        tracking_error_m=err, clearance_m=clearance, failsafe=board.failsafe, message=board.message,
    )


def plan_view(map_path: str, planned_path: np.ndarray | None, track: Any) -> dict[str, Any]:
    """The ``{"cmd": "plan"}`` reply: the planned path thinned to at most 500 points, and the track."""
    pts: list[list[float]] = []
    path = planned_path
    if path is not None and len(path):
        step = max(1, int(math.ceil(len(path) / MAX_VIEW_POINTS)))
        sub = path[::step]
        if not np.array_equal(sub[-1], path[-1]) and len(sub) < MAX_VIEW_POINTS:
            sub = np.vstack([sub, path[-1:]])
        pts = sub[:MAX_VIEW_POINTS].tolist()
    return {"ok": True, "map_path": map_path, "planned_path": pts, "track": [list(p) for p in track]}


def with_sensing(status: MissionStatus, sensing: SensingRuntime) -> MissionStatus:
    """The status with the last sensing decision, the last scan's returns and the tracked people."""
    d = sensing.last
    returns = sensing.returns_m()
    step = max(1, int(math.ceil(len(returns) / MAX_RETURNS)))
    people = tuple((round(t.position_xy_m[0], 2), round(t.position_xy_m[1], 2), round(t.radius_m, 2))
                   for t in sensing.tracks() if t.kind.person_like)
    return replace(status, sensing="" if d is None else f"{d.reason.value}: {d.detail}",
                   sensing_action="" if d is None else d.action.value,
                   sensor_returns_m=tuple((round(float(p[0]), 2), round(float(p[1]), 2)) for p in returns[::step]),
                   people_m=people)
