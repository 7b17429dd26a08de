"""Sensor configurations, noisy quantised readings and their MAVLink messages (pure: no clock, no I/O).

Angles of ``OBSTACLE_DISTANCE`` are in the body FRD frame (MAV_FRAME_BODY_FRD): bin ``i`` looks
``angle_offset + i * increment`` degrees clockwise from the nose, in the horizontal plane (roll and pitch
are ignored). Distances are centimetres: 0 = closer than ``min_distance`` (touching), ``max_distance + 1``
= nothing within range, 65535 = unknown (a dropped ray, or a bin outside the field of view).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .raycast import FloatArray

BINS = 72
UNKNOWN_CM = 65535
MAV_FRAME_BODY_FRD = mavlink.MAV_FRAME_BODY_FRD  # 12
MAV_COMP_ID_PERIPHERAL = mavlink.MAV_COMP_ID_PERIPHERAL  # 158
ROTATION_PITCH_90, ROTATION_PITCH_270 = 24, 25  # MAV_SENSOR_ROTATION_*: up, down


class ProximityKind(Enum):
    DEPTH = "depth"
    LIDAR360 = "lidar360"


@dataclass(frozen=True)
class ProximityConfig:
    """A horizontal proximity sensor sending ``OBSTACLE_DISTANCE`` (angles deg, distances m, times s)."""

    kind: ProximityKind = ProximityKind.DEPTH
    fov_deg: float = 87.0
    increment_deg: float = 87.0 / BINS
    angle_offset_deg: float = -43.5
    min_distance_m: float = 0.2
    max_distance_m: float = 8.0
    rate_hz: float = 15.0
    noise_std_m: float = 0.02  # Gaussian range noise
    dropout: float = 0.01  # probability that a ray returns nothing (65535)
    latency_s: float = 0.05  # capture (time_usec) to delivery
    sensor_type: int = mavlink.MAV_DISTANCE_SENSOR_INFRARED

    @classmethod
    def depth(cls, **overrides: float) -> ProximityConfig:
        """Forward depth camera: 87 deg, 0.2-8 m, 15 Hz, ``increment_f`` = HFOV/72, offset -HFOV/2."""
        return cls(**overrides)  # type: ignore[arg-type]

    @classmethod
    def lidar360(cls, **overrides: float) -> ProximityConfig:
        """360 deg scanning lidar: 72 bins of 5 deg from the nose, 0.2-12 m, 10 Hz."""
        base = dict(kind=ProximityKind.LIDAR360, fov_deg=360.0, increment_deg=5.0, angle_offset_deg=0.0,
                    max_distance_m=12.0, rate_hz=10.0, sensor_type=mavlink.MAV_DISTANCE_SENSOR_LASER)
        base.update(overrides)
        return cls(**base)  # type: ignore[arg-type]

    def bin_angles_deg(self) -> FloatArray:
        """Clockwise angle from the nose of each of the 72 bins (deg)."""
        return self.angle_offset_deg + self.increment_deg * np.arange(BINS, dtype=float)

    def in_fov(self) -> np.ndarray:
        """Which bins lie inside the field of view (the rest report 65535)."""
        return self.increment_deg * np.arange(BINS, dtype=float) < self.fov_deg - 1e-9

    @property
    def min_cm(self) -> int:
        return int(round(self.min_distance_m * 100.0))

    @property
    def max_cm(self) -> int:
        return int(round(self.max_distance_m * 100.0))


@dataclass(frozen=True)
class RangefinderConfig:
    """Rangefinders straight down (orientation 25) and optionally up (24) sending ``DISTANCE_SENSOR``."""

    up: bool = False
    min_distance_m: float = 0.1
    max_distance_m: float = 8.0
    rate_hz: float = 20.0
    noise_std_m: float = 0.01
    latency_s: float = 0.02


def quantise_scan(config: ProximityConfig, true_m: FloatArray, rng: np.random.Generator,
                  extra_noise_std_m: float = 0.0) -> np.ndarray:
    """72 uint16 centimetre readings from true distances (m): noise, dropouts, the range limits."""
    std = math.hypot(config.noise_std_m, extra_noise_std_m)
    measured = true_m + rng.normal(0.0, std, true_m.shape) if std > 0 else np.array(true_m, dtype=float)
    cm = np.rint(np.maximum(measured, 0.0) * 100.0)
    out = np.where(cm > config.max_cm, config.max_cm + 1, cm)
    out = np.where(np.isfinite(true_m) & (true_m > config.max_distance_m), config.max_cm + 1, out)
    out = np.where(cm < config.min_cm, 0, out)
    if config.dropout > 0:
        out = np.where(rng.random(true_m.shape) < config.dropout, UNKNOWN_CM, out)
    out = np.where(config.in_fov(), out, UNKNOWN_CM)
    return out.astype(np.uint16)


def quantise_range(config: RangefinderConfig, true_m: float, rng: np.random.Generator,
                   extra_noise_std_m: float = 0.0) -> int:
    """One rangefinder reading in cm (``max + 1`` beyond range; readings below min are kept as read)."""
    std = math.hypot(config.noise_std_m, extra_noise_std_m)
    measured = true_m + float(rng.normal(0.0, std)) if std > 0 else true_m
    if not math.isfinite(measured) or measured > config.max_distance_m:
        return int(round(config.max_distance_m * 100.0)) + 1
    return int(round(max(measured, 0.0) * 100.0))


def obstacle_distance(config: ProximityConfig, capture_s: float, distances_cm: np.ndarray
                      ) -> mavlink.MAVLink_message:
    """OBSTACLE_DISTANCE (id 330) for a scan captured at ``capture_s`` (simulated seconds)."""
    inc = int(min(max(round(config.increment_deg), 1), 255))
    return mavlink.MAVLink_obstacle_distance_message(
        int(capture_s * 1e6), config.sensor_type, [int(d) for d in distances_cm], inc, config.min_cm,
        config.max_cm, float(config.increment_deg), float(config.angle_offset_deg), MAV_FRAME_BODY_FRD)


def distance_sensor(config: RangefinderConfig, capture_s: float, distance_cm: int, up: bool
                    ) -> mavlink.MAVLink_message:
    """DISTANCE_SENSOR (id 132): id 0 down (orientation 25), id 1 up (24); laser, 2 deg beam."""
    min_cm = int(round(config.min_distance_m * 100.0))
    max_cm = int(round(config.max_distance_m * 100.0))
    in_range = min_cm <= distance_cm <= max_cm
    variance_cm2 = int(min(round((config.noise_std_m * 100.0) ** 2), 254))
    return mavlink.MAVLink_distance_sensor_message(
        int(capture_s * 1000.0) & 0xFFFFFFFF, min_cm, max_cm, int(distance_cm), mavlink.MAV_DISTANCE_SENSOR_LASER,
        1 if up else 0, ROTATION_PITCH_90 if up else ROTATION_PITCH_270, variance_cm2,
        math.radians(2.0), math.radians(2.0), [0.0, 0.0, 0.0, 0.0], 100 if in_range else 1)
