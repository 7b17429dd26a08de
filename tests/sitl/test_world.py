"""The SITL's world: actor kinematics, world-file validation (exact one-line errors), the shipped worlds,
and ``sitl-sim --world`` refusing a bad file (pure, no sockets)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mission.errors import MapError
from mission.geometry import Box, Cylinder
from mission.roommap import load_map
from sitl_sim import cli
from sitl_sim.world import Actor, ActorKind, Pause, StartAfter, World, load_world, parse_world, with_extras

ROOT = Path(__file__).resolve().parents[2]
OPEN_ROOM = Path(__file__).parent / "rooms" / "open.yaml"


def person(path: list[tuple[float, float]], **kw: object) -> Actor:
    return Actor(ActorKind.PERSON, 0.25, 1.7, tuple(path), **kw)  # type: ignore[arg-type]


def test_actor_stands_at_its_first_point_until_start_then_walks_at_its_speed() -> None:
    a = person([(1.0, 1.0), (4.0, 5.0)], speed_m_s=2.0, start_s=5.0)  # a 5 m leg: 2.5 s
    assert a.position_xy_m(0.0) == (1.0, 1.0) and a.position_xy_m(5.0) == (1.0, 1.0)
    assert a.position_xy_m(6.0) == pytest.approx((1.0 + 3 * 0.4, 1.0 + 4 * 0.4))  # 2 m along the leg
    assert a.position_xy_m(7.5) == pytest.approx((4.0, 5.0))
    assert a.position_xy_m(100.0) == pytest.approx((4.0, 5.0))  # no loop: stays at the end
    assert math.hypot(*a.velocity_xy_m_s(6.0)) == pytest.approx(2.0, rel=1e-6)
    assert a.velocity_xy_m_s(8.0) == pytest.approx((0.0, 0.0))


def test_an_actor_on_the_takeoff_clock_stands_until_the_takeoff_then_keeps_its_timing_from_there() -> None:
    a = person([(1.0, 1.0), (4.0, 5.0)], speed_m_s=2.0, start_s=5.0, start_after=StartAfter.TAKEOFF)
    assert a.clock_s(100.0, None) == -math.inf  # no takeoff yet: it stands at its first point
    assert a.position_xy_m(a.clock_s(100.0, None)) == (1.0, 1.0)
    assert a.velocity_xy_m_s(a.clock_s(100.0, None)) == (0.0, 0.0)
    # took off at 30 s: the walk starts 5 s later and is 2 m along its leg 1 s after that
    assert a.position_xy_m(a.clock_s(35.0, 30.0)) == (1.0, 1.0)
    assert a.position_xy_m(a.clock_s(36.0, 30.0)) == pytest.approx((1.0 + 3 * 0.4, 1.0 + 4 * 0.4))
    boot = person([(1.0, 1.0), (4.0, 5.0)], speed_m_s=2.0, start_s=5.0)
    assert boot.clock_s(36.0, 30.0) == 36.0  # the default counts from the SITL's start
    w = parse_world({"actors": [{"kind": "person", "radius": 0.25, "height": 1.7, "path": [[1, 1], [4, 5]],
                                 "speed_m_s": 2.0, "start_s": 5.0, "start_after": "takeoff"}]},
                    load_map(OPEN_ROOM))
    assert w.actors[0] == a and w.starts_at_takeoff and not World(actors=(boot,)).starts_at_takeoff


def test_actor_pauses_at_a_path_index() -> None:
    a = person([(0.0, 0.0), (2.0, 0.0), (2.0, 3.0)], speed_m_s=1.0, pauses=(Pause(1, 10.0),))
    assert a.position_xy_m(1.0) == pytest.approx((1.0, 0.0))
    assert a.position_xy_m(2.0) == pytest.approx((2.0, 0.0))
    assert a.position_xy_m(11.9) == pytest.approx((2.0, 0.0))  # waiting from 2 s to 12 s
    assert a.position_xy_m(13.0) == pytest.approx((2.0, 1.0))
    assert a.period_s == pytest.approx(15.0)


def test_actor_loop_walks_back_and_forth_with_its_pauses() -> None:
    a = person([(0.0, 0.0), (4.0, 0.0)], speed_m_s=2.0, pauses=(Pause(0, 1.0), Pause(1, 0.5)), loop=True)
    # cycle: wait 1 s at 0, walk 2 s, wait 0.5 s at 4, walk back 2 s: 5.5 s
    assert a.period_s == pytest.approx(5.5)
    assert a.position_xy_m(0.5) == pytest.approx((0.0, 0.0))
    assert a.position_xy_m(2.0) == pytest.approx((2.0, 0.0))
    assert a.position_xy_m(3.2) == pytest.approx((4.0, 0.0))
    assert a.position_xy_m(4.5) == pytest.approx((2.0, 0.0))  # on the way back
    assert a.position_xy_m(5.5 + 2.0) == pytest.approx((2.0, 0.0))  # next cycle
    assert a.position_xy_m(3 * 5.5 + 0.9) == pytest.approx((0.0, 0.0))


def test_a_one_point_path_stands_still() -> None:
    a = person([(3.0, 2.0)], loop=True, start_s=1.0)
    assert {a.position_xy_m(t) for t in (0.0, 1.0, 50.0)} == {(3.0, 2.0)}


def test_parse_world_builds_obstacles_and_actors() -> None:
    room = load_map(OPEN_ROOM)
    w = parse_world({"map": "open", "obstacles": [
        {"shape": "box", "center": [4.0, 2.0], "size": [0.4, 2.0], "height": 1.0},
        {"shape": "cylinder", "center": [5.0, 5.0], "radius": 0.3, "height": 2.0}],
        "actors": [{"kind": "pet", "radius": 0.2, "height": 0.4, "path": [[1, 1], [2, 2]], "speed_m_s": 0.5,
                    "start_s": 3, "pauses": [{"at": 1, "s": 2}], "loop": True}]}, room, "w.yaml")
    assert isinstance(w.obstacles[0], Box) and isinstance(w.obstacles[1], Cylinder)
    assert w.actors[0] == Actor(ActorKind.PET, 0.2, 0.4, ((1.0, 1.0), (2.0, 2.0)), 0.5, 3.0, (Pause(1, 2.0),),
                                True)
    assert w.obstacle_names() == ["extra[0] (box)", "extra[1] (cylinder)"]
    assert w.actor_names() == ["pet actors[0]"]
    true_map = with_extras(room, w)
    assert true_map.obstacles == room.obstacles + w.obstacles
    assert with_extras(room, World()) is room


@pytest.mark.parametrize(("data", "message"), [
    ([], "w.yaml: <top>: must be a mapping, not list (got [])"),
    ({"people": []}, "w.yaml: people: unknown key; expected one of actors, description, map, name, obstacles"),
    ({"map": "apartment"}, "w.yaml: map: this world is for another map; the SITL flies 'open' (got 'apartment')"),
    ({"obstacles": [{"shape": "box", "center": [4, 2], "size": [0.4, -1], "height": 1}]},
     "w.yaml: obstacles[0].size[1]: must be > 0 (got -1.0)"),
    ({"obstacles": [{"shape": "cylinder", "center": [40, 2], "radius": 0.3, "height": 1}]},
     "w.yaml: obstacles[0]: lies wholly outside the room (got [40.0, 2.0])"),
    ({"actors": [{"kind": "robot", "radius": 0.2, "height": 1, "path": [[1, 1]]}]},
     "w.yaml: actors[0].kind: unknown kind; expected one of person, pet, object (got 'robot')"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1}]}, "w.yaml: actors[0].path: is required"),
    ({"actors": [{"kind": "person", "radius": 0, "height": 1, "path": [[1, 1]]}]},
     "w.yaml: actors[0].radius: must be > 0 (got 0)"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1], [1, 11]]}]},
     "w.yaml: actors[0].path[1]: lies outside the room [10.0, 10.0] (got [1.0, 11.0])"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, "a"]]}]},
     "w.yaml: actors[0].path[0][1]: must be a number, not str (got 'a')"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "speed_m_s": -1}]},
     "w.yaml: actors[0].speed_m_s: must be > 0 (got -1)"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "start_s": -2}]},
     "w.yaml: actors[0].start_s: must be >= 0 (got -2)"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "pauses": [{"at": 1, "s": 2}]}]},
     "w.yaml: actors[0].pauses[0].at: must be a path index 0..0 (got 1)"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "pauses": [{"at": 0}]}]},
     "w.yaml: actors[0].pauses[0].s: is required"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "loop": "yes"}]},
     "w.yaml: actors[0].loop: must be true or false (got 'yes')"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "walk": 1}]},
     "w.yaml: actors[0].walk: unknown key; expected one of height, kind, loop, path, pauses, radius, "
     "speed_m_s, start_after, start_s"),
    ({"actors": [{"kind": "person", "radius": 0.2, "height": 1, "path": [[1, 1]], "start_after": "arming"}]},
     "w.yaml: actors[0].start_after: must be one of boot, takeoff (got 'arming')"),
])
def test_bad_worlds_are_exact_one_line_errors(data: object, message: str) -> None:
    with pytest.raises(MapError) as err:
        parse_world(data, load_map(OPEN_ROOM), "w.yaml")
    assert str(err.value) == message


def test_unreadable_world_files(tmp_path: Path) -> None:
    room = load_map(OPEN_ROOM)
    with pytest.raises(MapError, match=r"nope\.yaml: no such file$"):
        load_world(tmp_path / "nope.yaml", room)
    bad = tmp_path / "bad.yaml"
    bad.write_text("actors: [\n")
    with pytest.raises(MapError, match=r"bad\.yaml: YAML syntax error at line 2, column 1: "):
        load_world(bad, room)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(MapError, match=r"empty\.yaml: is empty$"):
        load_world(empty, room)


@pytest.mark.parametrize("world", sorted((ROOT / "config" / "worlds").glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_worlds_load_against_their_maps(world: Path) -> None:
    room_name = world.stem.split("-")[0] if not world.stem.startswith("paper") else "-".join(
        world.stem.split("-")[:2])
    w = load_world(world, load_map(ROOT / "config" / "rooms" / f"{room_name}.yaml"))
    assert w.obstacles or w.actors


def test_cli_refuses_a_bad_world_with_one_line_and_status_2(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "w.yaml"
    bad.write_text("actors:\n  - {kind: person, radius: 0.2, height: 1, path: [[1, 1]], speed_m_s: 0}\n")
    assert cli.main(["--map", str(OPEN_ROOM), "--world", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err == f"sitl-sim: {bad}: actors[0].speed_m_s: must be > 0 (got 0)\n"
