"""A replan start that the estimate's drift put inside an obstacle's buffer (companion.planning.escape_start)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.config import PlannerSettings
from companion.planning import ESCAPE_MARGIN_M, PlanningError, escape_start, plan_leg
from mission.roommap import parse_map
from mission.safety import NORMAL

# a 0.8 m box (as in the apartment) in a 6 x 4 x 2.5 m room; NORMAL keeps 0.35 m (0.25 radius + 0.10 buffer)
ROOM = parse_map({"room": {"size": [6.0, 4.0, 2.5]}, "obstacles": [
    {"shape": "box", "center": [3.0, 2.0], "size": [0.8, 0.8], "height": 1.2}]})


def margin(p: tuple) -> float:
    return float(ROOM.clearance_margin(np.asarray([p]), NORMAL)[0])


def test_a_free_start_is_kept() -> None:
    assert escape_start(ROOM, (1.0, 1.0, 1.0), NORMAL) == (1.0, 1.0, 1.0)


def test_the_planner_refuses_a_start_in_the_buffer_and_accepts_the_escaped_one() -> None:
    # 0.19 m from the box's west face: 0.16 m inside the buffer, as in the aborted PX4 flight
    start = (2.41, 2.0, 1.0)
    assert margin(start) == pytest.approx(-0.16)
    settings = PlannerSettings(iterations=30, hs_iterations=5)
    with pytest.raises(PlanningError, match="inside obstacles"):
        plan_leg(ROOM, start, (0.8, 0.8, 1.0), settings, NORMAL)
    free = escape_start(ROOM, start, NORMAL)
    assert margin(free) >= ESCAPE_MARGIN_M - 1e-9
    # the nearest way out is straight back west, about the depth it was in
    assert np.linalg.norm(np.subtract(free, start)) == pytest.approx(0.16 + ESCAPE_MARGIN_M, abs=0.02)
    assert free[0] < start[0] and abs(free[1] - 2.0) < 0.05
    assert plan_leg(ROOM, free, (0.8, 0.8, 1.0), settings, NORMAL).feasible


def test_the_escape_never_comes_closer_to_the_surface() -> None:
    # within the vehicle's radius of the box's north face (0.15 m): out to the north, not along the face
    start = (3.0, 2.55, 1.0)
    free = escape_start(ROOM, start, NORMAL)
    assert margin(free) >= ESCAPE_MARGIN_M - 1e-9
    seg = np.linspace(start, free, 50)
    assert np.all(np.diff(ROOM.obstacle_distance(seg)) >= -1e-9)


def test_inside_the_obstacle_is_refused() -> None:
    with pytest.raises(PlanningError, match="inside an obstacle"):
        escape_start(ROOM, (3.0, 2.0, 1.0), NORMAL)


def test_too_deep_for_the_escape_limit_is_refused() -> None:
    with pytest.raises(PlanningError, match="no free point within 0.10 m"):
        escape_start(ROOM, (2.41, 2.0, 1.0), NORMAL, max_escape_m=0.10)


def test_a_wall_counts_like_an_obstacle() -> None:
    start = (0.2, 2.0, 1.0)  # 0.2 m from the west wall
    free = escape_start(ROOM, start, NORMAL)
    assert free[0] == pytest.approx(0.35 + ESCAPE_MARGIN_M, abs=0.02)


def test_a_start_in_a_no_overfly_column_escapes_out_of_it():
    """Backed away from a person to 1.25 m over the edge of the dining table (0.75 m high, no-overfly): the
    replan starts at the nearest point out of its inflated column, not over the table."""
    from mission.roommap import load_map
    from tests.helpers.sitl import REPO_ROOT

    apartment = load_map(REPO_ROOT / "config" / "rooms" / "apartment.yaml")
    start = (2.137, 4.547, 1.248)  # measured: where the crossing scenario's retreat ended
    assert apartment.clearance_margin(np.array([start]), NORMAL)[0] >= 0.0  # nothing to touch there
    assert apartment.planning_margin(np.array([start]), NORMAL)[0] < 0.0  # but no plan may start there
    q = escape_start(apartment, start, NORMAL)
    assert apartment.planning_margin(np.array([q]), NORMAL)[0] >= ESCAPE_MARGIN_M - 1e-9
    assert np.linalg.norm(np.subtract(q, start)) < 0.3
