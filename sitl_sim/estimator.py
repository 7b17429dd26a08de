"""A realistic mode (``sitl-sim --realism px4-sih``): the response and the estimate of a PX4 SIH quadrotor.

Our own controller tracks a setpoint almost perfectly and reports the true position. A real PX4 does
neither: its estimate overshoots a takeoff by tenths of a metre and settles in seconds, trails a 1 m/s ramp
by over half a metre, and drifts while hovering. This module reproduces that around the unchanged vehicle
model, as a wrapper (:class:`RealisticVehicle`) with two parts:

- response: each finite setpoint position component passes through a second-order filter (natural
  frequency ``*_natural_hz``, damping ``*_damping``, horizontal and vertical apart; the setpoint velocity
  and acceleration feed it forward) before the controller sees it. Along a ramp of speed v it trails by
  about ``2 * damping * (1 - velocity_feedforward) / (2 pi natural_hz) * v``; where the ramp stops, an
  underdamped filter overshoots.
- estimate: the reported position (and the one the controller holds, so the estimate, not the truth, sits
  on the setpoint) is the true one plus a drift, an Ornstein-Uhlenbeck process per axis (standard
  deviation ``drift_std_m``, correlation time ``drift_tau_s``) from an explicit numpy Generator.

Pure: simulated time only, no sockets, clocks or printing. Room frame ENU, SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sitl_sim.types import CollisionEvent, Disturbances, Setpoint, Vec3, VehicleState

FILTER_DT_S = 0.002  # the filters' integration step (s)


@dataclass(frozen=True)
class RealismParams:
    """The response and estimate model (see the module docstring). Units: Hz, 1, m, s."""

    horizontal_natural_hz: float
    horizontal_damping: float
    vertical_natural_hz: float
    vertical_damping: float
    drift_std_m: tuple[float, float, float]  # east, north, up
    drift_tau_s: float
    velocity_feedforward: float = 0.0  # fraction of the setpoint velocity fed forward (0..1)
    vertical_velocity_feedforward: float | None = None  # the vertical axis' own fraction (None: the same)

    def ramp_lag_s(self, vertical: bool = False) -> float:
        """Steady lag behind a constant-speed ramp (s): multiply by the speed for metres."""
        hz, zeta = ((self.vertical_natural_hz, self.vertical_damping) if vertical
                    else (self.horizontal_natural_hz, self.horizontal_damping))
        return 2.0 * zeta * (1.0 - self.feedforward(vertical)) / (2.0 * math.pi * hz)

    def feedforward(self, vertical: bool = False) -> float:
        """The fraction of the setpoint velocity fed forward on the horizontal or the vertical axis."""
        if vertical and self.vertical_velocity_feedforward is not None:
            return self.vertical_velocity_feedforward
        return self.velocity_feedforward


# The PX4 SIH behaviour this mode imitates; how the numbers were chosen is in docs/px4-sih.md.
# Fitted to three fresh-start default-parameter PX4 SIH flights (02e73e3b6f): a horizontal response that
# feeds the setpoint velocity forward in full (the ramp error is the estimate's, not a filter lag), a slow,
# overdamped vertical one (no takeoff overshoot; the estimate creeps up to the target height for seconds,
# as PX4's did), and a fast-wandering estimate (0.2 m, 2 s) that the controller cannot hold on the
# setpoint: most of PX4's hover wander and ramp error.
PX4_SIH = RealismParams(horizontal_natural_hz=0.60, horizontal_damping=0.70, vertical_natural_hz=0.12,
                        vertical_damping=2.00, drift_std_m=(0.20, 0.20, 0.03), drift_tau_s=2.0,
                        velocity_feedforward=1.0, vertical_velocity_feedforward=0.8)
REALISMS: dict[str, RealismParams] = {"px4-sih": PX4_SIH}


class ResponseFilter:
    """Second-order filter of a 3-D position setpoint with velocity/acceleration feed-forward (pure).

    State per axis: position p, velocity v. ``p'' = 2 zeta w (k v_sp - v) + w^2 (p_sp - p)`` with k the
    velocity feed-forward fraction: an under-damped follower that trails a ramp (k < 1) and overshoots
    where it stops; NaN setpoint components reset that axis to the actual position (not controlled).
    """

    def __init__(self, params: RealismParams, position_m: Vec3):
        w_h = 2.0 * math.pi * params.horizontal_natural_hz
        w_v = 2.0 * math.pi * params.vertical_natural_hz
        self._w2 = np.array([w_h * w_h, w_h * w_h, w_v * w_v])
        self._2zw = np.array([2.0 * params.horizontal_damping * w_h, 2.0 * params.horizontal_damping * w_h,
                              2.0 * params.vertical_damping * w_v])
        self._kff = np.array([params.feedforward(), params.feedforward(), params.feedforward(vertical=True)])
        self.position_m = np.array(position_m, dtype=float)
        self.velocity_m_s = np.zeros(3)

    def reset(self, position_m: Vec3) -> None:
        self.position_m = np.array(position_m, dtype=float)
        self.velocity_m_s = np.zeros(3)

    def step(self, dt_s: float, sp_position_m: Vec3, sp_velocity_m_s: Vec3, actual_m: Vec3) -> None:
        """Advance ``dt_s`` towards the setpoint (semi-implicit Euler in ``FILTER_DT_S`` steps)."""
        free = ~np.isfinite(sp_position_m)
        p_sp = np.where(free, 0.0, sp_position_m)
        v_ff = self._kff * np.nan_to_num(sp_velocity_m_s, nan=0.0)
        n = max(1, int(math.ceil(dt_s / FILTER_DT_S - 1e-9)))
        h = dt_s / n
        p, v = self.position_m, self.velocity_m_s
        for _ in range(n):
            acc = self._2zw * (v_ff - v) + self._w2 * (p_sp - p)
            v = v + h * acc
            p = p + h * v
        self.position_m = np.where(free, actual_m, p)
        self.velocity_m_s = np.where(free, 0.0, v)


class Drift:
    """Ornstein-Uhlenbeck drift per axis (m), exact discretisation, from an explicit Generator."""

    def __init__(self, std_m: tuple[float, float, float], tau_s: float, rng: np.random.Generator):
        self.std_m = np.asarray(std_m, dtype=float)
        self.tau_s = float(tau_s)
        self.rng = rng
        self.offset_m = np.zeros(3)

    def step(self, dt_s: float) -> None:
        if dt_s <= 0.0:
            return
        a = math.exp(-dt_s / self.tau_s)
        self.offset_m = a * self.offset_m + self.std_m * math.sqrt(1.0 - a * a) * self.rng.standard_normal(3)


class RealisticVehicle:
    """A :class:`~sitl_sim.types.VehicleModel` around another: shaped setpoints, a drifting estimate.

    ``state`` reports the estimate (true position + drift) as the position; everything else (physics,
    collisions, battery) is the inner vehicle's. The controller is given the shaped setpoint minus the
    drift, so the estimate sits where the shaped setpoint is, as on a real autopilot.
    """

    def __init__(self, inner: Any, params: RealismParams, rng: np.random.Generator):
        self.inner = inner
        self.params = params
        self.drift = Drift(params.drift_std_m, params.drift_tau_s, rng)
        self.response = ResponseFilter(params, inner.state.position_m)
        self._setpoint: Setpoint | None = None
        self._state: VehicleState | None = None

    # -- VehicleModel ---------------------------------------------------------------------------------
    @property
    def disturbances(self) -> Disturbances:
        return self.inner.disturbances  # type: ignore[no-any-return]

    @disturbances.setter
    def disturbances(self, value: Disturbances) -> None:
        self.inner.disturbances = value

    @property
    def collision_events(self) -> list[CollisionEvent]:
        return self.inner.collision_events  # type: ignore[no-any-return]

    @property
    def state(self) -> VehicleState:
        if self._state is None:
            s = self.inner.state
            self._state = replace(s, position_m=s.position_m + self.drift.offset_m)
        return self._state

    def set_setpoint(self, setpoint: Setpoint) -> None:
        self._setpoint = setpoint
        self._apply()

    def arm(self) -> None:
        self.response.reset(self.state.position_m)
        self.inner.arm()
        self._state = None

    def disarm(self) -> None:
        self.inner.disarm()
        self._setpoint = None
        self._state = None

    def step(self, dt_s: float) -> VehicleState:
        self.drift.step(dt_s)
        estimate = self.inner.state.position_m + self.drift.offset_m
        sp = self._setpoint
        if sp is not None and sp.position_m is not None and self.inner.armed:
            vel = sp.velocity_m_s if sp.velocity_m_s is not None else np.zeros(3)
            self.response.step(dt_s, np.asarray(sp.position_m, dtype=float), np.asarray(vel, dtype=float),
                               estimate)
        else:
            self.response.reset(estimate)
        self._apply()
        self.inner.step(dt_s)
        self._state = None
        return self.state

    def __getattr__(self, name: str) -> Any:  # everything else (landed, armed, params, ...) is the inner's
        return getattr(self.inner, name)

    # -- internals ------------------------------------------------------------------------------------
    def _apply(self) -> None:
        sp = self._setpoint
        if sp is None:
            return
        if sp.position_m is None:
            self.inner.set_setpoint(sp)
            return
        pos = np.asarray(sp.position_m, dtype=float)
        shaped = np.where(np.isfinite(pos), self.response.position_m, np.nan) - self.drift.offset_m
        vel = sp.velocity_m_s
        if vel is not None:
            v = np.asarray(vel, dtype=float)
            vel = np.where(np.isfinite(pos) & np.isfinite(v), self.response.velocity_m_s, v)
        self.inner.set_setpoint(Setpoint(shaped, vel, None if vel is not None else sp.acceleration_m_s2,
                                         sp.yaw_rad, sp.yaw_rate_rad_s))
