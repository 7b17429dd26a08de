"""Fly one drawn mission end to end: ``sitl-sim`` + ``companion fly --clock autopilot`` + the watcher.

Into the mission's own folder go ``home.yaml`` (and ``world.yaml`` with a person), ``companion.yaml``, the
SITL's log, the companion's output, its summary and flight logs, and the watcher's track. Ports follow
PX4's arithmetic for instance N: the SITL binds 14580+N and 18570+N, the companion listens on 14540+N, the
watcher on 24550+N (``--gcs-port``). Every process runs in its own process group and is killed (SIGTERM,
then SIGKILL) when the mission ends, whatever happens.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .classify import CompanionRecord, Verdict, classify
from .draw import Mission
from .watcher import Watcher

READY_MARK = "sitl-sim: ready"
SITL_READY_S = 30.0
SETTLE_S = 5.0  # wall seconds to wait, after the companion exits, for the vehicle to show disarmed
SENSING = {"enabled": True, "stale_s": 1.0, "control_delay_s": 0.4}


def api_port(instance: int) -> int:
    return 14540 + instance


def gcs_port(instance: int) -> int:
    return 24550 + instance


@dataclass(frozen=True)
class MissionRecord:
    """One mission's result, as the JSON report writes it (SPEC keys first)."""

    seed: int
    home: str
    outcome: str
    reason: str
    min_clearance_m: float | None
    min_person_distance_m: float | None
    duration_s: float  # simulated seconds from the first armed sample to the last sample seen (0: never armed)
    place: str
    faults: tuple[str, ...]
    person: bool
    wall_s: float
    folder: str
    replay: str
    attempts: int = 1  # 2: its first worker was killed (Ray) and it was flown again

    def to_json(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["faults"] = list(self.faults)
        return d


def replay_command(seed: int, speedup: float) -> str:
    return f"companion campaign replay {seed} --speedup {speedup:g}"


def control_socket(instance: int) -> Path:
    """The companion's control socket for a worker's instance: short, in the temp folder (a Unix socket's
    path has at most 107 bytes; mission folders under a report folder are often longer)."""
    folder = Path(tempfile.gettempdir()) / f"companion-campaign-{os.getuid()}"
    folder.mkdir(mode=0o700, exist_ok=True)
    return folder / f"{instance}.sock"


def _config(mission: Mission, instance: int, folder: Path, sensing: bool | None = None) -> dict[str, Any]:
    cfg: dict[str, Any] = {
        "link": {"connect": f"udpin:127.0.0.1:{api_port(instance)}", "connect_timeout_s": 30},
        "control": {"socket": str(control_socket(instance))},
        "logs": {"dir": str(folder / "logs")},
        "mission": {"hover_s": 2.0},
        "web": {"listen": None},
    }
    if (mission.person is not None) if sensing is None else sensing:
        cfg["sensing"] = dict(SENSING)
        cfg["setpoints"] = {"yaw": "path"}  # the depth camera looks where the drone goes
    return cfg


def _start(cmd: list[str], out_path: Path, cwd: Path) -> subprocess.Popen[bytes]:
    out = open(out_path, "wb")  # noqa: SIM115 - the child keeps its own descriptor
    try:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT, cwd=cwd,
                                start_new_session=True)
    finally:
        out.close()


def _kill(proc: subprocess.Popen[bytes] | None, timeout_s: float = 5.0) -> None:
    """SIGTERM the process group, then SIGKILL it (stray children too)."""
    if proc is None:
        return
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(timeout_s)
            if sig == signal.SIGTERM:
                continue
        except subprocess.TimeoutExpired:
            continue


def _alive_groups(pid_file: Path) -> list[int]:
    """Process groups an earlier attempt of this mission left running (its worker was killed): the ids in
    ``pid_file`` whose process still runs one of our two commands on this folder."""
    try:
        pids = [int(w) for w in pid_file.read_text().split()]
    except (OSError, ValueError):
        return []
    alive = []
    for pid in pids:
        try:
            cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(pid_file.parent) in cmdline and ("sitl_sim" in cmdline or "companion" in cmdline):
            alive.append(pid)
    return alive


def kill_leftovers(folder: Path) -> int:
    """Kill the process groups (SITL, companion) an earlier, killed attempt left in ``folder``; how many."""
    groups = _alive_groups(folder / "pids.txt")
    for pid in groups:
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(pid, sig)
            except (ProcessLookupError, PermissionError):
                break
            deadline = time.monotonic() + 3.0
            while time.monotonic() < deadline and Path(f"/proc/{pid}").exists():
                time.sleep(0.05)
    return len(groups)


def _wait_ready(proc: subprocess.Popen[bytes], log_path: Path) -> None:
    deadline = time.monotonic() + SITL_READY_S
    while time.monotonic() < deadline:
        if READY_MARK in log_path.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            raise RuntimeError(f"sitl-sim exited with {proc.returncode}: "
                               f"{log_path.read_text(errors='replace').strip()[-300:]}")
        time.sleep(0.05)
    raise RuntimeError(f"sitl-sim not ready within {SITL_READY_S:g} s")


def _companion_record(exit_code: int | None, summary_path: Path) -> CompanionRecord:
    try:
        summary = json.loads(summary_path.read_text())
    except (OSError, ValueError):
        return CompanionRecord(exit_code, None, "")
    return CompanionRecord(exit_code, str(summary.get("result")), str(summary.get("exit_reason", "")))


def run_mission(mission: Mission, instance: int, folder: Path, speedup: float = 1.0,
                timeout_s: float = 300.0, stop: threading.Event | None = None,
                sitl_args: tuple[str, ...] = (), sensing: bool | None = None) -> MissionRecord:
    """Fly ``mission`` on SITL instance ``instance`` (its ports, above) in ``folder``; ``timeout_s`` is the
    wall-clock limit of the companion's run; ``stop`` set ends it early (as a timeout). ``sitl_args`` go to
    ``sitl-sim`` as they are (e.g. ``--sensor lidar360``); ``sensing`` switches the companion's sensing on
    or off (None: on when a person walks). Returns the classified record; raises RuntimeError when the SITL
    does not start."""
    started = time.monotonic()
    folder.mkdir(parents=True, exist_ok=True)
    kill_leftovers(folder)
    map_path = folder / "home.yaml"
    map_path.write_text(mission.home.yaml_text)
    config_path = folder / "companion.yaml"
    config_path.write_text(yaml.safe_dump(_config(mission, instance, folder, sensing), sort_keys=False))
    sitl_cmd = [sys.executable, "-m", "sitl_sim", "--map", str(map_path), "--instance", str(instance),
                "--sysid", "1", "--gcs-port", str(gcs_port(instance)), "--speedup", f"{speedup:g}",
                "--seed", str(mission.seed), *sitl_args]
    for fault in mission.faults:
        sitl_cmd += ["--fault", fault]
    world = mission.world_yaml()
    if world is not None:
        (folder / "world.yaml").write_text(world)
        sitl_cmd += ["--world", str(folder / "world.yaml")]
    summary_path = folder / "summary.json"
    fly_cmd = [sys.executable, "-m", "companion", "fly", "--config", str(config_path), "--map", str(map_path),
               "--to", mission.place, "--summary", str(summary_path), "--clock", "autopilot"]
    (folder / "commands.txt").write_text(" ".join(sitl_cmd) + "\n" + " ".join(fly_cmd) + "\n")
    watcher = Watcher(gcs_port(instance)).start()
    sitl: subprocess.Popen[bytes] | None = None
    fly: subprocess.Popen[bytes] | None = None
    sitl_exit: int | None = None
    exit_code: int | None = None
    try:
        sitl = _start(sitl_cmd, folder / "sitl.log", folder)
        (folder / "pids.txt").write_text(f"{sitl.pid}\n")
        _wait_ready(sitl, folder / "sitl.log")
        fly = _start(fly_cmd, folder / "companion.out", folder)
        (folder / "pids.txt").write_text(f"{sitl.pid}\n{fly.pid}\n")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not (stop is not None and stop.is_set()):
            exit_code = fly.poll()
            if exit_code is not None:
                break
            if sitl.poll() is not None:
                sitl_exit = sitl.returncode
                break
            time.sleep(0.2)
        settle = time.monotonic() + SETTLE_S
        while time.monotonic() < settle and not watcher.landed_and_disarmed() and sitl.poll() is None:
            time.sleep(0.1)
    finally:
        _kill(fly)
        _kill(sitl)
        watcher.close()
    watcher.write(folder)
    record = watcher.record(sitl_exit)
    verdict: Verdict = classify(mission.home.room_map, mission.place, mission.person, record,
                                _companion_record(exit_code, summary_path))
    armed_t = record.boot_s[record.armed] if len(record.boot_s) else record.boot_s
    duration = float(record.boot_s[-1] - armed_t[0]) if len(armed_t) else 0.0
    return MissionRecord(mission.seed, mission.home.room_map.name, verdict.outcome.value, verdict.reason,
                         _round(verdict.min_clearance_m), _round(verdict.min_person_distance_m), round(duration, 2),
                         mission.place, mission.faults, mission.person is not None,
                         round(time.monotonic() - started, 2), str(folder), replay_command(mission.seed, speedup))


def _round(value: float | None) -> float | None:
    return None if value is None else round(value, 3)
