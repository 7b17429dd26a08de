"""Sensed obstacles added to the map the mission flies in: one by a wall, inflated by the person clearance,
reaches through the wall; it must still make a valid map that keeps the vehicle away from it."""

from __future__ import annotations

import numpy as np
import pytest

from companion.map_updates import MapHolder, fitted_in_room
from mission.roommap import load_map
from mission.safety import LOW_LIGHT
from tests.helpers.sitl import REPO_ROOT

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
SIZE = (12.0, 8.0, 2.6)


def cylinder(x, y, r, height=1.8):
    return {"shape": "cylinder", "center": [x, y], "radius": r, "height": height, "base": 0.0}


def test_a_cylinder_inside_the_room_is_kept_as_it_is():
    c = cylinder(4.0, 3.0, 0.6)
    assert fitted_in_room([c], SIZE) == [c]


def test_one_through_the_west_wall_becomes_its_bounding_box_cut_at_the_wall():
    (box,) = fitted_in_room([cylinder(0.3, 5.0, 0.8)], SIZE)
    assert box["shape"] == "box"
    assert box["center"] == pytest.approx([0.55, 5.0]) and box["size"] == pytest.approx([1.1, 1.6])


def test_one_through_the_ceiling_is_cut_at_the_ceiling():
    (box,) = fitted_in_room([cylinder(4.0, 3.0, 0.5, height=3.0)], SIZE)
    assert box["height"] == pytest.approx(2.6)


def test_one_wholly_outside_is_left_out():
    assert fitted_in_room([cylinder(-1.0, 3.0, 0.5)], SIZE) == []


def test_the_sensed_map_is_valid_and_the_space_by_the_wall_is_kept_out():
    holder = MapHolder(load_map(APARTMENT, LOW_LIGHT), str(APARTMENT), LOW_LIGHT)
    person = cylinder(0.35, 5.0, 0.25 + 0.1 + 0.5)  # by the west wall, radius + inflation + person clearance
    new_map = holder.apply_sensed([person])
    assert holder.version == 1
    assert len(new_map.obstacles) == len(load_map(APARTMENT, LOW_LIGHT).obstacles) + 1
    # inside the cylinder is inside the obstacle; so is the space between it and the wall
    for point in ([0.35, 5.0, 1.0], [0.05, 5.0, 1.0], [1.0, 5.0, 1.0]):
        assert new_map.obstacle_distance(np.array([point]))[0] <= 0.0, point
