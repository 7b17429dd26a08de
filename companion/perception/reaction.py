"""Reaction rules: a pure function ``decide(state, situation, ...) -> (Decision, state)`` once per tick.

Rules, first match wins (every decision carries a :class:`SenseReason` and a human-readable detail):

1. No scan for ``timeout_s`` in flight: FAILSAFE ``SENSOR_TIMEOUT`` (hold, then land; see :data:`ACTIONS`).
2. A person (a track seen moving: the velocity of one that never moved is jitter) approaching within
   ``clearance + person_clearance`` of the vehicle, or a walking person whose swept path
   (``person_horizon_s`` ahead) reaches the vehicle: RETREAT to a setpoint off the person's line, never
   toward them, free on the map; HOLD ``CORNERED`` when no direction is free.
3. Blocked (held or retreating) for ``blocked_timeout_s``: RETURN_TO_DOCK (``blocked_action: dock`` and the
   caller says the return is feasible) or LAND at the nearest free floor spot.
4. Hovering (no path): GO at speed 0 (nothing to govern).
5. A never-moved obstacle seen for ``static_confirm_s`` blocks the path ahead and was not replanned around
   yet: REPLAN with cylinder primitives for every confirmed static obstacle (hold while the planner works).
6. The governor: speed = min(cruise, allowed_speed(free distance ahead, data age)); a person-like track
   (at least ``person_radius_m`` big) keeps ``person_clearance_m`` more than the vehicle's clearance, a walking
   person is swept along its velocity. A governed speed below ``hold_speed_m_s`` is a HOLD; after a hold the
   vehicle goes on only when the free distance has exceeded the stopping distance at cruise speed plus
   ``resume_margin_m`` for ``resume_clear_s`` (hysteresis).
6a. Where the governor allows more: a person-like track within ``watch_range_m`` blocks the path ahead and is
   walking (a track seen moving), or the governor is down to :data:`WATCH_APPROACH_M_S`: SLOW at
   :data:`WATCH_CRAWL_M_S`, watching them (a forward camera keeps them in view; see below).
6b. A person-like track within ``PASS_BESIDE_RANGE_M`` beside the way ahead, where a sensor with its
   nose on the way cannot see them (:func:`companion.perception.watching.beside_unseen`): SLOW at
   ``PASS_BESIDE_M_S`` with the nose turned toward them, or at ``WATCH_CRAWL_M_S`` where even the turned
   nose would not see them.
7. No fresh data (``stale_s``) for the direction of travel: the speed is capped at ``creep_speed_m_s``.

A HOLD or RETREAT, and a SLOW for a person at a crawl (:data:`WATCH_CRAWL_M_S`), also names the nearest
person-like track within ``watch_range_m`` (``look_at_xy_m``; rule 6b names the one beside the way), to which
the streamer turns the nose: right at them while the setpoint stands (nearly) still, and while it moves as far
as keeps the direction of travel in the sensor's view (``look_off_travel_max_rad``; the module
:mod:`companion.perception.watching`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace

import numpy as np

from companion.failsafe import Action
from companion.perception.escape import landing_spot, retreat_setpoint
from companion.perception.governor import Keepout, allowed_speed_m_s, free_distance_along, stopping_distance_m
from companion.perception.placement import PlacedScan
from companion.perception.settings import SensingConfig
from companion.perception.tracking import ObstacleKind, Track
from companion.perception.watching import (
    WATCH_APPROACH_M_S,
    WATCH_CRAWL_M_S,
    beside_unseen,
    look_off_travel_max_rad,
    travel_bearing,
    watched_person,
)
from mission.geometry import Cylinder
from mission.roommap import RoomMap
from mission.safety import SafetyProfile

Vec3 = tuple[float, float, float]


class Reaction(enum.Enum):
    GO = "go"
    SLOW = "slow"
    CREEP = "creep"
    HOLD = "hold"
    RETREAT = "retreat"
    REPLAN = "replan"
    RETURN_TO_DOCK = "return_to_dock"
    LAND = "land"
    FAILSAFE = "failsafe"


class SenseReason(enum.Enum):
    CLEAR = "clear"
    OBSTACLE_AHEAD = "obstacle_ahead"
    PERSON_AHEAD = "person_ahead"
    PERSON_APPROACHING = "person_approaching"
    CORNERED = "cornered"
    STATIC_OBSTACLE = "static_obstacle"
    BLOCKED = "blocked"
    NO_DATA_AHEAD = "no_data_ahead"
    SENSOR_TIMEOUT = "sensor_timeout"


# What the executor does for a sensing failsafe (the same Action enum as companion.failsafe).
ACTIONS: dict[SenseReason, Action] = {SenseReason.SENSOR_TIMEOUT: Action.LAND}


@dataclass(frozen=True)
class Situation:
    """What the reaction needs at ``time_s`` (companion clock), room frame.

    ``path_ahead_m`` (M, 3): the remaining planned path starting at the vehicle, or None when hovering.
    ``scan``: the latest placed scan (its ``time_s`` on the same clock). ``last_scan_s``: when the last scan
    arrived (None: never). ``confirm_delay_s``: how long an obstacle seen for the first time waits before it
    counts (``confirm_scans - 1`` scan intervals); the governor adds it to its reaction time.
    """

    time_s: float
    position_m: Vec3
    velocity_m_s: Vec3
    path_ahead_m: np.ndarray | None = field(default=None, compare=False)
    cruise_speed_m_s: float = 1.0
    tracks: tuple[Track, ...] = ()
    scan: PlacedScan | None = None
    last_scan_s: float | None = None
    in_flight: bool = True
    return_feasible: bool = True
    confirm_delay_s: float = 0.0  # how long a new obstacle waits for confirmation (scans in a row) (s)


@dataclass(frozen=True)
class ReactionState:
    holding: bool = False
    clear_since_s: float | None = None
    blocked_since_s: float | None = None
    replanned_ids: frozenset[int] = frozenset()
    # the retreat being flown (its setpoint, and when it was last decided): the next retreat within
    # RETREAT_SIDE_MEMORY_S keeps to its side of the walker's line (see retreat_setpoint)
    retreat_xy_m: tuple[float, float] | None = None
    retreat_s: float | None = None


@dataclass(frozen=True)
class Decision:
    action: Reaction
    reason: SenseReason
    detail: str
    speed_m_s: float  # the speed limit along the path (m/s)
    setpoint_m: Vec3 | None = None  # RETREAT target, LAND spot (floor point)
    obstacles: tuple[Cylinder, ...] = ()  # REPLAN: extra obstacles for the planner (map form)
    free_distance_m: float = math.inf
    nearest_person_m: float | None = None  # from the vehicle centre to the nearest person-like surface
    look_at_xy_m: tuple[float, float] | None = None  # HOLD, RETREAT: keep this person in the sensor's view
    # ... while moving faster than a crawl, the nose turns toward them by at most this much from the direction
    # of travel (rad): what keeps both the way ahead and the person in the sensor's field of view
    look_off_travel_max_rad: float = 0.0


def keepouts_for(tracks: tuple[Track, ...], time_s: float, config: SensingConfig,
                 clearance_m: float) -> list[Keepout]:
    """The keep-out of every track at ``time_s`` (see rule 6)."""
    out = []
    for tr in tracks:
        p = tr.predicted_xy(time_s, config.coast_s)
        radius = _radius(tr, config) + clearance_m + (config.person_clearance_m if tr.kind.person_like else 0.0)
        end = p
        if tr.kind is ObstacleKind.PERSON and tr.speed_m_s > config.moving_speed_m_s:
            h = config.person_horizon_s
            end = (p[0] + tr.velocity_xy_m_s[0] * h, p[1] + tr.velocity_xy_m_s[1] * h)
        out.append(Keepout(p, end, radius, tr.track_id))
    return out


def _radius(tr: Track, config: SensingConfig) -> float:
    """A track's radius, at least ``person_radius_m`` for a person-like one."""
    return max(tr.radius_m, config.person_radius_m) if tr.kind.person_like else tr.radius_m


def replan_obstacles(tracks: tuple[Track, ...], config: SensingConfig, height_m: float) -> tuple[Cylinder, ...]:
    """Cylinders for the planner: radius = cluster radius + inflation (+ person clearance if person-sized).

    The planner adds the vehicle's own clearance, as it does for the map's obstacles. A horizontal scan does
    not see an obstacle's height, so the cylinder stands from the floor to ``height_m`` (the room height).
    """
    out = []
    for tr in tracks:
        extra = config.person_clearance_m if tr.kind.person_like else 0.0
        out.append(Cylinder(tr.position_xy_m, max(_radius(tr, config), 0.05) + config.replan_inflation_m + extra,
                            height_m))
    return tuple(out)


def as_map_update(obstacles: tuple[Cylinder, ...]) -> list[dict[str, object]]:
    """The ``map_update`` command's obstacle list (the map YAML's obstacle form)."""
    return [{"shape": "cylinder", "center": [round(o.center_xy_m[0], 3), round(o.center_xy_m[1], 3)],
             "radius": round(o.radius_m, 3), "height": round(o.height_m, 3), "base": round(o.base_m, 3)}
            for o in obstacles]


def sensor_timeout(last_scan_s: float | None, time_s: float, config: SensingConfig,
                   in_flight: bool = True) -> SenseReason | None:
    """The failsafe predicate: no scan for ``timeout_s`` while in flight."""
    if not in_flight:
        return None
    if last_scan_s is None or time_s - last_scan_s > config.timeout_s:
        return SenseReason.SENSOR_TIMEOUT
    return None


def _surface_m(tr: Track, x: np.ndarray, t: float, config: SensingConfig) -> float:
    p = tr.predicted_xy(t, config.coast_s)
    return math.hypot(x[0] - p[0], x[1] - p[1]) - _radius(tr, config)


RETREAT_SIDE_MEMORY_S = 3.0  # a retreat decided this recently sets the side of the next one
APPROACH_EVIDENCE_M = 0.2  # a track not (yet) seen moving must have come this much closer since first seen


def _approaching(tr: Track, x: np.ndarray, t: float, config: SensingConfig, reach_m: float) -> bool:
    """A person coming at the vehicle. The filtered velocity of a track that was never seen moving may be its
    returns' jitter (backing away from that is a phantom), and one seen moving takes a second to be called a
    person, by when someone walking at the vehicle is 0.8 m nearer: a track not (yet) seen moving counts
    as approaching when it has also come ``APPROACH_EVIDENCE_M`` closer since it was first seen."""
    p = np.asarray(tr.predicted_xy(t, config.coast_s))
    if tr.kind is not ObstacleKind.PERSON:
        o = np.asarray(tr.origin_xy_m if tr.origin_xy_m is not None else tr.position_xy_m)
        if float(np.hypot(*(x[:2] - o)) - np.hypot(*(x[:2] - p))) < APPROACH_EVIDENCE_M:
            return False
    rel = x[:2] - p
    dist = float(np.hypot(*rel))
    u = rel / dist if dist > 1e-6 else np.zeros(2)
    closing = float(np.asarray(tr.velocity_xy_m_s) @ u)  # the person's own approach, not the vehicle's
    radius = _radius(tr, config)
    if dist - radius < reach_m and closing > config.retreat_closing_m_s:
        return True
    if tr.speed_m_s > config.moving_speed_m_s and closing > 0.0:
        ab = np.asarray(tr.velocity_xy_m_s) * config.person_horizon_s
        denom = float(ab @ ab)
        s = float(np.clip((rel @ ab) / denom, 0.0, 1.0)) if denom > 1e-12 else 0.0
        return float(np.hypot(*(x[:2] - (p + s * ab)))) < reach_m + radius
    return False


def _heading_observed(sit: Situation, config: SensingConfig) -> bool:
    scan = sit.scan
    if scan is None or sit.time_s - scan.time_s > config.stale_s or sit.path_ahead_m is None:
        return False
    travel = travel_bearing(sit)
    return True if travel is None else scan.observes(travel)  # arriving: no horizontal travel to look for


WATCHING = frozenset({Reaction.HOLD, Reaction.RETREAT})  # decisions that turn the nose to the nearest person


def decide(state: ReactionState, sit: Situation, config: SensingConfig, profile: SafetyProfile,
           room_map: RoomMap) -> tuple[Decision, ReactionState]:
    """One tick of the reaction rules (see the module text)."""
    t, x = sit.time_s, np.asarray(sit.position_m, float)
    people = [tr for tr in sit.tracks if tr.kind.person_like]
    gaps = [(_surface_m(tr, x, t, config), tr) for tr in people]
    nearest = min((g for g, _ in gaps), default=None)
    watched = watched_person(gaps, t, config)

    def done(d: Decision, st: ReactionState) -> tuple[Decision, ReactionState]:
        crawling = (d.action is Reaction.SLOW and d.reason is SenseReason.PERSON_AHEAD
                    and d.speed_m_s <= WATCH_CRAWL_M_S)
        look = watched if d.action in WATCHING or crawling else d.look_at_xy_m  # rule 6b names its own
        return replace(d, nearest_person_m=nearest, look_at_xy_m=look,
                       look_off_travel_max_rad=look_off_travel_max_rad(sit.scan) if look is not None else 0.0), st

    def blocked(st: ReactionState) -> ReactionState:
        return replace(st, holding=True, clear_since_s=None,
                       blocked_since_s=st.blocked_since_s if st.blocked_since_s is not None else t)

    # 1. sensor timeout
    if sensor_timeout(sit.last_scan_s, t, config, sit.in_flight) is not None:
        silent = "never received" if sit.last_scan_s is None else f"none for {t - sit.last_scan_s:.1f} s"
        return done(Decision(Reaction.FAILSAFE, SenseReason.SENSOR_TIMEOUT, f"no sensor data ({silent}): hold, "
                             "then land", 0.0), blocked(state))
    keepouts = keepouts_for(sit.tracks, t, config, profile.clearance_m)
    reach = profile.clearance_m + config.person_clearance_m

    # 2. a person coming at the vehicle
    threats = [tr for tr in people if _approaching(tr, x, t, config, reach)]
    if threats:
        tr = min(threats, key=lambda k: _surface_m(k, x, t, config))
        gap = _surface_m(tr, x, t, config)
        others = [k for k in keepouts if k.track_id != tr.track_id]
        recent = state.retreat_s is not None and t - state.retreat_s <= RETREAT_SIDE_MEMORY_S
        target = retreat_setpoint(room_map, sit.position_m, tr.predicted_xy(t, config.coast_s), tr.velocity_xy_m_s,
                                  profile, config.retreat_distance_m, others, config.moving_speed_m_s,
                                  sit.velocity_m_s, config.brake_accel_m_s2, config.person_horizon_s,
                                  keep_side_of_xy_m=state.retreat_xy_m if recent else None)
        st = blocked(state)
        if target is not None:
            st = replace(st, retreat_xy_m=(target[0], target[1]), retreat_s=t)
        if target is None:
            return done(Decision(Reaction.HOLD, SenseReason.CORNERED, f"cornered: person {gap:.1f} m away and no "
                                 "free direction to back away", 0.0), st)
        return done(Decision(Reaction.RETREAT, SenseReason.PERSON_APPROACHING, f"backing away: person "
                             f"{gap:.1f} m away, approaching at {tr.speed_m_s:.1f} m/s", sit.cruise_speed_m_s,
                             setpoint_m=target), st)

    # 3. blocked for too long
    if state.blocked_since_s is not None and t - state.blocked_since_s >= config.blocked_timeout_s:
        waited = t - state.blocked_since_s
        if config.blocked_action == "dock" and sit.return_feasible:
            return done(Decision(Reaction.RETURN_TO_DOCK, SenseReason.BLOCKED, f"blocked for {waited:.0f} s: "
                                 "returning to the dock", 0.0), state)
        spot = landing_spot(room_map, sit.position_m, profile, keepouts)
        where = "here" if spot is None else f"at ({spot[0]:.1f}, {spot[1]:.1f})"
        return done(Decision(Reaction.LAND, SenseReason.BLOCKED, f"blocked for {waited:.0f} s: landing {where}",
                             0.0, setpoint_m=spot if spot is not None else (float(x[0]), float(x[1]), 0.0)), state)

    # 4. hovering
    if sit.path_ahead_m is None:
        return done(Decision(Reaction.GO, SenseReason.CLEAR, "clear", 0.0),
                    replace(state, holding=False, clear_since_s=None, blocked_since_s=None))

    free = free_distance_along(sit.path_ahead_m, keepouts, config.lookahead_m)
    by_id = {tr.track_id: tr for tr in sit.tracks}
    blocker = by_id.get(free.track_id)

    # 5. replan around a confirmed static obstacle
    static = tuple(tr for tr in sit.tracks if tr.kind is not ObstacleKind.PERSON
                   and t - tr.static_since_s >= config.static_confirm_s and tr.hits >= 3)
    if blocker is not None and blocker in static and blocker.track_id not in state.replanned_ids:
        obstacles = replan_obstacles(static, config, float(room_map.size_m[2]))
        st = replace(blocked(state), replanned_ids=state.replanned_ids | {tr.track_id for tr in static})
        return done(Decision(Reaction.REPLAN, SenseReason.STATIC_OBSTACLE, f"replanning: unmapped obstacle "
                             f"{free.distance_m:.1f} m ahead ({blocker.width_m:.1f} m wide)", 0.0,
                             obstacles=obstacles, free_distance_m=free.distance_m), st)

    # 6. the governor, with the hold hysteresis
    # the reaction waits for the data's age and for a new obstacle's confirmation: both count as delay
    age = (0.0 if sit.scan is None else max(t - sit.scan.time_s, 0.0)) + max(sit.confirm_delay_s, 0.0)
    speed = min(sit.cruise_speed_m_s, allowed_speed_m_s(free.distance_m, config, age))
    what = "obstacle"
    reason = SenseReason.OBSTACLE_AHEAD
    if blocker is not None and blocker.kind.person_like:
        what, reason = ("person" if blocker.kind is ObstacleKind.PERSON else "someone"), SenseReason.PERSON_AHEAD
    ahead = f"{what} {free.distance_m:.1f} m ahead"
    if speed < config.hold_speed_m_s:
        return done(Decision(Reaction.HOLD, reason, f"waiting: {ahead}", 0.0, free_distance_m=free.distance_m),
                    blocked(state))
    if state.holding:
        need = stopping_distance_m(sit.cruise_speed_m_s, config, age) + config.resume_margin_m
        if free.distance_m < need:
            return done(Decision(Reaction.HOLD, reason, f"waiting: {ahead}", 0.0,
                                 free_distance_m=free.distance_m), blocked(state))
        since = state.clear_since_s if state.clear_since_s is not None else t
        if t - since < config.resume_clear_s:
            return done(Decision(Reaction.HOLD, SenseReason.CLEAR, f"waiting: clear for {t - since:.1f} s of "
                                 f"{config.resume_clear_s:.1f} s", 0.0, free_distance_m=free.distance_m),
                        replace(state, clear_since_s=since))
    state = replace(state, holding=False, clear_since_s=None, blocked_since_s=None)

    # 6a. someone walking in the way, or the last part of the approach to someone standing: crawl, watching them
    walking = (blocker is not None and blocker.kind is ObstacleKind.PERSON
               and blocker.speed_m_s > config.moving_speed_m_s)
    if (blocker is not None and blocker.kind.person_like and watched is not None and speed > WATCH_CRAWL_M_S
            and (walking or speed <= WATCH_APPROACH_M_S)):
        return done(Decision(Reaction.SLOW, SenseReason.PERSON_AHEAD, f"crawling, watching them: {ahead}",
                             WATCH_CRAWL_M_S, free_distance_m=free.distance_m), state)

    # 6b. passing someone beside the way whom the sensor cannot see: slower, the nose turned toward them
    beside = beside_unseen(gaps, sit, config)
    if beside is not None and speed > beside[2]:
        gap, tr, passing = beside
        who = "person" if tr.kind is ObstacleKind.PERSON else "someone"
        how = "crawling" if passing <= WATCH_CRAWL_M_S else f"slowing to {passing:.1f} m/s"
        return done(Decision(Reaction.SLOW, SenseReason.PERSON_AHEAD, f"{how}, watching them: {who} {gap:.1f} m "
                             "away beside the way", passing, free_distance_m=free.distance_m,
                             look_at_xy_m=tr.predicted_xy(t, config.coast_s)), state)

    # 7. no data for the direction of travel
    if not _heading_observed(sit, config) and speed > config.creep_speed_m_s:
        return done(Decision(Reaction.CREEP, SenseReason.NO_DATA_AHEAD, f"creeping at {config.creep_speed_m_s:.1f}"
                             " m/s: no fresh sensor data for the direction of travel", config.creep_speed_m_s,
                             free_distance_m=free.distance_m), state)
    if speed < sit.cruise_speed_m_s:
        return done(Decision(Reaction.SLOW, reason, f"slowing to {speed:.1f} m/s: {ahead}", speed,
                             free_distance_m=free.distance_m), state)
    return done(Decision(Reaction.GO, SenseReason.CLEAR, "clear", speed, free_distance_m=free.distance_m), state)
