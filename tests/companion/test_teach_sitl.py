"""`companion teach` and `companion frame check` against the real daemon (`companion run`) and the SITL.

SITL instances 101..105 (the port table in tests/helpers/sitl.py: their mirrors 61..65 and 141..145 are
unused). The SITL starts under the dock of ITS map; a
companion map whose dock lies elsewhere is how a deliberate frame offset is made.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from companion.control import request
from mission.roommap import load_map
from tests.companion.conftest import SMALL_ROOM
from tests.companion.e2e import Watcher, wait_until
from tests.helpers.sitl import REPO_ROOT, held_instance, private_gcs_port, start_sitl

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(300)]

INSTANCES = (101, 102, 103, 104, 105)
# The SITL 4x faster than real time, the daemon on its clock (--clock autopilot): teaching and the frame
# check read positions, not the wall clock; the 40 s hover (simulated) leaves 10 s of wall time to teach.
SPEEDUP = "4"

# the SITL starts at (1.0, 2.0) (SMALL_ROOM's dock); this map says the dock is 0.6 m further east, has a
# sofa where the drone really stands and a landmark "here" above it
OFFSET_ROOM = textwrap.dedent("""\
    # a hand-made map whose dock is 0.6 m off
    name: offset
    room: {size: [6.0, 4.0, 2.5]}
    places: {dock: [1.6, 2.0, 1.0], here: [1.0, 2.0, 1.4]}  # here: above the sofa
    obstacles:
      - {shape: box, name: sofa, center: [1.0, 2.0], size: [0.4, 0.4], height: 0.9}
""")


@pytest.fixture
def instance() -> Iterator[int]:
    with held_instance(INSTANCES) as n:
        yield n


@contextlib.contextmanager
def daemon(tmp: Path, n: int, companion_map: Path, sitl_map: Path, frame: dict[str, Any] | None) -> Iterator[str]:
    """SITL on ``sitl_map`` + ``companion run`` on ``companion_map``; yields the control socket once the daemon
    reports a position. Both are stopped on the way out (the daemon must exit 0)."""
    cfg: dict[str, Any] = {"link": {"connect": f"udpin:127.0.0.1:{14540 + n}", "connect_timeout_s": 20},
                           "control": {"socket": str(tmp / "control.sock")}, "logs": {"dir": str(tmp / "logs")},
                           "mission": {"hover_s": 40.0}, "planner": {"iterations": 300}}
    if frame is not None:
        cfg["frame"] = frame
    (tmp / "companion.yaml").write_text(yaml.safe_dump(cfg))
    sitl = start_sitl(tmp, n, "--speedup", SPEEDUP, map_path=sitl_map)
    out = open(tmp / "daemon.out", "wb")  # noqa: SIM115 - the child keeps its own descriptor
    proc = subprocess.Popen([sys.executable, "-m", "companion", "run", "--config", str(tmp / "companion.yaml"),
                             "--map", str(companion_map), "--clock", "autopilot"], cwd=REPO_ROOT,
                            env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)
    out.close()
    sock = str(tmp / "control.sock")
    try:
        wait_until(lambda: os.path.exists(sock) or proc.poll() is not None, 40, "the control socket")
        assert proc.poll() is None, (tmp / "daemon.out").read_text()
        wait_until(lambda: status(sock)["vehicle"]["position_m"] is not None, 30, "a position estimate")
        wait_until(lambda: (status(sock)["vehicle"]["telemetry_age_s"] or 9) < 0.5, 30, "fresh telemetry")
        yield sock
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            rc = proc.wait(20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            rc = proc.wait(5)
        sitl.stop()
    assert rc == 0, (tmp / "daemon.out").read_text()


def status(sock: str) -> dict[str, Any]:
    return request(sock, {"cmd": "status"})["status"]  # type: ignore[no-any-return]


def cli(sock: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion", *args, "--socket", sock], cwd=REPO_ROOT,
                          env=dict(os.environ, PYTHONPATH=str(REPO_ROOT)), capture_output=True, text=True, timeout=60)


def test_a_map_off_by_0_6_m_is_reported_and_teaching_is_checked(tmp_path: Path, instance: int) -> None:
    sitl_map, room = tmp_path / "small.yaml", tmp_path / "offset.yaml"
    sitl_map.write_text(SMALL_ROOM)
    room.write_text(OFFSET_ROOM)
    with daemon(tmp_path, instance, room, sitl_map, {"origin": [0.0, 0.0, 0.0]}) as sock:  # sitl_sim's origin
        dock = cli(sock, "frame", "check")
        assert dock.returncode == 1, dock.stdout + dock.stderr
        line = dock.stdout.strip()
        assert "dock (pinned)" in line and "OFF (horizontal" in line, line
        dx = float(line.split("off by x ")[1].split(",")[0])
        assert dx == pytest.approx(-0.6, abs=0.05)  # the drone is at 1.0, the map says 1.6
        here = cli(sock, "frame", "check", "--landmark", "here")
        assert here.returncode == 0 and here.stdout.strip().endswith(": ok"), here.stdout + here.stderr
        # teaching: refusals first, then a place that is valid
        inside = cli(sock, "teach", "cushion", "--z-m", "0.6")
        assert inside.returncode == 2 and "inside sofa" in inside.stderr, inside.stderr
        floor = cli(sock, "teach", "floor")
        assert floor.returncode == 2 and "lower than 0.20 m" in floor.stderr, floor.stderr
        bad = cli(sock, "teach", "Bad Name")
        assert bad.returncode == 2 and "not a place name" in bad.stderr and bad.stderr.count("\n") == 1
        assert room.read_text() == OFFSET_ROOM and not (tmp_path / "offset.yaml.bak").exists()
        ok = cli(sock, "teach", "above-sofa", "--z-m", "1.4")
        assert ok.returncode == 0, ok.stdout + ok.stderr
        taught = load_map(room).places["above-sofa"]
        assert np.allclose(taught, (1.0, 2.0, 1.4), atol=0.05) and taught[2] == 1.4
        assert (tmp_path / "offset.yaml.bak").read_text() == OFFSET_ROOM
        assert "# a hand-made map whose dock is 0.6 m off" in room.read_text()
        assert "# here: above the sofa" in room.read_text()
        again = cli(sock, "teach", "above-sofa", "--z-m", "1.5")  # the daemon has the new place already
        assert again.returncode == 2 and "exists" in again.stderr and "--replace" in again.stderr
        assert cli(sock, "teach", "above-sofa", "--z-m", "1.5", "--replace").returncode == 0
        assert load_map(room).places["above-sofa"][2] == 1.5


def test_teach_while_hovering_then_fly_to_the_taught_place(tmp_path: Path, instance: int) -> None:
    room = tmp_path / "small.yaml"
    room.write_text(SMALL_ROOM)
    watcher = Watcher(private_gcs_port(instance)).start()
    try:
        with daemon(tmp_path, instance, room, room, None) as sock:  # no pinned origin: aligned at the dock
            early = cli(sock, "teach", "spot")
            assert early.returncode == 2 and "not aligned yet" in early.stderr, early.stderr
            dock = cli(sock, "frame", "check")
            assert dock.returncode == 0 and "the dock now defines the frame" in dock.stdout, dock.stdout + dock.stderr
            away = cli(sock, "frame", "check", "--landmark", "near")  # still on the dock, 'near' is 1.5 m east
            assert away.returncode == 1 and "OFF (horizontal 1.5" in away.stdout, away.stdout
            assert request(sock, {"cmd": "goto", "place": "shelf"}) == {"ok": True}
            wait_until(lambda: status(sock)["state"] == "hover", 120, "hovering at the shelf")
            taught = cli(sock, "teach", "reading-spot")
            assert taught.returncode == 0, taught.stdout + taught.stderr
            spot = load_map(room).places["reading-spot"]
            assert np.linalg.norm(np.subtract(spot, (4.5, 2.0, 1.0))) < 0.3  # where it hovered
            wait_until(lambda: status(sock)["state"] == "idle", 120, "back on the dock")
            first_flight = len(watcher.samples)
            assert request(sock, {"cmd": "goto", "place": "reading-spot"}) == {"ok": True}
            wait_until(lambda: status(sock)["state"] == "hover", 120, "hovering at the taught place")
            wait_until(lambda: status(sock)["state"] == "idle", 120, "back on the dock again")
            flown_after = np.asarray([s.position_m for s in watcher.samples[first_flight:] if s.armed])
            closest = float(np.min(np.linalg.norm(flown_after - np.asarray(spot), axis=1)))
            assert closest < 0.25, closest
    finally:
        watcher.close()
