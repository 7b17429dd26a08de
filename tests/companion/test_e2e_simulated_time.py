"""The companion on the autopilot's clock (``--clock autopilot``) against a SITL ten times faster than real time.

Checked in the autopilot's own time (``time_boot_ms`` of the LOCAL_POSITION_NED messages in the flight's
tlog, interpolated at the wall times the companion logged its events): the 4 s hover lasts 4 s of simulated
time, and the setpoint stream runs at 20 Hz of simulated time. Both would be off by the SITL's speed-up if
the companion timed them on the wall clock.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

from tests.companion.e2e import REPO_ROOT, Flight

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
INSTANCE = 30  # tests/helpers/sitl.py: 70 is unused, so nothing 40 apart runs at once
HOVER_S = 4.0


def _event_wall_s(flight: Flight, message: str) -> float:
    event = next(e for e in flight.events() if e["message"].startswith(message))
    return datetime.fromisoformat(event["wall_time"]).timestamp()


def _tlog(flight: Flight) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(wall, autopilot seconds) of the FC's LOCAL_POSITION_NED, and the wall times of our setpoints."""
    log = mavutil.mavlink_connection(str(flight.log_dir() / "flight.tlog"))
    wall, boot, setpoints = [], [], []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() == "LOCAL_POSITION_NED":
            wall.append(msg._timestamp)
            boot.append(msg.time_boot_ms / 1000.0)
        elif msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            setpoints.append(msg._timestamp)
    return np.array(wall), np.array(boot), np.array(setpoints)


def test_hover_and_setpoint_rate_run_in_the_autopilots_time(tmp_path: Path) -> None:
    flight = Flight(tmp_path, INSTANCE, REPO_ROOT / "config" / "rooms" / "apartment.yaml", "--speedup", "10",
                    config={"mission": {"hover_s": HOVER_S}})
    try:
        flight.start_sitl()
        rc = flight.fly("armchair", "--clock", "autopilot", timeout_s=240)
        assert rc == 0, flight.output()
        assert flight.summary()["result"] == "completed"
        hover_from, hover_to = _event_wall_s(flight, "hovering at"), _event_wall_s(flight, "return leg:")
        wall, boot, setpoints = _tlog(flight)
    finally:
        flight.close()
    sim_from, sim_to = np.interp([hover_from, hover_to], wall, boot)
    assert sim_to - sim_from == pytest.approx(HOVER_S, abs=0.4)  # the hover, in simulated seconds
    sent = np.count_nonzero((setpoints >= hover_from) & (setpoints <= hover_to))
    assert sent / (sim_to - sim_from) == pytest.approx(20.0, rel=0.1)  # 20 Hz of simulated time
