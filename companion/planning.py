"""The companion's one entry into the planner (``mission.planner``), with typed failures.

Also a tiny stand-in planner (:func:`straight_line_plan`) for unit tests and for the takeoff climb: a
straight line whose dense clearance is checked exactly like a real plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from companion.config import PlannerSettings
from companion.setpoints import LineTrajectory
from mission.roommap import RoomMap
from mission.safety import SafetyProfile
from mission.vehicle import Vehicle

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


def _fmt(p: Vec3) -> str:
    return "(" + ", ".join(f"{c:.2f}" for c in p) + ")"
