"""One row per companion flight from its log directory: the numbers docs/benchmarks.md records for the
flights against PX4 SIH (or any autopilot that sends POSITION_TARGET_LOCAL_NED).

    .venv/bin/python bench/px4_flights.py logs/FLIGHT1 logs/FLIGHT2 ... [--json out.json]

From ``summary.json``: result, duration, the model's energy, the pack's charge at the end. From
``events.jsonl``: the error to the place when the companion declared its arrival, and the leg windows.
From ``flight.tlog`` (the autopilot's LOCAL_POSITION_NED and POSITION_TARGET_LOCAL_NED as the companion
received them): the tracking error on the legs as the companion's failsafe judges it
(:func:`companion.tracking.judge_tracking`, default tolerances), its largest lag (behind the autopilot's
target along the track), lead, cross-track and vertical parts, and how many samples it would have faulted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import datetime
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pymavlink import mavutil  # noqa: E402

from companion.tracking import TrackingSample, TrackingState, TrackingTolerances, judge_tracking  # noqa: E402

TARGET_MAX_AGE_S = 0.5


def leg_windows(events: list[dict[str, Any]]) -> list[tuple[float, float]]:
    """Unix-time windows from each "... leg: N m" state to the next "leg done" (or the end)."""
    out: list[tuple[float, float]] = []
    start: float | None = None
    for e in events:
        t = datetime.fromisoformat(e["wall_time"]).timestamp()
        msg = str(e.get("message", ""))
        if e["kind"] == "state" and " leg: " in msg and msg.split(" ")[0] in ("outbound", "return"):
            start = t if start is None else start
        elif start is not None and (msg.endswith("leg done") or e["kind"] in ("failsafe", "summary")):
            out.append((start, t))
            start = None
    return out


def judged_tracking(tlog: Path, windows: list[tuple[float, float]]) -> dict[str, float | int]:
    """The judge over every LOCAL_POSITION_NED of the legs against the latest fresh target (NED, the
    vertical flipped to up; the decomposition does not depend on the horizontal frame)."""
    conn = mavutil.mavlink_connection(str(tlog))
    tol = TrackingTolerances()
    target: tuple[float, tuple[float, float, float], tuple[float, float, float]] | None = None
    worst = {"lag_m": 0.0, "lead_m": 0.0, "cross_m": 0.0, "vertical_m": 0.0, "samples": 0, "faults": 0}
    state, window = TrackingState(), -1
    while True:
        msg = conn.recv_match(type=["LOCAL_POSITION_NED", "POSITION_TARGET_LOCAL_NED"])
        if msg is None:
            break
        t = float(msg._timestamp)
        if msg.get_type() == "POSITION_TARGET_LOCAL_NED":
            target = (t, (msg.x, msg.y, -msg.z), (msg.vx, msg.vy, -msg.vz))
            continue
        inside = [i for i, (a, b) in enumerate(windows) if a <= t <= b]
        if not inside or target is None or not all(math.isfinite(c) for c in target[1]):
            continue
        if inside[0] != window:
            state, window = TrackingState(), inside[0]
        age = t - target[0]
        s = TrackingSample(t, (msg.x, msg.y, -msg.z), (msg.vx, msg.vy, -msg.vz), target[1], target[2],
                           target[1], target[2], age)
        state, fault, err = judge_tracking(state, s, tol)
        if age > TARGET_MAX_AGE_S:
            continue
        worst["samples"] += 1
        worst["faults"] += fault is not None
        worst["lag_m"] = max(worst["lag_m"], err.along_m)
        worst["lead_m"] = max(worst["lead_m"], -err.along_m)
        worst["cross_m"] = max(worst["cross_m"], err.cross_m)
        worst["vertical_m"] = max(worst["vertical_m"], abs(err.vertical_m))
    return worst


def row(log_dir: Path) -> dict[str, Any]:
    summary = json.loads((log_dir / "summary.json").read_text())
    events = [json.loads(line) for line in (log_dir / "events.jsonl").read_text().splitlines() if line.strip()]
    arrived = [e for e in events if e["kind"] == "state" and str(e.get("message", "")).startswith("arrived at")]
    return {
        "flight": log_dir.name,
        "result": summary["result"],
        "exit_reason": summary.get("exit_reason"),
        "duration_s": summary["duration_s"],
        "goal_error_m": arrived[0].get("error_m") if arrived else None,
        "replans": summary.get("replans"),
        "failsafes": summary.get("failsafes"),
        "min_clearance_m": summary.get("min_clearance_m"),
        "energy_model_j": summary.get("energy_j"),
        "pack_energy_used_j": summary.get("battery_energy_used_j"),
        "pack_pct_end": summary.get("battery_pct_end"),
        "tracking": judged_tracking(log_dir / "flight.tlog", leg_windows(events)),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs", type=Path, nargs="+", help="companion log directories (logs/<flight>)")
    p.add_argument("--json", type=Path, default=None)
    a = p.parse_args(argv)
    rows = []
    for d in a.logs:
        if not (d / "summary.json").exists():
            print(f"px4_flights: {d}: no summary.json", file=sys.stderr)
            return 2
        rows.append(row(d))
    print("| flight | result | duration | goal error | lag / lead / cross / vertical max | judge faults | "
          "replans | min clearance | energy model | pack |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        tr = r["tracking"]
        goal = "-" if r["goal_error_m"] is None else f"{r['goal_error_m']:.2f} m"
        clear = "-" if r["min_clearance_m"] is None else f"{r['min_clearance_m']:+.2f} m"
        pack = (f"{r['pack_energy_used_j']:.0f} J" if r["pack_energy_used_j"] is not None
                else f"{r['pack_pct_end']:.0f} % left")
        print(f"| {r['flight']} | {r['result']} | {r['duration_s']:.1f} s | {goal} | {tr['lag_m']:.2f} / "
              f"{tr['lead_m']:.2f} / {tr['cross_m']:.2f} / {tr['vertical_m']:.2f} m | {tr['faults']} of "
              f"{tr['samples']} | {r['replans']} | {clear} | {r['energy_model_j']:.0f} J | {pack} |")
    if a.json is not None:
        a.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
