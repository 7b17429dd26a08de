"""The flight report's figures (matplotlib, Agg backend): one function per PNG.

Every function takes the parsed :class:`companion.flight_record.FlightRecord` (room frame) and writes one file;
nothing here reads logs or prints.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from companion.flight_analysis import event_times, flight_tracking_error  # noqa: E402
from companion.flight_record import FlightRecord, Series  # noqa: E402
from mission.errors import MapError  # noqa: E402
from mission.geometry import Box, Cylinder  # noqa: E402
from mission.roommap import RoomMap, load_map  # noqa: E402

PLAN_STYLE: dict[str, dict[str, Any]] = {
    "outbound": dict(color="tab:blue", ls="--", lw=1.6, zorder=5, label="planned outbound"),
    "return": dict(color="tab:green", ls="--", lw=1.6, zorder=5, label="planned return")}
FLOWN_STYLE: dict[str, Any] = dict(color="tab:red", lw=1.4, label="flown")


def room_map_for(record: FlightRecord, override: str | None = None) -> RoomMap | None:
    """The flight's room map: ``--map``, else summary ``map_path``, else summary ``map`` if a file."""
    candidates = [override, record.summary.get("map_path"), record.summary.get("map")]
    for c in candidates:
        if not c or not isinstance(c, str):
            continue
        for path in (Path(c), record.log_dir / c):
            if path.is_file():
                try:
                    return load_map(path)
                except MapError as exc:
                    record.warnings.append(f"map: {exc}")
                    return None
    record.warnings.append("no readable room map (summary.json map_path); plots without obstacles")
    return None


def _footprint(o: Cylinder | Box, n: int = 32) -> np.ndarray:
    """(k, 2) polygon of an obstacle's footprint, room frame."""
    cx, cy = o.center_xy_m
    if isinstance(o, Cylinder):
        a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        return np.stack([cx + o.radius_m * np.cos(a), cy + o.radius_m * np.sin(a)], axis=1)
    hx, hy = 0.5 * o.size_xy_m[0], 0.5 * o.size_xy_m[1]
    c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def _obstacle_color(o: Cylinder | Box, room_z: float) -> tuple[str, float]:
    """Walls and tall furniture dark, low furniture light (the vehicle may fly over it)."""
    top = o.top_m
    if top >= min(1.5, 0.9 * room_z):
        return "0.25", 0.85
    if top >= 1.0:
        return "0.5", 0.6
    return "0.72", 0.45


def _draw_room_top(ax: Any, room_map: RoomMap) -> None:
    sx, sy, sz = room_map.size_m
    room = np.array([[0, 0], [sx, 0], [sx, sy], [0, sy]])
    ax.add_patch(Polygon(room, closed=True, fill=False, ec="k", lw=1.2))
    for o in room_map.obstacles:
        color, alpha = _obstacle_color(o, sz)
        if isinstance(o, Cylinder):
            ax.add_patch(Circle(o.center_xy_m, o.radius_m, fc=color, ec="0.2", alpha=alpha, lw=0.5))
        else:
            ax.add_patch(Polygon(_footprint(o), closed=True, fc=color, ec="0.2", alpha=alpha, lw=0.5))
    for name, p in room_map.places.items():
        ax.plot(p[0], p[1], marker="o", ms=4, color="purple")
        ax.annotate(name, (p[0], p[1]), textcoords="offset points", xytext=(4, 4), fontsize=7, color="purple")


def _prism_faces(o: Cylinder | Box) -> list[np.ndarray]:
    poly = _footprint(o, 24)
    lo, hi = o.base_m, o.top_m
    bottom = np.column_stack([poly, np.full(len(poly), lo)])
    top = np.column_stack([poly, np.full(len(poly), hi)])
    faces = [bottom, top]
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        faces.append(np.array([bottom[i], bottom[j], top[j], top[i]]))
    return faces


def plot_path_3d(record: FlightRecord, room_map: RoomMap | None, out: Path) -> Path:
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    if room_map is not None:
        sz = room_map.size_m[2]
        for o in room_map.obstacles:
            color, alpha = _obstacle_color(o, sz)
            ax.add_collection3d(Poly3DCollection(_prism_faces(o), facecolor=color, edgecolor="0.35",
                                                 linewidths=0.2, alpha=alpha * 0.45))
        ax.set_xlim(0, room_map.size_m[0])
        ax.set_ylim(0, room_map.size_m[1])
        ax.set_zlim(0, room_map.size_m[2])
        ax.set_box_aspect(room_map.size_m)
    for leg, pts in record.plans.items():
        p = np.asarray(pts)
        if len(p):
            ax.plot(p[:, 0], p[:, 1], p[:, 2], **PLAN_STYLE.get(leg, {}))
    if len(record.position_m):
        q = record.position_m.values
        ax.plot(q[:, 0], q[:, 1], q[:, 2], **FLOWN_STYLE)
        ax.scatter(*q[0], color="k", s=20, label="start")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title(_title(record, "planned vs flown path"))
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, out / "path_3d.png")


def plot_path_top(record: FlightRecord, room_map: RoomMap | None, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(10, 7))
    if room_map is not None:
        _draw_room_top(ax, room_map)
        ax.set_xlim(-0.2, room_map.size_m[0] + 0.2)
        ax.set_ylim(-0.2, room_map.size_m[1] + 0.2)
    for leg, pts in record.plans.items():
        p = np.asarray(pts)
        if len(p):
            ax.plot(p[:, 0], p[:, 1], **PLAN_STYLE.get(leg, {}))
    if len(record.position_m):
        q = record.position_m.values
        ax.plot(q[:, 0], q[:, 1], **FLOWN_STYLE)
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.grid(True, alpha=0.3)
    ax.set_title(_title(record, "top view (walls dark, low furniture light)"))
    ax.legend(loc="best", fontsize=8)
    return _save(fig, out / "path_top.png")


def _mark_events(ax: Any, record: FlightRecord) -> None:
    for t, message in event_times(record):
        ax.axvline(t, color="0.6", lw=0.6, ls=":")
        ax.annotate(message[:12], (t, 1.0), xycoords=("data", "axes fraction"), rotation=90, fontsize=6,
                    va="top", ha="right", color="0.4")


def plot_velocity(record: FlightRecord, out: Path) -> Path:
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    v = record.velocity_m_s
    if len(v):
        ax1.plot(v.t_s, np.linalg.norm(v.values, axis=1), color="k", lw=1.2, label="|v|")
        for i, (name, color) in enumerate(zip(("vx east", "vy north", "vz up"), ("tab:red", "tab:green",
                                                                              "tab:blue"), strict=True)):
            ax2.plot(v.t_s, v.values[:, i], color=color, lw=1.0, label=name)
    _mark_events(ax1, record)
    ax1.set_ylabel("speed [m/s]")
    ax2.set_ylabel("velocity [m/s]")
    ax2.set_xlabel("time [s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax1.set_title(_title(record, "velocity (room frame)"))
    return _save(fig, out / "velocity.png")


def plot_attitude(record: FlightRecord, out: Path) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
    a = record.attitude_deg
    labels = ("roll [deg]", "pitch [deg] (nose up +)", "heading [deg] (room, CCW from east)")
    for i, ax in enumerate(axes):
        if len(a):
            ax.plot(a.t_s, a.values[:, i], lw=1.0)
        ax.set_ylabel(labels[i], fontsize=8)
        ax.grid(True, alpha=0.3)
    _mark_events(axes[0], record)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(_title(record, "attitude"))
    return _save(fig, out / "attitude.png")


def plot_tracking_error(record: FlightRecord, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(10, 4))
    err: Series = flight_tracking_error(record)
    if len(err):
        ax.plot(err.t_s, err.values[:, 0], color="tab:orange", lw=1.0,
                label="|position - setpoint| (in OFFBOARD/GUIDED)")
        i = int(np.argmax(err.values[:, 0]))
        ax.plot(err.t_s[i], err.values[i, 0], "v", color="tab:red",
                label=f"max {err.values[i, 0]:.2f} m at {err.t_s[i]:.1f} s")
    else:
        ax.text(0.5, 0.5, "no setpoints in force in the tlog", transform=ax.transAxes, ha="center")
    _mark_events(ax, record)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tracking error [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(_title(record, "tracking error"))
    return _save(fig, out / "tracking_error.png")


def plot_battery(record: FlightRecord, out: Path) -> Path:
    fig, ax1 = plt.subplots(figsize=(10, 4))
    b = record.battery
    ax2 = ax1.twinx()
    if len(b):
        ax1.plot(b.t_s, b.values[:, 0], color="tab:blue", lw=1.0, label="voltage")
        ax2.plot(b.t_s, b.values[:, 1], color="tab:purple", lw=1.0, ls="--", label="remaining")
    else:
        ax1.text(0.5, 0.5, "no battery messages in the tlog", transform=ax1.transAxes, ha="center")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("voltage [V]", color="tab:blue")
    ax2.set_ylabel("remaining [%]", color="tab:purple")
    ax1.grid(True, alpha=0.3)
    ax1.set_title(_title(record, "battery"))
    return _save(fig, out / "battery.png")


def plot_sensing(record: FlightRecord, out: Path) -> Path:
    """Distance from the vehicle centre to the nearest person and to the nearest unmapped return."""
    fig, ax = plt.subplots(figsize=(10, 4))
    s = record.sensing
    ax.plot(s.t_s, s.values[:, 0], color="tab:orange", lw=1.2, label="nearest person (surface)")
    ax.plot(s.t_s, s.values[:, 1], color="tab:gray", lw=1.0, label="nearest unmapped return")
    ax.axhline(0.35, color="tab:red", lw=0.8, ls="--", label="vehicle clearance 0.35 m")
    ax.set_xlabel("time [s] (from the first sensing tick)")
    ax.set_ylabel("distance [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(_title(record, "sensing: distance to people and unmapped obstacles"))
    return _save(fig, out / "sensing.png")


def write_all(record: FlightRecord, room_map: RoomMap | None, out: Path) -> list[Path]:
    """All PNGs into ``out`` (which exists): six, plus sensing.png when the flight had sensing on."""
    paths = [plot_path_3d(record, room_map, out), plot_path_top(record, room_map, out),
             plot_velocity(record, out), plot_attitude(record, out), plot_tracking_error(record, out),
             plot_battery(record, out)]
    if len(record.sensing):
        paths.append(plot_sensing(record, out))
    return paths


def _title(record: FlightRecord, what: str) -> str:
    s = record.summary
    head = " · ".join(str(x) for x in (s.get("map"), s.get("place"), s.get("result")) if x)
    head = Path(head).name if "/" in head and " · " not in head else head
    return f"{what}\n{head}" if head else what


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
