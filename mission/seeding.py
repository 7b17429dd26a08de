"""Seeds for the optimiser from the corridors, and the verified fallbacks plan_path may fly instead.

A seed is K waypoints whose spline already passes the dense check. :func:`corridor_seeds` finds K and a
seed on the shortest corridor (evenly along its route, or on the route's corners first, for K = 5, 6, ...
24), then seeds at the same K on the other corridors whose route is at most 15 % longer. When no K up to
24 works (a tight weave: the spline through few waypoints cuts a corner), the
route-smoothed spline of :func:`mission.corridors.spline_on_band` (waypoints 0.15-0.6 m apart along the
band) is the seed and sets K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .broadphase import ClearanceField
from .corridors import Corridor, spline_on_band
from .cost import CostWeights, PathCost
from .geometry import FloatArray
from .roommap import RoomMap
from .safety import SafetyProfile
from .spline import resample_polyline
from .verify import dense_spline_points, verify_path

SEED_WAYPOINTS = 5
MAX_WAYPOINTS = 24
ALTERNATIVE_SLACK = 1.15  # other corridors seed part of the population if their route is at most 15 % longer


@dataclass(frozen=True)
class Seed:
    """A verified seed: waypoints (K, 3), the corridor's rank (0: shortest route) and how it was built."""

    waypoints_m: FloatArray
    corridor: int
    kind: str  # "route-seed" (K from 5..24) or "route-smoothed" (dense waypoints along the band)


def route_waypoint_candidates(route: FloatArray, k: int) -> list[FloatArray]:
    """Ways of putting k waypoints on a route polyline: evenly by arc length, and corners first."""
    dense = resample_polyline(route, 0.01)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    even = dense[np.searchsorted(s, np.linspace(0, s[-1], k + 2)[1:-1]).clip(0, len(dense) - 1)]
    out = [even]
    corners = route[1:-1]
    if 0 < len(corners) <= k:
        rs = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
        fill = k - len(corners)
        # spread the remaining waypoints over the longest legs
        legs = np.diff(rs)
        extra = np.zeros(len(legs), dtype=int)
        for _ in range(fill):
            extra[int(np.argmax(legs / (extra + 1)))] += 1
        pts = []
        for i in range(len(legs)):
            a, b = route[i], route[i + 1]
            for j in range(extra[i]):
                pts.append(a + (b - a) * (j + 1) / (extra[i] + 1))
            if i + 1 < len(route) - 1:
                pts.append(route[i + 1])
        out.append(np.array(pts))
    return out


def _verified(room_map: RoomMap, cost: PathCost, start: FloatArray, goal: FloatArray, wp: FloatArray,
              profile: SafetyProfile) -> bool:
    c = float(cost(wp.reshape(1, -1))[0])
    return cost.is_feasible_cost(c) and verify_path(room_map, dense_spline_points(start, wp, goal), profile).ok


def _seed_at(room_map: RoomMap, cost: PathCost, start: FloatArray, goal: FloatArray, corridor: Corridor,
             k: int, profile: SafetyProfile) -> FloatArray | None:
    for cand in route_waypoint_candidates(corridor.route_m, k):
        if len(cand) == k and _verified(room_map, cost, start, goal, cand, profile):
            return cand
    return None


def corridor_seeds(room_map: RoomMap, start: FloatArray, goal: FloatArray, profile: SafetyProfile,
                   field: ClearanceField, weights: CostWeights, corridors: list[Corridor], k_fixed: int | None,
                   band_margin_m: float) -> tuple[int, list[Seed]]:
    """K and the seeds (best corridor first); no seeds if no corridor gives a verified spline."""
    k_values = [k_fixed] if k_fixed is not None else list(range(SEED_WAYPOINTS, MAX_WAYPOINTS + 1))
    k_default = k_fixed if k_fixed is not None else SEED_WAYPOINTS
    for rank, corridor in enumerate(corridors):
        for k in k_values:
            cost = PathCost(room_map, start, goal, k, profile, weights, field)
            wp = _seed_at(room_map, cost, start, goal, corridor, k, profile)
            if wp is None:
                continue
            seeds = [Seed(wp, rank, "route-seed")]
            for other_rank, other in enumerate(corridors):
                if other_rank == rank or other.length_m > ALTERNATIVE_SLACK * corridor.length_m:
                    continue
                other_wp = _seed_at(room_map, cost, start, goal, other, k, profile)
                if other_wp is not None:
                    seeds.append(Seed(other_wp, other_rank, "route-seed"))
            return k, seeds
        if k_fixed is None:
            smoothed = spline_on_band(room_map, field, corridor, start, goal, profile, band_margin_m)
            if smoothed is not None:
                return len(smoothed[0]), [Seed(smoothed[0], rank, "route-smoothed")]
    return k_default, []


def seeded_population(seeds: list[Seed], population: int, fraction: float, dims: int,
                      rng: np.random.Generator) -> FloatArray:
    """The seeded part of the initial population (rows of ``dims``): each seed once, then jittered copies
    (N(0, 5 cm)), shared out over the seeds, the first seed's share the largest."""
    n_seeded = max(1, int(round(fraction * population)), len(seeds))
    shares = [n_seeded // len(seeds)] * len(seeds)
    shares[0] += n_seeded - sum(shares)
    rows = [s.waypoints_m.reshape(1, -1) for s in seeds]
    for seed, share in zip(seeds, shares, strict=True):
        base = seed.waypoints_m.reshape(1, -1)
        if share > 1:
            rows.append(base + rng.normal(0.0, 0.05, (share - 1, dims)))
    return np.concatenate(rows)[:max(n_seeded, len(seeds))]
