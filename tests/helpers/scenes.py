"""Generated rooms whose ground truth is known, as a nav2 occupancy grid or as a scanned point cloud.

``apartment_truth`` is a 20 x 15 m flat (outer walls, inner walls with doorways, furniture, a table and a
hanging lamp) as axis-aligned boxes ``TrueBox(x0, y0, x1, y1, base, top)`` in the room frame. ``write_grid``
rasterises it (a cell is occupied when its centre lies in a box footprint) into a PGM + map_server YAML;
``scan_cloud`` samples the visible surfaces of the same boxes, floor and ceiling as a scanner would, with
noise and stray points. Used by the import tests and bench/map_import.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from mission.geometry import Box

FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205  # what map_saver writes in trinary mode


@dataclass(frozen=True)
class TrueBox:
    x0: float
    y0: float
    x1: float
    y1: float
    base: float
    top: float

    def box(self) -> Box:
        return Box((0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)), (self.x1 - self.x0, self.y1 - self.y0),
                   self.top - self.base, 0.0, self.base)


def apartment_truth(size_x: float = 20.0, size_y: float = 15.0, ceiling: float = 2.5, wall: float = 0.1,
                    furniture: bool = True) -> list[TrueBox]:
    """Walls (``wall`` thick, full height) with doorways, and furniture of several heights."""
    h = ceiling
    boxes = [
        TrueBox(0, 0, size_x, wall, 0, h), TrueBox(0, size_y - wall, size_x, size_y, 0, h),
        TrueBox(0, 0, wall, size_y, 0, h), TrueBox(size_x - wall, 0, size_x, size_y, 0, h),
        # an inner wall at x = 8 with a 0.9 m door at y 3.0..3.9, and one at y = 9 with doors
        TrueBox(8.0, wall, 8.0 + wall, 3.0, 0, h), TrueBox(8.0, 3.9, 8.0 + wall, 9.0, 0, h),
        TrueBox(wall, 9.0, 4.0, 9.0 + wall, 0, h), TrueBox(4.9, 9.0, 12.0, 9.0 + wall, 0, h),
        TrueBox(12.9, 9.0, size_x - wall, 9.0 + wall, 0, h),
        TrueBox(14.0, wall, 14.0 + wall, 5.0, 0, h), TrueBox(14.0, 6.0, 14.0 + wall, 9.0, 0, h),
    ]
    if furniture:
        boxes += [
            TrueBox(1.0, 1.0, 3.0, 1.9, 0, 0.9),        # sofa
            TrueBox(5.0, 5.0, 6.6, 5.8, 0, 1.9),        # wardrobe
            TrueBox(10.0, 11.0, 12.0, 13.0, 0, 0.5),    # bed
            TrueBox(16.0, 2.0, 17.2, 2.6, 0, 0.85),     # kitchen counter
        ]
    return boxes


def table_and_lamp(ceiling: float = 2.5) -> list[TrueBox]:
    """A table (top slab on four legs) and a lamp hanging from the ceiling: space under both."""
    legs = [TrueBox(x, y, x + 0.06, y + 0.06, 0.0, 0.72) for x in (3.0, 4.14) for y in (11.0, 11.74)]
    return [TrueBox(3.0, 11.0, 4.2, 11.8, 0.72, 0.76), *legs, TrueBox(6.0, 12.0, 6.4, 12.4, 1.8, ceiling)]


def rasterise(boxes: list[TrueBox], size_x: float, size_y: float, res: float) -> np.ndarray:
    """Occupied cells (rows from y = 0 upwards): a cell whose centre is inside a box footprint."""
    cols, rows = round(size_x / res), round(size_y / res)
    xc = (np.arange(cols) + 0.5) * res
    yc = (np.arange(rows) + 0.5) * res
    occ = np.zeros((rows, cols), dtype=bool)
    for b in boxes:
        occ[np.ix_((yc >= b.y0) & (yc <= b.y1), (xc >= b.x0) & (xc <= b.x1))] = True
    return occ


def write_grid(folder: Path, occupied: np.ndarray, res: float, origin: tuple[float, float, float] = (0, 0, 0),
               unknown: np.ndarray | None = None, name: str = "map", extra_yaml: str = "") -> Path:
    """A map_saver-style trinary PGM + YAML (ROS map_saver's thresholds 0.65 / 0.196, under which its unknown
    pixel 205, occupancy 0.19608, is neither free nor occupied); returns the YAML's path."""
    pixels = np.full(occupied.shape, FREE_PIXEL, dtype=np.uint8)
    if unknown is not None:
        pixels[unknown] = UNKNOWN_PIXEL
    pixels[occupied] = OCCUPIED_PIXEL
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.flipud(pixels), mode="L").save(folder / f"{name}.pgm")
    yaml_path = folder / f"{name}.yaml"
    yaml_path.write_text(f"image: {name}.pgm\nmode: trinary\nresolution: {res}\norigin: {list(origin)}\n"
                         f"negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n{extra_yaml}")  # 205 reads as unknown
    return yaml_path


def scan_cloud(boxes: list[TrueBox], size: tuple[float, float, float], rng: np.random.Generator,
               density_per_m2: float = 400.0, noise_m: float = 0.005, strays: int = 200) -> np.ndarray:
    """Points on what a scanner sees: the floor (not under solid furniture), the ceiling (not above what
    hangs from it), every box's sides, its top (unless at the ceiling) and its bottom (when it hangs), plus
    Gaussian noise and uniformly scattered strays."""
    sx, sy, sz = size
    parts = []
    solid = [b for b in boxes if b.base <= 0.0 and (b.x1 - b.x0) * (b.y1 - b.y0) > 0.05]

    def plane(n: int, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> np.ndarray:
        return rng.uniform(lo, hi, size=(n, 3))

    floor = plane(int(density_per_m2 * sx * sy), (0, 0, 0), (sx, sy, 0))
    hidden = np.zeros(len(floor), dtype=bool)
    for b in solid:
        if b.top - b.base > 0.3 or b.top >= sz:  # a table's legs are thin: the floor under it is seen
            hidden |= (floor[:, 0] > b.x0) & (floor[:, 0] < b.x1) & (floor[:, 1] > b.y0) & (floor[:, 1] < b.y1)
    ceiling = plane(int(density_per_m2 * sx * sy), (0, 0, sz), (sx, sy, sz))
    covered = np.zeros(len(ceiling), dtype=bool)
    for b in boxes:
        if b.top >= sz:  # what hangs from the ceiling hides it
            covered |= (ceiling[:, 0] > b.x0) & (ceiling[:, 0] < b.x1) & (ceiling[:, 1] > b.y0) & (ceiling[:, 1] < b.y1)
    parts += [floor[~hidden], ceiling[~covered]]
    for b in boxes:
        dx, dy, dz = b.x1 - b.x0, b.y1 - b.y0, b.top - b.base

        def n_of(area: float) -> int:
            return max(4, math.ceil(density_per_m2 * area))

        if b.top < sz:
            parts.append(plane(n_of(dx * dy), (b.x0, b.y0, b.top), (b.x1, b.y1, b.top)))
        if b.base > 0.0:
            parts.append(plane(n_of(dx * dy), (b.x0, b.y0, b.base), (b.x1, b.y1, b.base)))
        for x in (b.x0, b.x1):
            parts.append(plane(n_of(dy * dz), (x, b.y0, b.base), (x, b.y1, b.top)))
        for y in (b.y0, b.y1):
            parts.append(plane(n_of(dx * dz), (b.x0, y, b.base), (b.x1, y, b.top)))
    cloud = np.concatenate(parts)
    cloud = cloud[(cloud[:, 0] >= 0) & (cloud[:, 0] <= sx) & (cloud[:, 1] >= 0) & (cloud[:, 1] <= sy)]
    cloud = cloud + rng.normal(0.0, noise_m, cloud.shape)
    stray = rng.uniform((0.5, 0.5, 0.3), (sx - 0.5, sy - 0.5, sz - 0.3), size=(strays, 3))
    return np.concatenate([cloud, stray])


def write_ply(path: Path, points: np.ndarray, binary: bool = True) -> Path:
    from plyfile import PlyData, PlyElement

    vertex = np.empty(len(points), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    vertex["x"], vertex["y"], vertex["z"] = points[:, 0], points[:, 1], points[:, 2]
    PlyData([PlyElement.describe(vertex, "vertex")], text=not binary).write(str(path))
    return path
