"""Clustering, tracking, classification and expiry, fed through the pipeline by the test ray model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.perception import ObstacleKind, Perception, SensingConfig
from companion.perception.tracking import cluster_points
from mission.roommap import parse_map
from tests.companion.perception_raymodel import (
    Circle,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)

ROOM_XY = (10.0, 6.0)
ROOM = parse_map({"room": {"size": [10.0, 6.0, 2.5]}})
RATE_HZ = 15.0


CAMERA = Sensor()


def feed(p: Perception, t: float, position, yaw: float, circles, sensor=CAMERA):
    """One sensor frame at time t: the pose messages, then the scan taken at t (arrives at t)."""
    p.on_message(local_position_msg(t, *position), t)
    p.on_message(attitude_msg(t, yaw), t)
    cm = scan_cm(position[0], position[1], yaw, sensor, ROOM_XY, list(circles))
    return p.on_message(obstacle_distance_msg(cm, sensor, t), t)


def test_clusters_split_by_gap_and_centre_behind_the_visible_arc():
    arc = [(5.0 - 0.25 * math.cos(a), 3.0 + 0.25 * math.sin(a)) for a in np.linspace(-1.2, 1.2, 7)]
    far = [(5.0, 5.0), (5.1, 5.0)]
    clusters = sorted(cluster_points(np.array(arc + far), (1.0, 3.0), gap_m=0.3), key=lambda c: c.center_xy_m[1])
    assert [c.n_points for c in clusters] == [7, 2]
    person = clusters[0]
    assert person.center_xy_m == pytest.approx((5.0, 3.0), abs=0.06)  # the arc's centroid is nearer; pushed back
    assert person.width_m == pytest.approx(2 * 0.25 * math.sin(1.2), abs=1e-9)


def test_no_points_no_clusters():
    assert cluster_points(np.zeros((0, 2)), (0.0, 0.0), 0.3) == []


@pytest.mark.parametrize("vehicle_speed", [0.0, 0.5])
@pytest.mark.parametrize("person_speed", [1.0, 1.4])
def test_person_crossing_is_tracked_with_velocity(vehicle_speed, person_speed):
    p = Perception(ROOM, SensingConfig())
    result = None
    velocities = []
    for k in range(int(2.5 * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        vehicle = (1.0 + vehicle_speed * k / RATE_HZ, 3.0, 1.2)
        person = Circle(6.0, 1.2 + person_speed * k / RATE_HZ, 0.25)
        result = feed(p, t, vehicle, 0.0, [person])
        assert result is not None
        assert len(result.explained_m) > 0  # the east wall
        assert len(result.tracks) == 1
        if k >= 1.5 * RATE_HZ:
            velocities.append(result.tracks[0].velocity_xy_m_s)
    tr = result.tracks[0]
    assert tr.kind is ObstacleKind.PERSON and tr.seen_moving
    # 1.2 deg bins at 5 m are 10 cm wide: single estimates jitter, their mean over the last second does not
    assert np.mean(velocities, axis=0) == pytest.approx((0.0, person_speed), abs=0.15)
    assert np.max(np.abs(np.asarray(velocities) - (0.0, person_speed))) < 0.4
    assert tr.position_xy_m == pytest.approx((person.x, person.y), abs=0.2)


def test_standing_object_seen_by_a_moving_vehicle_stays_static():
    p = Perception(ROOM, SensingConfig())
    chair = Circle(5.0, 3.6, 0.25)
    sofa = Circle(7.0, 1.8, 0.6)
    for k in range(int(3 * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        result = feed(p, t, (1.0 + 0.5 * t, 3.0, 1.2), 0.0, [chair, sofa])
    kinds = sorted((tr.position_xy_m[0], tr.kind, tr.seen_moving, tr.speed_m_s) for tr in result.tracks)
    assert [k[1] for k in kinds] == [ObstacleKind.PERSON_SIZED, ObstacleKind.OBJECT]
    assert not any(k[2] for k in kinds) and all(k[3] < 0.3 for k in kinds)


def test_a_person_who_stops_is_still_a_person():
    p = Perception(ROOM, SensingConfig())
    for k in range(int(4 * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        person = Circle(6.0, 1.2 + 1.2 * min(t, 1.5), 0.25)  # walks 1.5 s, then stands
        result = feed(p, t, (1.0, 3.0, 1.2), 0.0, [person])
    (tr,) = result.tracks
    assert tr.kind is ObstacleKind.PERSON and tr.speed_m_s < 0.3


def test_expires_when_the_predicted_position_is_in_view_and_unseen():
    cfg = SensingConfig(expire_misses=3)
    p = Perception(ROOM, cfg)
    person = Circle(5.0, 3.0, 0.25)
    for k in range(15):
        feed(p, k / RATE_HZ, (1.0, 3.0, 1.2), 0.0, [person])
    assert len(p.tracks) == 1
    counts = []
    for k in range(15, 20):
        counts.append(len(feed(p, k / RATE_HZ, (1.0, 3.0, 1.2), 0.0, []).tracks))  # gone from the world
    assert counts == [1, 1, 0, 0, 0]


def test_kept_out_of_view_until_the_memory_runs_out():
    cfg = SensingConfig(memory_s=2.0)
    p = Perception(ROOM, cfg)
    person = Circle(5.0, 3.0, 0.25)
    for k in range(15):
        feed(p, k / RATE_HZ, (2.0, 3.0, 1.2), 0.0, [person])
    last_seen = 14 / RATE_HZ
    alive = {}
    for k in range(15, 15 + int(3 * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        alive[t] = len(feed(p, t, (2.0, 3.0, 1.2), math.pi, [person]).tracks)  # looking west: it is behind
    assert all(n == 1 for t, n in alive.items() if t - last_seen <= 2.0)
    assert all(n == 0 for t, n in alive.items() if t - last_seen > 2.0 + 1e-9)


def test_occluded_is_not_a_miss():
    p = Perception(ROOM, SensingConfig(expire_misses=2))
    person = Circle(6.0, 3.0, 0.25)
    for k in range(15):
        feed(p, k / RATE_HZ, (1.0, 3.0, 1.2), 0.0, [person])
    # the person leaves, but a wide screen now stands in front of where they were: nothing can be said
    screen = Circle(3.5, 3.0, 0.7)
    for k in range(15, 30):
        feed(p, k / RATE_HZ, (1.0, 3.0, 1.2), 0.0, [screen])
    near_person = [tr for tr in p.tracks if math.hypot(tr.position_xy_m[0] - 6.0, tr.position_xy_m[1] - 3.0) < 0.3]
    assert len(near_person) == 1


LOW_LIGHT_NOISE_M = 0.054  # the SITL's 2 cm plus a 5 cm `sensor:noisy` fault (as in test_perception_noise)


def stand_then_walk(seed: int, vehicle_speed_m_s: float, heading_deg: float, stand_s: float = 3.0,
                    walk_s: float = 1.0, walk_speed_m_s: float = 1.2) -> list[tuple[float, float, bool]]:
    """Someone stands 4 m ahead of the vehicle (nose east, hovering or flying east), then walks off at
    ``heading_deg``; a noisy camera. Per scan: (seconds walked, their track's speed, seen moving)."""
    rng = np.random.default_rng(seed)
    p = Perception(ROOM, SensingConfig())
    out = []
    for k in range(int((stand_s + walk_s) * RATE_HZ)):
        t = 1.0 + k / RATE_HZ
        walked = max(0.0, k / RATE_HZ - stand_s)
        x = 5.0 + walk_speed_m_s * walked * math.cos(math.radians(heading_deg))
        y = 2.5 + walk_speed_m_s * walked * math.sin(math.radians(heading_deg))
        vehicle = (1.0 + vehicle_speed_m_s * k / RATE_HZ, 3.0, 1.2)
        p.on_message(local_position_msg(t, *vehicle), t)
        p.on_message(attitude_msg(t, 0.0), t)
        cm = scan_cm(vehicle[0], vehicle[1], 0.0, CAMERA, ROOM_XY, [Circle(x, y, 0.25)], rng, LOW_LIGHT_NOISE_M)
        result = p.on_message(obstacle_distance_msg(cm, CAMERA, t), t)
        assert result is not None
        near = [tr for tr in result.tracks if math.hypot(tr.position_xy_m[0] - x, tr.position_xy_m[1] - y) < 0.5]
        if near and k >= RATE_HZ // 2:  # after the first half second (a new track starts at rest)
            tr = min(near, key=lambda tr: math.hypot(tr.position_xy_m[0] - x, tr.position_xy_m[1] - y))
            out.append((walked, tr.speed_m_s, tr.seen_moving))
    return out


@pytest.mark.parametrize("vehicle_speed_m_s", [0.0, 0.5])
def test_a_person_standing_before_a_noisy_camera_never_looks_like_walking(vehicle_speed_m_s):
    """Measured (17 Dec): the centre was put behind the nearest return, and which of the three or four
    returns across a person's front is the nearest changes with the noise from scan to scan: the centre
    jumped sideways by a bin (8 cm at 4 m), and a person standing still was filtered up to 0.78 m/s,
    above the 0.5 m/s that counts as walking. Its bearing is now the middle of the returns' extent."""
    for seed in range(20):
        standing = [(speed, moving) for walked, speed, moving in stand_then_walk(seed, vehicle_speed_m_s, 90.0)
                    if walked == 0.0]
        assert len(standing) >= 30
        assert max(speed for speed, _ in standing) < SensingConfig().moving_speed_m_s, seed
        assert not any(moving for _, moving in standing), seed


@pytest.mark.parametrize("vehicle_speed_m_s", [0.0, 0.5])
@pytest.mark.parametrize("heading_deg", [90.0, 180.0])  # across the view; straight at the vehicle
def test_someone_who_was_standing_and_starts_to_walk_is_tracked_at_walking_speed_within_0_4_s(
        vehicle_speed_m_s, heading_deg):
    """The same jitter made the filter slow to follow a start: 0.62-0.76 m/s 0.4 s after someone set off at
    1.2 m/s (the worst of 20 noisy runs; in the crossing benchmark the retreats from such starts came
    late and short)."""
    for seed in range(20):
        track = stand_then_walk(seed, vehicle_speed_m_s, heading_deg)
        at = [speed for walked, speed, _ in track if abs(walked - 0.4) < 0.034]
        assert at and min(at) >= 0.9, (seed, at)
