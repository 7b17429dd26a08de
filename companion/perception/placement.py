"""Scans placed in the room frame, and the returns the static map explains kept apart from the rest.

Placement: bin ``i`` of a body-frame scan looks along room angle ``yaw - bearing_i`` (room yaw is
counter-clockwise from east, MAVLink bearings are clockwise); a north-aligned scan along
``north_room_rad - bearing_i`` where ``north_room_rad`` is the room angle of the flight controller's north
(pi/2 for the identity alignment). The scan is taken as horizontal, at the sensor's height (roll and pitch
are ignored: a few degrees of tilt move a return at 4 m by about 0.1-0.3 m vertically, not horizontally).

Separation (:class:`MapExplainer`): a return is explained when its horizontal distance to a wall of the room
or to the footprint of a mapped obstacle whose vertical extent reaches within ``vertical_band_m`` of the scan
height is at most the tolerance; returns outside the room are explained too (seen through a door or past
a wall's end, nothing the vehicle can fly into). Distances are ``mission.geometry``'s exact ones.

The tolerance adapts to the sensor (:class:`ResidualNoise`): ``explained_tolerance_m`` is its floor, and it
rises to ``|median| + noise_sigmas * sigma`` of the recent residuals (signed distances of returns within the
floor of a mapped surface; sigma from their median absolute deviation), capped at
``explained_tolerance_max_m``. A depth camera in low light, or furniture a few centimetres off the map,
spreads the returns round the surfaces they hit; a fixed 0.15 m would leave one return in twenty beyond it,
each one an obstacle nobody put there. Only returns already explained by the floor feed the estimate, so a
person standing near a wall never widens it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from companion.perception.decode import BinState, ObstacleScan, RangeReading, ScanFrame, VerticalDirection
from companion.perception.pose import Pose
from mission.geometry import ObstacleArrays, room_interior_distance
from mission.roommap import RoomMap

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlacedScan:
    """A scan in the room frame: per bin a room angle (rad, CCW from east), a state and a range (m).

    ``points_m`` (K, 3) are the returns, ``point_bins`` (K,) their bin indices; ``origin_m`` is the sensor.
    """

    time_s: float
    origin_m: tuple[float, float, float]
    angles_rad: FloatArray = field(compare=False)
    ranges_m: FloatArray = field(compare=False)
    states: NDArray[np.int8] = field(compare=False)
    half_width_rad: float
    min_range_m: float
    max_range_m: float
    points_m: FloatArray = field(compare=False)
    point_bins: NDArray[np.intp] = field(compare=False)

    def bins_covering(self, angle_rad: float, extra_rad: float = 0.0) -> NDArray[np.intp]:
        """Indices of the bins whose sector overlaps ``angle_rad +- extra_rad``."""
        diff = np.abs((self.angles_rad - angle_rad + math.pi) % (2.0 * math.pi) - math.pi)
        return np.flatnonzero(diff <= self.half_width_rad + extra_rad)

    @property
    def half_fov_rad(self) -> float:
        """Half the horizontal angle the scan covered, from its first to its last bin that measured something
        (a return or free space), rad: about 0.76 for an 87 deg depth camera, pi for a 360 deg lidar."""
        seen = np.flatnonzero((self.states == BinState.RETURN) | (self.states == BinState.NOTHING))
        if len(seen) == 0:
            return 0.0
        unwrapped = np.unwrap(self.angles_rad)  # the bins in their order around the sensor
        extent = abs(float(unwrapped[seen[-1]] - unwrapped[seen[0]])) + 2.0 * self.half_width_rad
        return min(math.pi, 0.5 * extent)

    def observes(self, angle_rad: float) -> bool:
        """True when a bin covering ``angle_rad`` measured something (a return or free space)."""
        idx = self.bins_covering(angle_rad)
        st = self.states[idx]
        return bool(np.any((st == BinState.RETURN) | (st == BinState.NOTHING)))


def sensor_origin(pose: Pose, forward_m: float = 0.0) -> tuple[float, float, float]:
    x, y, z = pose.position_m
    return (x + forward_m * math.cos(pose.yaw_rad), y + forward_m * math.sin(pose.yaw_rad), z)


def place_scan(scan: ObstacleScan, pose: Pose, north_room_rad: float = math.pi / 2.0,
               sensor_forward_m: float = 0.0) -> PlacedScan:
    """Place ``scan`` with the vehicle ``pose`` at the scan's time (see the module text for the angles)."""
    base = pose.yaw_rad if scan.frame is ScanFrame.BODY else north_room_rad
    angles = (base - scan.bearings_rad + math.pi) % (2.0 * math.pi) - math.pi
    origin = sensor_origin(pose, sensor_forward_m)
    bins = np.flatnonzero(scan.states == BinState.RETURN)
    r = scan.ranges_m[bins]
    pts = np.empty((len(bins), 3))
    pts[:, 0] = origin[0] + r * np.cos(angles[bins])
    pts[:, 1] = origin[1] + r * np.sin(angles[bins])
    pts[:, 2] = origin[2]
    return PlacedScan(scan.time_s, origin, angles, scan.ranges_m, scan.states, scan.half_width_rad,
                      scan.min_range_m, scan.max_range_m, pts, bins)


def place_vertical(reading: RangeReading, pose: Pose) -> tuple[float, float, float] | None:
    """Where a down- or up-looking range hits (room frame), or None without a valid range."""
    if reading.range_m is None or reading.direction is VerticalDirection.HORIZONTAL:
        return None
    x, y, z = pose.position_m
    dz = -reading.range_m if reading.direction is VerticalDirection.DOWN else reading.range_m
    return (x, y, z + dz)


class ResidualNoise:
    """Running robust spread of the residuals of explained returns (m): median and MAD of the last ``window``.

    Pure; ``update`` with each scan's residuals (signed distances to the nearest mapped surface).
    """

    MIN_SAMPLES = 200  # below this, the floor tolerance alone

    def __init__(self, window: int = 3000):
        self._buf = np.zeros(window)
        self._n = 0
        self._i = 0

    def update(self, residuals_m: FloatArray) -> None:
        r = np.asarray(residuals_m, dtype=float).ravel()[-len(self._buf):]
        k = len(r)
        if k == 0:
            return
        idx = (self._i + np.arange(k)) % len(self._buf)
        self._buf[idx] = r
        self._i = int((self._i + k) % len(self._buf))
        self._n = min(self._n + k, len(self._buf))

    def tolerance_m(self, floor_m: float, cap_m: float, sigmas: float) -> float:
        if self._n < self.MIN_SAMPLES:
            return floor_m
        r = self._buf[: self._n]
        median = float(np.median(r))
        sigma = 1.4826 * float(np.median(np.abs(r - median)))
        return float(min(cap_m, max(floor_m, abs(median) + sigmas * sigma)))


class MapExplainer:
    """Which returns the static map explains (see the module text)."""

    def __init__(self, room_map: RoomMap, tolerance_m: float = 0.15, vertical_band_m: float = 0.5,
                 tolerance_max_m: float | None = None, noise_sigmas: float = 4.0):
        self.room_map = room_map
        self.floor_tolerance_m = tolerance_m
        self.tolerance_max_m = tolerance_m if tolerance_max_m is None else max(tolerance_m, tolerance_max_m)
        self.noise_sigmas = noise_sigmas
        self.noise = ResidualNoise()
        self.vertical_band_m = vertical_band_m
        self._arrays: ObstacleArrays = room_map.arrays
        self._size = np.asarray(room_map.size_m, dtype=float)

    def horizontal_distance(self, points_m: FloatArray) -> FloatArray:
        """Horizontal distance (K,) from each point to the nearest wall or relevant obstacle footprint."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        faces = room_interior_distance(pts, self._size)[:, :4]
        d = faces.min(axis=1)
        if len(self._arrays) and len(pts):
            a = self._arrays
            z = pts[:, 2:3]
            zc = np.clip(z, a.base, a.top)  # (K, M): evaluating at the slab height leaves the footprint distance
            grid = np.empty((len(pts), len(a), 3))
            grid[..., 0] = pts[:, 0:1]
            grid[..., 1] = pts[:, 1:2]
            grid[..., 2] = zc
            d_obs = ObstacleArrays.sdf_rows(grid, a)
            far = np.maximum(a.base - z, z - a.top) > self.vertical_band_m
            d_obs = np.where(far, np.inf, d_obs)
            d = np.minimum(d, d_obs.min(axis=1))
        return d

    @property
    def tolerance_m(self) -> float:
        """The tolerance in force (m): the floor, widened by the measured residual noise up to the cap."""
        return self.noise.tolerance_m(self.floor_tolerance_m, self.tolerance_max_m, self.noise_sigmas)

    def explained(self, points_m: FloatArray, learn: bool = False) -> NDArray[np.bool_]:
        """Mask (K,): True where the map explains the return; ``learn`` feeds the residual noise estimate
        (after judging this scan) with the returns inside the floor tolerance."""
        d = self.horizontal_distance(points_m)
        mask = d <= self.tolerance_m
        if learn:
            self.noise.update(d[np.abs(d) <= self.floor_tolerance_m])
        return mask

    def vertical_explained(self, point_m: tuple[float, float, float]) -> bool:
        """A down/up return explained by the floor, the ceiling or a mapped obstacle (3-D distance)."""
        p = np.asarray(point_m, dtype=float)
        faces = room_interior_distance(p, self._size)
        d = min(float(faces[4]), float(faces[5]), float(self.room_map.obstacle_distance(p)))
        return d <= self.tolerance_m
