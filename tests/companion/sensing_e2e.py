"""Helpers of the sensing end-to-end tests: the SITL's ground truth about its world's actors.

The SITL moves every actor as a function of its simulated time (``sitl_sim.world.Actor.position_xy_m``), and
its LOCAL_POSITION_NED carries that time as ``time_boot_ms``; the watcher records both, so the distance from
the vehicle centre to a person's surface is measured against where the SITL had the person at that sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sitl_sim.world import World, load_world
from tests.companion.e2e import Flight
from tests.helpers.sitl import REPO_ROOT

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
WORLDS = REPO_ROOT / "config" / "worlds"
VEHICLE_CLEARANCE_M = 0.35  # vehicle radius 0.25 m + buffer 0.10 m
PERSON_CLEARANCE_M = 0.5  # safety.person_clearance_m, the default
TOWARD_M_S = 0.1  # the vehicle "moves toward" a person when it closes on them faster than this
# On this shared machine (2 cores, load 14) the SITL runs behind real time (0.6-0.9x): a scan mapped onto
# the companion clock looks older than it is (the default stale_s 0.5 s made the vehicle creep on and off),
# and the vehicle answers later than on an idle machine (even with control_delay_s 0.4 s it stopped 0.56-0.63 m
# from a standing person's surface, inside the 0.85 m keep-out). The tests state those delays.
SENSING = {"sensing": {"enabled": True, "stale_s": 1.0, "control_delay_s": 0.4}, "setpoints": {"yaw": "path"},
           "planner": {"iterations": 300}, "safety": {"max_replans": 6}}


def config(**sections: dict[str, Any]) -> dict[str, Any]:
    """SENSING with some keys changed (merged per section)."""
    out = {k: dict(v) for k, v in SENSING.items()}
    for section, values in sections.items():
        out.setdefault(section, {}).update(values)
    return out


@dataclass(frozen=True)
class Approach:
    """Closest approaches of the vehicle centre to the actors' surfaces over the airborne samples (m)."""

    min_surface_m: float  # at any time
    min_surface_toward_m: float  # while the vehicle moved toward that actor faster than TOWARD_M_S
    samples: int


def world(path: Path, flight: Flight) -> World:
    return load_world(path, flight.room_map)


def approach(flight: Flight, w: World) -> Approach:
    """Distances of the airborne samples to every actor at the SITL time of the sample."""
    assert flight.watcher is not None
    best, best_toward, n = math.inf, math.inf, 0
    for s in flight.watcher.samples:
        if not s.armed or s.position_m[2] <= 0.05:
            continue
        n += 1
        x = np.asarray(s.position_m[:2])
        v = np.asarray(s.velocity_m_s[:2])
        for actor in w.actors:
            a = np.asarray(actor.position_xy_m(s.boot_s))
            rel = a - x
            dist = float(np.hypot(*rel))
            surface = dist - actor.radius_m
            best = min(best, surface)
            if dist > 1e-6 and float(v @ rel) / dist > TOWARD_M_S:
                best_toward = min(best_toward, surface)
    return Approach(best, best_toward, n)


def collisions(flight: Flight) -> list[str]:
    assert flight.watcher is not None
    return [t for t in flight.watcher.texts if "collision" in t.lower()]


def sensing_events(flight: Flight) -> list[dict[str, Any]]:
    return [e for e in flight.events() if e["kind"] == "sensing" and "action" in e]


def actions(flight: Flight) -> list[str]:
    return [e["action"] for e in sensing_events(flight)]


def failsafe_reasons(flight: Flight) -> list[str]:
    return [e["reason"] for e in flight.events() if e["kind"] == "failsafe" and "reason" in e and e.get("phase")]


def wait_state(flight: Flight, states: tuple[str, ...], timeout_s: float) -> None:
    """Until the companion's control socket reports one of ``states``."""
    from companion.control import request
    from tests.companion.e2e import wait_until

    sock = str(flight.tmp / "control.sock")

    def in_state() -> bool:
        try:
            return request(sock, {"cmd": "status"}, 2.0)["status"]["state"] in states  # type: ignore[no-any-return]
        except OSError:
            return False

    wait_until(in_state, timeout_s, f"companion state {states}", period_s=0.05)
