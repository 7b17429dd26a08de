"""The campaign on a local Ray (the optional extra ``ray``): skipped only when Ray is not installed; with Ray
installed every misbehaviour fails. One worker is killed in the middle of its mission: that mission is
flown again on the same instance (what the dead attempt left running is killed first) and reported with
``attempts: 2``. Instances 163 and 164 (tests/helpers/sitl.py).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from companion.campaign.draw import mission_seed
from tests.helpers.sitl import REPO_ROOT

pytest.importorskip("ray")
pytestmark = [pytest.mark.sitl, pytest.mark.slow]
BASE_INSTANCE = 163


def _running_in(folder: Path) -> list[int]:
    """Processes whose command line names ``folder`` (the mission's SITL and companion)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(folder) in cmdline and "-m" in cmdline:
            out.append(int(entry.name))
    return out


def test_a_campaign_on_a_local_ray_survives_a_killed_worker(tmp_path: Path) -> None:
    out, out_json = tmp_path / "missions", tmp_path / "ray.json"
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "companion", "campaign", "--homes", "2", "--seed", "3",
                             "--workers", "2", "--base-instance", str(BASE_INSTANCE), "--speedup", "2", "--ray",
                             "local", "--out", str(out), "--json", str(out_json)], cwd=REPO_ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        victim = mission_seed(3, 0)
        folder = out / f"m-{victim}"
        deadline = time.monotonic() + 180
        # kill the worker once its mission's companion is flying (the pid file names both processes)
        while time.monotonic() < deadline:
            pids = (folder / "pids.txt").read_text().split() if (folder / "pids.txt").exists() else []
            if len(pids) == 2 and (folder / "worker.pid").exists():
                break
            assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
            time.sleep(0.2)
        else:
            raise AssertionError("the mission never started its companion")
        first_attempt = [int(p) for p in pids]
        os.kill(int((folder / "worker.pid").read_text()), signal.SIGKILL)
        stdout, _ = proc.communicate(timeout=420)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    doc = json.loads(out_json.read_text())
    records = {m["seed"]: m for m in doc["missions"]}
    assert set(records) == {mission_seed(3, 0), mission_seed(3, 1)}, stdout
    assert records[victim]["attempts"] == 2, stdout
    assert not records[victim]["reason"].startswith("not flown"), records[victim]
    assert records[mission_seed(3, 1)]["attempts"] == 1
    for m in records.values():
        assert m["outcome"] in ("completed", "aborted_safe", "unsafe")
        assert (Path(m["folder"]) / "watcher-samples.csv").exists()
    assert not any(Path(f"/proc/{pid}").exists() for pid in first_attempt)  # the dead attempt's processes
    assert _running_in(out) == []
