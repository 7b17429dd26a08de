"""Benchmark: the SITL's cost with the world and sensors on (must stay >= 20x real time).

CPU time per simulated second of the whole endpoint (physics, commander, PX4 default streams) hovering in
the apartment, without sensors and with the world's actors plus the depth camera (15 Hz) or the 360 deg
lidar (10 Hz) and the rangefinders, and the cost of one 72-ray scan against every primitive. One core,
no sockets. Speedups are compared within one run (the machine is shared and noisy).

    .venv/bin/python bench/sitl_sensors.py [--seconds 20] [--repeat 3] [--world config/worlds/...]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.roommap import load_map  # noqa: E402
from sitl_sim.commander import Commander, CommanderConfig  # noqa: E402
from sitl_sim.endpoint import Endpoint  # noqa: E402
from sitl_sim.modes import PX4  # noqa: E402
from sitl_sim.physics.vehicle import QuadrotorVehicle  # noqa: E402
from sitl_sim.sensors.model import ProximityConfig, RangefinderConfig  # noqa: E402
from sitl_sim.sensors.suite import SensorSuite  # noqa: E402
from sitl_sim.world import World, load_world, with_extras  # noqa: E402

FRAME_S = 0.004
ROOT = Path(__file__).resolve().parents[1]


def hovering(map_path: str, world: World, sensor: str | None) -> Endpoint:
    room = load_map(map_path)
    true_map = with_extras(room, world)
    vehicle = QuadrotorVehicle(room_map=true_map, start_position_m=(room.dock[0], room.dock[1], 0.0))
    commander = Commander(vehicle, CommanderConfig(dialect=PX4, estimator_init_s=0.5))
    suite = None
    if sensor is not None:
        proximity = ProximityConfig.depth() if sensor == "depth" else ProximityConfig.lidar360()
        suite = SensorSuite(world, true_map, vehicle, np.random.default_rng(0), proximity,
                            RangefinderConfig(up=True))
    ep = Endpoint(commander, sensing=suite)
    for _ in range(int(1.0 / FRAME_S)):
        ep.step(FRAME_S)
    commander.arm(ep.now_s)
    commander._start_takeoff(ep.now_s, 1.0)
    for _ in range(int(5.0 / FRAME_S)):
        ep.step(FRAME_S)
        ep.take_outgoing()
    assert abs(vehicle.state.position_m[2] - 1.0) < 0.1, "not hovering"
    return ep


def measure(seconds: float, map_path: str, world: World, sensor: str | None) -> tuple[float, float, float]:
    """(CPU s per simulated s of the endpoint, of the sensor suite's steps alone, sensor messages per s)."""
    ep = hovering(map_path, world, sensor)
    suite = ep.sensing
    inside = [0.0]
    if suite is not None:
        step = suite.step

        def timed(endpoint: Endpoint) -> None:
            t = time.process_time()
            step(endpoint)
            inside[0] += time.process_time() - t

        suite.step = timed  # type: ignore[method-assign]
    sent0 = suite.sent if suite is not None else 0
    t0 = time.process_time()
    for _ in range(int(seconds / FRAME_S)):
        ep.step(FRAME_S)
        ep.take_outgoing()
    cpu = time.process_time() - t0
    sent = (suite.sent - sent0) if suite is not None else 0
    return cpu / seconds, inside[0] / seconds, sent / seconds


def scan_cost_us(map_path: str, world: World, sensor: str, n: int = 2000) -> tuple[float, int]:
    """Best-of-5 mean CPU microseconds of one true scan (72 rays x all primitives), and the primitive count."""
    room = load_map(map_path)
    true_map = with_extras(room, world)
    vehicle = QuadrotorVehicle(room_map=true_map, start_position_m=(room.dock[0], room.dock[1], 1.0))
    cfg = ProximityConfig.depth() if sensor == "depth" else ProximityConfig.lidar360()
    suite = SensorSuite(world, true_map, vehicle, np.random.default_rng(0), cfg)
    best = math.inf
    for _ in range(5):
        t0 = time.process_time()
        for k in range(n):
            suite.true_scan_m(0.01 * k, (3.0, 2.5, 1.0), 0.001 * k)
        best = min(best, (time.process_time() - t0) / n)
    return best * 1e6, len(suite.static) + len(world.actors)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per row")
    ap.add_argument("--map", default=str(ROOT / "config" / "rooms" / "apartment.yaml"))
    ap.add_argument("--world", default=str(ROOT / "config" / "worlds" / "apartment-hallway-crossing.yaml"))
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs per row (default 3)")
    args = ap.parse_args()
    world = load_world(args.world, load_map(args.map))
    rows = [("endpoint, no sensors", World(), None),
            ("endpoint + world + depth 15 Hz + rangefinders", world, "depth"),
            ("endpoint + world + lidar360 10 Hz + rangefinders", world, "lidar360")]
    runs: list[list[tuple[float, float, float]]] = [[] for _ in rows]
    for _ in range(args.repeat):  # rows interleaved, so a change of the machine's load hits them all
        for k, (_, w, s) in enumerate(rows):
            runs[k].append(measure(args.seconds, args.map, w, s))
    results = [(name, *min(r)) for (name, _, _), r in zip(rows, runs, strict=True)]
    print(f"sitl_sim sensors benchmark: {args.seconds:g} simulated s per row (best of {args.repeat}), hover, "
          f"one core, world {Path(args.world).name}")
    print(f"{'configuration':50s} {'CPU ms/sim s':>12s} {'vs none':>8s} {'max speedup':>11s} "
          f"{'suite ms/sim s':>14s} {'sensor msgs/s':>13s}")
    base = results[0][1]
    for name, cpu, suite_cpu, msgs in results:
        print(f"{name:50s} {cpu * 1e3:12.1f} {cpu / base:7.2f}x {1.0 / cpu:10.0f}x {suite_cpu * 1e3:14.1f} "
              f"{msgs:13.1f}")
    for sensor in ("depth", "lidar360"):
        us, n = scan_cost_us(args.map, world, sensor)
        print(f"one {sensor} scan (72 rays x {n} primitives): {us:.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
