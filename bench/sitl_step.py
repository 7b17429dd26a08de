"""Benchmark: simulated seconds per wall second of the SITL vehicle step at 1 kHz, next to rotorpy.

Usage (rotorpy is in the optional ``bench`` extra; without it only our rows are printed)::

    python bench/sitl_step.py [--seconds 2] [--repeats 7] [--rotorpy-seconds 1]

Our rows: the full :class:`sitl_sim.physics.vehicle.QuadrotorVehicle` step (RK4 dynamics + cascaded
controller + battery + ground/collision checks) advanced in 4 ms frames like the endpoint does (one state
snapshot per frame), with and without a room map, and the bare RK4 dynamics step. rotorpy rows:
``Multirotor.step`` (scipy ``solve_ivp`` RK45 per step) with and without its ``SE3Control`` controller,
at the same 1 kHz. The best of ``--repeats`` runs is reported; everything runs on one core.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mission.roommap import load_map  # noqa: E402
from sitl_sim.physics.dynamics import make_step  # noqa: E402
from sitl_sim.physics.params import default_params  # noqa: E402
from sitl_sim.physics.vehicle import QuadrotorVehicle  # noqa: E402
from sitl_sim.types import Setpoint  # noqa: E402

HZ = 1000.0
ROOT = Path(__file__).resolve().parents[1]


def best_of(repeats: int, setup: Callable[[], Callable[[], None]]) -> float:
    """Smallest wall time of ``repeats`` runs of the callable returned by ``setup()`` (setup not timed)."""
    best = float("inf")
    for _ in range(repeats):
        run = setup()
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return best


def ours(seconds: float, with_map: bool) -> Callable[[], None]:
    room = load_map(ROOT / "config" / "rooms" / "apartment.yaml") if with_map else None
    start = (3.0, 2.5, 1.0)
    v = QuadrotorVehicle(room_map=room, start_position_m=start, physics_hz=HZ)
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array(start)))
    v.step(1.0)  # settle in hover
    targets = [np.array([3.5, 2.5, 1.2]), np.array(start)]

    def run() -> None:
        for k in range(int(seconds * 250)):
            if k % 500 == 0:
                v.set_setpoint(Setpoint(position_m=targets[(k // 500) % 2]))
            v.step(0.004)

    return run


def ours_dynamics(seconds: float) -> Callable[[], None]:
    p = default_params()
    step = make_step(p)
    w = p.hover_rotor_speed_rad_s
    volts = (p.steady_voltage_v(w),) * 4
    drive = (1.0,) * 4
    wind = (0.0, 0.0, 0.0)
    h = 1.0 / HZ

    def run() -> None:
        s = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, w, w, w, w]
        for _ in range(int(seconds * HZ)):
            s = step(s, volts, drive, wind, h)

    return run


def rotorpy_cases(seconds: float, with_controller: bool) -> Callable[[], None]:
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    vehicle = Multirotor(quad_params)
    controller = SE3Control(quad_params)
    hover = np.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    flat = {"x": np.array([0.5, 0.0, 0.2]), "x_dot": np.zeros(3), "x_ddot": np.zeros(3),
            "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}
    h = 1.0 / HZ

    def run() -> None:
        state = {k: np.array(v, dtype=float) for k, v in vehicle.initial_state.items()}
        state["rotor_speeds"] = np.full(4, hover)
        # slightly above hover: an exactly steady state makes solve_ivp start from tiny steps (slower)
        control = {"cmd_motor_speeds": np.full(4, 1.01 * hover)}
        for k in range(int(seconds * HZ)):
            if with_controller:
                control = controller.update(k * h, state, flat)
            state = vehicle.step(state, control, h)

    return run


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per run of our model")
    ap.add_argument("--rotorpy-seconds", type=float, default=1.0, help="simulated seconds per rotorpy run")
    ap.add_argument("--repeats", type=int, default=7, help="best of this many runs (shared machines are noisy)")
    args = ap.parse_args(argv)

    rows: list[tuple[str, str, float, float]] = []

    def add(name: str, integrator: str, sim_s: float, setup: Callable[[], Callable[[], None]]) -> None:
        wall = best_of(args.repeats, setup)
        rows.append((name, integrator, sim_s / wall, wall / (sim_s * HZ) * 1e6))

    s = args.seconds
    add("sitl_sim QuadrotorVehicle: dynamics + controller + battery", "RK4", s, lambda: ours(s, False))
    add("sitl_sim QuadrotorVehicle, apartment map (collisions on)", "RK4", s, lambda: ours(s, True))
    add("sitl_sim dynamics only", "RK4", s, lambda: ours_dynamics(s))
    note = ""
    try:
        import rotorpy  # noqa: F401
    except ImportError:
        note = "rotorpy is not installed (pip install rotorpy, the bench extra): its rows are missing."
    else:
        r = args.rotorpy_seconds
        add("rotorpy Multirotor.step + SE3Control", "solve_ivp RK45", r, lambda: rotorpy_cases(r, True))
        add("rotorpy Multirotor.step only", "solve_ivp RK45", r, lambda: rotorpy_cases(r, False))

    print(f"Python {platform.python_version()} on {platform.machine()} ({platform.processor() or 'cpu'}), "
          f"one core, 1 kHz steps, best of {args.repeats}\n")
    print("| model | integrator | sim s / wall s | us per 1 kHz step |")
    print("|---|---|---:|---:|")
    for name, integ, speed, us in rows:
        print(f"| {name} | {integ} | {speed:.1f}x | {us:.1f} |")
    if note:
        print(f"\n{note}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
