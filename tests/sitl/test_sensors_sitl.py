"""Sensors and actors over real UDP with pymavlink: OBSTACLE_DISTANCE fields with a known obstacle in
front, the sensor faults on the wire, and a person walking into a hovering vehicle.

Instances 90..92 (API 14630..14632, GCS 14640..14642): no other suite uses 80..82 or 100..102.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.helpers.mavclient import UdpClient

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
NAN = math.nan
LOITER = 50593792
WALL = "obstacles:\n  - {shape: box, center: [4.0, 2.0], size: [0.4, 2.0], height: 1.5}\n"


def world(tmp_path: Path, text: str) -> str:
    path = tmp_path / "world.yaml"
    path.write_text(text)
    return str(path)


def collect_until(c: UdpClient, kind: str, done: Callable[[Any], bool], timeout_s: float) -> list[Any]:
    """Every ``kind`` received until one satisfies ``done`` (included); fails after ``timeout_s``."""
    out = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = c.conn.recv_match(type=[kind, "STATUSTEXT"], blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "STATUSTEXT":
            c.seen.append(m)
            continue
        out.append(m)
        if done(m):
            return out
    raise AssertionError(f"timed out after {timeout_s} s collecting {kind}")


def test_obstacle_distance_sees_a_box_ahead(sitl: Callable[..., Any], tmp_path: Path) -> None:
    # the vehicle rests at the dock (2, 2) facing east; the box's west face is at x = 3.8: 1.8 m ahead
    h = sitl(90, "--speedup", "2", "--world", world(tmp_path, WALL), "--sensor-dropout", "0", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        m = c.wait("OBSTACLE_DISTANCE", timeout_s=20)
        assert (m.get_srcSystem(), m.get_srcComponent()) == (h.system_id, 158)  # the vehicle's system (N+1)
        assert len(m.distances) == 72 and m.frame == 12  # MAV_FRAME_BODY_FRD
        assert m.increment_f == pytest.approx(87.0 / 72.0) and m.angle_offset == pytest.approx(-43.5)
        assert (m.min_distance, m.max_distance) == (20, 800)
        for i in range(72):
            a = math.radians(-43.5 + i * 87.0 / 72.0)
            lateral = 1.8 * math.tan(a)
            if abs(lateral) < 0.95:  # on the box's face
                assert m.distances[i] == pytest.approx(180.0 / math.cos(a), abs=10), i
            elif abs(lateral) > 1.05:  # past its edges: the walls (x = 10, y = 0) lie farther
                assert m.distances[i] > 250, i
        d = c.wait("DISTANCE_SENSOR", timeout_s=10)
        assert (d.get_srcComponent(), d.orientation, d.min_distance, d.max_distance) == (158, 25, 10, 800)
    finally:
        c.close()


def test_sensor_faults_show_on_the_wire(sitl: Callable[..., Any], tmp_path: Path) -> None:
    h = sitl(91, "--speedup", "2", "--world", world(tmp_path, WALL), "--sensor-dropout", "0", "--rangefinder",
             "none", "--fault", "sensor:silent@4+2", "--fault", "sensor:frozen@8+2",
             "--fault", "sensor:noisy,0.5@12+2", map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        msgs = collect_until(c, "OBSTACLE_DISTANCE", lambda m: m.time_usec > 14_500_000, 60)
        captured = [m.time_usec * 1e-6 for m in msgs]
        # silent: nothing captured in [4, 6); on both sides the 15 Hz stream
        assert not [t for t in captured if 4.0 <= t < 6.0]
        assert len([t for t in captured if 2.5 <= t < 4.0]) >= 18
        # frozen: from 8 to 10 s the stream goes on, repeating the scan captured just before 8 s
        assert not [t for t in captured if 8.0 <= t < 10.0]
        last_before = max(m.time_usec for m in msgs if m.time_usec < 8_000_000)
        stale = [m for m in msgs if m.time_usec == last_before]
        assert len(stale) >= 25  # one scan, sent about 30 times at 15 Hz
        assert len({tuple(m.distances) for m in stale}) == 1
        # noisy: the bins on the box face (1.8 m) spread by about 0.5 m, against 0.02 m outside the fault
        face = [i for i in range(72) if abs(1.8 * math.tan(math.radians(-43.5 + i * 87 / 72))) < 0.9]

        def spread(lo: float, hi: float) -> float:
            rows = [m for m in msgs if lo <= m.time_usec * 1e-6 < hi]
            errors = [m.distances[i] - 180.0 / math.cos(math.radians(-43.5 + i * 87 / 72))
                      for m in rows for i in face]
            return math.sqrt(sum(e * e for e in errors) / len(errors))

        assert spread(12.0, 14.0) > 30.0 and spread(10.5, 12.0) < 5.0
        texts = c.texts()
        assert "fault: sensor silent at t=4s for 2s" in texts and "fault: sensor noisy 0.5 m at t=12s for 2s" in texts
    finally:
        c.close()


def test_a_person_walking_into_a_hovering_vehicle_is_a_collision(sitl: Callable[..., Any], tmp_path: Path) -> None:
    person = ("actors:\n  - {kind: person, radius: 0.25, height: 1.7, path: [[6.0, 2.0], [1.0, 2.0]], "
              "speed_m_s: 1.0, start_s: 14}\n")
    h = sitl(92, "--speedup", "3", "--world", world(tmp_path, person), map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        c.wait("HEARTBEAT", lambda m: m.autopilot == 12, 20, "PX4 heartbeat")
        c.wait("SYS_STATUS", lambda m: m.onboard_control_sensors_health & 0x10000000, 30, "armable")
        assert c.command(400, 1) == 0
        assert c.command(22, 0, 0, 0, NAN, NAN, NAN, 1.0) == 0
        c.wait("HEARTBEAT", lambda m: m.custom_mode == LOITER and m.base_mode & 128, 30, "hovering in LOITER")
        hover = c.wait("LOCAL_POSITION_NED", lambda m: m.z < -0.9)
        assert not [t for t in c.texts() if t.startswith("collision")]
        text = c.wait("STATUSTEXT", lambda m: m.text.startswith("collision person"), 30, "collision person")
        assert text.text.startswith("collision person actors[0] at ") and text.severity == 4
        assert not text.text.endswith("(disarmed)")
        assert math.hypot(hover.x - 2.0, hover.y - 2.0) < 0.3
    finally:
        c.close()


def test_a_person_walking_into_the_parked_disarmed_vehicle_is_reported_as_such(sitl: Callable[..., Any],
                                                                                tmp_path: Path) -> None:
    person = ("actors:\n  - {kind: person, radius: 0.25, height: 1.7, path: [[6.0, 2.0], [1.0, 2.0]], "
              "speed_m_s: 1.0, start_s: 2}\n")
    h = sitl(93, "--speedup", "3", "--world", world(tmp_path, person), map_path=ROOM)
    c = UdpClient(h.api_port)
    try:
        c.wait("HEARTBEAT", lambda m: m.autopilot == 12 and not m.base_mode & 128, 20, "PX4 heartbeat, disarmed")
        text = c.wait("STATUSTEXT", lambda m: m.text.startswith("collision person"), 30, "collision person")
        assert text.text.startswith("collision person actors[0] at ") and text.text.endswith(" m/s (disarmed)")
    finally:
        c.close()
