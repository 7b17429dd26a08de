"""Test helper, independent of the code under test: a 2-D ray caster producing real OBSTACLE_DISTANCE messages.

The world is the room rectangle [0, X] x [0, Y] plus vertical circles (people, unmapped and mapped cylinders).
Bin ``i`` looks ``offset_deg + i * increment_deg`` clockwise from the nose (BODY_FRD) or from north.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=158)


@dataclass(frozen=True)
class Circle:
    x: float
    y: float
    r: float


@dataclass(frozen=True)
class Rect:
    """A box footprint: centre, full sizes, yaw (rad, counter-clockwise)."""

    x: float
    y: float
    sx: float
    sy: float
    yaw: float = 0.0


@dataclass(frozen=True)
class Sensor:
    """A forward depth camera by default: 87 deg across 72 bins, 0.2-8 m."""

    hfov_deg: float = 87.0
    min_m: float = 0.2
    max_m: float = 8.0
    bins: int = 72

    @property
    def increment_deg(self) -> float:
        return self.hfov_deg / self.bins

    @property
    def offset_deg(self) -> float:
        return -self.hfov_deg / 2.0 if self.hfov_deg < 360.0 else 0.0


LIDAR_360 = Sensor(hfov_deg=360.0, min_m=0.1, max_m=8.0)


def scan_cm(ox: float, oy: float, yaw_rad: float, sensor: Sensor, room_xy: tuple[float, float],
            circles: list[Circle], rng: np.random.Generator | None = None, noise_m: float = 0.0,
            rects: tuple[Rect, ...] = ()) -> list[int]:
    """The 72 (``sensor.bins``) distances in cm, with MAVLink's codes for nothing seen and touching."""
    bearings = np.radians(sensor.offset_deg + np.arange(sensor.bins) * sensor.increment_deg)
    angles = yaw_rad - bearings
    dx, dy = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 1e-12, (room_xy[0] - ox) / dx, np.where(dx < -1e-12, -ox / dx, np.inf))
        ty = np.where(dy > 1e-12, (room_xy[1] - oy) / dy, np.where(dy < -1e-12, -oy / dy, np.inf))
    r = np.minimum(tx, ty)
    for c in circles:
        fx, fy = ox - c.x, oy - c.y
        b = fx * dx + fy * dy
        disc = b * b - (fx * fx + fy * fy - c.r * c.r)
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        hit = (disc >= 0) & (t >= 0)
        r = np.where(hit, np.minimum(r, t), r)
    for b in rects:  # slab method in the box's own frame
        c, s_ = math.cos(b.yaw), math.sin(b.yaw)
        lx, ly = c * (ox - b.x) + s_ * (oy - b.y), -s_ * (ox - b.x) + c * (oy - b.y)
        ldx, ldy = c * dx + s_ * dy, -s_ * dx + c * dy
        with np.errstate(divide="ignore", invalid="ignore"):
            t1x, t2x = (-b.sx / 2 - lx) / ldx, (b.sx / 2 - lx) / ldx
            t1y, t2y = (-b.sy / 2 - ly) / ldy, (b.sy / 2 - ly) / ldy
        near = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))
        far = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
        hit = (near <= far) & (far >= 0)
        r = np.where(hit, np.minimum(r, np.maximum(near, 0.0)), r)
    if rng is not None and noise_m > 0:
        r = r + rng.normal(0.0, noise_m, r.shape)
    cm = np.rint(r * 100.0)
    cm = np.where(r > sensor.max_m, int(round(sensor.max_m * 100)) + 1, np.where(r < sensor.min_m, 0, cm))
    return [int(v) for v in cm]


def obstacle_distance_msg(distances_cm: list[int], sensor: Sensor, time_s: float,
                          frame: int = mavlink.MAV_FRAME_BODY_FRD, offset_deg: float | None = None,
                          increment: int = 0, use_increment_f: bool = True):
    """A real pymavlink OBSTACLE_DISTANCE message (packed and parsed back, as it arrives on a link)."""
    msg = mavlink.MAVLink_obstacle_distance_message(
        int(time_s * 1e6), mavlink.MAV_DISTANCE_SENSOR_INFRARED, distances_cm, increment,
        int(round(sensor.min_m * 100)), int(round(sensor.max_m * 100)),
        sensor.increment_deg if use_increment_f else 0.0,
        sensor.offset_deg if offset_deg is None else offset_deg, frame)
    return MAV.decode(bytearray(msg.pack(MAV)))


def local_position_msg(time_s: float, x_enu: float, y_enu: float, z_enu: float, vx: float = 0.0, vy: float = 0.0,
                       wire: bool = True):
    """LOCAL_POSITION_NED for the identity alignment (north = room y, east = room x); ``wire``: packed and
    parsed back (else the message object as built, which the closed loop uses to save time)."""
    m = mavlink.MAVLink_local_position_ned_message(int(time_s * 1000), y_enu, x_enu, -z_enu, vy, vx, 0.0)
    return MAV.decode(bytearray(m.pack(MAV))) if wire else m


def attitude_msg(time_s: float, yaw_room_rad: float, wire: bool = True):
    yaw_ned = math.atan2(math.cos(yaw_room_rad), math.sin(yaw_room_rad))  # pi/2 - yaw, wrapped
    m = mavlink.MAVLink_attitude_message(int(time_s * 1000), 0.0, 0.0, yaw_ned, 0.0, 0.0, 0.0)
    return MAV.decode(bytearray(m.pack(MAV))) if wire else m
