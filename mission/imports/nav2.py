"""A ROS map_server / nav2 occupancy grid (map YAML + PGM/PNG image) -> an imported room (pure core +
file reading).

The YAML keys and the pixel rule are those of nav2_map_server's map_io, so a grid reads here as nav2
itself would publish it:

- ``image`` (required; relative to the YAML's folder), ``resolution`` (m per cell), ``origin``
  ``[x, y, yaw]`` (the pose of the lower-left pixel's outer corner in the map frame), ``free_thresh``,
  ``occupied_thresh``, ``negate`` (0/1 or a boolean), all required; ``mode`` ``trinary`` (default),
  ``scale`` or ``raw``. Other keys are ignored, as map_server ignores them.
- each pixel's shade is the mean of its red, green and blue channels (and, in trinary mode, of its
  alpha when the image has one) on 0..1; ``occ = shade`` if negate, else ``1 - shade``.
  trinary: ``occ > occupied_thresh`` occupied (100), ``occ < free_thresh`` free (0), else unknown (-1).
  scale: any transparency -> unknown; the same two thresholds; between them
  ``rint((occ - free) / (occupied - free) * 100)``. raw: ``round(shade * 255)`` if it is 0..100, else -1.
- the image's top row is the grid's last row (y grows upwards).

For the drone a cell is free only when its occupancy is below ``free_thresh`` (0 in trinary and scale
mode, ``value / 100 < free_thresh`` in raw mode); unknown cells count as occupied. The room frame is the
grid frame: the map frame shifted by the origin and turned by its yaw, room = R(-yaw) (map - origin), so
the lower-left pixel's corner is (0, 0).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mission.errors import MapError
from mission.roommap import FieldParser, read_yaml_file

from .heights import Heights, cell_classes
from .merge import merge_cells
from .output import Prism

OCCUPIED, FREE, UNKNOWN = 100, 0, -1
MAX_CELLS = 25_000_000  # 5000 x 5000 cells: a 250 m square at 5 cm


class MapMode(enum.Enum):
    TRINARY = "trinary"
    SCALE = "scale"
    RAW = "raw"


@dataclass(frozen=True)
class Nav2Map:
    """The map YAML's parameters, as map_server reads them."""

    image_path: Path
    resolution_m: float
    origin_xy_m: tuple[float, float]
    origin_yaw_rad: float
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: MapMode
    source: str

    def map_to_room(self, xy_map_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Map-frame points (..., 2) -> room frame: R(-yaw) (p - origin)."""
        c, s = math.cos(self.origin_yaw_rad), math.sin(self.origin_yaw_rad)
        d = np.asarray(xy_map_m, dtype=float) - np.asarray(self.origin_xy_m)
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def read_nav2_yaml(path: str | Path) -> Nav2Map:
    """Parse a map_server YAML (raises :class:`MapError`: file, key, value)."""
    source = str(path)
    data = read_yaml_file(path, "nav2 map YAML")
    p = FieldParser(source)
    if not isinstance(data, dict):
        raise p.fail("<top>", "must be a mapping of map_server keys", data)
    for key in ("image", "resolution", "origin", "free_thresh", "occupied_thresh", "negate"):
        if key not in data:
            raise p.fail(key, "is required (map_server needs image, resolution, origin, free_thresh, "
                         "occupied_thresh, negate)", has_value=False)
    image = p.text("image", data["image"])
    if not image:
        raise p.fail("image", "is empty", image)
    image_path = Path(image) if Path(image).is_absolute() else Path(path).parent / image
    resolution = p.positive("resolution", data["resolution"])
    ox, oy, oyaw = p.vector("origin", data["origin"], 3)
    free = p.number("free_thresh", data["free_thresh"])
    occupied = p.number("occupied_thresh", data["occupied_thresh"])
    if not 0.0 <= free < occupied <= 1.0:
        raise p.fail("free_thresh", f"must satisfy 0 <= free_thresh < occupied_thresh <= 1 (occupied_thresh "
                     f"{occupied:g})", free)
    negate = _negate(p, data["negate"])
    raw_mode = data.get("mode", MapMode.TRINARY.value)
    try:
        mode = MapMode(raw_mode)
    except ValueError:
        raise p.fail("mode", "must be trinary, scale or raw", raw_mode) from None
    return Nav2Map(image_path, resolution, (ox, oy), oyaw, negate, occupied, free, mode, source)


def _negate(p: FieldParser, value: Any) -> bool:
    """map_server reads negate as an int, else as a bool."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value != 0
    raise p.fail("negate", "must be 0, 1, true or false", value)


def read_image_channels(m: Nav2Map) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """The image as (rgb (h, w, 3) on 0..1, alpha (h, w) on 0..1 or None), top row first."""
    from PIL import Image, UnidentifiedImageError

    where = str(m.image_path)
    try:
        with Image.open(m.image_path) as img:
            img.load()
            w, h = img.size
            if w * h > MAX_CELLS:
                raise MapError(m.source, "image", f"{where} has {w} x {h} pixels; at most {MAX_CELLS} cells",
                               has_value=False)
            return _channels(img)
    except FileNotFoundError:
        raise MapError(m.source, "image", f"{where}: no such file", has_value=False) from None
    except UnidentifiedImageError:
        raise MapError(m.source, "image", f"{where}: not an image Pillow can read (PGM, PNG, ...)",
                       has_value=False) from None
    except OSError as exc:
        raise MapError(m.source, "image", f"{where}: cannot read: {exc}", has_value=False) from None


def _channels(img: Any) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    mode = img.mode
    if mode in ("I;16", "I;16B", "I;16L", "I"):  # 16-bit grey (PGM maxval > 255)
        grey = np.asarray(img, dtype=np.float64) / 65535.0
        return np.repeat(grey[..., None], 3, axis=-1), None
    if mode == "P":
        img = img.convert("RGBA" if "transparency" in img.info else "RGB")
    elif mode in ("1", "F"):
        img = img.convert("L")
    elif mode not in ("L", "LA", "RGB", "RGBA"):
        img = img.convert("RGBA" if "A" in mode else "RGB")
    a = np.asarray(img, dtype=np.float64) / 255.0
    if img.mode == "L":
        return np.repeat(a[..., None], 3, axis=-1), None
    if img.mode == "LA":
        return np.repeat(a[..., :1], 3, axis=-1), a[..., 1]
    if img.mode == "RGB":
        return a, None
    return a[..., :3], a[..., 3]


def occupancy_grid(m: Nav2Map, rgb: NDArray[np.float64], alpha: NDArray[np.float64] | None) -> NDArray[np.int8]:
    """map_server's cell values (0..100, -1 unknown); row 0 is the grid's lowest row (image bottom)."""
    if m.mode is MapMode.TRINARY and alpha is not None:
        shade = (rgb.sum(axis=-1) + alpha) / 4.0
    else:
        shade = rgb.sum(axis=-1) / 3.0
    occ = shade if m.negate else 1.0 - shade
    cells = np.full(shade.shape, UNKNOWN, dtype=np.int8)
    if m.mode is MapMode.RAW:
        percent = np.round(shade * 255.0)
        valid = (percent >= FREE) & (percent <= OCCUPIED)
        cells[valid] = percent[valid].astype(np.int8)
    else:
        occupied = m.occupied_thresh < occ
        free = occ < m.free_thresh
        cells[occupied] = OCCUPIED
        cells[free & ~occupied] = FREE
        if m.mode is MapMode.SCALE:
            between = ~occupied & ~free
            scaled = np.rint((occ - m.free_thresh) / (m.occupied_thresh - m.free_thresh) * 100.0)
            cells[between] = scaled[between].astype(np.int8)
            if alpha is not None:
                cells[alpha != 1.0] = UNKNOWN
    return np.flipud(cells)


def blocked_cells(m: Nav2Map, cells: NDArray[np.int8]) -> NDArray[np.bool_]:
    """Cells the drone must treat as solid: unknown, or occupancy not below ``free_thresh``."""
    if m.mode is MapMode.RAW:
        return (cells == UNKNOWN) | (cells.astype(np.float64) / 100.0 >= m.free_thresh)
    return cells != FREE


@dataclass(frozen=True)
class GridImport:
    """The result of a grid import: the room (frame: the grid's), its prisms and what was merged."""

    size_m: tuple[float, float, float]
    prisms: tuple[Prism, ...]
    blocked_cells: int
    grid_shape: tuple[int, int]  # rows (y), columns (x)
    offset_m: tuple[float, float]
    yaw_deg: float


def import_grid(m: Nav2Map, blocked: NDArray[np.bool_], heights: Heights) -> GridImport:
    """Blocked cells -> merged box prisms, one merge per height class (pure)."""
    res = m.resolution_m
    classes = cell_classes(blocked, res, heights, m.map_to_room)
    prisms: list[Prism] = []
    for k, level in enumerate(heights.levels()):
        mask = classes == k
        if not mask.any():
            continue
        rects = merge_cells(mask)
        for i, rect in enumerate(rects):
            name = level.name if len(rects) == 1 else f"{level.name} {i + 1}"
            prisms.append(Prism(name, rect.col * res, rect.row * res, (rect.col + rect.cols) * res,
                                (rect.row + rect.rows) * res, level.base_m, level.top_m))
    rows, cols = blocked.shape
    return GridImport((cols * res, rows * res, heights.ceiling_m), tuple(prisms), int(blocked.sum()),
                      (rows, cols), m.origin_xy_m, math.degrees(m.origin_yaw_rad))


def load_nav2(path: str | Path, heights: Heights) -> tuple[Nav2Map, GridImport]:
    """Read a map YAML and its image and import it (raises :class:`MapError`)."""
    m = read_nav2_yaml(path)
    rgb, alpha = read_image_channels(m)
    cells = occupancy_grid(m, rgb, alpha)
    return m, import_grid(m, blocked_cells(m, cells), heights)
