"""The PX4 SIH realistic mode (sitl_sim.estimator) on the real vehicle model: it wanders while hovering,
trails a 1 m/s ramp and takes its time to settle after the takeoff like PX4 SIH did, does not overshoot the
takeoff, is reproducible for a seed, and is off by default.

Thresholds from three fresh-start, default-parameter PX4 SIH flights (02e73e3b6f, bench/autopilot_response.py
--hover 5, bench/results/autopilot-response/px4-sih-default-r1..r3.json): medians hover wander 0.39 m, ramp
lag max 0.48 m, takeoff overshoot 0.00 m (largest 0.09 m), settle to 5 cm never (2 of 3; the third 7.6 s).
The mode's median over five seeds must lie within 30 % of PX4's wander and lag medians; its takeoff
overshoot within 0.03 m of PX4's median (30 % of PX4's largest: a relative band around 0 is empty); its
median settle time at least 5 s (never settled counts as infinite). Our default vehicle stays far below the
wander and lag floors and settles at once, so the test fails when the mode is off.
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
FRAME_S = 0.01
SEEDS = range(5)
PX4_WANDER_M = 0.387  # medians of px4-sih-default-r1..r3
PX4_LAG_M = 0.479
PX4_LAG_MAX_M = 1.071  # the largest of the three runs (r1)
PX4_OVERSHOOT_MAX_M = 0.094
SETTLE_BAND_M = 0.05  # the bench's settle band


def fly(realistic: bool, seed: int = 0) -> dict[str, float]:
    """The bench's flight: 1 m up at 0.5 m/s, 4 s to settle, 5 s hover, 3 m east at 1 m/s, 5 s hold.
    Metrics on the reported (estimated) state, against the sent setpoint (m)."""
    vehicle = QuadrotorVehicle(start_position_m=START)
    v = RealisticVehicle(vehicle, PX4_SIH, np.random.default_rng(seed)) if realistic else vehicle
    v.arm()
    top = np.array((START[0], START[1], 1.0))
    end = (START[0] + 3.0, START[1], 1.0)
    out = {"overshoot_m": 0.0, "wander_m": 0.0, "lag_m": 0.0, "cross_m": 0.0, "settle_s": 0.0}
    t = 0.0
    for takeoff, line, hold_s in ((True, LineTrajectory(START, tuple(top), 0.5, 1.0), 9.0),
                                  (False, LineTrajectory(tuple(top), end, 1.0, 1.0), 5.0)):
        t0 = t
        while t - t0 < line.duration_s + hold_s:
            s = line.sample(t - t0)
            moving = t - t0 < line.duration_s
            v.set_setpoint(Setpoint(position_m=np.asarray(s.position_m),
                                    velocity_m_s=np.asarray(s.velocity_m_s) if moving else np.zeros(3)))
            state = v.step(FRAME_S)
            t += FRAME_S
            p = state.position_m
            if takeoff:
                out["overshoot_m"] = max(out["overshoot_m"], float(p[2]) - 1.0)
                after_ramp_s = t - t0 - line.duration_s
                if after_ramp_s > 0.0 and abs(float(p[2]) - 1.0) > SETTLE_BAND_M:
                    # still outside the band: settled (if ever) only later; outside in the last second
                    # of the hold counts as never
                    out["settle_s"] = after_ramp_s if after_ramp_s < hold_s - 1.0 else float("inf")
                if t - t0 >= line.duration_s + 4.0:
                    out["wander_m"] = max(out["wander_m"], float(np.linalg.norm(p - top)))
            else:
                out["lag_m"] = max(out["lag_m"], float(s.position_m[0] - p[0]))
                out["cross_m"] = max(out["cross_m"], abs(float(p[1] - START[1])))
    out["final_x_m"] = float(v.state.position_m[0])
    return out


def median(flights: list[dict[str, float]]) -> dict[str, float]:
    return {k: float(np.median([f[k] for f in flights])) for k in flights[0]}


@pytest.fixture(scope="module")
def realistic() -> list[dict[str, float]]:
    return [fly(True, seed=s) for s in SEEDS]


def test_realistic_mode_wanders_and_lags_like_px4_sih(realistic: list[dict[str, float]]) -> None:
    m = median(realistic)
    assert 0.7 * PX4_WANDER_M <= m["wander_m"] <= 1.3 * PX4_WANDER_M
    assert 0.7 * PX4_LAG_M <= m["lag_m"] <= 1.3 * PX4_LAG_M
    assert m["overshoot_m"] <= 0.3 * PX4_OVERSHOOT_MAX_M
    assert m["settle_s"] >= 5.0  # PX4: never (2 of 3), 7.6 s
    assert m["cross_m"] < 0.6  # PX4 median cross-track 0.31 m: it wanders, it does not leave the line
    assert abs(m["final_x_m"] - (START[0] + 3.0)) < 0.5  # and gets there


def test_default_vehicle_tracks_tightly() -> None:
    d = fly(False)
    assert d["overshoot_m"] < 0.1
    assert d["wander_m"] < 0.7 * PX4_WANDER_M / 4  # far below the mode's floor
    assert d["lag_m"] < 0.7 * PX4_LAG_M  # 0.23 m (the acceleration phase), below the mode's floor
    assert d["settle_s"] < 5.0


def test_realistic_mode_is_reproducible_for_a_seed(realistic: list[dict[str, float]]) -> None:
    assert fly(True, seed=0) == realistic[0]
    assert fly(True, seed=1) != realistic[0]  # the drift differs with the seed


def test_realism_is_off_by_default() -> None:
    assert build_parser().parse_args(["--map", "m.yaml"]).realism == "off"
    assert build_parser().parse_args(["--map", "m.yaml", "--realism", "px4-sih"]).realism == "px4-sih"
