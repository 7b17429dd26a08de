"""Keeping people in the sensor's view: where the nose turns, and how fast to pass someone it cannot see.

Pure functions of the reaction's :class:`~companion.perception.reaction.Situation` (room frame, metres,
radians, seconds). :mod:`companion.perception.reaction` decides with them; the streamer applies the turn
(``Streamer.set_look_at``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from companion.perception.placement import PlacedScan
from companion.perception.settings import SensingConfig
from companion.perception.tracking import Track
from mission.frames import wrap_pi

if TYPE_CHECKING:
    from companion.perception.reaction import Situation

HEADING_PROBE_M = 0.3  # the direction of travel: from the vehicle to the path point this far along
# A SLOW for a person at this speed (the crawl up to a hold) turns the nose to them, as a HOLD or RETREAT does
# (reaction.WATCHING). Measured (bench/crossings.py, 17 Dec): the
# vehicle crawled at 0.06-0.12 m/s toward someone standing 60 deg off its nose, 0.95 m from their surface,
# its nose on the path; they started to walk at it unseen, and it saw them again at 0.45 m, too late.
WATCH_CRAWL_M_S = 0.15
# A walking person in the way (rule 6a) is crawled past at WATCH_CRAWL_M_S and watched, whatever the governor
# allows; someone standing in the way, once the governor is down to WATCH_APPROACH_M_S (the last half metre
# or so before the hold). Measured (bench/crossings.py, 17 Dec): slowed to 0.3-0.5 m/s for a walker whose
# swept keep-out crossed the path, the vehicle flew on with its nose on the path while they came from 67
# degrees off it, unseen (their track coasting where last seen), and it saw them again 0.17 m away; and it
# approached someone standing 60 degrees off its nose at 0.16-0.27 m/s, just above the crawl, and they walked
# into it unseen. The nose turns at the autopilot's yaw rate (about 45 deg/s): the turn must start early.
WATCH_APPROACH_M_S = 0.5
# Slowing to the crawl from 1 m/s takes about a second at the braking deceleration, and until the setpoint is
# that slow the streamer kept the nose on the path. Measured (bench/crossings.py, 17 Dec, crossing 7): someone
# standing 63 deg off the direction of travel, 1.7 m from the vehicle, was out of the 87 deg camera's view for
# the 1.07 s the vehicle took to slow down; they set off at it meanwhile, and it saw them again at 0.5 m. The
# nose now turns toward them at once, as far as keeps the direction of travel this far inside the field of view.
LOOK_TRAVEL_MARGIN_RAD = math.radians(10.0)
# Rule 6b: someone this near (surface) beside the way, where a sensor whose nose is on the way cannot see them,
# is passed at PASS_BESIDE_M_S, the nose turned toward them. Measured (bench/crossings.py, 17 Dec, crossing
# 47 of seed 2): the vehicle flew on at 1 m/s past someone standing 1.1-1.5 m from it, 58 deg off the way
# ahead and out of the camera's view; their track stood where it was last seen while they set off at the
# vehicle, and they walked into it 1.5 s later. In crossing 90 someone stood out of view 2.0-2.7 m away
# (tracked), 44-60 deg off the way ahead, and set off at the vehicle as it passed. Behind the vehicle (more
# than PASS_BESIDE_MAX_OFF_RAD off the way ahead) slowing down would only let a walker catch up. Someone
# whom the nose, turned as far as keeps the way ahead in view, still does not bring into it is passed at the
# crawl, the nose right at them. Measured (crossing 5, the next run): passing at 0.5 m/s, the nose turned,
# someone 84-91 deg off the way ahead stayed out of view, set off at 1.13 m/s and reached the vehicle.
# Whether the turned nose brings them into view is judged with the person LOOK_TRAVEL_MARGIN_RAD inside the
# field of view's edge: measured (crossing 5 with the walks timed from the takeoff, 17 Dec), someone 71-78 deg
# off the way ahead was passed at 0.5 m/s with the nose turned 35 deg toward them, 36-43 deg off the nose at the
# camera's 43.5 deg edge; their track stood still while they set off at the vehicle, and it saw them again
# 0.9 m away, too late to back away.
PASS_BESIDE_RANGE_M = 2.5
PASS_BESIDE_M_S = 0.5
PASS_BESIDE_MAX_OFF_RAD = math.radians(110.0)


def look_off_travel_max_rad(scan: PlacedScan | None) -> float:
    """How far the nose may turn from the direction of travel and still see it (rad): half the last scan's
    field of view less ``LOOK_TRAVEL_MARGIN_RAD``; pi for a 360 deg sensor; 0 before any scan."""
    if scan is None:
        return 0.0
    half = scan.half_fov_rad
    return math.pi if half >= math.pi - 1e-6 else max(0.0, half - LOOK_TRAVEL_MARGIN_RAD)


def watched_person(gaps: list[tuple[float, Track]], t: float, config: SensingConfig
                    ) -> tuple[float, float] | None:
    """Where the nearest person-like track within ``watch_range_m`` (``gaps``: surface distance, track) is
    predicted to be, if any.

    A vehicle that holds or backs away for someone turns its nose to them: a forward depth camera (87 deg)
    otherwise loses a person it waits for as soon as they are off its nose, and then does not see them start
    to walk at it. Measured in bench/crossings.py: the vehicle held 1.65 m from a standing person 100 deg
    off its nose, the person then walked into it, and the back-away came when they touched."""
    if config.watch_range_m <= 0.0 or not gaps:
        return None
    gap, tr = min(gaps, key=lambda g: g[0])
    if gap > config.watch_range_m:
        return None
    p = tr.predicted_xy(t, config.coast_s)
    return (float(p[0]), float(p[1]))


def travel_bearing(sit: Situation) -> float | None:
    """The direction of travel (rad, room frame): to the path point ``HEADING_PROBE_M`` along; None when
    hovering or arriving (no horizontal travel left)."""
    if sit.path_ahead_m is None:
        return None
    path = np.asarray(sit.path_ahead_m, dtype=float)
    d = np.hypot(path[:, 0] - sit.position_m[0], path[:, 1] - sit.position_m[1])
    far = np.flatnonzero(d >= HEADING_PROBE_M)
    if len(far) == 0:
        return None
    q = path[far[0]]
    return math.atan2(q[1] - sit.position_m[1], q[0] - sit.position_m[0])


def beside_unseen(gaps: list[tuple[float, Track]], sit: Situation, config: SensingConfig
                   ) -> tuple[float, Track, float] | None:
    """The nearest person-like track (``gaps``: surface distance, track) within ``PASS_BESIDE_RANGE_M`` that
    a sensor with its nose on the way ahead does not see: more than half the field of view off the direction
    of travel, and not behind (at most ``PASS_BESIDE_MAX_OFF_RAD`` off it), with the speed to pass them at:
    ``PASS_BESIDE_M_S`` where the nose, turned as far as keeps the way ahead in view, brings them
    ``LOOK_TRAVEL_MARGIN_RAD`` inside it, else ``WATCH_CRAWL_M_S`` (the nose then turns right at them). None
    with a 360 deg sensor."""
    travel = travel_bearing(sit)
    if sit.scan is None or travel is None or sit.scan.half_fov_rad >= math.pi - 1e-6:
        return None
    half = sit.scan.half_fov_rad
    seen_turned = half - LOOK_TRAVEL_MARGIN_RAD + look_off_travel_max_rad(sit.scan)
    best: tuple[float, Track, float] | None = None
    for gap, tr in gaps:
        if gap > PASS_BESIDE_RANGE_M:
            continue
        p = tr.predicted_xy(sit.time_s, config.coast_s)
        bearing = math.atan2(p[1] - sit.position_m[1], p[0] - sit.position_m[0])
        off = abs(wrap_pi(bearing - travel))
        if half < off <= PASS_BESIDE_MAX_OFF_RAD and (best is None or gap < best[0]):
            best = (gap, tr, PASS_BESIDE_M_S if off <= seen_turned else WATCH_CRAWL_M_S)
    return best
