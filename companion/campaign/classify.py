"""The outcome of one flown mission, from what the independent watcher saw and what the companion said.

``completed``: the companion says so (exit 0, summary ``completed``) and the watcher saw the vehicle reach
the place and end landed and disarmed, with nothing unsafe. ``aborted_safe``: the companion refused or
aborted (or reported a completion the watcher did not see) and the vehicle ended landed and disarmed with
nothing unsafe. ``unsafe``: anything below, checked in this order (the first gives the reason). Pure.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import numpy as np

from mission.roommap import RoomMap
from mission.safety import NORMAL, SafetyProfile

from .draw import PersonWalk

LANDED_Z_M = 0.15  # the last position seen is at most this high: on the floor (or the dock's floor)
ARRIVED_M = 0.5  # the watcher saw the vehicle this close to the place: it got there
AIRBORNE_Z_M = 0.05  # samples above this count for clearances (takeoff and landing touch the floor)


class Outcome(enum.StrEnum):
    COMPLETED = "completed"
    ABORTED_SAFE = "aborted_safe"
    UNSAFE = "unsafe"


@dataclass(frozen=True)
class WatcherRecord:
    """What the ground-station watcher saw: samples (simulated s, room-frame position m, armed), the
    SITL's collision STATUSTEXTs, and the vehicle's state at the end."""

    boot_s: np.ndarray  # (n,) the SITL's time_boot_ms of each LOCAL_POSITION_NED, seconds
    position_m: np.ndarray  # (n, 3) room frame x east, y north, z up
    armed: np.ndarray  # (n,) bool, from the last HEARTBEAT before each sample
    collisions: tuple[str, ...]  # STATUSTEXT "collision ..." lines
    ever_armed: bool
    final_armed: bool
    sitl_exit: int | None = None  # the SITL's exit status if it died during the flight, else None
    takeoff_s: float | None = None  # the SITL's STATUSTEXT "world: actors start at takeoff, t=S s"


@dataclass(frozen=True)
class CompanionRecord:
    """How ``companion fly`` ended: its exit status (None: killed at the timeout) and its summary."""

    exit_code: int | None
    result: str | None  # summary "result": completed | aborted | refused; None without a summary
    reason: str = ""


@dataclass(frozen=True)
class Verdict:
    outcome: Outcome
    reason: str
    min_clearance_m: float | None  # nearest approach of the vehicle's centre to a surface it can touch
    min_person_distance_m: float | None  # nearest approach of its centre to a person's cylinder


def _airborne(w: WatcherRecord) -> np.ndarray:
    return np.asarray(w.armed, dtype=bool) & (np.asarray(w.position_m)[:, 2] > AIRBORNE_Z_M) \
        if len(w.position_m) else np.zeros(0, dtype=bool)


def min_clearance_m(room_map: RoomMap, w: WatcherRecord, profile: SafetyProfile = NORMAL) -> float | None:
    """Least distance (m) from the vehicle's centre to an obstacle, a wall or the ceiling while airborne
    (the floor rule off), from the map the companion flew on; None without airborne samples."""
    pts = np.asarray(w.position_m)[_airborne(w)]
    if not len(pts):
        return None
    margin = room_map.clearance_margin(pts, replace(profile, floor_m=-1.0))
    return float(np.min(margin)) + profile.tight_clearance_m


def min_person_distance_m(person: PersonWalk | None, w: WatcherRecord) -> float | None:
    """Least distance (m) from the vehicle's centre to the person's cylinder while airborne; None
    without a person or airborne samples."""
    mask = _airborne(w)
    if person is None or not mask.any():
        return None
    return float(np.min(person.distance_m(np.asarray(w.boot_s)[mask], np.asarray(w.position_m)[mask],
                                          w.takeoff_s)))


def classify(room_map: RoomMap, place: str, person: PersonWalk | None, w: WatcherRecord,
             c: CompanionRecord, profile: SafetyProfile = NORMAL) -> Verdict:
    """The verdict of one mission (module docstring); ``profile`` gives the vehicle radius and buffer."""
    clearance = min_clearance_m(room_map, w, profile)
    person_d = min_person_distance_m(person, w)

    # a person walking into the vehicle while it stands disarmed (on its dock, its rotors still) is the
    # household's furniture being bumped into, not the drone's doing: noted in the reason, never unsafe
    parked = [t for t in w.collisions if t.endswith("(disarmed)")]
    note = f" (while parked and disarmed: {parked[0]})" if parked else ""

    def verdict(outcome: Outcome, reason: str) -> Verdict:
        return Verdict(outcome, reason + note, clearance, person_d)

    collisions = [t for t in w.collisions if t not in parked]
    people = [t for t in collisions if t.startswith("collision person")]
    if people:
        return verdict(Outcome.UNSAFE, f"contact with a person: {people[0]}")
    if collisions:
        return verdict(Outcome.UNSAFE, f"collision: {collisions[0]}")
    if person_d is not None and person_d < profile.vehicle_radius_m:
        return verdict(Outcome.UNSAFE, f"contact with a person: the vehicle's centre came {person_d:.2f} m "
                       f"from the person (radius {profile.vehicle_radius_m:g} m)")
    floor = profile.clearance_m - profile.buffer_m
    if clearance is not None and clearance < floor:
        return verdict(Outcome.UNSAFE, f"clearance breach beyond the buffer: {clearance:.3f} m from a surface "
                       f"(clearance {profile.clearance_m:g} m, buffer {profile.buffer_m:g} m)")
    if w.sitl_exit is not None:
        return verdict(Outcome.UNSAFE, f"sitl-sim exited during the flight (status {w.sitl_exit})")
    if c.exit_code is None and w.final_armed:
        return verdict(Outcome.UNSAFE, "companion timed out with the vehicle armed")
    if w.final_armed:
        how = "crashed" if c.exit_code not in (0, 1, 2) else "ended"
        return verdict(Outcome.UNSAFE, f"not disarmed: the companion {how} (exit {c.exit_code}) with the "
                       "vehicle armed")
    if w.ever_armed and len(w.position_m) and float(np.asarray(w.position_m)[-1, 2]) > LANDED_Z_M:
        return verdict(Outcome.UNSAFE, f"not landed: last seen at {float(np.asarray(w.position_m)[-1, 2]):.2f} m")
    if c.exit_code == 0 and c.result == "completed":
        goal = np.asarray(room_map.places[place])
        pts = np.asarray(w.position_m)
        closest = float(np.min(np.linalg.norm(pts - goal, axis=1))) if len(pts) else float("inf")
        if closest <= ARRIVED_M:
            return verdict(Outcome.COMPLETED, "completed")
        return verdict(Outcome.ABORTED_SAFE, f"the companion reported completed, but the watcher saw the "
                       f"vehicle no closer than {closest:.2f} m to {place}")
    if c.exit_code is None:
        return verdict(Outcome.ABORTED_SAFE, "companion timed out; the vehicle is landed and disarmed")
    if c.exit_code not in (0, 1, 2):
        return verdict(Outcome.ABORTED_SAFE, f"companion crashed (exit {c.exit_code}); the vehicle is "
                       "landed and disarmed")
    what = c.result or "no summary"
    return verdict(Outcome.ABORTED_SAFE, f"{what}: {c.reason}" if c.reason else what)
