"""End-to-end: `companion fly` against sitl_sim (PX4 dialect) on every shipped map.

Checked by the independent ground-station watcher, not by the companion's own account: clearance of
everything flown against the map, arrival within 0.3 m of the place, landing at the dock, disarmed.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.companion.e2e import assert_logs_intact, wait_until
from tests.helpers.sitl import REPO_ROOT

ROOMS = REPO_ROOT / "config" / "rooms"

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]


def check_mission(flight, place_point, dock):  # type: ignore[no-untyped-def]
    w = flight.watcher
    wait_until(lambda: not w.armed and w.ever_armed, 10, "the watcher to see the disarm")
    assert w.ever_armed
    assert w.min_margin_m(flight.room_map) >= -0.05, "flew into the clearance margin"
    assert w.closest_approach_m(place_point) <= 0.3, "never within 0.3 m of the place"
    end = np.asarray(w.final().position_m)
    assert np.linalg.norm(end[:2] - np.asarray(dock[:2])) <= 0.3, f"landed at {end}, not at the dock {dock}"
    assert end[2] < 0.1
    assert not any("collision" in t.lower() for t in w.texts), w.texts
    s = flight.summary()
    assert s["result"] == "completed" and s["arrived"] is True
    assert s["dialect"] in ("px4", "ardupilot")
    assert s["planned_length_m"] > 0 and s["flown_length_m"] > 0.8 * s["planned_length_m"]
    # one vehicle model: its energy of the whole flight agrees with what the SITL's pack counted
    assert s["energy_source"] == "model" and s["battery_energy_used_j"] is not None, s
    assert s["energy_j"] == pytest.approx(s["battery_energy_used_j"], rel=0.15), s
    assert s["energy_j"] > s["planned_energy_j"] > 0  # takeoff, hover, landing and the ground are in it too
    assert_logs_intact(flight)
    for name in ("plan-outbound.json", "plan-return.json"):
        assert (flight.log_dir() / name).exists()


def test_apartment_dock_armchair_dock(flight_factory):  # type: ignore[no-untyped-def]
    f = flight_factory(ROOMS / "apartment.yaml").start_sitl()
    rc = f.fly("armchair")
    assert rc == 0, f.output()
    check_mission(f, f.room_map.places["armchair"], f.room_map.dock)
    # plain `companion fly` ends with the summary table, the rows of summary.json
    out, s = f.output(), f.summary()
    assert f"flight {f.log_dir().name}" in out
    for label, value in (("planned length", f"{s['planned_length_m']:.2f} m"),
                         ("flown length", f"{s['flown_length_m']:.2f} m"), ("result", "completed")):
        assert any(label in line and value in line for line in out.splitlines()), (label, value, out)


@pytest.mark.slow
@pytest.mark.parametrize("room", ["paper-35", "paper-50"])
def test_paper_start_goal_start(flight_factory, room):  # type: ignore[no-untyped-def]
    f = flight_factory(ROOMS / f"{room}.yaml", config={"mission": {"hover_s": 1.0}}).start_sitl()
    rc = f.fly("goal", timeout_s=200)
    assert rc == 0, f.output()
    check_mission(f, f.room_map.goal, f.room_map.dock)
