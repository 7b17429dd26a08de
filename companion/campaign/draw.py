"""One mission from its seed: the home, the place to fly to, the faults, and maybe a person crossing.

Everything comes from ``numpy.random.default_rng(seed)`` in a fixed order (home first, then place, faults,
person), so a mission seed alone replays the mission. The mission seeds of a campaign come from its seed
(:func:`mission_seed`). Faults are written in the SITL's own grammar (``sitl-sim --help``); a person is an
actor of a world file (docs/sensing-sitl.md) walking back and forth between two free points of the
place's room. The mix (every probability and range) is documented in docs/campaign.md. Pure.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from .homes import Home, generate_home

# fault kind -> probability; "none" the rest. One fault at most per mission.
FAULT_MIX: dict[str, float] = {"none": 0.45, "gust": 0.15, "loss": 0.10, "latency": 0.10, "noise": 0.05,
                               "maperr": 0.15}
GUST_SPEED_M_S = (0.5, 1.5)
GUST_START_S = (5.0, 20.0)
GUST_DURATION_S = (1.0, 3.0)
LOSS_PCT = (5.0, 20.0)
LATENCY_MS = (20.0, 100.0)
NOISE_STD_M = (0.01, 0.03)
MAPERR_M = (0.03, 0.10)  # length of the displacement, in a uniformly drawn direction
PERSON_P = 0.25
PERSON_SPEED_M_S = (0.6, 1.2)
PERSON_START_S = (0.0, 20.0)
PERSON_RADIUS_M = 0.25
PERSON_HEIGHT_M = (1.55, 1.9)


@dataclass(frozen=True)
class PersonWalk:
    """A person walking back and forth between two points (room frame x, y, metres) from ``start_s``
    (simulated seconds since the SITL started), without pauses (with ``loop`` False: once from a to b, then
    standing at b): the world file's actor, and the watcher's own account of where the person is when it
    measures how close the drone came."""

    a_xy_m: tuple[float, float]
    b_xy_m: tuple[float, float]
    speed_m_s: float
    start_s: float
    radius_m: float
    height_m: float
    loop: bool = True
    start_after: str = "boot"  # or "takeoff": ``start_s`` from the vehicle's first takeoff (the world file's key)

    def position_xy_m(self, time_s: np.ndarray, takeoff_s: float | None = None) -> np.ndarray:
        """Where the person stands at simulated times ``time_s`` (n,): (n, 2) metres. A walk that starts at
        takeoff needs the SITL's ``takeoff_s`` (its STATUSTEXT); without one the person stood at ``a``."""
        a, b = np.asarray(self.a_xy_m), np.asarray(self.b_xy_m)
        length = float(np.linalg.norm(b - a))
        t = np.asarray(time_s, dtype=float)
        if self.start_after == "takeoff":
            t = t - takeoff_s if takeoff_s is not None else np.full_like(t, -np.inf)
        walked = np.clip(t - self.start_s, 0.0, None) * self.speed_m_s
        if not self.loop:
            walked = np.minimum(walked, length)
        phase = np.mod(walked, 2.0 * length)
        along = np.where(phase <= length, phase, 2.0 * length - phase) / length
        return a + along[:, None] * (b - a)

    def distance_m(self, time_s: np.ndarray, points_m: np.ndarray, takeoff_s: float | None = None) -> np.ndarray:
        """Distance from points (n, 3) at times (n,) to the person's cylinder surface (0 inside), metres."""
        xy = self.position_xy_m(time_s, takeoff_s)
        horizontal = np.clip(np.linalg.norm(points_m[:, :2] - xy, axis=1) - self.radius_m, 0.0, None)
        above = np.clip(points_m[:, 2] - self.height_m, 0.0, None)
        return np.hypot(horizontal, above)

    def actor(self) -> dict[str, Any]:
        """The world file's actor entry (docs/sensing-sitl.md)."""
        return {"kind": "person", "radius": self.radius_m, "height": self.height_m,
                "path": [list(self.a_xy_m), list(self.b_xy_m)], "speed_m_s": self.speed_m_s,
                "start_s": self.start_s, "loop": self.loop,
                **({"start_after": self.start_after} if self.start_after != "boot" else {})}


@dataclass(frozen=True)
class Mission:
    """One drawn mission: its seed, home, place, SITL faults (grammar of ``sitl-sim --fault``) and person."""

    seed: int
    home: Home
    place: str
    faults: tuple[str, ...]
    person: PersonWalk | None

    @property
    def fault_kind(self) -> str:
        return self.faults[0].split(":")[0] if self.faults else "none"

    def world_yaml(self) -> str | None:
        """The world file's text when a person walks, else None."""
        if self.person is None:
            return None
        doc = {"name": f"mission-{self.seed}", "map": self.home.room_map.name, "actors": [self.person.actor()]}
        return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)


def mission_seed(campaign_seed: int, index: int) -> int:
    """The seed of mission ``index`` (0-based) of the campaign ``campaign_seed``: a 31-bit integer."""
    state = np.random.SeedSequence([campaign_seed, index]).generate_state(1, dtype=np.uint32)
    return int(state[0] >> 1)


def _u(rng: np.random.Generator, lo_hi: tuple[float, float], digits: int = 2) -> float:
    return round(float(rng.uniform(lo_hi[0], lo_hi[1])), digits)


def _fault(rng: np.random.Generator) -> tuple[str, ...]:
    kinds = list(FAULT_MIX)
    kind = kinds[int(rng.choice(len(kinds), p=np.array(list(FAULT_MIX.values())) / sum(FAULT_MIX.values())))]
    if kind == "none":
        return ()
    if kind == "gust":
        speed, heading = _u(rng, GUST_SPEED_M_S), float(rng.uniform(0.0, 2.0 * math.pi))
        vx, vy = round(speed * math.cos(heading), 2), round(speed * math.sin(heading), 2)
        return (f"gust:{vx:g},{vy:g},0@{_u(rng, GUST_START_S, 1):g}+{_u(rng, GUST_DURATION_S, 1):g}",)
    if kind == "loss":
        return (f"loss:{_u(rng, LOSS_PCT, 0):g}",)
    if kind == "latency":
        return (f"latency:{_u(rng, LATENCY_MS, 0):g}",)
    if kind == "noise":
        return (f"noise:{_u(rng, NOISE_STD_M, 3):g}",)
    length, heading = _u(rng, MAPERR_M), float(rng.uniform(0.0, 2.0 * math.pi))
    return (f"maperr:{round(length * math.cos(heading), 3):g},{round(length * math.sin(heading), 3):g}",)


def _person(rng: np.random.Generator, home: Home, place: str) -> PersonWalk | None:
    """A person walking between two points of the place's room (clear of furniture at knee height)."""
    if rng.random() >= PERSON_P:
        return None
    room_map = home.room_map
    px, py, _pz = room_map.places[place]
    cell = next(c for c in home.cells if c.x0_m <= px <= c.x1_m and c.y0_m <= py <= c.y1_m)
    ends: list[tuple[float, float]] = []
    for _ in range(60):
        p = (_u(rng, (cell.x0_m + 0.4, cell.x1_m - 0.4)), _u(rng, (cell.y0_m + 0.4, cell.y1_m - 0.4)))
        if float(room_map.obstacle_distance(np.array([p[0], p[1], 0.5]))) < PERSON_RADIUS_M + 0.1:
            continue
        if ends and math.dist(ends[0], p) < 1.5:
            continue
        ends.append(p)
        if len(ends) == 2:
            return PersonWalk(ends[0], ends[1], _u(rng, PERSON_SPEED_M_S), _u(rng, PERSON_START_S, 1),
                              PERSON_RADIUS_M, _u(rng, PERSON_HEIGHT_M))
    return None


@functools.lru_cache(maxsize=64)  # the pool asks for a mission's speed-up before flying it: one draw (0.18 s)
def draw_mission(seed: int) -> Mission:
    """The mission of ``seed``: always the same home, place, faults and person for the same seed (immutable,
    so drawn once per process and shared)."""
    rng = np.random.default_rng(seed)
    home = generate_home(rng, name=f"home-{seed}")
    place = home.places[int(rng.integers(len(home.places)))]
    faults = _fault(rng)
    person = _person(rng, home, place)
    return Mission(seed, home, place, faults, person)
