"""The one place where room-frame ENU and MAVLink LOCAL_NED meet (design section 3 (docs/design.md)).

Room frame: x east, y north, z up, origin at a floor corner. LOCAL_NED: north, east, down, relative to
the flight controller's local origin. A :class:`FrameAlignment` says where that origin sits in the room
(``origin_m``, ENU) and how the flight controller's north is rotated against the room's y axis
(``yaw_deg``, positive counter-clockwise seen from above). ``sitl_sim`` uses the identity alignment.
Angles: MAVLink yaw is clockwise from north; room yaw is counter-clockwise from east.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def enu_to_ned(v: FloatArray) -> FloatArray:
    """Swap an ENU vector (..., 3) into NED: (x, y, z) -> (y, x, -z)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def ned_to_enu(v: FloatArray) -> FloatArray:
    """Swap a NED vector (..., 3) into ENU: (n, e, d) -> (e, n, -d)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """Heading counter-clockwise from east -> heading clockwise from north, wrapped to (-pi, pi]."""
    return wrap_pi(math.pi / 2.0 - yaw_enu_rad)


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    return wrap_pi(math.pi / 2.0 - yaw_ned_rad)


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(angle_rad + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def quaternion_enu_flu_to_ned_frd(q_wxyz: FloatArray) -> FloatArray:
    """Attitude quaternion body FLU -> ENU converted to body FRD -> NED (as MAVLink ATTITUDE_QUATERNION)."""
    w, x, y, z = (float(c) for c in q_wxyz)
    # q_ned_frd = q_(NED<-ENU) * q_(ENU<-FLU) * q_(FLU<-FRD)
    s = math.sqrt(0.5)
    q1 = (0.0, s, s, 0.0)  # NED <- ENU: rotation of pi about (1, 1, 0)/sqrt(2)
    q3 = (0.0, 1.0, 0.0, 0.0)  # FLU <- FRD: rotation of pi about x
    out = _qmul(_qmul(q1, (w, x, y, z)), q3)
    return np.array(out if out[0] >= 0 else tuple(-c for c in out))


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@dataclass(frozen=True)
class FrameAlignment:
    """Where the flight controller's LOCAL_NED origin lies in the room, and its north's rotation."""

    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0

    def _rot(self) -> FloatArray:
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def room_to_local_ned(self, p_room_m: FloatArray) -> FloatArray:
        """Room ENU position(s) (..., 3) -> flight-controller LOCAL_NED position(s)."""
        local_enu = (np.asarray(p_room_m, dtype=float) - np.asarray(self.origin_m)) @ self._rot()
        return enu_to_ned(local_enu)

    def local_ned_to_room(self, p_ned_m: FloatArray) -> FloatArray:
        local_enu = ned_to_enu(p_ned_m)
        return local_enu @ self._rot().T + np.asarray(self.origin_m)

    def room_vector_to_ned(self, v_room: FloatArray) -> FloatArray:
        """A free vector (velocity, acceleration) room ENU -> LOCAL_NED."""
        return enu_to_ned(np.asarray(v_room, dtype=float) @ self._rot())

    def ned_vector_to_room(self, v_ned: FloatArray) -> FloatArray:
        return ned_to_enu(v_ned) @ self._rot().T

    def room_yaw_to_ned(self, yaw_room_rad: float) -> float:
        return yaw_enu_to_ned(yaw_room_rad - math.radians(self.yaw_deg))

    def ned_yaw_to_room(self, yaw_ned_rad: float) -> float:
        return wrap_pi(yaw_ned_to_enu(yaw_ned_rad) + math.radians(self.yaw_deg))

    @staticmethod
    def from_dock(dock_floor_room_m: FloatArray, local_ned_on_dock_m: FloatArray,
                  yaw_deg: float = 0.0) -> FrameAlignment:
        """Alignment that maps the reported docked local position onto the dock's floor point.

        origin = dock position on the floor - reported local position (rotated into the room frame).
        """
        rot = FrameAlignment(yaw_deg=yaw_deg)
        offset = rot.ned_vector_to_room(np.asarray(local_ned_on_dock_m, dtype=float))
        origin = np.asarray(dock_floor_room_m, dtype=float) - offset
        return FrameAlignment(tuple(float(c) for c in origin), yaw_deg)  # type: ignore[arg-type]
