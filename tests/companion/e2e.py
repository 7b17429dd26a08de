"""End-to-end harness: the SITL, the ``companion`` CLI as a subprocess, and an independent watcher.

The watcher is a plain pymavlink client on the SITL's ground-station link, on the test's own port
(``--gcs-port 24550+N``, tests/helpers/sitl.py; PX4's shared 14550 would mix test runs): it never talks to the
companion, records what the vehicle really did (LOCAL_POSITION_NED, which sitl_sim puts at the room
origin with yaw 0), and can act as the pilot's ground station (mode changes). Every process is stopped in
``close()`` (fixtures call it even when a test fails).

Clock decision: by default the companion runs on the SITL's clock (``--clock autopilot``: its rates,
deadlines and failsafe timers in simulated time) and the SITL runs ``SPEEDUP`` times faster than real time,
so a flight takes a fraction of its simulated duration. A test of a wall-clock fact (the streamer's jitter,
the watchdog) asks for ``clock="wall"``, which always runs the SITL in real time. Timeouts in this harness
are wall-clock bounds on how long a test may take, never the thing checked.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pymavlink import mavutil

from mission.roommap import RoomMap, load_map
from mission.safety import NORMAL
from tests.helpers.sitl import REPO_ROOT, SitlHandle, private_gcs_port, start_sitl

SPEEDUP = 10.0  # the SITL's --speedup under ``clock="autopilot"`` unless a test asks otherwise
# QGroundControl's PX4 mode names -> pymavlink's px4_map keys ((base_mode, main mode, sub mode) there)
PX4_MODES = {"POSCTL": "POSCTL", "AUTO.LOITER": "LOITER", "AUTO.LAND": "LAND", "OFFBOARD": "OFFBOARD"}


@dataclass
class Sample:
    t_s: float
    position_m: tuple[float, float, float]
    armed: bool
    mode: int
    boot_s: float = 0.0  # the SITL's time_boot_ms: its simulated time, the clock of the world's actors
    velocity_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class Watcher:
    """Independent ground-station listener on the SITL's --gcs-port; commands go to the system id of the
    vehicle's HEARTBEAT (N+1 for instance N)."""

    port: int
    conn: Any = None
    samples: list[Sample] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    armed: bool = False
    custom_mode: int = 0
    ever_armed: bool = False
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self) -> Watcher:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=254,
                                               source_component=190)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        last_hb = 0.0
        asked = False
        while not self._stop.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.2)
            now = time.monotonic()
            if now - last_hb > 1.0 and self.conn.target_system:
                self.conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
                last_hb = now
                if not asked:
                    self.conn.mav.command_long_send(self.conn.target_system, 1, 511, 0, 32, 40000, 0, 0, 0, 0, 0)
                    asked = True
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.armed = bool(msg.base_mode & 128)
                self.ever_armed |= self.armed
                self.custom_mode = msg.custom_mode
            elif kind == "LOCAL_POSITION_NED":
                self.samples.append(Sample(now, (msg.y, msg.x, -msg.z), self.armed, self.custom_mode,
                                           msg.time_boot_ms * 1e-3, (msg.vy, msg.vx, -msg.vz)))
            elif kind == "STATUSTEXT":
                self.texts.append(f"{now:.2f} {msg.text}")

    def set_px4_mode(self, name: str) -> None:
        _base_mode, main, sub = mavutil.px4_map[PX4_MODES[name]]
        self._set_mode(main << 16 | sub << 24, main, sub)

    def set_apm_mode(self, number: int) -> None:
        self._set_mode(number, number, 0)

    def _set_mode(self, custom_mode: int, param2: float, param3: float) -> None:
        """DO_SET_MODE as a ground station sends it: up to 3 tries, each until the HEARTBEAT shows it."""
        for _ in range(3):
            self.conn.mav.command_long_send(self.conn.target_system, 1, 176, 0, 1, param2, param3, 0, 0, 0, 0)
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                if self.custom_mode == custom_mode:
                    return
                time.sleep(0.02)

    def inject_fault(self, spec: str) -> None:
        """Ask the SITL (started with --fault-control) for a fault now: STATUSTEXT "fault:SPEC", whose @T
        counts from its receipt. The SITL announces the fault's start as STATUSTEXT "fault: ..."."""
        text = f"fault:{spec}"
        assert len(text) <= 50, text
        self.conn.mav.statustext_send(6, text.encode())

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self.conn is not None:
            self.conn.close()

    # -------------------------------------------------------------- checks
    def airborne_points(self) -> np.ndarray:
        pts = [s.position_m for s in self.samples if s.armed and s.position_m[2] > 0.05]
        return np.asarray(pts, dtype=float).reshape(-1, 3)

    def min_margin_m(self, room_map: RoomMap, profile: Any = NORMAL) -> float:
        """Clearance margin of everything flown (floor rule off: takeoff and landing touch it)."""
        pts = self.airborne_points()
        if not len(pts):
            return float("inf")
        return float(np.min(room_map.clearance_margin(pts, replace(profile, floor_m=-1.0))))

    def closest_approach_m(self, point: tuple[float, float, float]) -> float:
        pts = self.airborne_points()
        return float(np.min(np.linalg.norm(pts - np.asarray(point), axis=1))) if len(pts) else float("inf")

    def final(self) -> Sample:
        return self.samples[-1]


def flown_speed(times_s: np.ndarray, points_m: np.ndarray,
                half_window_s: float = 0.25) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Horizontal speed (m/s) at each sample from its neighbours +-half_window_s away (nan at the ends), and
    the index range (lo, hi) of each sample's window. ``times_s``: the SITL's own time stamps."""
    lo = np.searchsorted(times_s, times_s - half_window_s)
    hi = np.clip(np.searchsorted(times_s, times_s + half_window_s) - 1, 0, len(times_s) - 1)
    dt = times_s[hi] - times_s[lo]
    step = np.linalg.norm(points_m[hi, :2] - points_m[lo, :2], axis=1)
    return np.where(dt > half_window_s, step / np.maximum(dt, 1e-9), np.nan), lo, hi


def wait_until(cond: Any, timeout_s: float, what: str, period_s: float = 0.1) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(period_s)


class Flight:
    """One SITL + one watcher + one ``companion`` process, cleaned up by :meth:`close`."""

    def __init__(self, tmp_path: Path, instance: int, map_path: str | Path, *sitl_args: str,
                 config: dict[str, Any] | None = None, clock: str = "autopilot", speedup: float | None = None,
                 sitl_map: str | Path | None = None):
        self.tmp = Path(tmp_path)
        # the SITL's world: the companion's map unless the test flies a map that differs from the truth
        self.sitl_map_path = str(sitl_map if sitl_map is not None else map_path)
        self.clock = clock  # companion --clock: "autopilot" times the companion on the SITL's time_boot_ms
        if clock == "wall" and speedup not in (None, 1.0):
            raise ValueError("a companion on the wall clock needs a SITL in real time (speedup 1)")
        if "--speedup" in sitl_args and speedup is not None:
            raise ValueError("give the speed-up once: speedup= or --speedup")
        if "--speedup" not in sitl_args:
            speed = speedup if speedup is not None else (SPEEDUP if clock == "autopilot" else 1.0)
            sitl_args = (*sitl_args, "--speedup", f"{speed:g}")
        self.instance = instance
        self.map_path = str(map_path)
        self.room_map = load_map(map_path)
        self.sitl: SitlHandle | None = None
        self.watcher: Watcher | None = None
        self.proc: subprocess.Popen[bytes] | None = None
        self.sitl_args = sitl_args
        cfg: dict[str, Any] = {
            "link": {"connect": f"udpin:127.0.0.1:{14540 + instance}", "connect_timeout_s": 20},
            "control": {"socket": str(self.tmp / "control.sock")},
            "logs": {"dir": str(self.tmp / "logs")},
            "mission": {"hover_s": 2.0},
            # `companion run` serves the page (default 127.0.0.1:8080): one port per instance, 28000+N
            "web": {"listen": f"127.0.0.1:{28000 + instance}", "token_file": str(self.tmp / "web-token")},
        }
        for section, values in (config or {}).items():
            cfg.setdefault(section, {}).update(values)
        self.config_path = self.tmp / "companion.yaml"
        self.config_path.write_text(yaml.safe_dump(cfg))
        self.summary_path = self.tmp / "summary.json"
        self.stdout_path = self.tmp / "companion.out"

    def start_sitl(self) -> Flight:
        self.watcher = Watcher(private_gcs_port(self.instance)).start()  # start_sitl's --gcs-port
        self.sitl = start_sitl(self.tmp, self.instance, *self.sitl_args, map_path=self.sitl_map_path)
        return self

    def daemon_command(self) -> list[str]:
        """``companion run`` on this flight's config and map, on this flight's clock: a daemon on the wall
        clock beside a SITL at 10x would see the vehicle react ten times too fast to its setpoints."""
        return [sys.executable, "-m", "companion", "run", "--config", str(self.config_path), "--map",
                self.map_path, "--clock", self.clock]

    def start_companion(self, to: str, *extra: str) -> Flight:
        cmd = [sys.executable, "-m", "companion", "fly", "--config", str(self.config_path), "--map",
               self.map_path, "--to", to, "--summary", str(self.summary_path), "--clock", self.clock, *extra]
        env = dict(os.environ)
        env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        out = open(self.stdout_path, "wb")  # noqa: SIM115 - the child keeps its own descriptor
        try:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT,
                                         cwd=REPO_ROOT, env=env, start_new_session=True)
        finally:
            out.close()
        return self

    def fly(self, to: str, *extra: str, timeout_s: float = 150.0) -> int:
        self.start_companion(to, *extra)
        return self.wait(timeout_s)

    def wait(self, timeout_s: float = 150.0) -> int:
        assert self.proc is not None
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"companion did not finish within {timeout_s:g} s:\n{self.output()}") from None

    def output(self) -> str:
        try:
            return self.stdout_path.read_text(errors="replace")
        except OSError:
            return ""

    def summary(self) -> dict[str, Any]:
        return json.loads(self.summary_path.read_text())  # type: ignore[no-any-return]

    def log_dir(self) -> Path:
        dirs = sorted((self.tmp / "logs").iterdir())
        assert dirs, "no flight log folder"
        return dirs[-1]

    def events(self) -> list[dict[str, Any]]:
        return [json.loads(line) for line in (self.log_dir() / "events.jsonl").read_text().splitlines()]

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                try:
                    os.killpg(self.proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.proc.wait(5)
        if self.sitl is not None:
            self.sitl.stop()
        if self.watcher is not None:
            self.watcher.close()
            (self.tmp / "watcher-texts.txt").write_text("\n".join(self.watcher.texts) + "\n")
            rows = [f"{s.t_s:.3f},{s.boot_s:.3f},{s.position_m[0]:.3f},{s.position_m[1]:.3f},{s.position_m[2]:.3f},"
                    f"{s.velocity_m_s[0]:.3f},{s.velocity_m_s[1]:.3f},{int(s.armed)}" for s in self.watcher.samples]
            (self.tmp / "watcher-samples.csv").write_text("t_s,boot_s,x_m,y_m,z_m,vx_m_s,vy_m_s,armed\n"
                                                           + "\n".join(rows) + "\n")


def assert_logs_intact(flight: Flight) -> None:
    d = flight.log_dir()
    for name in ("flight.tlog", "events.jsonl", "summary.json"):
        assert (d / name).exists(), f"{name} missing in {d}"
    for line in (d / "events.jsonl").read_text().splitlines():
        json.loads(line)
    m = mavutil.mavlink_connection(str(d / "flight.tlog"))
    n = 0
    while m.recv_match() is not None:
        n += 1
    assert n > 50, "tlog has almost nothing in it"
