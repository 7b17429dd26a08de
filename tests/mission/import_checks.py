"""Checks shared by the import tests: the imported room against the true boxes, and a drawn top view."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mission.geometry import Box, ObstacleArrays
from mission.roommap import RoomMap
from tests.helpers.scenes import TrueBox


def inside_points(boxes: list[TrueBox], rng: np.random.Generator, n: int = 400) -> np.ndarray:
    return np.concatenate([rng.uniform((b.x0, b.y0, b.base), (b.x1, b.y1, b.top), size=(n, 3)) for b in boxes])


def as_true_boxes(room: RoomMap) -> list[TrueBox]:
    out = []
    for o in room.obstacles:
        assert isinstance(o, Box) and o.yaw_rad == 0.0
        (cx, cy), (sx, sy) = o.center_xy_m, o.size_xy_m
        out.append(TrueBox(cx - sx / 2, cy - sy / 2, cx + sx / 2, cy + sy / 2, o.base_m, o.top_m))
    return out


def uncovered_m(room: RoomMap, truth: list[TrueBox], rng: np.random.Generator) -> float:
    """How far the worst point of a true prism lies outside every imported prism."""
    return float(room.obstacle_distance(inside_points(truth, rng)).max())


def overcovered_m(room: RoomMap, truth: list[TrueBox], rng: np.random.Generator) -> float:
    """How far the worst point of an imported prism lies outside every true prism."""
    arrays = ObstacleArrays.from_obstacles([b.box() for b in truth])
    return float(arrays.sdf(inside_points(as_true_boxes(room), rng, 200)).min(axis=-1).max())


def draw_top(room: RoomMap, path: Path, points: np.ndarray | None = None) -> np.ndarray:
    """The room's top view (and a path) drawn to a PNG; returns its pixels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    from mission.plots import draw_obstacles_top

    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=80)
    draw_obstacles_top(ax, room)
    if points is not None:
        ax.plot(points[:, 0], points[:, 1], "r-")
    fig.savefig(path)
    plt.close(fig)
    return np.asarray(Image.open(path).convert("L"))
