"""Before a replan the vehicle settles at its hold point: there and slow, not only slow."""

from __future__ import annotations

import math

import numpy as np

from companion.failsafe_supervisor import Phase
from companion.step_flight import SETTLE_BEFORE_REPLAN_S, SETTLE_RADIUS_M, settle_at
from companion.telemetry import Snapshot


class BrakingVehicle:
    """A position loop like a multicopter's (second order, damping 0.6, 3 rad/s) told to hold at the origin
    while it flies at 1 m/s along x: it overshoots by about 0.15 m, stops there, and comes back."""

    def __init__(self) -> None:
        self.t_s = 0.0
        self.x = np.zeros(2)
        self.v = np.array([1.0, 0.0])
        self.ticks: list[tuple[float, float, float]] = []  # (time, distance from the hold point, speed)

    def now(self) -> float:
        return self.t_s

    def sleep(self, dt_s: float) -> None:
        for _ in range(10):
            h = dt_s / 10
            a = -9.0 * self.x - 2 * 0.6 * 3.0 * self.v
            self.v = self.v + a * h
            self.x = self.x + self.v * h
        self.t_s += dt_s

    def tick(self, phase: Phase) -> Snapshot:
        assert phase is Phase.HOLD
        self.ticks.append((self.t_s, float(np.hypot(*self.x)), float(np.hypot(*self.v))))
        return Snapshot(self.t_s, position_m=(float(self.x[0]), float(self.x[1]), 1.0),
                        velocity_m_s=(float(self.v[0]), float(self.v[1]), 0.0))


def test_a_vehicle_braking_past_its_hold_point_settles_back_on_it_before_the_replan():
    vehicle = BrakingVehicle()
    settle_at(vehicle, (0.0, 0.0, 1.0))  # type: ignore[arg-type]
    _, far_m, _ = max(vehicle.ticks, key=lambda tk: tk[1])
    assert far_m > 0.12  # it did overshoot: slowest there, at the far end
    slow_far = [tk for tk in vehicle.ticks if tk[2] < 0.15 and tk[1] > 0.1]
    assert slow_far, "the overshoot has a slow moment far from the hold point (where a plan once started)"
    assert math.hypot(*vehicle.x) <= SETTLE_RADIUS_M
    assert float(np.hypot(*vehicle.v)) < 0.15
    assert vehicle.t_s < SETTLE_BEFORE_REPLAN_S


def test_settling_gives_up_after_its_time():
    class Drifting(BrakingVehicle):
        def sleep(self, dt_s: float) -> None:  # a steady wind: 0.3 m off, never closer
            self.x = np.array([0.3, 0.0])
            self.v = np.zeros(2)
            self.t_s += dt_s

    vehicle = Drifting()
    settle_at(vehicle, (0.0, 0.0, 1.0))  # type: ignore[arg-type]
    assert SETTLE_BEFORE_REPLAN_S <= vehicle.t_s < SETTLE_BEFORE_REPLAN_S + 0.2
