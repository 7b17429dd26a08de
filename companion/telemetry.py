"""Telemetry: the latest of every stream the companion needs, frozen into a :class:`Snapshot` on demand.

The link's reader thread feeds :meth:`Telemetry.on_message`; the executor, the failsafes and the status
publisher read :meth:`Telemetry.snapshot`, a frozen value in the room frame (ENU, via
``mission.frames.FrameAlignment``) and in the flight controller's LOCAL_NED.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from mission.frames import FrameAlignment

Vec3 = tuple[float, float, float]

LANDED_STATES = {0: "UNKNOWN", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}
PREARM_OK_BIT = 0x10000000  # MAV_SYS_STATUS_PREARM_CHECK

# Streams the companion asks for on its link (message id, rate Hz).
WANTED_STREAMS: tuple[tuple[int, float], ...] = (
    (mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 30.0),
    (mavlink.MAVLINK_MSG_ID_ATTITUDE, 20.0),
    (mavlink.MAVLINK_MSG_ID_SYS_STATUS, 2.0),
    (mavlink.MAVLINK_MSG_ID_BATTERY_STATUS, 2.0),
    (mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, 2.0),
    (mavlink.MAVLINK_MSG_ID_HOME_POSITION, 0.5),
)


@dataclass(frozen=True)
class Snapshot:
    """Everything known about the vehicle at ``time_s`` (companion monotonic clock)."""

    time_s: float
    connected: bool = False
    heartbeat_age_s: float | None = None
    autopilot: int | None = None
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int = 0
    armed: bool = False
    mode: str = "UNKNOWN"
    position_ned_m: Vec3 | None = None
    velocity_ned_m_s: Vec3 | None = None
    position_m: Vec3 | None = None  # room frame ENU
    velocity_m_s: Vec3 | None = None  # room frame ENU
    attitude_rad: Vec3 | None = None  # roll, pitch, yaw (NED, clockwise from north)
    yaw_room_rad: float | None = None  # counter-clockwise from room east
    battery_v: float | None = None
    battery_pct: float | None = None  # 0..100
    battery_current_a: float | None = None
    battery_energy_used_j: float | None = None
    battery_consumed_mah: float | None = None  # BATTERY_STATUS current_consumed
    landed_state: str = "UNKNOWN"
    # the autopilot's own position-controller target (POSITION_TARGET_LOCAL_NED; PX4 sends it at 10 Hz on
    # its onboard link); NaN components are fields the autopilot does not control
    target_position_ned_m: Vec3 | None = None
    target_velocity_ned_m_s: Vec3 | None = None
    target_position_m: Vec3 | None = None  # room frame ENU
    target_velocity_m_s: Vec3 | None = None  # room frame ENU
    prearm_ok: bool | None = None
    loss_pct: float = 0.0
    latency_s: float | None = None
    stream_ages_s: tuple[tuple[str, float], ...] = field(default_factory=tuple)
    statustexts: tuple[str, ...] = field(default_factory=tuple)

    def age_s(self, stream: str) -> float:
        """Seconds since ``stream`` (a MAVLink message name) was last received; inf if never."""
        for name, age in self.stream_ages_s:
            if name == stream:
                return age
        return math.inf

    @property
    def in_air(self) -> bool:
        return self.landed_state in ("IN_AIR", "TAKEOFF", "LANDING")


class Telemetry:
    """Thread-safe store of the latest telemetry messages."""

    def __init__(self, link: Any, alignment: FrameAlignment | None = None):
        self._link = link
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[Any, float]] = {}
        self._texts: list[str] = []
        self.alignment = alignment or FrameAlignment()
        self.mode_namer: Callable[[int, int], str] = lambda base, custom: f"{base}/{custom}"
        self._listeners: list[Callable[[Any, float], None]] = []
        link.add_listener(self.on_message)

    def add_listener(self, fn: Callable[[Any, float], None]) -> None:
        self._listeners.append(fn)

    def on_message(self, msg: Any, now: float) -> None:
        target = getattr(self._link, "target_system", None)
        if target is not None and msg.get_srcSystem() != target:
            return
        name = msg.get_type()
        if name == "HEARTBEAT" and msg.get_srcComponent() != getattr(self._link, "target_component", 1):
            return
        with self._lock:
            self._latest[name] = (msg, now)
            if name == "STATUSTEXT":
                self._texts = (self._texts + [str(msg.text).rstrip("\x00")])[-10:]
        for fn in self._listeners:
            fn(msg, now)

    def last(self, name: str) -> tuple[Any, float] | None:
        with self._lock:
            return self._latest.get(name)

    def snapshot(self, now: float | None = None) -> Snapshot:
        link = self._link
        now = link.clock.now() if now is None else now
        with self._lock:
            latest = dict(self._latest)
            texts = tuple(self._texts)
        stats = link.stats()
        values: dict[str, Any] = {
            "time_s": now,
            "connected": stats.connected,
            "heartbeat_age_s": stats.heartbeat_age_s,
            "autopilot": getattr(link, "autopilot", None),
            "loss_pct": stats.loss_pct,
            "latency_s": stats.latency_s,
            "stream_ages_s": tuple((k, now - t) for k, (_, t) in sorted(latest.items())),
            "statustexts": texts,
        }
        if "HEARTBEAT" in latest:
            hb = latest["HEARTBEAT"][0]
            values.update(
                base_mode=hb.base_mode, custom_mode=hb.custom_mode, system_status=hb.system_status,
                armed=bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
                mode=self.mode_namer(hb.base_mode, hb.custom_mode),
            )
        if "LOCAL_POSITION_NED" in latest:
            lp = latest["LOCAL_POSITION_NED"][0]
            p_ned = np.array([lp.x, lp.y, lp.z], dtype=float)
            v_ned = np.array([lp.vx, lp.vy, lp.vz], dtype=float)
            values.update(
                position_ned_m=_vec(p_ned), velocity_ned_m_s=_vec(v_ned),
                position_m=_vec(self.alignment.local_ned_to_room(p_ned)),
                velocity_m_s=_vec(self.alignment.ned_vector_to_room(v_ned)),
            )
        if "ATTITUDE" in latest:
            att = latest["ATTITUDE"][0]
            values.update(attitude_rad=(float(att.roll), float(att.pitch), float(att.yaw)),
                          yaw_room_rad=self.alignment.ned_yaw_to_room(float(att.yaw)))
        if "SYS_STATUS" in latest:
            ss = latest["SYS_STATUS"][0]
            if ss.voltage_battery not in (0, 65535):
                values["battery_v"] = ss.voltage_battery / 1000.0
            if ss.battery_remaining >= 0:
                values["battery_pct"] = float(ss.battery_remaining)
            if ss.current_battery >= 0:
                values["battery_current_a"] = ss.current_battery / 100.0
            if ss.onboard_control_sensors_present & PREARM_OK_BIT:
                values["prearm_ok"] = bool(ss.onboard_control_sensors_health & PREARM_OK_BIT)
        if "BATTERY_STATUS" in latest:
            bs = latest["BATTERY_STATUS"][0]
            if bs.battery_remaining >= 0:
                values["battery_pct"] = float(bs.battery_remaining)
            if bs.energy_consumed >= 0:
                values["battery_energy_used_j"] = bs.energy_consumed * 100.0  # hJ -> J
            if bs.current_consumed >= 0:
                values["battery_consumed_mah"] = float(bs.current_consumed)
            cells = [c for c in bs.voltages if c != 65535]
            if cells and "battery_v" not in values:
                values["battery_v"] = sum(cells) / 1000.0
        if "POSITION_TARGET_LOCAL_NED" in latest:
            pt = latest["POSITION_TARGET_LOCAL_NED"][0]
            t_ned = np.array([pt.x, pt.y, pt.z], dtype=float)
            tv_ned = np.array([pt.vx, pt.vy, pt.vz], dtype=float)
            values.update(
                target_position_ned_m=_vec(t_ned), target_velocity_ned_m_s=_vec(tv_ned),
                target_position_m=_vec(_keep_nan(self.alignment.local_ned_to_room, t_ned)),
                target_velocity_m_s=_vec(_keep_nan(self.alignment.ned_vector_to_room, tv_ned)),
            )
        if "EXTENDED_SYS_STATE" in latest:
            values["landed_state"] = LANDED_STATES.get(latest["EXTENDED_SYS_STATE"][0].landed_state, "UNKNOWN")
        return Snapshot(**values)


def _keep_nan(convert: Callable[[Any], Any], v_ned: np.ndarray) -> np.ndarray:
    """Convert NED -> room with the horizontal / vertical NaN (uncontrolled) parts kept NaN, not spread."""
    horizontal_nan = bool(np.isnan(v_ned[:2]).any())
    vertical_nan = bool(np.isnan(v_ned[2]))
    out = np.array(convert(np.nan_to_num(v_ned, nan=0.0)), dtype=float)
    if horizontal_nan:
        out[:2] = np.nan
    if vertical_nan:
        out[2] = np.nan
    return out


def _vec(a: Any) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))
