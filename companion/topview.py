"""A top view of the room drawn with terminal characters (pure: no I/O, no clock).

The room (ENU, x east to the right, y north up) is rasterised onto a grid of character cells. A terminal
cell is about twice as tall as it is wide, so one cell covers ``scale_m`` east-west and ``2 * scale_m``
north-south, which keeps the room's proportions. Layers, from the bottom:

- obstacle footprints, filled: walls and tall furniture ``█``, mid-height furniture ``▓``, low furniture
  ``░`` (lighter: the vehicle may fly over it);
- the planned path and the flown track as braille dots (2 x 4 dots per cell, square dots);
- sensing: the last scan's returns as red braille dots, tracked people ``☻``;
- places (dock ``⌂``, current target ``◎``) and the vehicle, an arrow pointing along its heading.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from rich.style import Style
from rich.text import Text

from mission.geometry import obstacle_sdf
from mission.roommap import RoomMap

FLOOR, LOW, MID, TALL = 0, 1, 2, 3
FILL_CHARS = {FLOOR: " ", LOW: "░", MID: "▓", TALL: "█"}
FILL_COLORS = {FLOOR: "grey11", LOW: "grey35", MID: "grey58", TALL: "grey85"}
ARROWS = ("→", "↗", "↑", "↖", "←", "↙", "↓", "↘")  # ENU yaw 0, 45, 90, ... degrees (CCW from east)
VEHICLE_NO_HEADING = "●"
DOCK_GLYPH = "⌂"
TARGET_GLYPH = "◎"
PLAN_COLOR = "cyan"
TRACK_COLOR = "yellow"
VEHICLE_COLOR = "bold bright_red"
RETURN_COLOR = "red"
PERSON_GLYPH = "☻"
PERSON_COLOR = "bold orange1"

_BRAILLE_BITS = ((0x01, 0x08), (0x02, 0x10), (0x04, 0x20), (0x40, 0x80))  # [dot row][dot col]

Point3 = Sequence[float]


@dataclass(frozen=True)
class Grid:
    """How the room maps onto ``cols`` x ``rows`` character cells."""

    room_x_m: float
    room_y_m: float
    scale_m: float  # metres per cell horizontally (a cell is 2 * scale_m tall)
    cols: int
    rows: int

    @staticmethod
    def fit(room_x_m: float, room_y_m: float, width: int, height: int) -> Grid:
        """The largest grid with the room's aspect that fits ``width`` x ``height`` cells."""
        width, height = max(width, 4), max(height, 2)
        scale = max(room_x_m / width, room_y_m / (2.0 * height))
        cols = min(width, max(1, math.ceil(room_x_m / scale - 1e-9)))
        rows = min(height, max(1, math.ceil(room_y_m / (2.0 * scale) - 1e-9)))
        return Grid(room_x_m, room_y_m, scale, cols, rows)

    def cell(self, x_m: float, y_m: float) -> tuple[int, int] | None:
        """(row, col) of the cell holding room point (x, y); None outside the room."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return None
        if x_m < 0.0 or y_m < 0.0 or x_m > self.room_x_m or y_m > self.room_y_m:
            return None
        col = min(self.cols - 1, int(x_m / self.scale_m))
        row = min(self.rows - 1, int((self.room_y_m - y_m) / (2.0 * self.scale_m)))
        return row, col

    def dot(self, x_m: float, y_m: float) -> tuple[int, int] | None:
        """(dot row, dot col) in the braille raster (2 dots per cell across, 4 down)."""
        c = self.cell(x_m, y_m)
        if c is None:
            return None
        half = self.scale_m / 2.0
        dc = min(2 * self.cols - 1, int(x_m / half))
        dr = min(4 * self.rows - 1, int((self.room_y_m - y_m) / half))
        return dr, dc

    def centers(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell centre coordinates, each (rows, cols), metres."""
        xs = (np.arange(self.cols) + 0.5) * self.scale_m
        ys = self.room_y_m - (np.arange(self.rows) + 0.5) * 2.0 * self.scale_m
        gx, gy = np.meshgrid(xs, ys)
        return gx, gy


def obstacle_class(top_m: float, room_z_m: float) -> int:
    """Walls and tall furniture (top >= 1.5 m or >= 90 % of the ceiling), mid (>= 1.0 m), low."""
    if top_m >= min(1.5, 0.9 * room_z_m):
        return TALL
    if top_m >= 1.0:
        return MID
    return LOW


def occupancy(room_map: RoomMap, grid: Grid) -> np.ndarray:
    """(rows, cols) int array of the tallest obstacle class touching each cell."""
    gx, gy = grid.centers()
    classes = np.zeros((grid.rows, grid.cols), dtype=int)
    # A cell touches a footprint when its centre lies within half a cell width of it (thin walls show).
    reach = 0.5 * grid.scale_m
    for obstacle in room_map.obstacles:
        z_mid = obstacle.base_m + 0.5 * obstacle.height_m
        points = np.stack([gx, gy, np.full_like(gx, z_mid)], axis=-1)
        hit = obstacle_sdf(points, obstacle) <= reach
        cls = obstacle_class(obstacle.top_m, room_map.size_m[2])
        classes = np.where(hit, np.maximum(classes, cls), classes)
    return classes


def polyline_dots(points: Sequence[Point3] | np.ndarray | None, grid: Grid) -> np.ndarray:
    """(4 * rows, 2 * cols) bool raster of a polyline through room points (z ignored)."""
    dots = np.zeros((4 * grid.rows, 2 * grid.cols), dtype=bool)
    if points is None or len(points) == 0:
        return dots
    xy = np.asarray([(float(p[0]), float(p[1])) for p in points], dtype=float)
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) == 0:
        return dots
    step = grid.scale_m / 4.0
    a, b = xy[:-1], xy[1:]
    n = np.maximum(1, np.ceil(np.hypot(*(b - a).T) / step).astype(int)) if len(xy) > 1 else np.zeros(0, int)
    seg = np.repeat(np.arange(len(n)), n)
    starts = np.concatenate([[0], np.cumsum(n)[:-1]]) if len(n) else np.zeros(0, int)
    t = ((np.arange(int(n.sum())) - starts[seg] + 1) / n[seg])[:, None]
    pts = np.concatenate([xy[:1], a[seg] + t * (b[seg] - a[seg])])
    half = grid.scale_m / 2.0
    inside = ((pts[:, 0] >= 0) & (pts[:, 0] <= grid.room_x_m) & (pts[:, 1] >= 0)
              & (pts[:, 1] <= grid.room_y_m))
    pts = pts[inside]
    dc = np.minimum(2 * grid.cols - 1, (pts[:, 0] / half).astype(int))
    dr = np.minimum(4 * grid.rows - 1, ((grid.room_y_m - pts[:, 1]) / half).astype(int))
    dots[dr, dc] = True
    return dots


def point_dots(points: Sequence[Sequence[float]] | None, grid: Grid) -> np.ndarray:
    """(4 * rows, 2 * cols) bool raster of single room points (x, y), e.g. sensor returns."""
    dots = np.zeros((4 * grid.rows, 2 * grid.cols), dtype=bool)
    for p in points or ():
        d = grid.dot(float(p[0]), float(p[1]))
        if d is not None:
            dots[d] = True
    return dots


def braille_bits(dots: np.ndarray, row: int, col: int) -> int:
    block = dots[4 * row:4 * row + 4, 2 * col:2 * col + 2]
    bits = 0
    for r in range(4):
        for c in range(2):
            if block[r, c]:
                bits |= _BRAILLE_BITS[r][c]
    return bits


def braille_grid(dots: np.ndarray) -> np.ndarray:
    """(rows, cols) braille bit patterns of a (4 * rows, 2 * cols) dot raster, all cells at once."""
    rows, cols = dots.shape[0] // 4, dots.shape[1] // 2
    weights = np.array(_BRAILLE_BITS)  # [dot row][dot col]
    blocks = dots.reshape(rows, 4, cols, 2)
    return np.einsum("rics,is->rc", blocks.astype(int), weights)


def heading_arrow(yaw_deg: float | None) -> str:
    """The arrow closest to an ENU heading (degrees counter-clockwise from east)."""
    if yaw_deg is None or not math.isfinite(yaw_deg):
        return VEHICLE_NO_HEADING
    return ARROWS[round(yaw_deg / 45.0) % 8]


def draw(room_map: RoomMap, width: int, height: int, *, planned_path: Sequence[Point3] | None = None,
         track: Sequence[Point3] | None = None, vehicle_m: Point3 | None = None,
         yaw_deg: float | None = None, target_m: Point3 | None = None,
         vehicle_stale: bool = False, returns_m: Sequence[Sequence[float]] | None = None,
         people_m: Sequence[Sequence[float]] | None = None) -> Text:
    """The room's top view as ``grid.rows`` lines of at most ``width`` cells (see module docstring).
    ``returns_m``: sensor returns (x, y); ``people_m``: tracked people (x, y, ...), room frame, m."""
    sx, sy, _ = room_map.size_m
    grid = Grid.fit(sx, sy, width, height)
    occ = occupancy(room_map, grid)
    plan_bits = braille_grid(polyline_dots(planned_path, grid))
    track_bits = braille_grid(polyline_dots(track, grid))
    return_bits = braille_grid(point_dots(returns_m, grid))

    glyphs: dict[tuple[int, int], tuple[str, str]] = {}
    for person in people_m or ():
        if (c := grid.cell(float(person[0]), float(person[1]))) is not None:
            glyphs[c] = (PERSON_GLYPH, PERSON_COLOR)
    dock = room_map.places.get("dock", room_map.start)
    if dock is not None and (c := grid.cell(dock[0], dock[1])) is not None:
        glyphs[c] = (DOCK_GLYPH, "bold green")
    if target_m is not None and (c := grid.cell(target_m[0], target_m[1])) is not None:
        glyphs[c] = (TARGET_GLYPH, "bold magenta")
    if vehicle_m is not None and (c := grid.cell(vehicle_m[0], vehicle_m[1])) is not None:
        glyphs[c] = (heading_arrow(yaw_deg), "bold grey50" if vehicle_stale else VEHICLE_COLOR)

    text = Text(no_wrap=True, overflow="crop")
    for row in range(grid.rows):
        run_chars: list[str] = []
        run_style = ""
        for col in range(grid.cols):
            char, style = _cell(row, col, occ, glyphs, track_bits, plan_bits, return_bits)
            if style != run_style and run_chars:
                text.append("".join(run_chars), Style.parse(run_style))
                run_chars = []
            run_style = style
            run_chars.append(char)
        if run_chars:
            text.append("".join(run_chars), Style.parse(run_style))
        if row < grid.rows - 1:
            text.append("\n")
    return text


def _cell(row: int, col: int, occ: np.ndarray, glyphs: dict[tuple[int, int], tuple[str, str]],
          track_bits: np.ndarray, plan_bits: np.ndarray, return_bits: np.ndarray | None = None) -> tuple[str, str]:
    """The character and style of one cell: glyph, else sensor returns, else braille path/track, else fill."""
    cls = int(occ[row, col])
    bg = FILL_COLORS[cls]
    if (row, col) in glyphs:
        char, style = glyphs[(row, col)]
        return char, f"{style} on {bg}"
    if return_bits is not None and int(return_bits[row, col]):
        return chr(0x2800 + int(return_bits[row, col])), f"{RETURN_COLOR} on {bg}"
    t_bits, p_bits = int(track_bits[row, col]), int(plan_bits[row, col])
    if t_bits or p_bits:
        return chr(0x2800 + (t_bits | p_bits)), f"{TRACK_COLOR if t_bits else PLAN_COLOR} on {bg}"
    return FILL_CHARS[cls], f"{FILL_COLORS[cls]} on grey11"


def legend() -> Text:
    text = Text(no_wrap=False, overflow="fold")
    for char, style, label in ((FILL_CHARS[TALL], FILL_COLORS[TALL], "wall "), (FILL_CHARS[MID],
                               FILL_COLORS[MID], "mid "), (FILL_CHARS[LOW], FILL_COLORS[LOW], "low "),
                               ("⠒", PLAN_COLOR, "plan "), ("⠒", TRACK_COLOR, "flown "),
                               ("→", VEHICLE_COLOR, "drone "), ("⠒", RETURN_COLOR, "returns "),
                               (PERSON_GLYPH, PERSON_COLOR, "person "), (DOCK_GLYPH, "bold green", "dock "),
                               (TARGET_GLYPH, "bold magenta", "target")):
        text.append(char, style)
        text.append(" " + label, "dim")
    return text
