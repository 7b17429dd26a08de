"""`mission` command line: exit codes, JSON fields, plots, quiet when piped."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ROOMS = ROOT / "config" / "rooms"


def run(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "mission", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def test_plan_json_to_stdout_has_the_contract_fields():
    proc = run("plan", str(ROOMS / "apartment.yaml"), "--start", "dock", "--goal", "armchair",
               "--iterations", "200", "--json", "-")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # quiet when piped
    data = json.loads(proc.stdout)
    for key in ("map", "algorithm", "seed", "feasible", "length_m", "cost", "waypoints", "path", "evaluations",
                "elapsed_s", "history"):
        assert key in data
    assert data["map"] == "apartment" and data["algorithm"] == "wca-hs" and data["feasible"] is True
    path = np.array(data["path"])
    assert np.allclose(path[0], [0.9, 7.5, 1.0]) and np.allclose(path[-1], [4.0, 6.0, 1.0])
    assert np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) <= 0.05 + 1e-9
    assert len(data["history"]) == 300 and data["evaluations"] > 0
    assert all(np.diff(data["history"]) <= 1e-12)


@pytest.mark.parametrize("algo", ["wca", "hs", "fa", "cs", "ga", "de", "aco", "abc"])
def test_plan_with_every_algorithm_name_runs(tmp_path, algo):
    out = tmp_path / f"{algo}.json"
    proc = run("plan", str(ROOMS / "paper-35.yaml"), "--algorithm", algo, "--iterations", "20",
               "--population", "10", "--json", str(out))
    assert proc.returncode in (0, 1), proc.stderr  # 1: no feasible path in 20 iterations, still a plan file
    assert json.loads(out.read_text())["algorithm"] == algo


def test_infeasible_plan_exits_1_and_still_writes_json(tmp_path):
    room = tmp_path / "walled.yaml"
    room.write_text("room: {size: [6, 4, 2.5]}\nstart: [1, 2, 1]\ngoal: [5, 2, 1]\nobstacles:\n"
                    "  - {shape: box, center: [3, 2], size: [0.2, 4.0], height: 2.5}\n")
    out = tmp_path / "plan.json"
    proc = run("plan", str(room), "--iterations", "30", "--hs-iterations", "10", "--json", str(out))
    assert proc.returncode == 1
    assert json.loads(out.read_text())["feasible"] is False


@pytest.mark.parametrize("args,needle", [
    (["plan", "MAP", "--algorithm", "pso"], "invalid choice"),
    (["plan", "MAP", "--seed", "-3"], "must be >= 0"),
    (["plan", "MAP", "--population", "zero"], "not an integer"),
    (["plan", "MAP", "--goal", "sofa"], "no place named 'sofa'"),
    (["plan", "MAP", "--goal", "5.9,4.6,1.0"], "goal: lies inside living-room wall inflated by 0.35 m"),
    (["plan", "MAP", "--start", "20,1,1"], "lies outside the room"),
    (["bench", "MAP", "--algorithms", "wca,pso"], "unknown pso"),
    (["plot", "/nonexistent/plan.json"], "no such file"),
])
def test_bad_input_exits_2_with_one_line(args, needle):
    args = [str(ROOMS / "apartment.yaml") if a == "MAP" else a for a in args]
    proc = run(*args)
    assert proc.returncode == 2
    assert needle in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr


def test_plot_writes_the_four_figures(tmp_path):
    plan = tmp_path / "plan.json"
    assert run("plan", str(ROOMS / "paper-35.yaml"), "--iterations", "100", "--json", str(plan)).returncode == 0
    proc = run("plot", str(plan), "--out", str(tmp_path / "plots"))
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert names == sorted(f"paper-35-wca-hs-{k}.png" for k in ("3d", "top", "convergence", "velocity"))
    assert all((tmp_path / "plots" / n).stat().st_size > 10_000 for n in names)


def test_bench_prints_a_table_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = run("bench", str(ROOMS / "paper-35.yaml"), "--runs", "2", "--algorithms", "wca-hs,de",
               "--iterations", "30", "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "| wca-hs |" in proc.stdout and "| de |" in proc.stdout
    rows = json.loads(out.read_text())["rows"]
    assert [r["algorithm"] for r in rows] == ["wca-hs", "de"] and all(r["runs"] == 2 for r in rows)


def test_plot_finds_the_map_from_the_plan_and_says_so_when_it_cannot(tmp_path, capsys):
    from mission.cli import main

    maps = tmp_path / "maps"
    maps.mkdir()
    custom = maps / "my-room.yaml"
    custom.write_text((ROOMS / "paper-35.yaml").read_text().replace("name: paper-35", "name: my-room"))
    plan = tmp_path / "plans" / "p.json"
    assert main(["plan", str(custom), "--iterations", "20", "--hs-iterations", "5", "--quiet",
                 "--json", str(plan)]) == 0
    data = json.loads(plan.read_text())
    assert data["map"] == "my-room" and Path(data["map_path"]) == custom.resolve()
    assert data["candidate"] in ("optimiser", "route-seed", "route-smoothed") and data["corridors_tried"] >= 1
    assert main(["plot", str(plan), "--out", str(tmp_path / "plots")]) == 0  # not in config/rooms: map_path
    assert len(list((tmp_path / "plots").glob("my-room-*.png"))) == 4
    moved = tmp_path / "moved"
    moved.mkdir()
    custom.rename(moved / "my-room.yaml")
    (moved / "p.json").write_text(plan.read_text())
    assert main(["plot", str(moved / "p.json"), "--out", str(tmp_path / "plots2")]) == 0  # beside the plan
    capsys.readouterr()
    (moved / "my-room.yaml").unlink()
    assert main(["plot", str(moved / "p.json"), "--out", str(tmp_path / "plots3")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not found" in err and "--map" in err
