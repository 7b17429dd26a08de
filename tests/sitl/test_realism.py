"""The PX4 SIH realistic mode (sitl_sim.estimator) on the real vehicle model: it overshoots a takeoff and
lags a 1 m/s ramp like PX4 SIH did, is reproducible for a seed, and is off by default.

Thresholds: the issue measured PX4 SIH overshooting the takeoff height by 0.3 m and trailing a 1 m/s
ramp by 0.5-1 m; the mode must show at least 70 % of the low ends (0.2 m, 0.35 m) and at most 130 % of
the high ends (0.4 m, 1.3 m). Our default vehicle stays below both floors.
"""

from __future__ import annotations

import numpy as np
import pytest

from companion.setpoints import LineTrajectory
from sitl_sim.cli import build_parser
from sitl_sim.estimator import PX4_SIH, RealisticVehicle
from sitl_sim.physics.vehicle import QuadrotorVehicle
from sitl_sim.types import Setpoint

START = (3.0, 2.0, 0.0)
FRAME_S = 0.004  # the endpoint's frame


def fly(realistic: bool, seed: int = 0) -> dict[str, float]:
    """Take off 1 m at 0.5 m/s, hold, then 3 m east at 1 m/s; metrics on the reported (estimated) state."""
    vehicle = QuadrotorVehicle(start_position_m=START)
    v = RealisticVehicle(vehicle, PX4_SIH, np.random.default_rng(seed)) if realistic else vehicle
    v.arm()
    top = (START[0], START[1], 1.0)
    end = (START[0] + 3.0, START[1], 1.0)
    out = {"overshoot_m": 0.0, "lag_m": 0.0, "cross_m": 0.0}
    t = 0.0
    for line, hold_s in ((LineTrajectory(START, top, 0.5, 1.0), 6.0), (LineTrajectory(top, end, 1.0, 1.0), 2.0)):
        t0 = t
        while t - t0 < line.duration_s + hold_s:
            s = line.sample(t - t0)
            moving = t - t0 < line.duration_s
            v.set_setpoint(Setpoint(position_m=np.asarray(s.position_m),
                                    velocity_m_s=np.asarray(s.velocity_m_s) if moving else np.zeros(3)))
            state = v.step(FRAME_S)
            t += FRAME_S
            p = state.position_m
            if line.goal[0] == START[0]:  # takeoff
                out["overshoot_m"] = max(out["overshoot_m"], float(p[2]) - 1.0)
            else:
                out["lag_m"] = max(out["lag_m"], float(s.position_m[0] - p[0]))
                out["cross_m"] = max(out["cross_m"], abs(float(p[1] - START[1])))
    out["final_x_m"] = float(v.state.position_m[0])
    return out


@pytest.fixture(scope="module")
def realistic() -> dict[str, float]:
    return fly(True, seed=3)


def test_realistic_mode_overshoots_and_lags_like_px4_sih(realistic: dict[str, float]) -> None:
    assert 0.2 <= realistic["overshoot_m"] <= 0.4
    assert 0.35 <= realistic["lag_m"] <= 1.3
    assert realistic["cross_m"] < 0.3  # lags along the line, does not wander off it
    assert abs(realistic["final_x_m"] - (START[0] + 3.0)) < 0.3  # and gets there


def test_default_vehicle_tracks_tightly() -> None:
    d = fly(False)
    assert d["overshoot_m"] < 0.1
    assert d["lag_m"] < 0.3  # 0.23 m measured (the acceleration phase), below the mode's 0.35 m floor


def test_realistic_mode_is_reproducible_for_a_seed(realistic: dict[str, float]) -> None:
    assert fly(True, seed=3) == realistic
    assert fly(True, seed=4) != realistic  # the drift differs with the seed


def test_realism_is_off_by_default() -> None:
    assert build_parser().parse_args(["--map", "m.yaml"]).realism == "off"
    assert build_parser().parse_args(["--map", "m.yaml", "--realism", "px4-sih"]).realism == "px4-sih"
