"""Benchmark: the pure perception core's cost per OBSTACLE_DISTANCE message and its reaction latency.

Usage::

    python bench/perception_step.py [--map config/rooms/apartment.yaml] [--scans 600] [--repeats 5] [--json OUT]

The stream: a forward depth camera (72 bins across 87 deg, 0.2-8 m, 15 Hz) on a vehicle flying through the
living room of the apartment map at 0.5 m/s, three people walking in view (three tracks), the walls and
furniture of the map in the rays. Scans come from the test ray model (``tests/companion/perception_raymodel``),
pre-generated outside the timed region as real pymavlink messages.

Rows (median and 95th percentile over all scans of the best of ``--repeats`` runs, one core), in CPU time
of the thread (``time.thread_time_ns``: the machine is shared, wall-clock time would count the waits for a
core):

* ``scan``: ``Perception.on_message(OBSTACLE_DISTANCE)``: decode, place with the interpolated pose, separate
  from the map, cluster, track (3 tracks);
* ``react``: ``Perception.react`` with a 10 m path ahead (0.05 m spacing) and the 3 tracks;
* ``latency``: ``scan`` + ``react`` for the scan on which a person first stands on the path: the pure
  core's share of the reaction time (from the message's arrival to the decision);
* the share of the 15 Hz frame period (66.7 ms) that ``scan`` + ``react`` take (a ratio within one run).

Also counted (not timed): the scans between a person stepping onto the path and the HOLD decision, and
between a person starting to walk and the track being classified as a person.

``--closed-loop N`` also runs the closed-loop simulation of ``tests/companion/test_perception_closed_loop``
(a point vehicle on a 10 m straight path at 1 m/s, a person crossing at 1.0-1.4 m/s who sets off within
``--start-max-s``) for seeds 0..N-1 with each sensor and prints the closest approaches.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from companion.perception import ObstacleKind, Perception, Reaction, SensingConfig  # noqa: E402
from mission.geometry import Cylinder  # noqa: E402
from mission.roommap import load_map  # noqa: E402
from tests.companion.perception_raymodel import (  # noqa: E402
    Circle,
    Rect,
    Sensor,
    attitude_msg,
    local_position_msg,
    obstacle_distance_msg,
    scan_cm,
)

RATE_HZ = 15.0
CAMERA = Sensor()


def people_at(t: float) -> list[Circle]:
    """Three people walking back and forth in the living room (x 1-5.5, y 1-7)."""
    def bounce(a: float, b: float, speed: float, t0: float) -> float:
        span = b - a
        s = (speed * (t + t0)) % (2 * span)
        return a + (s if s < span else 2 * span - s)
    return [Circle(4.5, bounce(2.0, 6.5, 1.0, 0.0), 0.25), Circle(bounce(2.5, 5.3, 0.8, 1.0), 2.2, 0.25),
            Circle(5.2, bounce(1.5, 5.0, 1.2, 2.0), 0.25)]


def map_shapes(room_map, z_m: float = 1.2) -> tuple[list[Circle], tuple[Rect, ...]]:
    """The map's obstacles that reach the scan height, as the ray model's circles and boxes."""
    tall = [o for o in room_map.obstacles if o.base_m <= z_m <= o.top_m]
    circles = [Circle(o.center_xy_m[0], o.center_xy_m[1], o.radius_m) for o in tall if isinstance(o, Cylinder)]
    rects = tuple(Rect(o.center_xy_m[0], o.center_xy_m[1], o.size_xy_m[0], o.size_xy_m[1], o.yaw_rad)
                  for o in tall if not isinstance(o, Cylinder))
    return circles, rects


def stream(room_map, n: int):
    """Pose and scan messages of the flight, at 30 Hz poses and 15 Hz scans (FC clock = companion clock)."""
    size = room_map.size_m[:2]
    walls, rects = map_shapes(room_map)
    frames = []
    for k in range(n):
        t = 1.0 + k / RATE_HZ
        x = 1.2 + 0.5 * ((k / RATE_HZ) % 6.0)  # fly east 3 m, jump back: stays in the living room
        pos = (x, 4.0, 1.2)
        poses = [(local_position_msg(t - d, x - 0.5 * d, 4.0, 1.2), attitude_msg(t - d, 0.0)) for d in (1 / 30, 0.0)]
        cm = scan_cm(pos[0], pos[1], 0.0, CAMERA, size, walls + people_at(t), rects=rects)
        frames.append((t, pos, poses, obstacle_distance_msg(cm, CAMERA, t)))
    return frames


def run_once(room_map, frames, path_len_m: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    p = Perception(room_map, SensingConfig())
    scan_us, react_us = [], []
    for t, pos, poses, msg in frames:
        for lp, att in poses:
            p.on_message(lp, t)
            p.on_message(att, t)
        t0 = time.thread_time_ns()
        p.on_message(msg, t)
        t1 = time.thread_time_ns()
        path = np.column_stack([np.linspace(pos[0], pos[0] + path_len_m, int(path_len_m / 0.05) + 1),
                                np.full(int(path_len_m / 0.05) + 1, pos[1]), np.full(int(path_len_m / 0.05) + 1, 1.2)])
        p.react(t, pos, (0.5, 0.0, 0.0), path, 1.0)
        t2 = time.thread_time_ns()
        scan_us.append((t1 - t0) / 1e3)
        react_us.append((t2 - t1) / 1e3)
    return np.array(scan_us), np.array(react_us)


def first_sight_latency(room_map, repeats: int) -> tuple[float, int]:
    """µs of scan + react on the scan where a person first stands on the path, and scans until HOLD."""
    size = room_map.size_m[:2]
    walls, rects = map_shapes(room_map)
    best, scans_to_hold = np.inf, -1
    for _ in range(repeats):
        p = Perception(room_map, SensingConfig())
        path = np.array([[1.5, 2.8, 1.2], [5.5, 2.8, 1.2]])
        for k in range(30):
            t = 1.0 + k / RATE_HZ
            p.on_message(local_position_msg(t, 1.5, 2.8, 1.2), t)
            p.on_message(attitude_msg(t, 0.0), t)
            person = [Circle(2.6, 2.8, 0.25)] if k >= 15 else []  # steps onto the path 1.1 m ahead
            msg = obstacle_distance_msg(scan_cm(1.5, 2.8, 0.0, CAMERA, size, walls + person, rects=rects), CAMERA, t)
            t0 = time.thread_time_ns()
            p.on_message(msg, t)
            d = p.react(t, (1.5, 2.8, 1.2), (0.0, 0.0, 0.0), path, 1.0)
            dt = (time.thread_time_ns() - t0) / 1e3
            if d.action is Reaction.HOLD and k >= 15:
                best = min(best, dt)
                scans_to_hold = k - 15 + 1
                break
    return best, scans_to_hold


def scans_to_person(room_map) -> int:
    """Scans from a person starting to walk (1.2 m/s across the view) to the track's PERSON class."""
    size = room_map.size_m[:2]
    walls, rects = map_shapes(room_map)
    p = Perception(room_map, SensingConfig())
    for k in range(60):
        t = 1.0 + k / RATE_HZ
        p.on_message(local_position_msg(t, 1.5, 2.8, 1.2), t)
        p.on_message(attitude_msg(t, 0.0), t)
        y = 1.8 + 1.2 * max(0.0, (k - 15) / RATE_HZ)
        cm = scan_cm(1.5, 2.8, 0.0, CAMERA, size, walls + [Circle(4.5, y, 0.25)], rects=rects)
        p.on_message(obstacle_distance_msg(cm, CAMERA, t), t)
        if k >= 15 and any(tr.kind is ObstacleKind.PERSON for tr in p.tracks):
            return k - 15 + 1
    return -1


def _loop_run(job: tuple[str, int, float]):
    from tests.companion.test_perception_closed_loop import CAMERA as LOOP_CAMERA
    from tests.companion.test_perception_closed_loop import LIDAR_360, run

    name, seed, start_max_s = job
    return run(seed, LIDAR_360 if name == "lidar360" else LOOP_CAMERA, SensingConfig(), start_max_s=start_max_s)


def closed_loop(n: int, start_max_s: float, workers: int) -> dict[str, dict[str, float]]:
    from multiprocessing import Pool

    cfg = SensingConfig()
    out = {}
    for name in ("lidar360", "camera87"):
        with Pool(workers) as pool:
            runs = pool.map(_loop_run, [(name, seed, start_max_s) for seed in range(n)])
        surf = [o.min_surface_m for o in runs]
        appr = [o.min_surface_approaching_m for o in runs]
        times = [o.reached_goal_s for o in runs if o.reached_goal_s is not None]
        row = {"seeds": n, "min_surface_m": min(surf), "min_surface_approaching_m": min(appr),
               "violations": sum(s < 0.35 or a < 0.35 + cfg.person_clearance_m
                                 for s, a in zip(surf, appr, strict=True)),
               "reached": len(times), "time_to_goal_p50_s": float(np.median(times)) if times else float("nan"),
               "time_to_goal_max_s": max(times) if times else float("nan"),
               "retreats": sum(Reaction.RETREAT in o.actions for o in runs)}
        out[name] = row
        print(f"  closed loop {name}, start within {start_max_s:g} s: {n} seeds, closest {row['min_surface_m']:.3f} m, "
              f"closest while approaching "
              f"{row['min_surface_approaching_m']:.3f} m, violations {row['violations']}, reached {row['reached']}, "
              f"10 m in p50 {row['time_to_goal_p50_s']:.1f} s / max {row['time_to_goal_max_s']:.1f} s, "
              f"retreats in {row['retreats']}")
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=str(ROOT / "config/rooms/apartment.yaml"))
    ap.add_argument("--scans", type=int, default=600)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", default=None)
    ap.add_argument("--closed-loop", type=int, default=0, metavar="N", help="closed-loop seeds per sensor")
    ap.add_argument("--start-max-s", type=float, default=1.5, help="closed loop: the person sets off within this")
    ap.add_argument("--workers", type=int, default=1, help="closed loop: processes")
    args = ap.parse_args()
    room_map = load_map(args.map)
    frames = stream(room_map, args.scans)
    best = None
    for _ in range(args.repeats):
        scan_us, react_us = run_once(room_map, frames)
        if best is None or np.median(scan_us + react_us) < np.median(best[0] + best[1]):
            best = (scan_us, react_us)
    assert best is not None
    scan_us, react_us = best
    latency_us, to_hold = first_sight_latency(room_map, args.repeats)
    to_person = scans_to_person(room_map)
    rows = {
        "scan_us": {"p50": float(np.median(scan_us)), "p95": float(np.percentile(scan_us, 95))},
        "react_us": {"p50": float(np.median(react_us)), "p95": float(np.percentile(react_us, 95))},
        "first_sight_latency_us": latency_us,
        "frame_share_p50": float(np.median(scan_us + react_us)) / (1e6 / RATE_HZ),
        "scans_to_hold": to_hold,
        "scans_to_person_class": to_person,
        "scans": args.scans, "repeats": args.repeats, "map": Path(args.map).name,
        "python": platform.python_version(), "machine": platform.machine(),
    }
    print(f"perception core, {args.map}: {args.scans} scans x {args.repeats} runs (best), thread CPU time")
    print(f"  scan  (decode+place+separate+cluster+track): p50 {rows['scan_us']['p50']:8.0f} us   "
          f"p95 {rows['scan_us']['p95']:8.0f} us")
    print(f"  react (10 m path, 3 tracks):                 p50 {rows['react_us']['p50']:8.0f} us   "
          f"p95 {rows['react_us']['p95']:8.0f} us")
    print(f"  first-sight latency (scan + react -> HOLD):      {latency_us:8.0f} us   "
          f"({to_hold} scan(s) from stepping onto the path to HOLD)")
    print(f"  share of the 15 Hz frame (p50):                  {100 * rows['frame_share_p50']:8.2f} %")
    print(f"  scans from starting to walk to the PERSON class: {to_person}")
    if args.closed_loop:
        rows["closed_loop"] = closed_loop(args.closed_loop, args.start_max_s, args.workers)
        rows["closed_loop_start_max_s"] = args.start_max_s
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
