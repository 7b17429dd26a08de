"""Benchmark: how long a full garbage collection stops the companion, with and without the flight's freeze.

Usage::

    python bench/heap_pauses.py [--map config/rooms/apartment.yaml] [--repeats 7]

In one process it builds what a companion holds in the air: the executor and every module it imports
(pymavlink's common and ardupilotmega dialects, NumPy, SciPy, the perception core), the apartment map and
one planned leg with the flight's planner (dock to bedside). Then it times ``gc.collect()`` (a full,
generation 2 collection: the GIL is held throughout, so no other thread of the companion runs) ``--repeats``
times, calls :func:`companion.heap.freeze_for_flight` (what the companion does before arming) and times it
again. Rows: tracked objects, median and worst wall time, median CPU time of the thread
(``time.thread_time``; wall time on this shared machine also counts waits for a core). In flight the
collections walk only what the flight itself allocates after the freeze. On a loaded two-core computer the
companion gets a fraction of a core, so a pause of CPU time c lasts several c of wall time.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _time_collections(repeats: int) -> tuple[int, list[float], list[float]]:
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.thread_time()
        gc.collect()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.thread_time() - c0)
    return len(gc.get_objects()), walls, cpus


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--map", default=str(ROOT / "config/rooms/apartment.yaml"))
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)

    from pymavlink.dialects.v20 import ardupilotmega, common  # noqa: F401

    import companion.executor  # noqa: F401 - the companion's whole import graph
    import companion.perception.pipeline  # noqa: F401
    from companion import heap
    from mission.planner import PlannerConfig, plan_path
    from mission.roommap import load_map

    room = load_map(args.map)
    plan = plan_path(room, room.dock, room.resolve("bedside"), PlannerConfig(seed=1))
    assert plan.feasible, "the bench leg must be plannable"

    rows = []
    for label, freeze in (("no freeze", False), ("frozen for the flight", True)):
        if freeze:
            frozen = heap.freeze_for_flight()
        objects, walls, cpus = _time_collections(args.repeats)
        rows.append((label, objects, statistics.median(walls), max(walls), statistics.median(cpus)))
    heap.release_after_flight()
    print(f"full collection (gc.collect), {args.repeats} repeats; {frozen} objects frozen")
    print(f"{'heap':<24}{'tracked objects':>16}{'wall p50 ms':>13}{'wall max ms':>13}{'cpu p50 ms':>12}")
    for label, objects, wall, worst, cpu in rows:
        print(f"{label:<24}{objects:>16}{wall * 1e3:>13.1f}{worst * 1e3:>13.1f}{cpu * 1e3:>12.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
