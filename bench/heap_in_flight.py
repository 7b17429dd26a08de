"""Benchmark: full garbage collections inside the companion during a SITL flight, with and without the freeze.

Usage::

    python bench/heap_in_flight.py [--busy 3] [--instance 190]

Flies the apartment's "person in the doorway" scenario (dock to bedside and back, depth camera, 1x, the
companion on the autopilot's clock) twice: once as shipped, once with :func:`companion.heap.freeze_for_flight`
replaced by a no-op. The companion runs under a probe (this file, started as ``heap_in_flight.py --probe
LOG -m companion ...``) that logs every full (generation 2) collection through ``gc.callbacks``: when, how
long (wall), how many objects it walked. ``--busy N`` starts N busy loops beside the flight, as a loaded
computer. Rows: full collections between arming and landing, their total and worst wall time, and the
worst wall time between two sends of the setpoint stream.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import runpy
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def probe(log_path: str, argv: list[str]) -> None:
    """Run ``python -m <module> ...`` (``argv``) with every full collection logged to ``log_path``."""
    sys.path.insert(0, str(ROOT))
    log = open(log_path, "a", buffering=1)  # noqa: SIM115 - open for the life of the process
    started: dict[str, float] = {}

    def on_gc(phase: str, info: dict[str, int]) -> None:
        if info["generation"] != 2:
            return
        if phase == "start":
            started["t"] = time.perf_counter()
            started["n"] = len(gc.get_objects())
        else:
            log.write(json.dumps({"wall_time": time.time(), "pause_s": time.perf_counter() - started["t"],
                                  "objects": started["n"]}) + "\n")

    gc.callbacks.append(on_gc)
    if os.environ.get("HEAP_BENCH_NO_FREEZE") == "1":
        from companion import heap

        heap.freeze_for_flight = lambda: 0  # the unfrozen arm of the comparison
    module, sys.argv = argv[1], [argv[1], *argv[2:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)


def _events(log_dir: Path) -> list[dict[str, object]]:
    path = next(log_dir.rglob("events.jsonl"))
    return [json.loads(line) for line in path.read_text().splitlines()]


def _stamp(text: str) -> float:
    import datetime as dt

    return dt.datetime.fromisoformat(text).timestamp()


def _largest_send_gap_s(log_dir: Path) -> float:
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(next(log_dir.rglob("flight.tlog"))))
    times = []
    while (msg := conn.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=False)) is not None:
        times.append(msg._timestamp)
    return max((b - a for a, b in zip(times, times[1:], strict=False)), default=0.0)


def fly(instance: int, freeze: bool) -> dict[str, object]:
    sys.path.insert(0, str(ROOT))
    from tests.companion.e2e import Flight
    from tests.companion.sensing_e2e import config

    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        gc_log = tmp_path / "gc.jsonl"
        wrapper = tmp_path / "python"
        wrapper.write_text(f'#!/bin/sh\nif [ "$2" = companion ]; then exec "{sys.executable}" "{__file__}" '
                           f'--probe "{gc_log}" "$@"; fi\nexec "{sys.executable}" "$@"\n')
        wrapper.chmod(0o755)
        real_python, sys.executable = sys.executable, str(wrapper)
        os.environ["HEAP_BENCH_NO_FREEZE"] = "0" if freeze else "1"
        world = ROOT / "config/worlds/apartment-doorway-brief.yaml"
        flight = Flight(tmp_path, instance, ROOT / "config/rooms/apartment.yaml", "--world", str(world),
                        config=config(sensing={"blocked_timeout_s": 60.0}), clock="autopilot", speedup=1.0)
        try:
            flight.start_sitl()
            rc = flight.fly("bedside", timeout_s=280)
        finally:
            flight.close()
            sys.executable = real_python
        events = _events(tmp_path)
        armed = next(_stamp(str(e["wall_time"])) for e in events if e.get("state") == "arming")
        landed = next(_stamp(str(e["wall_time"])) for e in events if e.get("message") == "landed and disarmed")
        pauses = [json.loads(line) for line in gc_log.read_text().splitlines()] if gc_log.exists() else []
        in_air = [p for p in pauses if armed <= p["wall_time"] <= landed]
        return {"freeze": freeze, "rc": rc, "full_collections_in_air": len(in_air),
                "in_air_pause_total_ms": round(1e3 * sum(p["pause_s"] for p in in_air), 1),
                "in_air_pause_max_ms": round(1e3 * max((p["pause_s"] for p in in_air), default=0.0), 1),
                "in_air_objects_max": max((p["objects"] for p in in_air), default=0),
                "full_collections_in_all": len(pauses),
                "largest_send_gap_ms": round(1e3 * _largest_send_gap_s(tmp_path), 1)}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--probe"]:
        probe(argv[1], argv[2:])
        return 0
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--busy", type=int, default=3, help="busy loops beside the flight (default 3)")
    parser.add_argument("--instance", type=int, default=190)
    args = parser.parse_args(argv)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    try:
        rows = [fly(args.instance, freeze=True), fly(args.instance + 1, freeze=False)]
    finally:
        for p in busy:
            p.kill()
            p.wait()
    for row in rows:
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
