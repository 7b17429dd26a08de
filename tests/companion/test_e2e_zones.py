"""End-to-end: a slow zone is honoured in the flown track (sitl_sim, PX4 dialect, `companion fly`).

The apartment with a 1 m wide band across the living room, x = 2 to 3 m, where the drone may fly at most
0.3 m/s; dock -> armchair -> dock crosses it twice at full height. The independent ground-station watcher's
LOCAL_POSITION_NED track gives the flown speed (central differences over +-0.25 s); inside the band (less
0.15 m at each side, so that each difference window lies in it) it must stay under 0.3 m/s plus
``TOLERANCE_M_S``, while elsewhere the same flight goes faster than 0.6 m/s.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from tests.companion.e2e import flown_speed, wait_until
from tests.helpers.sitl import REPO_ROOT

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(240)]

LIMIT_M_S = 0.3
TOLERANCE_M_S = 0.1  # tracking and estimate noise of the SITL's position controller
BAND_X_M = (2.0, 3.0)


def test_the_flown_speed_stays_under_the_slow_zone_limit(flight_factory, tmp_path):  # type: ignore[no-untyped-def]
    data = yaml.safe_load((REPO_ROOT / "config" / "rooms" / "apartment.yaml").read_text())
    x0, x1 = BAND_X_M
    data["zones"].append({"name": "play corner", "kind": "slow", "speed_m_s": LIMIT_M_S,
                          "polygon": [[x0, 0.2], [x1, 0.2], [x1, 7.8], [x0, 7.8]]})
    map_path = tmp_path / "apartment-slow-band.yaml"
    map_path.write_text(yaml.safe_dump(data))
    f = flight_factory(map_path, config={"mission": {"hover_s": 1.0}}).start_sitl()
    rc = f.fly("armchair")
    assert rc == 0, f.output()
    w = f.watcher
    wait_until(lambda: not w.armed and w.ever_armed, 10, "the watcher to see the disarm")
    samples = [s for s in w.samples if s.armed and s.position_m[2] > 0.5]
    times = np.array([s.boot_s for s in samples])  # the SITL's own (simulated) time
    points = np.array([s.position_m for s in samples])
    speed = flown_speed(times, points)[0]
    inside = (points[:, 0] > x0 + 0.15) & (points[:, 0] < x1 - 0.15) & np.isfinite(speed)
    outside = ((points[:, 0] < x0 - 0.5) | (points[:, 0] > x1 + 0.5)) & np.isfinite(speed)
    print(f"flown speed: at most {np.nanmax(speed[inside]):.3f} m/s in the band ({inside.sum()} samples), "
          f"{np.nanmax(speed[outside]):.3f} m/s elsewhere")
    assert inside.sum() >= 40, f"only {inside.sum()} samples in the band"  # both crossings, 25 Hz
    assert np.nanmax(speed[outside]) > 0.6
    assert np.nanmax(speed[inside]) <= LIMIT_M_S + TOLERANCE_M_S, (
        f"flew {np.nanmax(speed[inside]):.3f} m/s in the {LIMIT_M_S} m/s zone")
    assert f.summary()["result"] == "completed"


@pytest.mark.timeout(300)
def test_at_night_the_drone_goes_through_a_0_8_m_door_slowly(flight_factory, tmp_path):  # type: ignore[no-untyped-def]
    """Low-light profile, both doors 0.8 m: the full 0.50 m clearance does not fit, so the plan keeps 0.35 m
    in the door and passes it at no more than 0.3 m/s (the night rule of docs/maps.md)."""
    data = yaml.safe_load((REPO_ROOT / "config" / "rooms" / "apartment.yaml").read_text())
    for wall in data["walls"]:
        for door in wall["doors"]:
            door["width"] = 0.8
    map_path = tmp_path / "apartment-0.8.yaml"
    map_path.write_text(yaml.safe_dump(data))
    f = flight_factory(map_path, config={"mission": {"hover_s": 1.0}, "safety": {"profile": "low-light"}})
    f.start_sitl()
    rc = f.fly("bedside", timeout_s=220)
    assert rc == 0, f.output()
    w = f.watcher
    wait_until(lambda: not w.armed and w.ever_armed, 10, "the watcher to see the disarm")
    samples = [s for s in w.samples if s.armed and s.position_m[2] > 0.5]
    times = np.array([s.boot_s for s in samples])  # the SITL's own (simulated) time
    points = np.array([s.position_m for s in samples])
    speed = flown_speed(times, points, half_window_s=0.2)[0]
    in_door = (np.abs(points[:, 0] - 6.0) < 0.06) & (np.abs(points[:, 1] - 2.0) < 0.4) & np.isfinite(speed)
    print(f"night: at most {np.nanmax(speed[in_door]):.3f} m/s in the bedroom door ({in_door.sum()} samples)")
    assert in_door.sum() >= 4, "never went through the bedroom door"
    assert np.nanmax(speed[in_door]) <= 0.3 + TOLERANCE_M_S
    # and nowhere faster than the low-light profile's 0.5 m/s (speeds from the SITL's own time stamps: from
    # the watcher's arrival times, bunched on a loaded machine, this once read 0.80 m/s)
    print(f"night: at most {np.nanmax(speed):.3f} m/s anywhere")
    assert np.nanmax(speed) <= 0.5 + TOLERANCE_M_S
    assert w.min_margin_m(f.room_map) >= -0.05  # the normal 0.35 m clearance, flown
    assert f.summary()["result"] == "completed"
