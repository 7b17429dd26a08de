"""Plots of a plan (matplotlib, Agg): 3D and top views like the seed's Figs. 9-12, convergence like
Figs. 7-8, velocity like Fig. 13. Shell code: reads a plan JSON, writes PNG files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import MissionError
from .geometry import Box, Cylinder
from .roommap import RoomMap, load_map
from .safety import PROFILES
from .trajectory import time_path


def _load_plan(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise MissionError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"{path}: cannot read: {exc}") from None
    except json.JSONDecodeError as exc:
        raise MissionError(f"{path}: not JSON: {exc.msg} at line {exc.lineno}") from None
    for key in ("map", "path", "history"):
        if key not in data:
            raise MissionError(f"{path}: {key}: missing; not a `mission plan --json` file")
    return data


def map_candidates(plan: dict, plan_path: Path) -> list[Path]:
    """Where the plan's map may be, in order: its ``map_path`` as stored (absolute, or relative to the plan
    file's folder, then to the working directory), that file's name beside the plan and in config/rooms
    (of the working directory, then of this checkout), then ``<map>.yaml`` in those folders."""
    rooms = [Path("config/rooms"), Path(__file__).resolve().parent.parent / "config" / "rooms"]
    out: list[Path] = []
    stored = plan.get("map_path")
    if isinstance(stored, str) and stored:
        p = Path(stored)
        out += [p] if p.is_absolute() else [plan_path.parent / p, p]
        out += [plan_path.parent / p.name] + [r / p.name for r in rooms]
    name = f"{plan['map']}.yaml"
    out += [plan_path.parent / name] + [r / name for r in rooms]
    return list(dict.fromkeys(out))


def _find_map(plan: dict, plan_path: Path, map_path: Path | None) -> RoomMap:
    if map_path is not None:
        return load_map(map_path)
    for candidate in map_candidates(plan, plan_path):
        if candidate.is_file():
            return load_map(candidate)
    where = plan.get("map_path") or f"{plan['map']}.yaml"
    raise MissionError(f"{plan_path}: map: {where!r} not found beside the plan, in the working directory or in "
                       "config/rooms; give --map")


def draw_obstacles_top(ax, room_map: RoomMap) -> None:  # type: ignore[no-untyped-def]
    """Obstacle footprints on a matplotlib axis, shaded by height (walls dark, low furniture light)."""
    import matplotlib.patches as mpatches

    top = max(room_map.size_m[2], 1e-6)
    for o in room_map.obstacles:
        shade = 0.25 + 0.55 * (1.0 - min(o.top_m / top, 1.0))
        colour = (shade, shade, shade)
        if isinstance(o, Cylinder):
            ax.add_patch(mpatches.Circle(o.center_xy_m, o.radius_m, color=colour, zorder=2))
        elif isinstance(o, Box):
            sx, sy = o.size_xy_m
            c, s = np.cos(o.yaw_rad), np.sin(o.yaw_rad)
            corner = np.array(o.center_xy_m) - (c * sx / 2 - s * sy / 2, s * sx / 2 + c * sy / 2)
            ax.add_patch(mpatches.Rectangle(tuple(corner), sx, sy, angle=np.degrees(o.yaw_rad), color=colour,
                                            zorder=2))
    ax.set_xlim(0, room_map.size_m[0])
    ax.set_ylim(0, room_map.size_m[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")


def draw_obstacles_3d(ax, room_map: RoomMap) -> None:  # type: ignore[no-untyped-def]
    theta = np.linspace(0, 2 * np.pi, 24)
    for o in room_map.obstacles:
        if isinstance(o, Cylinder):
            xs = o.center_xy_m[0] + o.radius_m * np.cos(theta)
            ys = o.center_xy_m[1] + o.radius_m * np.sin(theta)
        else:
            sx, sy = o.size_xy_m
            local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy], [-sx, -sy]]) / 2
            c, s = np.cos(o.yaw_rad), np.sin(o.yaw_rad)
            xs = o.center_xy_m[0] + c * local[:, 0] - s * local[:, 1]
            ys = o.center_xy_m[1] + s * local[:, 0] + c * local[:, 1]
        zs = np.array([o.base_m, o.top_m])
        ax.plot_surface(np.tile(xs, (2, 1)), np.tile(ys, (2, 1)), np.repeat(zs[:, None], len(xs), axis=1),
                        color="0.6", alpha=0.35, linewidth=0)
    ax.set_xlim(0, room_map.size_m[0])
    ax.set_ylim(0, room_map.size_m[1])
    ax.set_zlim(0, room_map.size_m[2])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def plot_plan(plan_path: Path, out_dir: Path, map_path: Path | None = None) -> list[Path]:
    """Write ``<map>-3d.png``, ``<map>-top.png``, ``<map>-convergence.png``, ``<map>-velocity.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plan = _load_plan(plan_path)
    room_map = _find_map(plan, plan_path, map_path)
    path = np.asarray(plan["path"], dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or len(path) < 2:
        raise MissionError(f"{plan_path}: path: needs at least two [x, y, z] points")
    waypoints = np.asarray(plan.get("waypoints", []), dtype=float).reshape(-1, 3)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise MissionError(f"{out_dir}: cannot create: {exc.strerror}") from None
    stem = f"{plan['map']}-{plan.get('algorithm', 'plan')}"
    label = f"{plan.get('algorithm', '').upper()} ({plan.get('length_m', 0):.2f} m)"
    written = []

    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    draw_obstacles_3d(ax, room_map)
    ax.plot(*path.T, color="tab:blue", linewidth=2, label=label)
    if len(waypoints):
        ax.scatter(*waypoints.T, color="tab:orange", s=15, label="waypoints")
    ax.scatter(*path[0], color="green", s=40, label="start")
    ax.scatter(*path[-1], color="red", s=40, label="goal")
    ax.set_title(f"{room_map.name}: 3D view")
    ax.legend(loc="upper left")
    written.append(_save(fig, out_dir / f"{stem}-3d.png"))

    fig, ax = plt.subplots(figsize=(8, 8 * room_map.size_m[1] / room_map.size_m[0] + 0.5))
    draw_obstacles_top(ax, room_map)
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", linewidth=2, label=label, zorder=3)
    if len(waypoints):
        ax.scatter(waypoints[:, 0], waypoints[:, 1], color="tab:orange", s=15, zorder=4, label="waypoints")
    ax.scatter([path[0, 0]], [path[0, 1]], color="green", s=40, zorder=4, label="start")
    ax.scatter([path[-1, 0]], [path[-1, 1]], color="red", s=40, zorder=4, label="goal")
    for name, p in room_map.places.items():
        ax.annotate(name, p[:2], fontsize=8, xytext=(3, 3), textcoords="offset points")
    ax.set_title(f"{room_map.name}: top view")
    ax.legend(loc="best", fontsize=8)
    written.append(_save(fig, out_dir / f"{stem}-top.png"))

    history = np.asarray(plan["history"], dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4))
    if len(history):
        ax.plot(np.arange(1, len(history) + 1), history, color="tab:blue")
        finite = history[np.isfinite(history)]
        if len(finite) and finite.min() > 0 and finite.max() / finite.min() > 20:
            ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost")
    ax.set_title(f"{room_map.name}: convergence of {plan.get('algorithm', '')}")
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / f"{stem}-convergence.png"))

    prof = plan.get("profile", {})
    base = PROFILES.get(prof.get("name", "normal"), PROFILES["normal"])
    traj = time_path(path, prof.get("v_max_m_s", base.v_max_m_s), prof.get("a_max_m_s2", base.a_max_m_s2),
                     prof.get("tilt_max_deg", base.tilt_max_deg))
    t = np.linspace(0, traj.duration_s, 400)
    _, vel, _, _ = traj.sample_many(t)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, np.linalg.norm(vel, axis=1), label="|v|", color="k")
    for i, name in enumerate("xyz"):
        ax.plot(t, vel[:, i], label=f"v{name}", linewidth=1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("velocity [m/s]")
    ax.set_title(f"{room_map.name}: velocity along the timed path")
    ax.legend()
    ax.grid(alpha=0.3)
    written.append(_save(fig, out_dir / f"{stem}-velocity.png"))
    return written


def _save(fig, path: Path) -> Path:  # type: ignore[no-untyped-def]
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
