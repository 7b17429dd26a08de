"""A 20-mission campaign through the CLI against real SITLs (instances 160..167, tests/helpers/sitl.py),
then one of its missions replayed from the report's replay command: same home, same outcome. Missions with
a person fly at 2x (the companion's reaction takes wall time), the others at 10x.

Completed missions are checked against the watcher's own track (the mission folder's watcher-samples.csv):
the vehicle got within 0.5 m of the place and was last seen on the floor, disarmed.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from companion.campaign.draw import mission_seed
from mission.roommap import load_map
from tests.helpers.sitl import REPO_ROOT

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
BASE_INSTANCE = 160  # the campaign flies on 160 and 161, the replay on 162
REPLAY_INSTANCE = 162
CAMPAIGN_TIMEOUT_S, REPLAY_TIMEOUT_S = 900, 300  # wall-clock bounds on the two runs, never the thing checked
HOMES, SPEEDUP, PERSON_SPEEDUP = 20, 10, 2
KEYS = {"seed": int, "home": str, "outcome": str, "reason": str, "duration_s": float}


def _companion(*args: str, timeout_s: float) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.Popen([sys.executable, "-m", "companion", *args], cwd=REPO_ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except BaseException:  # over its bound, or the test itself timed out: SIGINT, so the campaign stops its
        proc.send_signal(signal.SIGINT)  # SITLs and companions (a SIGKILL would leave them flying)
        try:
            proc.communicate(timeout=60)
        finally:
            proc.kill()
            proc.wait()
        raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _check_completed(mission: dict[str, object]) -> None:
    folder = Path(str(mission["folder"]))
    track = np.loadtxt(folder / "watcher-samples.csv", delimiter=",", skiprows=1, ndmin=2)
    place = np.asarray(load_map(folder / "home.yaml").places[str(mission["place"])])
    assert np.min(np.linalg.norm(track[:, 1:4] - place, axis=1)) <= 0.5, mission
    assert track[-1, 3] <= 0.15 and track[-1, 4] == 0, mission  # last seen on the floor, disarmed
    assert track[:, 4].any(), mission  # it was armed
    assert json.loads((folder / "summary.json").read_text())["result"] == "completed"


# the suite's 300 s default is less than the two runs' own bounds: 4 missions at 2x took 259 s beside the rest
# of the suite here and more than 300 s in CI; the bound that matters is each run's, below
@pytest.mark.timeout(CAMPAIGN_TIMEOUT_S + REPLAY_TIMEOUT_S + 60)
def test_a_20_mission_campaign_and_a_replay(tmp_path: Path) -> None:
    out_json, report = tmp_path / "campaign.json", tmp_path / "report"
    run = _companion("campaign", "--homes", str(HOMES), "--seed", "1", "--workers", "2", "--base-instance",
                     str(BASE_INSTANCE), "--speedup", str(SPEEDUP), "--person-speedup", str(PERSON_SPEEDUP),
                     "--json", str(out_json), "--report", str(report), timeout_s=CAMPAIGN_TIMEOUT_S)
    doc = json.loads(out_json.read_text())
    missions = doc["missions"]
    assert sorted(m["seed"] for m in missions) == sorted(mission_seed(1, i) for i in range(HOMES)), run.stdout
    assert any(m["person"] for m in missions) and not all(m["person"] for m in missions)
    for m in missions:  # each flown, and to be replayed, at its own speed-up
        assert m["replay"].endswith(f"--speedup {PERSON_SPEEDUP if m['person'] else SPEEDUP}"), m
    unsafe = [m for m in missions if m["outcome"] == "unsafe"]
    assert run.returncode == (1 if unsafe else 0), run.stdout + run.stderr
    for m in missions:
        for key, kind in KEYS.items():
            assert isinstance(m[key], kind), (key, m)
        assert m["outcome"] in ("completed", "aborted_safe", "unsafe")
        assert m["min_clearance_m"] is None or isinstance(m["min_clearance_m"], float)
        assert m["min_person_distance_m"] is None or isinstance(m["min_person_distance_m"], float)
        assert (m["min_person_distance_m"] is None) or m["person"], m
        if m["outcome"] == "completed":
            _check_completed(m)
    summary = doc["summary"]
    assert summary["missions"] == HOMES and sum(summary["outcomes"].values()) == HOMES
    assert summary["outcomes"]["completed"] == sum(m["outcome"] == "completed" for m in missions)

    text = (report / "report.md").read_text()
    assert (report / "clearance.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for m in missions:
        assert str(m["seed"]) in text and m["outcome"] in text
    for m in missions:
        if m["outcome"] != "completed":
            assert f"- {m['seed']} ({m['outcome']}" in text  # listed for replay

    # replay one mission (a completed one if there is one) with the command the report gives for it
    chosen = next((m for m in missions if m["outcome"] == "completed"), missions[0])
    row = next(line for line in text.splitlines() if line.startswith(f"| {chosen['seed']} |"))
    command = re.findall(r"`([^`]+)`", row)[-1]
    argv = shlex.split(command)
    assert argv[:3] == ["companion", "campaign", "replay"]
    replay_json, replay_out = tmp_path / "replay.json", tmp_path / "replay"
    again = _companion(*argv[1:], "--instance", str(REPLAY_INSTANCE), "--out", str(replay_out), "--json",
                       str(replay_json), timeout_s=REPLAY_TIMEOUT_S)
    replayed = json.loads(replay_json.read_text())["missions"]
    assert len(replayed) == 1, again.stdout + again.stderr
    assert (replayed[0]["seed"], replayed[0]["home"], replayed[0]["place"], replayed[0]["faults"]) == \
        (chosen["seed"], chosen["home"], chosen["place"], chosen["faults"])
    assert (Path(replayed[0]["folder"]) / "home.yaml").read_bytes() == \
        (Path(str(chosen["folder"])) / "home.yaml").read_bytes()
    assert replayed[0]["outcome"] == chosen["outcome"], (replayed[0], chosen)
