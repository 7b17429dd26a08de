"""How late a 20 Hz thread wakes while another thread runs Python, at two GIL switch intervals.

The companion's setpoint streamer is a thread that sleeps to its next deadline; the mission, link and web
threads run Python meanwhile. When it wakes it waits for the interpreter lock, which CPython hands over
after ``sys.getswitchinterval()`` (5 ms by default). This bench runs a 20 Hz sleeper beside one busy Python
thread (pure-Python loops, like the mission thread's checks; it holds the lock until asked to drop it) and
reports the wake-up lateness (ms) at each interval, alternating the two in short blocks so that both see the
same machine load. With ``--fifo`` (root or CAP_SYS_NICE) the sleeper runs SCHED_FIFO like the streamer, so
what is left of its lateness is the interpreter lock, not the CPU scheduler.

    .venv/bin/python bench/gil_switch.py [--seconds 10] [--blocks 6] [--intervals-ms 5,1] [--fifo]
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time

import numpy as np

PERIOD_S = 0.05


def busy(stop: threading.Event) -> None:
    x = 0
    while not stop.is_set():
        for i in range(1000):
            x += i * i % 7


def lateness_ms(seconds: float) -> list[float]:
    out: list[float] = []
    t0 = time.perf_counter()
    k = 1
    while True:
        deadline = t0 + k * PERIOD_S
        if deadline - t0 > seconds:
            return out
        time.sleep(max(0.0, deadline - time.perf_counter()))
        out.append((time.perf_counter() - deadline) * 1e3)
        k += 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--seconds", type=float, default=10.0, help="per block")
    p.add_argument("--blocks", type=int, default=6, help="blocks per interval, alternating")
    p.add_argument("--intervals-ms", default="5,1")
    p.add_argument("--fifo", action="store_true", help="the sleeper at SCHED_FIFO 10, as the streamer")
    args = p.parse_args(argv)
    intervals = [float(v) for v in args.intervals_ms.split(",")]
    samples: dict[float, list[float]] = {iv: [] for iv in intervals}
    stop = threading.Event()
    worker = threading.Thread(target=busy, args=(stop,), daemon=True)
    worker.start()  # before the policy below: a thread inherits its creator's
    if args.fifo:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))  # this (the sleeper's) thread only
    try:
        for b in range(args.blocks):
            for iv in (intervals if b % 2 == 0 else intervals[::-1]):
                sys.setswitchinterval(iv / 1000.0)
                samples[iv] += lateness_ms(args.seconds)
    finally:
        stop.set()
        worker.join()
    for iv in intervals:
        a = np.asarray(samples[iv])
        q = np.percentile(a, [50, 99, 100])
        print(f"switch interval {iv:g} ms: wake-up lateness p50 {q[0]:.3f} ms, p99 {q[1]:.3f} ms, "
              f"max {q[2]:.3f} ms ({len(a)} wake-ups)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
