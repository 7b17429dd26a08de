"""A flight's logs read into one value: :class:`FlightRecord` (room frame, ENU metres, seconds).

:func:`load_flight` reads the folder the daemon writes (``flight.tlog``, ``events.jsonl``, ``summary.json``,
``plan-*.json``) and converts MAVLink LOCAL_NED to the room frame with the flight's
:class:`mission.frames.FrameAlignment` (``summary.json`` ``frame``). The report's plots
(:mod:`companion.report_plots`), its arithmetic (:mod:`companion.flight_analysis`) and its summary table
(:mod:`companion.summary_table`) all read this model; none of them imports another.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pymavlink.dialects.v20 import common as mavlink

from companion.dialects.modes import ardupilot_mode_number, px4_is_offboard
from mission.frames import FrameAlignment

FloatArray = NDArray[np.float64]
_POSITION_IGNORED = 0x1 | 0x2 | 0x4


def is_offboard(autopilot: int, custom_mode: int) -> bool:
    """Is the flight controller following the companion's setpoints (PX4 OFFBOARD, ArduPilot GUIDED)?"""
    if autopilot == mavlink.MAV_AUTOPILOT_PX4:
        return px4_is_offboard(custom_mode)
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return custom_mode == ardupilot_mode_number("GUIDED")
    return True  # unknown autopilot: assume the setpoints count


class ReportError(Exception):
    """A flight folder that cannot be reported on; the text is one line."""


@dataclass(frozen=True)
class Series:
    """Samples over time: ``t_s`` (N,) seconds since the first tlog record, ``values`` (N, k)."""

    t_s: FloatArray
    values: FloatArray

    @staticmethod
    def empty(k: int) -> Series:
        return Series(np.zeros(0), np.zeros((0, k)))

    def __len__(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class FlightRecord:
    """One flight, room frame (ENU, metres, seconds since the first tlog record)."""

    log_dir: Path
    summary: dict[str, Any]
    events: list[dict[str, Any]]
    plans: dict[str, list[tuple[float, float, float]]]  # "outbound" / "return" -> path points
    alignment: FrameAlignment
    t0_unix_s: float | None
    position_m: Series  # (N, 3)
    velocity_m_s: Series  # (N, 3)
    attitude_deg: Series  # (N, 3): roll, pitch (MAVLink, nose up positive), heading (room, CCW from east)
    battery: Series  # (N, 2): voltage V (nan if unknown), remaining % (nan if unknown)
    setpoint_m: Series  # (N, 3)
    offboard: Series = field(default_factory=lambda: Series.empty(1))  # (N, 1): 1 in OFFBOARD/GUIDED
    warnings: list[str] = field(default_factory=list)
    # sensing.csv (sensing on): (N, 2) nearest person, nearest unmapped return (m, nan: none), t_s from its
    # first row (the companion's clock, not the tlog's)
    sensing: Series = field(default_factory=lambda: Series.empty(2))




def _read_json(path: Path, warnings: list[str]) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        warnings.append(f"{path.name} missing")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        warnings.append(f"{path.name} unreadable: {exc}")
    return None


def _read_events(path: Path, warnings: list[str]) -> list[dict[str, Any]]:
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        warnings.append(f"{path.name} missing")
        return []
    except (OSError, UnicodeDecodeError) as exc:
        warnings.append(f"{path.name} unreadable: {exc}")
        return []
    events: list[dict[str, Any]] = []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            warnings.append(f"{path.name} line {i + 1} is not JSON (skipped)")
            continue
        if isinstance(record, dict):
            events.append(record)
    return events


def alignment_from_summary(summary: dict[str, Any] | None) -> FrameAlignment:
    frame = (summary or {}).get("frame") or {}
    try:
        origin = tuple(float(c) for c in frame.get("origin_m", (0.0, 0.0, 0.0)))
        yaw = float(frame.get("yaw_deg", 0.0))
    except (TypeError, ValueError):
        return FrameAlignment()
    if len(origin) != 3:
        return FrameAlignment()
    return FrameAlignment(origin, yaw)  # type: ignore[arg-type]


def _series(t: list[float], rows: list[Sequence[float]], k: int) -> Series:
    if not t:
        return Series.empty(k)
    return Series(np.asarray(t, dtype=float), np.asarray(rows, dtype=float).reshape(len(t), k))


def read_tlog(path: Path, alignment: FrameAlignment) -> tuple[float | None, dict[str, Series]]:
    """Parse a tlog into room-frame series. Returns (first record's Unix time, series by name)."""
    from pymavlink import mavutil

    try:
        mlog = mavutil.mavlink_connection(str(path), robust_parsing=True)
    except OSError as exc:
        raise ReportError(f"{path}: cannot open: {exc.strerror or exc}") from None
    kinds = ["LOCAL_POSITION_NED", "ATTITUDE", "SYS_STATUS", "BATTERY_STATUS", "HEARTBEAT",
             "SET_POSITION_TARGET_LOCAL_NED", "POSITION_TARGET_LOCAL_NED"]
    t0: float | None = None
    cols: dict[str, tuple[list[float], list[Sequence[float]]]] = {
        k: ([], []) for k in ("pos", "vel", "att", "sys_bat", "bat", "set", "target", "offboard")}

    def add(key: str, t: float, row: Sequence[float]) -> None:
        cols[key][0].append(t)
        cols[key][1].append(row)

    try:
        while True:
            msg = mlog.recv_match(type=kinds)
            if msg is None:
                break
            stamp = float(getattr(msg, "_timestamp", 0.0))
            if t0 is None:
                t0 = stamp
            t = stamp - t0
            name = msg.get_type()
            if name == "HEARTBEAT":
                if msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:  # the flight controller, not a GCS/companion
                    add("offboard", t, (1.0 if is_offboard(msg.autopilot, msg.custom_mode) else 0.0,))
            elif name == "LOCAL_POSITION_NED":
                add("pos", t, (msg.x, msg.y, msg.z))
                add("vel", t, (msg.vx, msg.vy, msg.vz))
            elif name == "ATTITUDE":
                heading = math.degrees(alignment.ned_yaw_to_room(msg.yaw))
                add("att", t, (math.degrees(msg.roll), math.degrees(msg.pitch), heading))
            elif name == "SYS_STATUS":
                v = msg.voltage_battery / 1000.0 if msg.voltage_battery not in (0, 65535) else math.nan
                pct = float(msg.battery_remaining) if msg.battery_remaining >= 0 else math.nan
                add("sys_bat", t, (v, pct))
            elif name == "BATTERY_STATUS":
                cells = [c for c in msg.voltages if c != 65535]
                v = sum(cells) / 1000.0 if cells else math.nan
                pct = float(msg.battery_remaining) if msg.battery_remaining >= 0 else math.nan
                add("bat", t, (v, pct))
            elif (msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED and not msg.type_mask & _POSITION_IGNORED
                  and all(math.isfinite(c) for c in (msg.x, msg.y, msg.z))):
                add("set" if name.startswith("SET_") else "target", t, (msg.x, msg.y, msg.z))
    finally:
        mlog.close()

    out: dict[str, Series] = {}
    pos = _series(*cols["pos"], 3)
    out["position_m"] = Series(pos.t_s, alignment.local_ned_to_room(pos.values)) if len(pos) else pos
    vel = _series(*cols["vel"], 3)
    out["velocity_m_s"] = Series(vel.t_s, alignment.ned_vector_to_room(vel.values)) if len(vel) else vel
    out["attitude_deg"] = _series(*cols["att"], 3)
    out["battery"] = _series(*cols["bat"], 2) if cols["bat"][0] else _series(*cols["sys_bat"], 2)
    sp = _series(*cols["set"], 3) if cols["set"][0] else _series(*cols["target"], 3)
    out["setpoint_m"] = Series(sp.t_s, alignment.local_ned_to_room(sp.values)) if len(sp) else sp
    out["offboard"] = _series(*cols["offboard"], 1)
    return t0, out


def read_sensing_csv(path: Path, warnings: list[str]) -> Series:
    """``sensing.csv`` -> Series of (nearest person, nearest unmapped) in m, nan where nothing was seen."""
    if not path.is_file():
        return Series.empty(2)
    t: list[float] = []
    rows: list[tuple[float, float]] = []
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        warnings.append(f"sensing.csv: {exc.strerror}")
        return Series.empty(2)
    for n, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        try:
            t.append(float(cells[0]))
            rows.append(tuple(float(c) if c else math.nan for c in cells[7:9]))  # type: ignore[arg-type]
        except (ValueError, IndexError):
            warnings.append(f"sensing.csv: line {n}: not a sample row")
            t = t[:len(rows)]
    if not rows:
        return Series.empty(2)
    times = np.asarray(t, dtype=float)
    return Series(times - times[0], np.asarray(rows, dtype=float).reshape(-1, 2))


def load_flight(log_dir: str | Path) -> FlightRecord:
    """Read a flight folder. Raises ReportError when it is not one (missing, not a folder, no logs)."""
    d = Path(log_dir)
    if not d.exists():
        raise ReportError(f"{d}: no such directory")
    if not d.is_dir():
        raise ReportError(f"{d}: not a directory")
    tlog, summary_path = d / "flight.tlog", d / "summary.json"
    if not tlog.is_file() and not summary_path.is_file():
        raise ReportError(f"{d}: not a flight log folder (neither flight.tlog nor summary.json)")
    warnings: list[str] = []
    summary = _read_json(summary_path, warnings)
    if summary is not None and not isinstance(summary, dict):
        warnings.append("summary.json is not an object")
        summary = None
    summary = summary or {}
    alignment = alignment_from_summary(summary)
    plans: dict[str, list[tuple[float, float, float]]] = {}
    for leg in ("outbound", "return"):
        p = d / f"plan-{leg}.json"
        if not p.exists():
            continue
        plan = _read_json(p, warnings)
        if isinstance(plan, dict) and isinstance(plan.get("path"), list):
            plans[leg] = [(float(q[0]), float(q[1]), float(q[2])) for q in plan["path"]
                          if isinstance(q, list) and len(q) >= 3]
    t0: float | None = None
    series: dict[str, Series] = {}
    if tlog.is_file():
        t0, series = read_tlog(tlog, alignment)
        if t0 is None:
            warnings.append("flight.tlog holds no position, attitude, battery or setpoint messages")
    else:
        warnings.append("flight.tlog missing")
    return FlightRecord(
        log_dir=d, summary=summary, events=_read_events(d / "events.jsonl", warnings), plans=plans,
        alignment=alignment, t0_unix_s=t0,
        position_m=series.get("position_m", Series.empty(3)),
        velocity_m_s=series.get("velocity_m_s", Series.empty(3)),
        attitude_deg=series.get("attitude_deg", Series.empty(3)),
        battery=series.get("battery", Series.empty(2)),
        setpoint_m=series.get("setpoint_m", Series.empty(3)),
        offboard=series.get("offboard", Series.empty(1)),
        warnings=warnings, sensing=read_sensing_csv(d / "sensing.csv", warnings))
