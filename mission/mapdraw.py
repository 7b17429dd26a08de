"""``mission map draw``: a map's top and side views in one PNG (matplotlib, Agg). Shell code.

Top view: the area the drone's centre cannot enter at the flight height shaded (the clearance from
everything, no-overfly columns and keep-out zones included), obstacles with their names (no-overfly ones
hatched), walls dark with their doors green, zones outlined (keep-out red, slow orange with the speed),
places with their names and, when they have one, their heading. Side view (looking north): every obstacle's
x extent from base to top, the ceiling and floor bands the drone keeps out of, the places.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import MissionError
from .geometry import Box, Cylinder, Obstacle
from .mapformat.checks import footprint_extent
from .mapformat.zones import ZoneKind
from .roommap import RoomMap
from .safety import NORMAL, SafetyProfile

GRID_M = 0.025


def _outline(o: Obstacle) -> np.ndarray:
    """The footprint outline (M, 2)."""
    if isinstance(o, Cylinder):
        t = np.linspace(0.0, 2.0 * math.pi, 40)
        return np.stack([o.center_xy_m[0] + o.radius_m * np.cos(t), o.center_xy_m[1] + o.radius_m * np.sin(t)], 1)
    assert isinstance(o, Box)
    sx, sy = o.size_xy_m
    local = np.array([[-sx, -sy], [sx, -sy], [sx, sy], [-sx, sy], [-sx, -sy]]) / 2.0
    c, s = math.cos(o.yaw_rad), math.sin(o.yaw_rad)
    return np.stack([o.center_xy_m[0] + c * local[:, 0] - s * local[:, 1],
                     o.center_xy_m[1] + s * local[:, 0] + c * local[:, 1]], 1)


def no_go_grid(room_map: RoomMap, height_m: float, profile: SafetyProfile = NORMAL,
               grid_m: float = GRID_M) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (nx,), y (ny,) cell centres and a (ny, nx) bool grid: True where the drone's centre may not be
    at ``height_m`` (its clearance margin there is negative)."""
    xs = np.arange(grid_m / 2, room_map.size_m[0], grid_m)
    ys = np.arange(grid_m / 2, room_map.size_m[1], grid_m)
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx, gy, np.full_like(gx, height_m)], axis=-1)
    blocked = np.concatenate([room_map.planning_margin(row, profile) < 0.0 for row in pts])
    return xs, ys, blocked.reshape(gx.shape)


def draw_map(room_map: RoomMap, out: Path, profile: SafetyProfile = NORMAL, height_m: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patches as mpatches
    import matplotlib.pyplot as plt

    X, Y, Z = room_map.size_m
    z = height_m if height_m is not None else _default_height(room_map)
    fig, (top, side) = plt.subplots(2, 1, figsize=(max(8.0, X * 0.9), max(8.0, (Y + Z) * 0.9 + 1.5)),
                                    gridspec_kw={"height_ratios": [Y, Z + 0.4]})
    xs, ys, blocked = no_go_grid(room_map, z, profile)
    top.imshow(np.where(blocked, 1.0, np.nan), origin="lower", extent=(0, X, 0, Y), cmap="Reds", vmin=0, vmax=2.5,
               alpha=0.55, interpolation="nearest", zorder=1)
    wall_rows = {i for i, name in enumerate(room_map.obstacle_names) if name in {w.label for w in room_map.walls}}
    for i, o in enumerate(room_map.obstacles):
        outline = _outline(o)
        is_wall = i in wall_rows
        hatch = "//" if i in room_map.no_overfly else None
        top.add_patch(mpatches.Polygon(outline, closed=True, facecolor="0.25" if is_wall else "0.8",
                                       edgecolor="0.1", hatch=hatch, linewidth=0.8, zorder=3))
        if not is_wall:
            label = room_map.name_of(i) + (" (no overfly)" if i in room_map.no_overfly else "")
            top.annotate(label, o.center_xy_m, ha="center", va="center", fontsize=7, zorder=6)
    for wall in room_map.walls:
        for door in wall.doors:
            (x0, y0), (x1, y1) = wall.door_ends_m(door)
            top.plot([x0, x1], [y0, y1], color="tab:green", linewidth=4, solid_capstyle="butt", zorder=4)
            top.annotate(f"door {door.width_m:g} m", (0.5 * (x0 + x1), 0.5 * (y0 + y1)), fontsize=7,
                         color="darkgreen", xytext=(4, 4), textcoords="offset points", zorder=6)
    for zone in room_map.zones:
        colour = "tab:red" if zone.kind is ZoneKind.KEEP_OUT else "tab:orange"
        ring = np.asarray(zone.polygon_m + zone.polygon_m[:1])
        top.plot(ring[:, 0], ring[:, 1], color=colour, linestyle="--", linewidth=1.5, zorder=5)
        text = f"{zone.label}: " + ("keep out" if zone.kind is ZoneKind.KEEP_OUT else f"slow {zone.speed_m_s:g} m/s")
        top.annotate(text, tuple(ring[:-1].min(axis=0)), fontsize=7, color=colour, xytext=(2, 2),
                     textcoords="offset points", zorder=6)
    for name, p in room_map.places.items():
        top.plot(p[0], p[1], marker="o", color="tab:blue", zorder=7)
        top.annotate(name, (p[0], p[1]), fontsize=8, color="tab:blue", xytext=(5, -10), textcoords="offset points",
                     zorder=7)
        yaw = room_map.place_yaw_rad(name)
        if yaw is not None:
            top.annotate("", (p[0] + 0.4 * math.cos(yaw), p[1] + 0.4 * math.sin(yaw)), (p[0], p[1]),
                         arrowprops={"arrowstyle": "->", "color": "tab:blue"}, zorder=7)
    top.set_xlim(0, X)
    top.set_ylim(0, Y)
    top.set_aspect("equal")
    top.set_xlabel("x east [m]")
    top.set_ylabel("y north [m]")
    top.set_title(f"{room_map.name}: top view; shaded: where the drone's centre cannot be at z = {z:.2f} m "
                  f"({profile.name} profile, {profile.clearance_m:.2f} m clearance)", fontsize=9)

    c = profile.clearance_m
    side.axhspan(Z - c, Z, color="tab:red", alpha=0.25, zorder=1)
    side.axhspan(0.0, profile.floor_m, color="tab:red", alpha=0.25, zorder=1)
    for i, o in enumerate(room_map.obstacles):
        x0, x1, _, _ = footprint_extent(o)
        is_wall = i in wall_rows
        if is_wall and x1 - x0 > 0.5:  # a wall along the view would hide the room behind it
            continue
        side.add_patch(mpatches.Rectangle((x0, o.base_m), x1 - x0, o.height_m, facecolor="0.25" if is_wall else "0.8",
                                          edgecolor="0.1", alpha=0.6 if is_wall else 0.9, linewidth=0.6, zorder=3))
        if i in room_map.no_overfly:
            side.add_patch(mpatches.Rectangle((x0 - c, o.base_m), x1 - x0 + 2 * c, Z - o.base_m, fill=False,
                                              hatch="//", edgecolor="tab:red", linewidth=0.5, zorder=2))
        if not is_wall:
            side.annotate(room_map.name_of(i), (0.5 * (x0 + x1), o.top_m), ha="center", va="bottom", fontsize=6,
                          rotation=90, zorder=6)
    for name, p in room_map.places.items():
        side.plot(p[0], p[2], marker="o", color="tab:blue", zorder=7)
        side.annotate(name, (p[0], p[2]), fontsize=7, color="tab:blue", xytext=(4, 4), textcoords="offset points")
    side.set_xlim(0, X)
    side.set_ylim(0, Z + 0.4)
    side.set_aspect("equal")
    side.set_xlabel("x east [m]")
    side.set_ylabel("z up [m]")
    side.set_title("side view, looking north; red: ceiling and floor bands, hatched: no-overfly columns "
                   "grown by the clearance", fontsize=9)
    fig.tight_layout()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise MissionError(f"{out}: cannot write: {exc.strerror}") from None
    finally:
        plt.close(fig)


def _default_height(room_map: RoomMap) -> float:
    if "dock" in room_map.places:
        return room_map.places["dock"][2]
    if room_map.start is not None:
        return room_map.start[2]
    return min(1.0, 0.5 * room_map.size_m[2])
