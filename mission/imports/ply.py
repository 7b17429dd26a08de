"""A point cloud of a phone or lidar scan (PLY) -> an imported room (pure core + file reading).

1. Reorient so that ``up`` is +z; drop statistical outliers (mean distance to the k nearest neighbours
   beyond mean + ``outlier_std`` standard deviations).
2. Floor: RANSAC plane through the lowest part of the cloud; the cloud is levelled so that plane is
   horizontal at z = 0. Ceiling: the highest dense height-histogram peak (or ``ceiling_m``).
3. Points between the floor and ceiling bands are binned into vertical columns of ``cell_m``; each
   column's points are split into segments at vertical gaps over ``gap_m``; segments with fewer than
   ``min_points`` points are dropped. A segment becomes the extent ``[lowest, highest]`` rounded outwards
   to ``z_step_m``; it reaches down to the floor unless the scan saw the floor in that column (the free
   space under a table), and up to the ceiling unless it saw the ceiling there (above a lamp that
   hangs from it, nothing); a gap under ``gap_m`` to the floor or ceiling is closed (the drone cannot use it).
4. Columns with the same extent are merged into boxes (:mod:`mission.imports.merge`).

The room frame: x, y the scan's horizontal axes turned by ``yaw_deg`` and shifted so the cloud's lowest
x and y are 0; z up from the floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mission.errors import MapError

from .merge import merge_cells
from .output import Prism

FloatArray = NDArray[np.float64]
UP_AXES = ("z", "-z", "y", "-y", "x", "-x")
MIN_POINTS = 100
MAX_POINTS = 20_000_000


@dataclass(frozen=True)
class PlyOptions:
    cell_m: float = 0.10  # column size
    up: str = "z"  # which axis of the scan points up (phone scans are often y-up)
    yaw_deg: float = 0.0  # turn the scan about the vertical (counter-clockwise) so walls line up with x, y
    min_points: int = 5  # points a column segment needs to count
    gap_m: float = 0.30  # an empty vertical gap this tall splits a column (a lamp above a table)
    z_step_m: float = 0.10  # bases are rounded down, tops up, to this step
    band_m: float = 0.05  # points this close to the floor or ceiling belong to it
    ceiling_m: float | None = None  # the room's height above the floor (default: found in the cloud)
    outlier_k: int = 8
    outlier_std: float = 2.0
    ransac_iterations: int = 200
    seed: int = 0


@dataclass(frozen=True)
class CloudImport:
    size_m: tuple[float, float, float]
    prisms: tuple[Prism, ...]
    points: int
    outliers: int
    columns: int  # occupied columns (after dropping sparse segments)
    segments_dropped: int
    floor_tilt_deg: float
    shift_m: tuple[float, float, float]  # room = R(yaw) levelled(scan) + shift


def read_ply_points(path: str | Path) -> FloatArray:
    """The x, y, z of the vertex element of a PLY file (ASCII or binary), shape (n, 3)."""
    from plyfile import PlyData, PlyHeaderParseError

    source = str(path)
    try:
        data = PlyData.read(str(path))
    except FileNotFoundError:
        raise MapError(source, "", "no such file", has_value=False) from None
    except (PlyHeaderParseError, ValueError, EOFError) as exc:
        raise MapError(source, "", f"not a readable PLY file: {str(exc).splitlines()[0]}", has_value=False) from None
    except OSError as exc:
        raise MapError(source, "", f"cannot read: {exc.strerror or exc}", has_value=False) from None
    if "vertex" not in data:
        raise MapError(source, "vertex", "the PLY file has no vertex element", has_value=False)
    vertex = data["vertex"].data
    names = vertex.dtype.names or ()
    missing = [k for k in ("x", "y", "z") if k not in names]
    if missing:
        raise MapError(source, "vertex", f"has no {', '.join(missing)} propert{'y' if len(missing) == 1 else 'ies'}",
                       has_value=False)
    points = np.stack([np.asarray(vertex[k], dtype=np.float64) for k in ("x", "y", "z")], axis=-1)
    points = points[np.isfinite(points).all(axis=1)]
    if len(points) < MIN_POINTS:
        raise MapError(source, "vertex", f"has {len(points)} finite points; a room needs at least {MIN_POINTS}",
                       has_value=False)
    if len(points) > MAX_POINTS:
        raise MapError(source, "vertex", f"has {len(points)} points; at most {MAX_POINTS}", has_value=False)
    return points


def reorient(points: FloatArray, up: str) -> FloatArray:
    """Rotate (right-handed) so the scan's ``up`` axis becomes +z."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    turned = {"z": (x, y, z), "-z": (x, -y, -z), "y": (z, x, y), "-y": (x, z, -y), "x": (y, z, x),
              "-x": (-y, z, -x)}[up]
    return np.stack(turned, axis=-1)


def remove_outliers(points: FloatArray, k: int, std_mult: float) -> NDArray[np.bool_]:
    """Statistical outlier removal: which points to keep."""
    from scipy.spatial import cKDTree

    k = min(k, len(points) - 1)
    dist, _ = cKDTree(points).query(points, k=k + 1)
    mean = dist[:, 1:].mean(axis=1)
    return mean <= mean.mean() + std_mult * mean.std()  # type: ignore[no-any-return]


def fit_floor(points: FloatArray, rng: np.random.Generator, iterations: int, tol_m: float) -> FloatArray:
    """RANSAC plane through the lowest fifth of the height range: its unit normal, pointing up."""
    z = points[:, 2]
    low = points[z <= z.min() + 0.2 * (z.max() - z.min())]
    if len(low) < 3:
        return np.array([0.0, 0.0, 1.0])
    if len(low) > 20_000:  # enough to find a plane; keeps each iteration's count cheap
        low = low[rng.choice(len(low), 20_000, replace=False)]
    best_normal, best_count = np.array([0.0, 0.0, 1.0]), -1
    for _ in range(iterations):
        a, b, c = low[rng.choice(len(low), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-9 or abs(n[2]) / norm < math.cos(math.radians(30)):  # not a floor-like plane
            continue
        n = n / norm
        count = int((np.abs((low - a) @ n) < tol_m).sum())
        if count > best_count:
            best_normal, best_count = n, count
    if best_normal[2] < 0:
        best_normal = -best_normal
    return best_normal


def level(points: FloatArray, normal: FloatArray) -> FloatArray:
    """Rotate so ``normal`` becomes +z (Rodrigues)."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(normal, z)
    s, c = np.linalg.norm(v), float(normal @ z)
    if s < 1e-12:
        return points
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    rot = np.eye(3) + vx + vx @ vx * ((1 - c) / s**2)
    return points @ rot.T  # type: ignore[no-any-return]


def floor_and_ceiling(z: FloatArray, band_m: float) -> tuple[float, float | None]:
    """Heights of the lowest and highest dense histogram peaks (1 cm bins); ceiling None if none above."""
    bins = np.arange(z.min(), z.max() + 0.02, 0.01)
    counts, edges = np.histogram(z, bins=bins)
    dense = np.flatnonzero(counts >= 0.25 * counts.max())
    floor_i, ceil_i = int(dense[0]), int(dense[-1])
    floor = _peak_height(z, edges[floor_i], band_m)
    if edges[ceil_i] - floor < 1.0:
        return floor, None
    return floor, _peak_height(z, edges[ceil_i], band_m)


def _peak_height(z: FloatArray, near: float, band_m: float) -> float:
    return float(np.median(z[np.abs(z - near) <= band_m]))


def import_cloud(points: FloatArray, opt: PlyOptions) -> CloudImport:
    """The pipeline of the module docstring (pure; the Generator only drives RANSAC)."""
    rng = np.random.default_rng(opt.seed)
    pts = reorient(points, opt.up)
    keep = remove_outliers(pts, opt.outlier_k, opt.outlier_std)
    outliers = int((~keep).sum())
    pts = pts[keep]
    normal = fit_floor(pts, rng, opt.ransac_iterations, tol_m=0.5 * opt.band_m)
    tilt_deg = math.degrees(math.acos(min(1.0, float(normal[2]))))
    pts = level(pts, normal)
    c, s = math.cos(math.radians(opt.yaw_deg)), math.sin(math.radians(opt.yaw_deg))
    pts = pts @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T
    floor, ceiling = floor_and_ceiling(pts[:, 2], opt.band_m)
    shift = np.array([-pts[:, 0].min(), -pts[:, 1].min(), -floor])
    pts = pts + shift
    if opt.ceiling_m is not None:
        height = opt.ceiling_m
    elif ceiling is not None:
        height = ceiling - floor
    else:
        height = float(pts[:, 2].max())
    cell = opt.cell_m
    n_x = max(1, math.ceil(pts[:, 0].max() / cell - 1e-9))
    n_y = max(1, math.ceil(pts[:, 1].max() / cell - 1e-9))
    col = np.clip(np.floor(pts[:, 0] / cell).astype(np.int64), 0, n_x - 1)
    row = np.clip(np.floor(pts[:, 1] / cell).astype(np.int64), 0, n_y - 1)
    column = row * n_x + col
    z = pts[:, 2]
    on_floor = np.abs(z) <= opt.band_m
    on_ceiling = np.abs(z - height) <= opt.band_m
    between = ~on_floor & ~on_ceiling & (z > 0.0) & (z < height)
    floor_seen = np.bincount(column[on_floor], minlength=n_x * n_y) > 0
    ceiling_seen = np.bincount(column[on_ceiling], minlength=n_x * n_y) > 0
    segments = _segments(column[between], z[between], opt)
    seg_col, seg_lo, seg_hi, seg_n = segments
    dense = seg_n >= opt.min_points
    dropped = int((~dense).sum())
    seg_col, seg_lo, seg_hi = seg_col[dense], seg_lo[dense], seg_hi[dense]
    step = opt.z_step_m
    base = np.floor(seg_lo / step + 1e-9) * step
    top = np.minimum(np.ceil(seg_hi / step - 1e-9) * step, height)
    base = np.where(floor_seen[seg_col], base, 0.0)
    top = np.where(ceiling_seen[seg_col], top, height)
    base = np.where(base < opt.gap_m, 0.0, base)  # a gap the drone cannot use is closed
    top = np.where(height - top < opt.gap_m, height, top)
    prisms: list[Prism] = []
    keys = np.stack([np.round(base, 6), np.round(top, 6)], axis=-1)
    classes, inverse = np.unique(keys, axis=0, return_inverse=True)
    for k, (b, t) in enumerate(classes):
        if t - b <= 1e-9:
            continue
        mask = np.zeros(n_x * n_y, dtype=bool)
        mask[seg_col[inverse.reshape(-1) == k]] = True
        for rect in merge_cells(mask.reshape(n_y, n_x)):
            prisms.append(Prism(f"scan {len(prisms) + 1}", rect.col * cell, rect.row * cell,
                                (rect.col + rect.cols) * cell, (rect.row + rect.rows) * cell, float(b), float(t)))
    return CloudImport((n_x * cell, n_y * cell, float(height)), tuple(prisms), len(points), outliers,
                       int(len(np.unique(seg_col))), dropped, tilt_deg, (float(shift[0]), float(shift[1]),
                                                                         float(shift[2])))


def _segments(column: NDArray[np.int64], z: FloatArray, opt: PlyOptions) -> tuple[NDArray[np.int64], FloatArray,
                                                                                   FloatArray, NDArray[np.int64]]:
    """Split each column's points at vertical gaps: (column, lowest z, highest z, count) per segment."""
    if len(column) == 0:
        empty = np.zeros(0)
        return np.zeros(0, dtype=np.int64), empty, empty, np.zeros(0, dtype=np.int64)
    order = np.lexsort((z, column))
    column, z = column[order], z[order]
    new = np.ones(len(z), dtype=bool)
    new[1:] = (column[1:] != column[:-1]) | (np.diff(z) > opt.gap_m)
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], len(z)) - 1
    return column[starts], z[starts], z[ends], ends - starts + 1


def load_ply(path: str | Path, opt: PlyOptions) -> CloudImport:
    return import_cloud(read_ply_points(path), opt)
