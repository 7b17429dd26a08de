"""Plan a path: WCA-HS (or a baseline) over K spline waypoints, seeded from free-space corridors.

``plan_path`` is the one entry point the CLI, the benchmarks and the companion daemon use. It never
reports a path as feasible unless the independent dense check (:func:`mission.verify.verify_path`,
points at most 1 cm apart, exact distances to every obstacle) passes.

With route seeding on (the default), the route search looks for up to ``PlannerConfig.corridors`` routes
through different corridors (:mod:`mission.corridors`); the shortest corridor's verified seed sets K and
seeds most of the seeded part of the population, corridors at most 15 % longer seed the rest
(:mod:`mission.seeding`). What is flown (``PlanResult.candidate``): the optimiser's best if it verifies
("optimiser"), else the shortest verified seed ("route-seed" or "route-smoothed"), else a route-smoothed
spline along the corridors in order ("route-smoothed"); "none" if nothing verifies. The chosen path is then
shortened by :mod:`mission.polish` (an elastic band on its waypoints, verified again at 1 cm;
``PlanResult.polish_rounds``, ``unpolished_length_m``). With route seeding off (the seed paper's setup)
there is neither fallback nor polish.

The trajectory obeys the map's slow zones. A profile that trades margin for speed (the low-light one,
``SafetyProfile.tight_buffer_m``) first plans with its full clearance; only when that finds no path does it
plan again keeping the tight clearance and time the path so that the speed never exceeds what the
clearance at each point allows (docs/maps.md, "Night"); ``PlanResult.margin_traded`` says so.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .broadphase import ClearanceField
from .corridors import Corridor, find_corridors, spline_on_band
from .cost import CostWeights, PathCost
from .energy import flight_energy_j
from .errors import PlanningInputError
from .geometry import FloatArray
from .graph import free_route
from .optim.registry import ALGORITHMS, make_optimizer
from .polish import polish_path
from .roommap import Point, RoomMap
from .safety import NORMAL, SafetyProfile
from .seeding import MAX_WAYPOINTS, SEED_WAYPOINTS, Seed, corridor_seeds, route_waypoint_candidates, seeded_population
from .spline import resample_polyline
from .trajectory import Trajectory, time_path
from .vehicle import Vehicle
from .verify import VerifyResult, allowed_speed_m_s, dense_spline_points, verify_path, verify_speed

Progress = Callable[[int, float], bool | None]
# a speed cap (slow zone, a trading profile's clearance rule) is reached this far before it along the path:
# the flight controller trails a commanded deceleration (mission.trajectory.time_path, cap_lead_m)
CAP_LEAD_M = 0.3
PATH_SPACING_M = 0.049  # the JSON path is <= 0.05 m apart even after rounding to 0.1 mm


@dataclass(frozen=True)
class PlannerConfig:
    """Planner options. ``waypoints=None`` chooses K from the map (at least the seed's 5)."""

    algorithm: str = "wca-hs"
    population: int = 50
    iterations: int | None = None  # None: the algorithm's seed default (WCA/WCA-HS 1000)
    hs_iterations: int = 100
    waypoints: int | None = None
    profile: SafetyProfile = NORMAL
    seed: int = 0
    seed_route: bool = True  # seed part of the harmony memory from a free-space route
    seeded_fraction: float = 0.2
    corridors: int = 3  # routes through different corridors the route search looks for (route seeding on)
    vehicle: Vehicle | None = None  # the model for the plan's energy; None: config/vehicle.yaml
    polish: bool = True  # shorten the verified path at the end (mission.polish; route seeding on only)
    weights: CostWeights = field(default_factory=CostWeights)

    def __post_init__(self) -> None:
        if self.algorithm not in ALGORITHMS:
            raise PlanningInputError(f"--algorithm: unknown {self.algorithm!r}; one of {', '.join(ALGORITHMS)}")
        for name in ("population", "hs_iterations"):
            if getattr(self, name) < 1:
                raise PlanningInputError(f"--{name.replace('_', '-')}: must be >= 1 (got {getattr(self, name)})")
        if self.iterations is not None and self.iterations < 1:
            raise PlanningInputError(f"--iterations: must be >= 1 (got {self.iterations})")
        if self.corridors < 1:
            raise PlanningInputError(f"--corridors: must be >= 1 (got {self.corridors})")
        if self.waypoints is not None and not 1 <= self.waypoints <= 60:
            raise PlanningInputError(f"--waypoints: must be in 1..60 (got {self.waypoints})")


@dataclass(frozen=True)
class PlanResult:
    map_name: str
    algorithm: str
    seed: int
    feasible: bool
    length_m: float
    cost: float
    waypoints: FloatArray  # (K, 3)
    path: FloatArray  # (N, 3), start to goal, spacing <= 0.05 m
    evaluations: int
    elapsed_s: float
    history: list[float]
    min_clearance_m: float  # smallest distance to an obstacle/wall surface minus nothing (true distance)
    min_margin_m: float  # smallest margin beyond the required clearance (>= 0 when feasible)
    trajectory: Trajectory | None
    energy_j: float
    start_m: FloatArray
    goal_m: FloatArray
    profile: SafetyProfile
    seeded: bool
    reason: str = ""
    candidate: str = "optimiser"  # what was flown: "optimiser", "route-seed", "route-smoothed" or "none"
    corridor: int = -1  # rank (by route length, 0 the shortest) of the corridor it came from; -1 unseeded
    corridors_tried: int = 0
    optimiser_feasible: bool = False  # the optimiser's own best passed the dense check
    map_source: str = "<memory>"  # the map file the plan was made on (RoomMap.source)
    polish_rounds: int = 0  # elastic-band rounds kept by mission.polish (0: flown as chosen)
    unpolished_length_m: float = 0.0  # length of the chosen candidate before the polish
    margin_traded: bool = False  # planned with the profile's tight clearance, slower where it is tight

    @property
    def duration_s(self) -> float:
        return self.trajectory.duration_s if self.trajectory is not None else 0.0

    def to_json_dict(self) -> dict[str, object]:
        """The ``mission plan --json`` object (design section 6 (docs/design.md))."""
        return {
            "map": self.map_name,
            "algorithm": self.algorithm,
            "seed": self.seed,
            "feasible": self.feasible,
            "length_m": round(self.length_m, 4),
            "cost": self.cost,
            "waypoints": np.round(self.waypoints, 4).tolist(),
            "path": np.round(self.path, 4).tolist(),
            "evaluations": self.evaluations,
            "elapsed_s": round(self.elapsed_s, 4),
            "history": [float(h) for h in self.history],
            "start": list(map(float, self.start_m)),
            "goal": list(map(float, self.goal_m)),
            "n_waypoints": int(len(self.waypoints)),
            "min_margin_m": round(self.min_margin_m, 4),
            "min_clearance_m": round(self.min_clearance_m, 4),
            "duration_s": round(self.duration_s, 3),
            "energy_j": round(self.energy_j, 2),
            "profile": {"name": self.profile.name, "clearance_m": self.profile.clearance_m,
                        "v_max_m_s": self.profile.v_max_m_s, "a_max_m_s2": self.profile.a_max_m_s2,
                        "tilt_max_deg": self.profile.tilt_max_deg, "floor_m": self.profile.floor_m},
            "seeded_from_route": self.seeded,
            "reason": self.reason,
            "candidate": self.candidate,
            "corridor": self.corridor,
            "corridors_tried": self.corridors_tried,
            "optimiser_feasible": self.optimiser_feasible,
            "polish_rounds": self.polish_rounds,
            "unpolished_length_m": round(self.unpolished_length_m, 4),
            "margin_traded": self.margin_traded,
            **({"map_path": self.map_source} if self.map_source != "<memory>" else {}),
        }


def choose_seed(room_map: RoomMap, start: FloatArray, goal: FloatArray, profile: SafetyProfile,
                field_: ClearanceField, weights: CostWeights, k_fixed: int | None,
                ) -> tuple[int, FloatArray | None, FloatArray | None]:
    """K and a feasible seed (K, 3) on the grid's shortest route, or (K, None, route) if none was found
    (the single-corridor seeding of earlier versions, kept for the benchmarks that compare with it)."""
    route = free_route(field_, start, goal, margin_m=weights.sample_margin_m + 0.01)
    k_min = k_fixed if k_fixed is not None else SEED_WAYPOINTS
    if route is None:
        return k_min, None, None
    k_values = [k_fixed] if k_fixed is not None else range(k_min, MAX_WAYPOINTS + 1)
    for k in k_values:
        cost = PathCost(room_map, start, goal, k, profile, weights, field_)
        for cand in route_waypoint_candidates(route, k):
            if len(cand) != k:
                continue
            c = float(cost(cand.reshape(1, -1))[0])
            if cost.is_feasible_cost(c) and verify_path(room_map, dense_spline_points(start, cand, goal),
                                                        profile).ok:
                return k, cand, route
    return k_min, None, route


def plan_path(room_map: RoomMap, start: Point | FloatArray, goal: Point | FloatArray,
              config: PlannerConfig = PlannerConfig(), rng: np.random.Generator | None = None,
              progress: Progress | None = None, clock: Callable[[], float] = time.perf_counter) -> PlanResult:
    """Plan from ``start`` to ``goal`` (room frame). Raises MapError/PlanningInputError on bad input."""
    profile = config.profile
    start_m = np.asarray(start, dtype=float)
    goal_m = np.asarray(goal, dtype=float)
    room_map.check_point("start", tuple(start_m), profile.tight())  # type: ignore[arg-type]
    room_map.check_point("goal", tuple(goal_m), profile.tight())  # type: ignore[arg-type]
    rng = rng if rng is not None else np.random.default_rng(config.seed)
    t0 = clock()
    result = _plan_once(room_map, start_m, goal_m, config, rng, progress, None, clock)
    if result.feasible or not profile.trades_margin:
        return replace(result, elapsed_s=clock() - t0)
    tight = replace(config, profile=profile.tight())
    traded = _plan_once(room_map, start_m, goal_m, tight, rng, progress, profile, clock)
    if not traded.feasible:
        return replace(result, elapsed_s=clock() - t0, evaluations=result.evaluations + traded.evaluations,
                       reason=f"{result.reason}; with the tight clearance {profile.tight_clearance_m:.2f} m "
                       f"too: {traded.reason}")
    return replace(traded, profile=profile, margin_traded=True, elapsed_s=clock() - t0,
                   evaluations=result.evaluations + traded.evaluations)


def speed_limit_for(room_map: RoomMap, profile: SafetyProfile, trade: SafetyProfile | None,
                    ) -> Callable[[FloatArray], FloatArray] | None:
    """The position-dependent speed cap for timing a path planned with ``profile``: the slow zones and,
    when ``trade`` is a profile that trades margin for speed, what the clearance allows. None when nothing
    caps the speed."""
    trading = trade if trade is not None and trade.trades_margin else None
    if not room_map.slow_zones and trading is None:
        return None
    return lambda pts: allowed_speed_m_s(room_map, pts, profile, trading)


def _plan_once(room_map: RoomMap, start_m: FloatArray, goal_m: FloatArray, config: PlannerConfig,
               rng: np.random.Generator, progress: Progress | None, trade: SafetyProfile | None,
               clock: Callable[[], float]) -> PlanResult:
    """One planning run with ``config.profile``'s geometry; ``trade``: the profile whose margin-for-speed
    rule times the path (the tight stage of a trading profile), or None."""
    profile = config.profile
    t0 = clock()
    field_ = ClearanceField.build(room_map, profile)
    weights = config.weights
    corridors: list[Corridor] = []
    seeds: list[Seed] = []
    k = config.waypoints or SEED_WAYPOINTS
    band_margin = weights.sample_margin_m + 0.02
    if config.seed_route:
        corridors = find_corridors(field_, start_m, goal_m, config.corridors, weights.sample_margin_m + 0.01)
        k, seeds = corridor_seeds(room_map, start_m, goal_m, profile, field_, weights, corridors,
                                  config.waypoints, band_margin)
    cost = PathCost(room_map, start_m, goal_m, k, profile, weights, field_)
    bounds = cost.bounds
    initial = None
    if seeds:
        initial = bounds.clip(seeded_population(seeds, config.population, config.seeded_fraction, 3 * k, rng))
    if config.seed_route and not corridors and config.profile.trades_margin:
        # the full-clearance stage of a trading profile: no route at all, so no optimiser run either
        points = dense_spline_points(start_m, np.linspace(start_m, goal_m, k + 2)[1:-1], goal_m)
        check = verify_path(room_map, points, profile)
        return PlanResult(room_map.name, config.algorithm, config.seed, False, check.length_m, float("inf"),
                          np.linspace(start_m, goal_m, k + 2)[1:-1], resample_polyline(points, PATH_SPACING_M),
                          0, clock() - t0, [], check.min_clearance_m, check.min_margin_m, None, 0.0,
                          start_m, goal_m, profile, False,
                          reason=f"no route keeps {profile.clearance_m:.2f} m clearance", candidate="none",
                          map_source=room_map.source)
    optimizer = make_optimizer(config.algorithm, population=config.population, iterations=config.iterations,
                               hs_iterations=config.hs_iterations)
    result = optimizer.minimize(cost, bounds, rng, initial=initial, callback=progress)
    best = result.best_x.reshape(k, 3)
    points = dense_spline_points(start_m, best, goal_m)
    check = verify_path(room_map, points, profile)
    optimiser_ok = check.ok
    chosen: tuple[FloatArray, FloatArray, VerifyResult, str, int] | None = None
    if check.ok:
        chosen = (best, points, check, "optimiser", seeds[0].corridor if seeds else -1)
    else:
        chosen = _fallback(room_map, field_, start_m, goal_m, profile, seeds, corridors, band_margin)
    if chosen is None:
        elapsed = clock() - t0
        return PlanResult(room_map.name, config.algorithm, config.seed, False, check.length_m,
                          float(result.best_cost), best, resample_polyline(points, PATH_SPACING_M),
                          result.evaluations, elapsed, list(result.history), check.min_clearance_m,
                          check.min_margin_m, None, 0.0, start_m, goal_m, profile, bool(seeds),
                          reason=f"no feasible path found: {check.describe()}", candidate="none",
                          corridors_tried=len(corridors), optimiser_feasible=False, map_source=room_map.source)
    wp, points, check, candidate, corridor = chosen
    unpolished_m, rounds = check.length_m, 0
    if config.polish and config.seed_route:
        polished = polish_path(room_map, start_m, goal_m, wp, profile, field_, weights, check)
        wp, points, check, rounds = polished.waypoints_m, polished.points_m, polished.check, polished.rounds
    trajectory = time_path(points, profile.v_max_m_s, profile.a_max_m_s2, profile.tilt_max_deg,
                           speed_limit=speed_limit_for(room_map, profile, trade), cap_lead_m=CAP_LEAD_M)
    speed = verify_speed(room_map, trajectory, profile, trade, tolerance_m_s=1e-6)
    if not speed.ok:  # the timing honours the caps by construction; this is the independent check
        return PlanResult(room_map.name, config.algorithm, config.seed, False, check.length_m, float("inf"), wp,
                          resample_polyline(points, PATH_SPACING_M), result.evaluations,
                          clock() - t0, list(result.history), check.min_clearance_m,
                          check.min_margin_m, None, 0.0, start_m, goal_m, profile, bool(seeds),
                          reason=f"the timed path is too fast: {speed.describe()}", candidate="none",
                          corridors_tried=len(corridors), map_source=room_map.source)
    energy = flight_energy_j(trajectory, config.vehicle)
    path_cost = PathCost(room_map, start_m, goal_m, len(wp), profile, weights, field_) if len(wp) != k else cost
    elapsed = clock() - t0
    return PlanResult(room_map.name, config.algorithm, config.seed, True, check.length_m,
                      float(path_cost(wp.reshape(1, -1))[0]), wp, resample_polyline(points, PATH_SPACING_M),
                      result.evaluations, elapsed, list(result.history), check.min_clearance_m,
                      check.min_margin_m, trajectory, energy, start_m, goal_m, profile, bool(seeds),
                      candidate=candidate, corridor=corridor, corridors_tried=len(corridors),
                      optimiser_feasible=optimiser_ok, map_source=room_map.source, polish_rounds=rounds,
                      unpolished_length_m=unpolished_m)


def _fallback(room_map: RoomMap, field_: ClearanceField, start_m: FloatArray, goal_m: FloatArray,
              profile: SafetyProfile, seeds: list[Seed], corridors: list[Corridor], band_margin_m: float,
              ) -> tuple[FloatArray, FloatArray, VerifyResult, str, int] | None:
    """The shortest verified seed, else the first corridor's route-smoothed spline that verifies."""
    best = None
    for seed in seeds:  # every seed was verified when it was made; check again for the numbers
        points = dense_spline_points(start_m, seed.waypoints_m, goal_m)
        check = verify_path(room_map, points, profile)
        if check.ok and (best is None or check.length_m < best[2].length_m):
            best = (seed.waypoints_m, points, check, seed.kind, seed.corridor)
    if best is not None:
        return best
    for rank, corridor in enumerate(corridors):
        smoothed = spline_on_band(room_map, field_, corridor, start_m, goal_m, profile, band_margin_m)
        if smoothed is not None:
            return (*smoothed, "route-smoothed", rank)
    return None
