"""Real homes end to end: from the dock to every place and back (sitl_sim PX4 at 10x, `companion fly`).

Two homes: the shipped apartment (walls with doors, no-overfly sofa, dining table and bed, slow zones by the
sofa and the bed) and a 20 x 15 m flat imported from a generated nav2 occupancy grid (``mission map import
nav2``), whose places are added as a household would teach them. In the imported flat the SITL flies the
ground truth the grid was drawn from, so a prism the import got wrong would be hit. Each mission is checked
from the independent watcher's track, not from the plan:

- the mission completed, came within 0.3 m of the place and landed at the dock;
- the flown track never entered the clearance buffer of what is really there by more than 0.10 m (the
  clearance-breach rule of the safety campaign), nor a no-overfly piece's column (nobody seated or lying is
  flown over);
- inside every slow zone the flown speed (central differences over +-0.25 s of the SITL's own time) stayed
  under the zone's limit plus the controller's tolerance.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.cli import main as mission_main
from mission.roommap import RoomMap, load_map
from mission.safety import NORMAL
from tests.companion.e2e import Flight, flown_speed, wait_until
from tests.helpers.scenes import TrueBox, apartment_truth, rasterise, write_grid
from tests.helpers.sitl import REPO_ROOT

pytestmark = [pytest.mark.sitl, pytest.mark.slow, pytest.mark.timeout(600)]

APARTMENT = REPO_ROOT / "config" / "rooms" / "apartment.yaml"
BUFFER_M = 0.10  # a breach of the clearance by more than this is a failure (docs/campaign.md)
SPEED_TOLERANCE_M_S = 0.1  # tracking and estimate noise of the SITL's position controller
FAST = {"mission": {"hover_s": 1.0}, "planner": {"iterations": 300}}
# Places in the imported flat, where a household would teach them: through the door in the wall at x = 8 m,
# through the north wall's door at x = 4.0 .. 4.9 m, and through the door at y = 5 .. 6 m in the wall at x = 14 m
FLAT_PLACES = {"study": [11.0, 4.0, 1.2], "bedroom": [4.5, 12.0, 1.0], "kitchen": [17.0, 4.0, 1.0]}


def check_mission(flight: Flight, first_sample: int, place: str, truth: RoomMap) -> int:
    """The checks of the module docstring on the watcher's samples from ``first_sample`` on; returns how many
    samples were inside a slow zone."""
    w = flight.watcher
    assert w is not None
    wait_until(lambda: not w.armed, 15, "the watcher to see the disarm")
    samples = [s for s in w.samples[first_sample:] if s.armed and s.position_m[2] > 0.05]
    assert len(samples) > 100, f"{place}: only {len(samples)} airborne samples"
    points = np.array([s.position_m for s in samples])
    times = np.array([s.boot_s for s in samples])  # the SITL's own (simulated) time
    goal = np.asarray(flight.room_map.places[place])
    assert float(np.min(np.linalg.norm(points - goal, axis=1))) <= 0.3, f"never within 0.3 m of {place}"
    end = np.asarray(w.final().position_m)
    dock = np.asarray(flight.room_map.dock)
    assert np.linalg.norm(end[:2] - dock[:2]) <= 0.3 and end[2] < 0.1, f"{place}: landed at {end}, not at the dock"
    no_floor = replace(NORMAL, floor_m=-1.0)  # takeoff and landing touch the floor
    clearance = float(np.min(truth.clearance_margin(points, no_floor)))
    assert clearance >= -BUFFER_M, f"{place}: into the clearance by {-clearance:.3f} m"
    columns = float(np.min(truth.planning_margin(points, no_floor)))  # the no-overfly columns as well
    assert columns >= -BUFFER_M, f"{place}: into a no-overfly column's clearance by {-columns:.3f} m"
    speed, lo, hi = flown_speed(times, points)
    limit = truth.speed_limit_m_s(points)
    # a window that reaches out of a zone is held to the loosest limit it touches
    allowed = np.array([limit[a:b + 1].max() for a, b in zip(lo, hi, strict=True)])
    zoned = np.isfinite(allowed) & np.isfinite(speed)
    print(f"{place}: least clearance margin {clearance:.3f} m, {columns:.3f} m with the no-overfly columns; "
          f"{int(zoned.sum())} samples in slow zones")
    if zoned.any():
        worst = int(np.argmax(speed[zoned] - allowed[zoned]))
        over = float(speed[zoned][worst] - allowed[zoned][worst])
        print(f"{place}: {speed[zoned][worst]:.3f} m/s where the limit is {allowed[zoned][worst]:.2f} m/s")
        assert over <= SPEED_TOLERANCE_M_S, (
            f"{place}: flew {speed[zoned][worst]:.2f} m/s where the limit is {allowed[zoned][worst]:.2f} m/s")
    assert flight.summary()["result"] == "completed", flight.output()
    return int(zoned.sum())


def fly_to_every_place(flight: Flight, places: list[str], truth: RoomMap) -> dict[str, int]:
    """One `companion fly` per place on the same SITL (the vehicle lands back on the dock each time); the
    samples flown inside slow zones, per place."""
    zoned = {}
    for place in places:
        assert flight.watcher is not None
        first = len(flight.watcher.samples)
        rc = flight.fly(place, timeout_s=240)
        assert rc == 0, f"{place}: exit {rc}\n{flight.output()}"
        zoned[place] = check_mission(flight, first, place, truth)
    return zoned


def test_the_apartment_from_the_dock_to_every_place_and_back(flight_factory) -> None:  # type: ignore[no-untyped-def]
    f = flight_factory(APARTMENT, config=FAST).start_sitl()
    room = load_map(APARTMENT)
    places = [p for p in room.places if p != "dock"]
    assert len(places) >= 4 and room.no_overfly and room.slow_zones  # the home this test is about
    zoned = fly_to_every_place(f, places, room)
    assert list(zoned) == places
    assert zoned["armchair"] >= 20 and zoned["bedside"] >= 20  # the sofa's and the bed's zones were flown


def _truth_map(truth: list[TrueBox], path: Path) -> Path:
    """The flat the grid was drawn from, as a map for the SITL's world (its collisions are the truth)."""
    doc = {"name": "flat-truth", "room": {"size": [20.0, 15.0, 2.5]}, "places": {"dock": [2.0, 5.0, 1.0]},
           "obstacles": [{"shape": "box", "name": f"true-{i}", "center": [(b.x0 + b.x1) / 2, (b.y0 + b.y1) / 2],
                          "size": [b.x1 - b.x0, b.y1 - b.y0], "height": b.top - b.base, "base": b.base}
                         for i, b in enumerate(truth)]}
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_a_flat_imported_from_a_nav2_grid_from_the_dock_to_every_place_and_back(tmp_path: Path,
                                                                               sitl_instance: int) -> None:
    truth = apartment_truth()
    res = 0.05
    grid = write_grid(tmp_path / "grid", rasterise(truth, 20.0, 15.0, res), res, (0.0, 0.0, 0.0))
    imported = tmp_path / "flat.yaml"
    assert mission_main(["map", "import", "nav2", str(grid), "--out", str(imported), "--dock", "2,5,1"]) == 0
    data = yaml.safe_load(imported.read_text())
    data["places"].update(FLAT_PLACES)  # what `companion teach` would add, one place at a time
    imported.write_text(yaml.safe_dump(data, sort_keys=False))
    world = _truth_map(truth, tmp_path / "flat-truth.yaml")
    assert mission_main(["map", "check", str(imported)]) == 0
    f = Flight(tmp_path, sitl_instance, imported, config=FAST, sitl_map=world)
    try:
        f.start_sitl()
        assert list(fly_to_every_place(f, list(FLAT_PLACES), load_map(world))) == list(FLAT_PLACES)
    finally:
        f.close()
