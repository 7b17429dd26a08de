"""Random homes and missions: reproducible from their seed, all valid, every place reachable (no sockets)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.campaign.draw import FAULT_MIX, draw_mission, mission_seed
from companion.campaign.homes import CATALOGUE, generate_home
from mission.reach import unreachable_places
from mission.roommap import parse_map


def test_same_seed_gives_a_byte_identical_home_and_mission() -> None:
    a, b = generate_home(np.random.default_rng(7)), generate_home(np.random.default_rng(7))
    assert a.yaml_text == b.yaml_text
    m1, m2 = draw_mission(12345), draw_mission(12345)
    assert m1.home.yaml_text == m2.home.yaml_text
    assert (m1.place, m1.faults, m1.person, m1.world_yaml()) == (m2.place, m2.faults, m2.person, m2.world_yaml())


def test_different_seeds_give_different_homes_and_mission_seeds() -> None:
    texts = {generate_home(np.random.default_rng(s)).yaml_text for s in range(10)}
    assert len(texts) == 10
    seeds = [mission_seed(1, i) for i in range(100)]
    assert len(set(seeds)) == 100
    assert mission_seed(1, 0) != mission_seed(2, 0)
    assert mission_seed(1, 3) == mission_seed(1, 3)


def test_200_homes_are_valid_and_every_place_is_reachable() -> None:
    rooms, pieces, places = [], set(), []
    for seed in range(200):
        home = generate_home(np.random.default_rng(seed))
        room_map = parse_map(home.document, f"home-{seed}")  # the map validation, as `mission map check`
        assert unreachable_places(room_map) == [], seed  # and its reachability, with the explanation
        sx, sy, sz = room_map.size_m
        assert 6.0 <= sx <= 12.0 and 5.0 <= sy <= 9.0 and 2.4 <= sz <= 2.8
        assert "dock" in room_map.places
        assert 2 <= len(home.places) <= 4
        rooms.append(len(home.cells))
        for wall in home.document["walls"]:
            assert all(0.8 <= d["width"] <= 1.0 for d in wall["doors"])
        pieces |= {o["name"].rstrip(" 0123456789") for o in home.document["obstacles"]}
        places.append(len(home.places))
    assert set(rooms) == {2, 3, 4}
    assert set(places) == {2, 3, 4}
    assert pieces == {c[0] for c in CATALOGUE}


def test_furniture_heights_decide_what_can_be_overflown() -> None:
    tall, low, seats = 0, 0, 0
    for seed in range(40):
        home = generate_home(np.random.default_rng(seed))
        ceiling = home.room_map.size_m[2]
        for o in home.document["obstacles"]:
            kind = o["name"].rstrip(" 0123456789")
            if kind in ("shelf", "wardrobe"):
                assert ceiling - o["height"] < 2 * 0.35  # no room above for the drone's clearance twice
                tall += 1
            if kind in ("coffee table", "desk"):
                assert o["height"] <= 0.8 and not o.get("no_overfly")
                low += 1
            if kind in ("sofa", "armchair", "bed", "dining table"):
                assert o["no_overfly"] is True
                seats += 1
    assert tall and low and seats


def test_the_fault_mix_and_people_follow_the_documented_distribution() -> None:
    missions = [draw_mission(mission_seed(5, i)) for i in range(100)]
    kinds = [m.fault_kind for m in missions]
    assert set(kinds) <= set(FAULT_MIX)
    assert kinds.count("none") / len(kinds) == pytest.approx(FAULT_MIX["none"], abs=0.15)
    assert len(set(kinds)) >= 5
    people = [m for m in missions if m.person is not None]
    assert 0.1 <= len(people) / len(missions) <= 0.4
    for m in people:
        world = m.world_yaml()
        assert world is not None and "kind: person" in world
        # the walk stays inside the place's room
        cell = next(c for c in m.home.cells
                    if c.x0_m <= m.home.room_map.places[m.place][0] <= c.x1_m
                    and c.y0_m <= m.home.room_map.places[m.place][1] <= c.y1_m)
        for x, y in (m.person.a_xy_m, m.person.b_xy_m):
            assert cell.x0_m < x < cell.x1_m and cell.y0_m < y < cell.y1_m
