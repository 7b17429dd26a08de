"""The sensing shell the endpoint steps: actor contacts, sensor schedules, latency and sensor faults.

:class:`SensorSuite` is called once per endpoint step (:meth:`SensorSuite.step`). It

- records a collision when the vehicle's sphere touches an actor (``person actors[0]`` ...), once per
  contact episode, with the speed of the vehicle relative to the actor (the actor does not push);
- starts the clock of the actors that start at takeoff (``start_after: takeoff``) when the vehicle first
  leaves the ground, and says so (STATUSTEXT ``world.TAKEOFF_TEXT``);
- captures an ``OBSTACLE_DISTANCE`` scan and ``DISTANCE_SENSOR`` readings on their schedules (simulated
  time), from the true vehicle pose and the actors' positions at the capture time, and delivers each
  ``latency_s`` later on the API link as component ``component_id`` (158, MAV_COMP_ID_PERIPHERAL);
- obeys the ``sensor:`` faults: silent (nothing sent), frozen (the last message again), noisy (more noise).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Protocol

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.roommap import RoomMap

from ..protocol import SEV_INFO
from ..world import TAKEOFF_TEXT, World
from . import model
from .model import MAV_COMP_ID_PERIPHERAL, ProximityConfig, RangefinderConfig
from .raycast import Primitives, Scene, vertical_distances

RELEASE_M = 0.02  # a contact episode ends this far clear of the actor
CONTACT_PERIOD_S = 0.02  # actor contacts are checked at 50 Hz of simulated time (a walker moves 2 cm)


class _Vehicle(Protocol):
    params: Any

    @property
    def state(self) -> Any: ...

    def record_collision(self, what: str, speed_m_s: float) -> None: ...


class SensorSuite:
    """World actors and sensors around one vehicle (room frame ENU; simulated seconds)."""

    def __init__(self, world: World, true_map: RoomMap, vehicle: _Vehicle, rng: np.random.Generator,
                 proximity: ProximityConfig | None = None, rangefinder: RangefinderConfig | None = None,
                 component_id: int = MAV_COMP_ID_PERIPHERAL, link_index: int = 0) -> None:
        self.world = world
        self.vehicle = vehicle
        self.rng = rng
        self.proximity = proximity
        self.rangefinder = rangefinder
        self.component_id = component_id
        self.link_index = link_index
        self.room_size_m = tuple(float(s) for s in true_map.size_m)
        self.static = Primitives.from_obstacles(true_map.obstacles)
        self.scene = Scene(self.static, self.room_size_m)  # type: ignore[arg-type]
        self._actor_r = np.array([a.radius_m for a in world.actors], dtype=float)
        self._actor_top = np.array([a.height_m for a in world.actors], dtype=float)
        self._next_contact_s = 0.0
        self.takeoff_s: float | None = None  # the vehicle's first takeoff (simulated s), the takeoff actors' 0
        self._bin_angles_rad = np.radians(proximity.bin_angles_deg()) if proximity is not None else np.zeros(0)
        self._actor_names = world.actor_names()
        self._radius_m = float(vehicle.params.radius_m)
        self._in_contact: set[int] = set()
        self._next_scan_s = 0.0
        self._next_range_s = 0.0
        self._queue: deque[tuple[float, mavlink.MAVLink_message]] = deque()
        self._last_scan: mavlink.MAVLink_message | None = None
        self._last_ranges: list[mavlink.MAVLink_message] = []
        self.sent = 0
        self._seq = 0

    def describe(self) -> str:
        """One line for the SITL's ready message."""
        parts = [f"world {self.world.name or '-'}: {len(self.world.obstacles)} extra obstacles, "
                 f"{len(self.world.actors)} actors"]
        if self.proximity is not None:
            parts.append(f"{self.proximity.kind.value} {self.proximity.rate_hz:g} Hz")
        if self.rangefinder is not None:
            parts.append("rangefinder down" + ("+up" if self.rangefinder.up else ""))
        return "; ".join(parts) + f" (component {self.component_id})"

    # -- geometry ------------------------------------------------------------------------------------
    def _actor_xy(self, time_s: float) -> np.ndarray:
        return np.array([a.position_xy_m(a.clock_s(time_s, self.takeoff_s)) for a in self.world.actors],
                        dtype=float).reshape(-1, 2)

    def true_scan_m(self, time_s: float, position_m: tuple[float, float, float], yaw_rad: float) -> np.ndarray:
        """True distances (m) of the 72 proximity rays at ``time_s`` (walls, obstacles, extras, actors)."""
        assert self.proximity is not None
        directions = yaw_rad - self._bin_angles_rad
        moving = None
        if self.world.actors:
            xy = self._actor_xy(time_s)
            moving = (xy[:, 0], xy[:, 1], self._actor_r, self._actor_top)
        return self.scene.cast((position_m[0], position_m[1]), position_m[2], directions, moving)

    def true_ranges_m(self, time_s: float, position_m: tuple[float, float, float]) -> tuple[float, float]:
        """True (down, up) rangefinder distances (m) at ``time_s``: floor/ceiling, obstacles, actors."""
        x, y, z = position_m
        down, up = vertical_distances(position_m, self.static, self.room_size_m[2])
        for a in self.world.actors:  # standing on the floor: only their tops can lie below the vehicle
            ax, ay = a.position_xy_m(a.clock_s(time_s, self.takeoff_s))
            if (x - ax) ** 2 + (y - ay) ** 2 <= a.radius_m ** 2 and a.height_m <= z:
                down = min(down, z - a.height_m)
        return down, up

    # -- the step ------------------------------------------------------------------------------------
    def step(self, endpoint: Any) -> None:
        """One step of ``endpoint`` (a :class:`~sitl_sim.endpoint.Endpoint`) at its ``now_s``."""
        now_s = endpoint.now_s
        faults = endpoint.faults
        commander = endpoint.commander
        if self.takeoff_s is None and commander.armed and not commander.on_ground():  # the first takeoff
            self.takeoff_s = now_s
            if self.world.starts_at_takeoff:
                commander.announce(SEV_INFO, TAKEOFF_TEXT.format(now_s))
        if self.world.actors and now_s >= self._next_contact_s:
            self._next_contact_s = max(self._next_contact_s + CONTACT_PERIOD_S, now_s)
            self._contacts(now_s)
        silent, frozen, extra_std = faults.sensor_state(now_s)
        if self.proximity is not None and now_s >= self._next_scan_s:
            self._next_scan_s = max(self._next_scan_s + 1.0 / self.proximity.rate_hz, now_s)
            if not silent:
                msg = self._last_scan if frozen else self._scan(now_s, extra_std)
                if msg is not None:
                    self._last_scan = msg
                    self._queue.append((now_s + self.proximity.latency_s, msg))
        if self.rangefinder is not None and now_s >= self._next_range_s:
            self._next_range_s = max(self._next_range_s + 1.0 / self.rangefinder.rate_hz, now_s)
            if not silent:
                msgs = self._last_ranges if frozen else self._ranges(now_s, extra_std)
                self._last_ranges = msgs
                for m in msgs:
                    self._queue.append((now_s + self.rangefinder.latency_s, m))
        while self._queue and self._queue[0][0] <= now_s + 1e-9:
            self._send(endpoint, self._queue.popleft()[1])
            self.sent += 1

    def _send(self, endpoint: Any, msg: mavlink.MAVLink_message) -> None:
        """Send on the endpoint's link as component ``component_id``, with this component's own sequence."""
        mav = endpoint.links[self.link_index].mav
        saved = mav.srcComponent, mav.seq
        mav.srcComponent, mav.seq = self.component_id, self._seq
        try:
            endpoint.send(self.link_index, msg)
        finally:
            self._seq = mav.seq
            mav.srcComponent, mav.seq = saved

    def _scan(self, now_s: float, extra_std: float) -> mavlink.MAVLink_message:
        assert self.proximity is not None
        st = self.vehicle.state
        p = st.position_m
        true_m = self.true_scan_m(now_s, (float(p[0]), float(p[1]), float(p[2])), float(st.euler_rad[2]))
        cm = model.quantise_scan(self.proximity, true_m, self.rng, extra_std)
        return model.obstacle_distance(self.proximity, now_s, cm)

    def _ranges(self, now_s: float, extra_std: float) -> list[mavlink.MAVLink_message]:
        assert self.rangefinder is not None
        cfg = self.rangefinder
        p = self.vehicle.state.position_m
        down, up = self.true_ranges_m(now_s, (float(p[0]), float(p[1]), float(p[2])))
        out = [model.distance_sensor(cfg, now_s, model.quantise_range(cfg, down, self.rng, extra_std), False)]
        if cfg.up:
            out.append(model.distance_sensor(cfg, now_s, model.quantise_range(cfg, up, self.rng, extra_std),
                                             True))
        return out

    def _contacts(self, now_s: float) -> None:
        st = self.vehicle.state
        x, y, z = (float(c) for c in st.position_m)
        r = self._radius_m
        for k, actor in enumerate(self.world.actors):
            clock_s = actor.clock_s(now_s, self.takeoff_s)
            ax, ay = actor.position_xy_m(clock_s)
            d_h = math.hypot(x - ax, y - ay) - actor.radius_m
            d_v = z - actor.height_m
            gap = math.hypot(max(d_h, 0.0), max(d_v, 0.0)) + min(max(d_h, d_v), 0.0)
            if gap < r:
                if k not in self._in_contact:
                    self._in_contact.add(k)
                    vx, vy = actor.velocity_xy_m_s(clock_s)
                    v = st.velocity_m_s
                    speed = math.sqrt((float(v[0]) - vx) ** 2 + (float(v[1]) - vy) ** 2 + float(v[2]) ** 2)
                    self.vehicle.record_collision(self._actor_names[k], speed)
            elif gap > r + RELEASE_M:
                self._in_contact.discard(k)
