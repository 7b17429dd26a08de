"""Can the drone get from its dock to every place? The route search answers, and says why not.

:func:`unreachable_places` runs the planner's route search (:func:`mission.graph.free_route`, the same
grid search that seeds WCA-HS) from the dock to every other place with the profile's (tightest)
clearance. For a place it cannot reach, the search runs again with a clearance of
``PROBE_CLEARANCE_M``; the narrowest point of that route is what stops the drone, and the problem names
it: a door too narrow (its width and the width the drone needs) or the obstacles the route squeezes
between (how close, and the clearance needed). :func:`reach_table` plans each leg in full (length, time,
feasibility) for ``mission map reach``. Pure: no printing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .broadphase import ClearanceField
from .errors import MapError
from .geometry import FloatArray
from .graph import free_route
from .mapformat.walls import Door, Wall
from .roommap import RoomMap
from .safety import NORMAL, SafetyProfile
from .spline import resample_polyline

PROBE_CLEARANCE_M = 0.05
ROUTE_MARGIN_M = 0.04  # what the planner's route seeding asks of its routes (sample margin + 0.01)


def _dock(room_map: RoomMap) -> tuple[str, tuple[float, float, float]] | None:
    if "dock" in room_map.places:
        return "places.dock", room_map.places["dock"]
    if room_map.start is not None:
        return "start", room_map.start
    return None


def targets(room_map: RoomMap) -> list[tuple[str, tuple[float, float, float]]]:
    """Every place (and the map's goal) other than the dock, with its key in the map."""
    dock = _dock(room_map)
    out = [(f"places.{k}", v) for k, v in room_map.places.items() if k != "dock"]
    if room_map.goal is not None and room_map.goal not in room_map.places.values():
        out.append(("goal", room_map.goal))
    return [(k, v) for k, v in out if dock is None or tuple(v) != tuple(dock[1])]


def unreachable_places(room_map: RoomMap, profile: SafetyProfile = NORMAL) -> list[MapError]:
    """One problem per place the route search cannot reach from the dock (empty when all are reachable)."""
    dock = _dock(room_map)
    goals = targets(room_map)
    if dock is None:
        if not goals:
            return []
        return [MapError(room_map.source, "places.dock", "is needed to check that the places can be reached "
                         "(or give the map a start)", has_value=False)]
    tight = profile.tight()
    field = ClearanceField.build(room_map, tight)
    problems = []
    for key, goal in goals:
        if free_route(field, np.asarray(dock[1]), np.asarray(goal), margin_m=ROUTE_MARGIN_M) is not None:
            continue
        problems.append(MapError(room_map.source, key, f"cannot be reached from the dock: "
                                 f"{why_blocked(room_map, dock[1], goal, tight)}", [float(v) for v in goal]))
    return problems


def why_blocked(room_map: RoomMap, start: tuple[float, float, float], goal: tuple[float, float, float],
                profile: SafetyProfile) -> str:
    """What stops a route from start to goal with ``profile``'s clearance: the narrowest door on the route
    found with a tiny clearance, else the narrowest point of the widest route there is (found by bisection
    on the clearance), named by what lies around it."""
    need = profile.clearance_m
    route = _route(room_map, start, goal, profile, PROBE_CLEARANCE_M)
    if route is None:
        return f"no opening at all leads there, not even one {2 * PROBE_CLEARANCE_M:.2f} m wide"
    doors = [(dr.width_m, wall.label, dr) for wall, dr in _doors_on(room_map, route, need)
             if dr.width_m < 2.0 * (need + ROUTE_MARGIN_M)]
    if doors:
        width, label, dr = min(doors, key=lambda t: t[0])
        return (f"the door in {label} at {dr.at_m:g} m is {width:g} m wide; the drone needs "
                f"{2 * (need + ROUTE_MARGIN_M):.2f} m ({need:.2f} m clearance each side and "
                f"{ROUTE_MARGIN_M:.2f} m to spare)")
    lo, hi = PROBE_CLEARANCE_M, need
    for _ in range(5):  # the widest way there: between lo (a route exists) and hi (none does)
        mid = 0.5 * (lo + hi)
        found = _route(room_map, start, goal, profile, mid)
        if found is not None:
            lo, route = mid, found
        else:
            hi = mid
    pts = resample_polyline(np.asarray(route, dtype=float), 0.02)
    d = room_map.surface_distance(pts)
    # A gap narrower than the drone needs has something within the clearance on both sides; a route that
    # only hugs one corner has not. The narrowest such gap on the widest route is what blocks the way.
    best: tuple[float, int, list[str]] | None = None
    for j in np.flatnonzero(d < need):
        names = _nearest_names(room_map, pts[j], need)
        if len(names) >= 2 and (best is None or d[j] < best[0]):
            best = (float(d[j]), int(j), names)
    if best is None:
        k = int(np.argmin(d))
        best = (float(d[k]), k, _nearest_names(room_map, pts[k], float(d[k]) + 0.05))
    dist, at, names = best
    q = pts[at]
    between = " and ".join(names[:2]) if names else "the room's walls"
    return (f"the widest way there passes {dist:.2f} m from {between} at ({q[0]:.2f}, {q[1]:.2f}, "
            f"{q[2]:.2f}); the drone needs {need:.2f} m clearance")


def _route(room_map: RoomMap, start: tuple[float, float, float], goal: tuple[float, float, float],
           profile: SafetyProfile, clearance_m: float) -> FloatArray | None:
    probe = replace(profile, vehicle_radius_m=clearance_m, buffer_m=0.0, tight_buffer_m=None,
                    floor_m=min(profile.floor_m, clearance_m))
    field = ClearanceField.build(room_map, probe)
    return free_route(field, np.asarray(start), np.asarray(goal), margin_m=0.0)


def _doors_on(room_map: RoomMap, route: FloatArray, reach_m: float) -> list[tuple[Wall, Door]]:
    """The doors a route goes through (some point of it in or near the opening)."""
    pts = resample_polyline(np.asarray(route, dtype=float), 0.02)
    out = []
    for wall in room_map.walls:
        for door in wall.doors:
            if any(_in_door(wall, door, q, reach_m) for q in pts):
                out.append((wall, door))
    return out


def _in_door(wall: Wall, door: Door, q: FloatArray, reach_m: float) -> bool:
    """Whether ``q`` lies in a door's opening, or within ``reach_m`` of it on either side."""
    (x0, y0), (x1, y1) = wall.door_ends_m(door)
    ux, uy = x1 - x0, y1 - y0
    length = math.hypot(ux, uy)
    t = ((q[0] - x0) * ux + (q[1] - y0) * uy) / (length * length)
    across = abs((q[0] - x0) * uy - (q[1] - y0) * ux) / length
    return bool(0.0 <= t <= 1.0 and across <= 0.5 * wall.thickness_m + reach_m
                and q[2] < wall.base_m + door.height_m)


def _nearest_names(room_map: RoomMap, q: FloatArray, within_m: float) -> list[str]:
    """Names of what lies within ``within_m`` of ``q``, nearest first, each once (the room's walls too)."""
    found: list[tuple[float, str]] = []
    arrays = room_map.planning_arrays
    if len(arrays):
        d = arrays.sdf(np.asarray(q, dtype=float))
        for j in np.argsort(d):
            if d[j] > within_m:
                break
            found.append((float(d[j]), room_map.planning_name(int(j)).removesuffix(" (no_overfly)")))
    for zone in room_map.keep_out_zones:
        dz = float(zone.sdf(np.asarray(q, dtype=float)))
        if dz <= within_m:
            found.append((dz, f"keep-out zone {zone.label}"))
    size = room_map.size_m
    for dist, name in ((q[0], "the west wall"), (size[0] - q[0], "the east wall"), (q[1], "the south wall"),
                       (size[1] - q[1], "the north wall"), (size[2] - q[2], "the ceiling")):
        if dist <= within_m:
            found.append((float(dist), name))
    out: list[str] = []
    for _, name in sorted(found):
        if name not in out:
            out.append(name)
    return out


@dataclass(frozen=True)
class Reach:
    """One leg of ``mission map reach``: dock to ``place``."""

    place: str
    feasible: bool
    length_m: float
    duration_s: float
    margin_traded: bool
    reason: str

    def to_json_dict(self) -> dict[str, object]:
        return {"place": self.place, "feasible": self.feasible, "length_m": round(self.length_m, 3),
                "duration_s": round(self.duration_s, 2), "margin_traded": self.margin_traded,
                "reason": self.reason}


def reach_table(room_map: RoomMap, profile: SafetyProfile = NORMAL, *, iterations: int = 200,
                seed: int = 0) -> list[Reach]:
    """Plan dock -> every place (the companion's planner, ``iterations`` WCA iterations) and report each."""
    from .planner import PlannerConfig, plan_path

    dock = _dock(room_map)
    if dock is None:
        raise MapError(room_map.source, "places.dock", "the map has neither places.dock nor start",
                       has_value=False)
    config = PlannerConfig(iterations=iterations, profile=profile, seed=seed)
    rows = []
    for key, goal in targets(room_map):
        name = key.removeprefix("places.")
        r = plan_path(room_map, dock[1], goal, config, np.random.default_rng(seed))
        rows.append(Reach(name, r.feasible, r.length_m if r.feasible else math.nan,
                          r.duration_s if r.feasible else math.nan, r.margin_traded, r.reason))
    return rows
