"""The companion's one entry into the planner (``mission.planner``), with typed failures.

Also a tiny stand-in planner (:func:`straight_line_plan`) for unit tests and for the takeoff climb: a
straight line whose dense clearance is checked exactly like a real plan.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from companion.config import PlannerSettings
from companion.setpoints import LineTrajectory
from mission.roommap import RoomMap
from mission.safety import SafetyProfile
from mission.vehicle import Vehicle

if TYPE_CHECKING:
    from companion.interfaces import Planner

Vec3 = tuple[float, float, float]


class PlanningError(Exception):
    """No plan could be made (planner missing, bad input, or no feasible path); one-line ``str``."""


def plan_leg(room_map: RoomMap, start_m: Vec3, goal_m: Vec3, settings: PlannerSettings, profile: SafetyProfile,
             *, replan: bool = False, vehicle: Vehicle | None = None) -> Any:
    """Plan start -> goal with the configured algorithm; returns a feasible ``PlanResult``.

    In flight (``replan=True``) the smaller replanning budget is used so that it finishes within ~1 s.
    ``vehicle``: the model for the plan's energy (the companion's vehicle.file; None: config/vehicle.yaml).
    Raises :class:`PlanningError` when the result is infeasible or the planner fails. The result
    satisfies :class:`companion.interfaces.Plan` (``PlanResult`` types its trajectory as optional, for
    infeasible results, which this function never returns).
    """
    try:
        from mission.planner import PlannerConfig, plan_path
    except ImportError as exc:
        raise PlanningError(f"the planner (mission.planner) is not available: {exc}") from None
    config = PlannerConfig(
        algorithm=settings.algorithm,
        population=settings.population,
        iterations=settings.replan_iterations if replan else settings.iterations,
        hs_iterations=settings.replan_hs_iterations if replan else settings.hs_iterations,
        waypoints=settings.waypoints,
        profile=profile,
        seed=settings.seed,
        vehicle=vehicle,
    )
    try:
        result = plan_path(room_map, start=np.asarray(start_m, dtype=float), goal=np.asarray(goal_m, dtype=float),
                           config=config)
    except (ValueError, ArithmeticError) as exc:
        raise PlanningError(f"planner failed: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") \
            from None
    except Exception as exc:  # the planner's typed input errors (mission.errors.MissionError)
        from mission.errors import MissionError

        if isinstance(exc, MissionError):
            raise PlanningError(str(exc)) from None
        raise
    if not result.feasible:
        raise PlanningError(
            f"no feasible path from {_fmt(start_m)} to {_fmt(goal_m)} (min clearance "
            f"{result.min_clearance_m:.2f} m)")
    return result


def warm_up(room_map: Any, settings: PlannerSettings, profile: SafetyProfile) -> float | None:
    """Plan once with a two-iteration budget (dock to the first other place, or to the map's goal) so that
    numba's compiled kernels are loaded before the first mission needs them (about 0.3 s per process).

    Returns the seconds it took, or None when the map has nothing to plan between or the plan failed: a
    warm-up never raises (the mission's own plan reports any real problem).
    """
    try:
        dock = room_map.dock
        targets = [p for name, p in room_map.places.items() if name != "dock"] + [room_map.goal]
        goal = next((t for t in targets if t is not None and tuple(t) != tuple(dock)), None)
        if goal is None:
            return None
        quick = replace(settings, iterations=2, hs_iterations=1)
        t0 = time.monotonic()
        plan_leg(room_map, tuple(dock), tuple(goal), quick, profile)
        return time.monotonic() - t0
    except Exception:  # a failed warm-up only means that the first plan loads the kernels itself
        return None


@dataclass
class StraightPlan:
    """A PlanResult look-alike for a straight line (tests, climbs)."""

    start_m: Vec3
    goal_m: Vec3
    trajectory: LineTrajectory
    path: np.ndarray
    feasible: bool
    min_clearance_m: float
    length_m: float
    energy_j: float = 0.0
    elapsed_s: float = 0.0
    waypoints: list[Vec3] = field(default_factory=list)

    def to_json_dict(self) -> dict[str, Any]:
        return {"map": "", "algorithm": "straight", "seed": 0, "feasible": self.feasible,
                "length_m": self.length_m, "cost": self.length_m, "waypoints": self.waypoints,
                "path": self.path.tolist(), "evaluations": 1, "elapsed_s": self.elapsed_s, "history": []}


def straight_line_plan(room_map: Any, start_m: Vec3, goal_m: Vec3, profile: SafetyProfile,
                       energy_j_per_m: float = 0.0) -> StraightPlan:
    t0 = time.perf_counter()
    traj = LineTrajectory(start_m, goal_m, profile.v_max_m_s, profile.a_max_m_s2)
    n = max(2, int(np.ceil(traj.length_m / 0.01)) + 1)
    path = np.linspace(np.asarray(start_m, float), np.asarray(goal_m, float), n)
    margin = float(np.min(room_map.clearance_margin(path, profile))) if room_map is not None else 1.0
    return StraightPlan(start_m, goal_m, traj, path, margin >= 0.0, margin, traj.length_m,
                        energy_j_per_m * traj.length_m, time.perf_counter() - t0)


ESCAPE_MAX_M = 0.5  # the farthest a replan start is moved out of the inflated geometry
ESCAPE_MARGIN_M = 0.03  # how far inside the allowed space the moved start lies


def _directions(n: int = 200) -> np.ndarray:
    """``n`` unit vectors spread evenly over the sphere (a Fibonacci lattice), deterministic."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (1.0 + 5.0 ** 0.5) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def escape_start(room_map: Any, start_m: Vec3, profile: SafetyProfile, *, max_escape_m: float = ESCAPE_MAX_M,
                 step_m: float = 0.01) -> Vec3:
    """Where a replan can start: ``start_m`` when it is in the space a plan may use (the profile's clearance
    and the no-overfly columns: ``RoomMap.planning_margin``), else the nearest point ``ESCAPE_MARGIN_M``
    inside it, reached by a straight segment that never comes closer to the un-inflated geometry (obstacle
    surfaces, walls, ceiling, floor, the vehicle's radius around its centre, no buffer) than the start
    already is.

    A replan after the estimate drifted toward an obstacle (or the vehicle coasted on after a hold, or backed
    away from a person over the dining table) starts inside the buffer or a no-overfly column, or even
    within the vehicle's radius of a surface according to the estimate, which the planner refuses; moving
    straight away from it is the safest thing the vehicle can do. Raises :class:`PlanningError` when the
    start lies inside an obstacle or outside the room (the estimate says it collided) or no such point lies
    within ``max_escape_m``. Metres, room frame; pure.
    """
    p = np.asarray(start_m, dtype=float)
    if float(room_map.planning_margin(p[None, :], profile)[0]) >= 0.0:
        return start_m
    solid = replace(profile, vehicle_radius_m=0.0, buffer_m=0.0, floor_m=0.0)
    if float(room_map.clearance_margin(p[None, :], solid)[0]) < 0.0:
        raise PlanningError(f"the start {_fmt(start_m)} is inside an obstacle or outside the room")
    body = replace(profile, buffer_m=0.0, floor_m=0.0)
    floor_body = min(0.0, float(room_map.clearance_margin(p[None, :], body)[0])) - 1e-9
    dirs = _directions()
    for d in np.arange(step_m, max_escape_m + step_m / 2, step_m):
        cand = p + d * dirs
        margin = room_map.planning_margin(cand, profile)
        for k in np.argsort(-margin):
            if margin[k] < ESCAPE_MARGIN_M:
                break
            seg = p + np.linspace(0.0, d, max(2, int(np.ceil(d / step_m)) + 1))[:, None] * dirs[k]
            if float(np.min(room_map.clearance_margin(seg, body))) >= floor_body:
                q = cand[k]
                return (float(q[0]), float(q[1]), float(q[2]))
    raise PlanningError(f"no free point within {max_escape_m:.2f} m of the start {_fmt(start_m)}")


def _fmt(p: Vec3) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in p) + ")"


def with_vehicle(planner: Planner, vehicle: Vehicle) -> Planner:
    """The default planner with the configured vehicle model (vehicle.file) for its energy figures."""
    if planner is plan_leg:
        return cast("Planner", functools.partial(plan_leg, vehicle=vehicle))
    return planner
