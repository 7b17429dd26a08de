"""Setpoint stream timing under load: interval error p50/p99 at 20 and 50 Hz.

The real streamer (companion.streamer.Streamer) sends SET_POSITION_TARGET_LOCAL_NED through the real
link (pymavlink codec, UDP, tlog on) to a local UDP sink, while a busy-loop process keeps another core
at 100 % (and, with --load N, N of them). Reports |interval - period| percentiles, missed ticks and the
companion's CPU use while streaming.

    .venv/bin/python bench/companion_setpoints.py [--seconds 20] [--load 1] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from companion.clock import MonotonicClock  # noqa: E402
from companion.link import MavLink  # noqa: E402
from companion.setpoints import LineTrajectory, TrajectorySource  # noqa: E402
from companion.streamer import Streamer  # noqa: E402
from companion.transport import UdpOutTransport  # noqa: E402
from mission.frames import FrameAlignment  # noqa: E402


def run(rate_hz: float, seconds: float, tlog: Path, rt: int) -> dict[str, float]:
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setblocking(False)
    port = sink.getsockname()[1]
    clock = MonotonicClock()
    link = MavLink(lambda: UdpOutTransport("127.0.0.1", port), clock=clock, url=f"udpout:127.0.0.1:{port}")
    link.target_system = 1
    link.set_tlog(tlog)
    link.start()
    traj = LineTrajectory((1.0, 1.0, 1.0), (9.0, 1.0, 1.0), 1.0, 1.0)
    streamer = Streamer(link, clock, lambda: FrameAlignment(), 2048, rate_hz, keep_intervals=100000,
                        realtime_priority=rt)
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    t0 = time.monotonic()
    streamer.start(TrajectorySource(traj, clock.now(), 0.0))
    received = 0
    while time.monotonic() - t0 < seconds:
        time.sleep(0.05)
        while True:
            try:
                sink.recv(65535)
                received += 1
            except BlockingIOError:
                break
    streamer.stop()
    wall = time.monotonic() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    link.close()
    sink.close()
    iv = np.asarray(streamer.stats().intervals_s)
    err_ms = np.abs(iv - 1.0 / rate_hz) * 1e3
    cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)
    return {"rate_hz": rate_hz, "sent": int(streamer.stats().sent), "missed_ticks": streamer.stats().missed_ticks,
            "p50_ms": float(np.percentile(err_ms, 50)), "p99_ms": float(np.percentile(err_ms, 99)),
            "max_ms": float(err_ms.max()), "cpu_pct_of_one_core": 100.0 * cpu / wall}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--load", type=int, default=1, help="busy-loop processes (default 1: the other core)")
    ap.add_argument("--realtime", type=int, default=0, help="SCHED_FIFO priority of the streamer (0: off)")
    ap.add_argument("--switch-interval-ms", type=float, default=None, help="sys.setswitchinterval")
    ap.add_argument("--json")
    args = ap.parse_args()
    if args.switch_interval_ms is not None:
        sys.setswitchinterval(args.switch_interval_ms / 1000.0)
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.load)]
    results = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for rate in (20.0, 50.0):
                r = run(rate, args.seconds, Path(tmp) / f"bench-{int(rate)}.tlog", args.realtime)
                r["busy_processes"] = args.load
                r["realtime_priority"] = args.realtime
                results.append(r)
                print(f"{rate:4.0f} Hz: p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  max {r['max_ms']:.2f} ms"
                      f"  missed {r['missed_ticks']}  sent {r['sent']}  CPU {r['cpu_pct_of_one_core']:.2f} %"
                      f"  (load: {args.load} busy process(es), {os.cpu_count()} cores)")
    finally:
        for p in busy:
            p.kill()
            p.wait()
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
