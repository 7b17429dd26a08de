"""Sensing end-to-end: the real companion flies against sitl_sim with a world the map does not show.

Each test reads as a checklist. Ground truth (where the SITL had each person) comes from the SITL's own
world model at the simulated time of every watcher sample (tests/companion/sensing_e2e.py).
"""

from __future__ import annotations

import pytest

from tests.companion.sensing_e2e import (
    APARTMENT,
    PERSON_CLEARANCE_M,
    SENSING,
    VEHICLE_CLEARANCE_M,
    WORLDS,
    actions,
    approach,
    collisions,
    world,
)

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(300)]


@pytest.mark.parametrize("dialect", ["px4", "ardupilot"])
def test_person_crossing_the_path_is_avoided_and_the_mission_completes(flight_factory, dialect):  # type: ignore[no-untyped-def]
    path = WORLDS / "apartment-crossing-fast.yaml"
    f = flight_factory(APARTMENT, "--world", str(path), "--sensor", "lidar360", "--dialect", dialect,
                       config=SENSING).start_sitl()
    rc = f.fly("bedside", "--dialect", dialect, timeout_s=240)
    assert rc == 0, f.output()
    assert f.summary()["result"] == "completed"
    assert collisions(f) == []
    a = approach(f, world(path, f))
    assert a.samples > 100
    assert a.min_surface_m >= VEHICLE_CLEARANCE_M, a
    assert a.min_surface_toward_m >= VEHICLE_CLEARANCE_M + PERSON_CLEARANCE_M, a
    seen = set(actions(f))
    assert seen & {"slow", "hold", "retreat"}, seen  # the person was in the way at least once
