"""Length polish of a verified path: pull each waypoint toward the chord of its neighbours (elastic band).

The optimiser's cost keeps every sample ``CostWeights.sample_margin_m`` (3 cm) beyond the clearance and
favours smooth paths; through a weave of narrow openings that rounds every forced turn a little wide.
This last step shortens the flown spline while the dense check still passes, so the path ends close to
the shortest safe one without giving up any clearance the design asks for:

- a round visits the waypoints in order; for waypoint ``i`` it tries moving it a fraction (1, 1/2, 1/4,
  1/8) of the way to the nearest point of the segment between its neighbours (the elastic band's pull),
  screens the four candidates at once with the compiled path cost (samples at least
  ``screen_margin_m`` beyond the clearance) and keeps the shortest that is not violated and shorter;
- rounds go on until one shortens the path by less than ``min_gain`` (relative) or ``max_rounds``;
- the result is checked by :func:`mission.verify.verify_path` (points 1 cm apart, exact distances) with at
  least ``keep_margin_m`` to spare; if it fails, the rounds are undone from the last one back, and the
  input (already verified by the caller) is returned unchanged if none passes.

Pure: no clock, no randomness. Returns the polished waypoints, their dense points and their check.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .broadphase import ClearanceField
from .cost import CostWeights, PathCost
from .geometry import FloatArray
from .roommap import RoomMap
from .safety import SafetyProfile
from .verify import VerifyResult, dense_spline_points, verify_path

FRACTIONS = np.array([1.0, 0.5, 0.25, 0.125])


@dataclass(frozen=True)
class PolishConfig:
    screen_margin_m: float = 0.012  # the screening samples' margin beyond the clearance
    keep_margin_m: float = 0.008  # the dense check's margin the polished path must keep
    max_rounds: int = 30
    min_gain: float = 2e-5  # stop when a round shortens the path by less than this fraction


@dataclass(frozen=True)
class Polished:
    waypoints_m: FloatArray  # (K, 3)
    points_m: FloatArray  # dense spline points, <= 1 cm apart
    check: VerifyResult
    rounds: int  # rounds kept (0: the input came back unchanged)


def _pull(knots: FloatArray, i: int) -> FloatArray:
    """Nearest point to knot ``i`` on the segment between its neighbours (knots include start and goal)."""
    prev, here, nxt = knots[i - 1], knots[i], knots[i + 1]
    d = nxt - prev
    t = float(np.clip(np.dot(here - prev, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
    return np.asarray(prev + t * d, dtype=float)


def polish_path(room_map: RoomMap, start_m: FloatArray, goal_m: FloatArray, waypoints_m: FloatArray,
                profile: SafetyProfile, field_: ClearanceField, weights: CostWeights,
                check: VerifyResult, config: PolishConfig = PolishConfig()) -> Polished:
    """Shorten the verified spline through ``waypoints_m`` (K, 3); see the module docstring."""
    wp = np.array(waypoints_m, dtype=float).reshape(-1, 3)
    k = len(wp)
    screen = PathCost(room_map, start_m, goal_m, k, profile,
                      replace(weights, sample_margin_m=config.screen_margin_m), field_)
    lo, hi = screen.bounds.lower.reshape(k, 3), screen.bounds.upper.reshape(k, 3)
    length = float(screen.terms(wp.reshape(1, -1))["length"][0])
    history = [wp.copy()]
    for _ in range(config.max_rounds):
        start_length = length
        for i in range(k):
            knots = np.concatenate([np.asarray(start_m, float)[None], wp, np.asarray(goal_m, float)[None]])
            step = _pull(knots, i + 1) - wp[i]
            if not np.any(step):
                continue
            trials = np.repeat(wp.reshape(1, -1), len(FRACTIONS), axis=0)
            moved = np.clip(wp[i] + FRACTIONS[:, None] * step, lo[i], hi[i])
            trials[:, 3 * i:3 * i + 3] = moved
            terms = screen.terms(trials)
            ok = np.logical_and(np.logical_not(terms["violated"]), terms["length"] < length - 1e-9)
            if np.any(ok):
                best = int(np.flatnonzero(ok)[np.argmin(terms["length"][ok])])
                wp[i] = moved[best]
                length = float(terms["length"][best])
        history.append(wp.copy())
        if start_length - length < config.min_gain * start_length:
            break
    for rounds in range(len(history) - 1, 0, -1):
        points = dense_spline_points(start_m, history[rounds], goal_m)
        result = verify_path(room_map, points, profile)
        if result.ok and result.min_margin_m >= config.keep_margin_m and result.length_m < check.length_m:
            return Polished(history[rounds], points, result, rounds)
    return Polished(np.asarray(waypoints_m, dtype=float).reshape(-1, 3),
                    dense_spline_points(start_m, waypoints_m, goal_m), check, 0)
