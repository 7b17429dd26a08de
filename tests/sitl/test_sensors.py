"""Ray casting against analytically known distances, scan quantisation, sensor faults' schedule, and the
suite inside an in-memory endpoint (real physics, pipes instead of sockets)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from mission.geometry import Box, Cylinder
from mission.roommap import load_map
from sitl_sim.faults import FaultPlan, FaultSpecError, parse_fault
from sitl_sim.sensors import model
from sitl_sim.sensors.model import UNKNOWN_CM, ProximityConfig, RangefinderConfig
from sitl_sim.sensors.raycast import Primitives, ray_distances, vertical_distances
from sitl_sim.sensors.suite import SensorSuite
from sitl_sim.world import TAKEOFF_TEXT, Actor, ActorKind, StartAfter, World, with_extras
from tests.helpers.pipes import OPEN_ROOM, PipeClient, make_endpoint

ROOM = (10.0, 10.0, 3.0)
NONE = Primitives.from_rows([])


def angles(*deg: float) -> np.ndarray:
    return np.radians(np.array(deg, dtype=float))


def test_walls_at_known_ranges() -> None:
    d = ray_distances((2.0, 3.0), 1.0, angles(0, 90, 180, 270, 45), NONE, ROOM)
    assert d == pytest.approx([8.0, 7.0, 2.0, 3.0, 7.0 * math.sqrt(2)])


def test_cylinder_exact_range_and_grazing_rays() -> None:
    prims = Primitives.from_obstacles([Cylinder((5.0, 0.0), 1.0, 2.0)])
    # straight at it: 4 m; at angle a the ray meets the circle at t = 5 cos a - sqrt(1 - 25 sin^2 a)
    a = math.radians(8.0)
    expected = 5.0 * math.cos(a) - math.sqrt(1.0 - 25.0 * math.sin(a) ** 2)
    d = ray_distances((0.0, 0.0), 1.0, angles(0, 8, 12, 180), prims, None)
    assert d[0] == pytest.approx(4.0) and d[1] == pytest.approx(expected)
    assert math.isinf(d[2]) and math.isinf(d[3])  # sin 12 deg * 5 > 1: misses; behind: misses


def test_box_at_a_yaw() -> None:
    # a 2 x 1 box centred 5 m north, yawed 30 deg: in its frame the ray goes (sin 30, cos 30) from
    # (-2.5, -4.33); it meets the face ly = -0.5 at t = (4.33 - 0.5) / cos 30
    prims = Primitives.from_obstacles([Box((0.0, 5.0), (2.0, 1.0), 2.0, math.radians(30.0))])
    d = ray_distances((0.0, 0.0), 0.5, angles(90), prims, None)
    assert d[0] == pytest.approx((5.0 * math.cos(math.radians(30)) - 0.5) / math.cos(math.radians(30)))


def test_heights_decide_what_a_horizontal_ray_hits() -> None:
    prims = Primitives.from_obstacles([Box((3.0, 0.0), (1.0, 1.0), 0.8), Cylinder((6.0, 0.0), 0.5, 2.0, 0.5)])
    assert ray_distances((0.0, 0.0), 0.5, angles(0), prims, None)[0] == pytest.approx(2.5)  # the box
    assert ray_distances((0.0, 0.0), 1.0, angles(0), prims, None)[0] == pytest.approx(5.5)  # over the box
    assert math.isinf(ray_distances((0.0, 0.0), 3.0, angles(0), prims, None)[0])  # over both


def test_inside_a_primitive_is_touching() -> None:
    prims = Primitives.from_obstacles([Cylinder((0.0, 0.0), 1.0, 2.0), Box((5.0, 5.0), (2.0, 2.0), 2.0)])
    assert ray_distances((0.2, 0.0), 1.0, angles(0, 90), prims, None) == pytest.approx([0.0, 0.0])
    assert ray_distances((5.5, 5.0), 1.0, angles(0, 200), prims, None) == pytest.approx([0.0, 0.0])


def test_an_actor_moving_across_the_beam() -> None:
    world = World(actors=(Actor(ActorKind.PERSON, 0.25, 1.7, ((4.0, -2.0), (4.0, 2.0)), speed_m_s=1.0),))
    suite = _suite(world, ProximityConfig.depth(noise_std_m=0.0, dropout=0.0))
    ahead = 36  # bin 36 looks straight ahead (-43.5 + 36 * 87/72 = 0 deg)
    for t, y in ((0.0, -2.0), (1.5, -0.5), (2.0, 0.0), (2.1, 0.1), (4.0, 2.0)):
        d = suite.true_scan_m(t, (1.0, 0.0, 1.0), 0.0)[ahead]
        if abs(y) < 0.25:
            assert d == pytest.approx(3.0 - math.sqrt(0.25 ** 2 - y ** 2)), t
        else:
            assert d == pytest.approx(9.0), t  # the wall x = 10 behind the person's path


def test_rangefinder_distances_down_and_up() -> None:
    prims = Primitives.from_obstacles([Box((3.0, 3.0), (1.0, 1.0), 0.8), Cylinder((3.0, 3.0), 0.3, 0.5, 2.5)])
    assert vertical_distances((3.0, 3.0, 1.5), prims, 3.0) == pytest.approx((0.7, 1.0))
    assert vertical_distances((6.0, 3.0, 1.5), prims, 3.0) == pytest.approx((1.5, 1.5))


def test_rangefinder_sees_an_actor_passing_below() -> None:
    world = World(actors=(Actor(ActorKind.PET, 0.2, 0.4, ((1.0, 2.0), (3.0, 2.0)), speed_m_s=1.0),))
    suite = _suite(world, rangefinder=RangefinderConfig())
    assert suite.true_ranges_m(0.0, (2.0, 2.0, 1.0)) == pytest.approx((1.0, 2.0))  # the pet 1 m away
    assert suite.true_ranges_m(1.0, (2.0, 2.0, 1.0)) == pytest.approx((0.6, 2.0))  # right below
    assert suite.true_ranges_m(1.0, (2.0, 2.0, 0.3)) == pytest.approx((0.3, 2.7))  # lower than its top


def test_quantise_scan_range_limits_dropouts_and_fov() -> None:
    cfg = ProximityConfig.depth(noise_std_m=0.0, dropout=0.0)
    true_m = np.full(72, 3.217)
    true_m[:3] = (0.1, 8.5, math.inf)
    cm = model.quantise_scan(cfg, true_m, np.random.default_rng(0))
    assert cm.dtype == np.uint16 and list(cm[:4]) == [0, 801, 801, 322]
    dropped = model.quantise_scan(ProximityConfig.depth(noise_std_m=0.0, dropout=0.5), np.full(72, 2.0),
                                  np.random.default_rng(1))
    assert set(dropped.tolist()) == {200, UNKNOWN_CM} and 20 < int((dropped == UNKNOWN_CM).sum()) < 52
    narrow = ProximityConfig.depth(noise_std_m=0.0, dropout=0.0, increment_deg=5.0)  # 87 deg = 18 bins
    cm = model.quantise_scan(narrow, np.full(72, 2.0), np.random.default_rng(0))
    assert list(cm[:18]) == [200] * 18 and set(cm[18:].tolist()) == {UNKNOWN_CM}
    noisy = model.quantise_scan(cfg, np.full(72, 4.0), np.random.default_rng(2), extra_noise_std_m=0.5)
    assert 30.0 < float(np.std(noisy.astype(float))) < 70.0


def test_sensor_fault_grammar_and_schedule() -> None:
    assert parse_fault("sensor:silent@3+2").values == (0.0, 0.0)
    assert parse_fault("sensor:frozen@7").values == (1.0, 0.0)
    assert parse_fault("sensor:noisy,0.4@1+1").describe() == "sensor noisy 0.4 m at t=1s for 1s"
    for bad in ("sensor:quiet", "sensor:noisy", "sensor:silent,2", "sensor:noisy,-1", "sensor:noisy,x"):
        with pytest.raises(FaultSpecError, match="--fault"):
            parse_fault(bad)
    plan = FaultPlan.parse(["sensor:silent@3+2", "sensor:frozen@4+2", "sensor:noisy,0.3@5+1"])
    assert plan.sensor_state(2.0) == (False, False, 0.0)
    assert plan.sensor_state(3.5) == (True, False, 0.0)
    assert plan.sensor_state(4.5) == (True, True, 0.0)
    assert plan.sensor_state(5.5) == (False, True, pytest.approx(0.3))
    assert plan.sensor_state(6.0) == (False, False, 0.0)


def _suite(world: World, proximity: ProximityConfig | None = None,
           rangefinder: RangefinderConfig | None = None) -> SensorSuite:
    room = load_map(OPEN_ROOM)
    from sitl_sim.physics.vehicle import QuadrotorVehicle

    vehicle = QuadrotorVehicle(room_map=with_extras(room, world), start_position_m=(2.0, 2.0, 0.0))
    return SensorSuite(world, with_extras(room, world), vehicle, np.random.default_rng(0), proximity, rangefinder)


def _piped(world: World, proximity: ProximityConfig | None, rangefinder: RangefinderConfig | None,
           faults: FaultPlan | None = None) -> PipeClient:
    ep = make_endpoint(faults)
    true_map = with_extras(load_map(OPEN_ROOM), world)
    ep.sensing = SensorSuite(world, true_map, ep.vehicle, np.random.default_rng(3), proximity, rangefinder)  # type: ignore[arg-type]
    return PipeClient(ep)


def test_suite_in_an_endpoint_sends_both_messages_at_their_rates_with_latency() -> None:
    world = World(obstacles=(Box((4.0, 2.0), (0.4, 2.0), 1.0),))
    c = _piped(world, ProximityConfig.depth(noise_std_m=0.0, dropout=0.0, latency_s=0.1),
               RangefinderConfig(up=True, noise_std_m=0.0))
    c.run(2.0)
    scans = c.of_type("OBSTACLE_DISTANCE")
    assert 29 <= len(scans) <= 30  # 15 Hz over 2 s, the first 0.1 s spent in the latency
    s = scans[-1]
    assert s.get_srcComponent() == 158 and s.get_srcSystem() == 1 and s.frame == 12
    assert s.distances[36] == 180 and s.increment_f == pytest.approx(87 / 72) and s.angle_offset == -43.5
    received = [t for t, m in c.received if m.get_type() == "OBSTACLE_DISTANCE"]
    assert received[-1] - scans[-1].time_usec * 1e-6 == pytest.approx(0.1, abs=0.005)
    seq = [m.get_seq() for _, m in c.received if m.get_srcComponent() == 158]
    assert len(seq) > 100 and all((b - a) % 256 == 1 for a, b in zip(seq, seq[1:], strict=False))  # its own
    ranges = c.of_type("DISTANCE_SENSOR")
    down = [m for m in ranges if m.orientation == 25]
    up = [m for m in ranges if m.orientation == 24]
    assert 38 <= len(down) <= 40 and len(up) == len(down)
    assert down[-1].current_distance == 0 and up[-1].current_distance == 300  # on the floor, 3 m ceiling
    assert down[-1].signal_quality == 1 and up[-1].signal_quality == 100


def test_actor_contact_is_a_collision_counted_once_per_episode() -> None:
    # the vehicle rests (disarmed) at (2, 2); a pet walks through it and on, then back (loop)
    world = World(actors=(Actor(ActorKind.PET, 0.2, 0.4, ((4.0, 2.0), (0.5, 2.0)), speed_m_s=1.0, loop=True),))
    c = _piped(world, None, None)
    c.run(4.0)
    assert [e.what for e in c.ep.vehicle.collision_events] == ["pet actors[0]"]
    assert c.ep.vehicle.collision_events[0].speed_m_s == pytest.approx(1.0, abs=0.05)
    assert "collision pet actors[0] at 1.0 m/s (disarmed)" in c.texts()  # the vehicle rests, disarmed
    c.run(4.0)  # back through the vehicle: a second episode
    assert len(c.ep.vehicle.collision_events) == 2 and c.ep.stats()["collisions"] == 2
    assert c.ep.vehicle.state.collisions == 2


def test_a_walk_on_the_takeoff_clock_starts_when_the_vehicle_leaves_the_ground_and_the_sitl_says_when() -> None:
    # a pet 1 m east of the vehicle walks 2 m further east 0.5 s after the takeoff, however late that is
    walk = Actor(ActorKind.PET, 0.2, 0.4, ((3.0, 2.0), (5.0, 2.0)), speed_m_s=1.0, start_s=0.5,
                 start_after=StartAfter.TAKEOFF)
    c = _piped(World(actors=(walk,)), ProximityConfig.lidar360(noise_std_m=0.0, dropout=0.0, latency_s=0.0), None)
    suite = c.ep.sensing
    assert isinstance(suite, SensorSuite)
    c.run(3.0)  # disarmed on the floor for 3 s: the pet stands
    assert suite.takeoff_s is None and suite._actor_xy(c.ep.now_s).tolist() == [[3.0, 2.0]]
    c.command(400, 1)  # arm
    c.command(22, 0, 0, 0, math.nan, math.nan, math.nan, 1.0)  # take off to 1 m
    c.run(1.0)
    assert not c.ep.commander.on_ground() and suite.takeoff_s is not None and 3.0 < suite.takeoff_s < 4.0
    texts = [t for t in c.texts() if t.startswith("world:")]
    assert texts == [TAKEOFF_TEXT.format(suite.takeoff_s)]
    walked_m = suite._actor_xy(c.ep.now_s)[0, 0] - 3.0  # 1 m/s from takeoff + 0.5 s
    assert walked_m == pytest.approx(max(c.ep.now_s - suite.takeoff_s - 0.5, 0.0), abs=1e-6)
    c.run(3.0)
    assert suite._actor_xy(c.ep.now_s).tolist() == [[5.0, 2.0]]  # at the end of its walk
    assert [t for t in c.texts() if t.startswith("world:")] == texts  # said once


def test_options_default_to_no_sensors_without_a_world_and_name_extra_obstacles(tmp_path: Path) -> None:
    from sitl_sim.cli import build_parser
    from sitl_sim.physics.vehicle import QuadrotorVehicle
    from sitl_sim.sensors import options

    room = load_map(OPEN_ROOM)
    plain = build_parser().parse_args(["--map", str(OPEN_ROOM)])
    vehicle = QuadrotorVehicle(room_map=room)
    assert options.build_suite(plain, World(), room, vehicle, np.random.default_rng(0)) is None
    path = tmp_path / "w.yaml"  # a box whose west face is 0.1 m from the resting vehicle's centre
    path.write_text("obstacles:\n  - {shape: box, center: [2.3, 2.0], size: [0.4, 0.4], height: 0.5}\n")
    args = build_parser().parse_args(["--map", str(OPEN_ROOM), "--world", str(path), "--rangefinder", "down+up"])
    world = options.load_world_option(args, room)
    true_map = with_extras(room, world)
    vehicle = QuadrotorVehicle(room_map=true_map, start_position_m=(2.0, 2.0, 0.0))
    suite = options.build_suite(args, world, true_map, vehicle, np.random.default_rng(0))
    assert suite is not None and suite.proximity == ProximityConfig.depth()
    assert suite.rangefinder == RangefinderConfig(up=True)
    assert vehicle.world.names == ["obstacles[0] (cylinder)", "extra[0] (box)"]
    vehicle.step(0.01)
    assert [e.what for e in vehicle.collision_events] == ["extra[0] (box)"]


def test_sensor_messages_are_signed_when_the_link_signs() -> None:
    key = bytes(range(32))
    ep = make_endpoint(signing_key=key)
    ep.sensing = SensorSuite(World(), load_map(OPEN_ROOM), ep.vehicle, np.random.default_rng(0),  # type: ignore[arg-type]
                             ProximityConfig.depth())
    c = PipeClient(ep, key=key)
    c.run(0.5)
    assert len(c.of_type("OBSTACLE_DISTANCE")) >= 6
    assert c.mav.signing.unsigned_count == 0 and c.mav.signing.badsig_count == 0
