"""``sitl-sim``: the simulated PX4/ArduPilot flight controller on UDP (design section 7 (docs/design.md)).

Bad arguments, a bad map or a bad signing key: one line on stderr, exit 2. Ready: one line on stderr
("sitl-sim: ready, ...") once both links are bound. SIGINT/SIGTERM: clean exit 0.
"""

from __future__ import annotations

import argparse
import gc
import logging
import sys
from typing import NoReturn

import numpy as np

from mission.errors import MapError
from mission.roommap import load_map
from mission.vehicle import DEFAULT_VEHICLE_FILE, load_vehicle

from . import faults as faults_mod
from .argtypes import int_in, number
from .commander import Commander, CommanderConfig
from .endpoint import Endpoint, Ports
from .faults import FaultPlan, FaultSpecError, displaced_map
from .modes import DIALECTS
from .sensors import options as sensing
from .signing import SigningKeyError, load_key, signing_timestamp_now
from .types import VehicleModel
from .udp import UdpEndpoint
from .world import with_extras

PROG = "sitl-sim"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{PROG}: error: {message}\n")
        raise SystemExit(2)


_positive = number(lambda v: 0 < v <= 1000, "in (0, 1000]")
_nonneg = number(lambda v: 0 <= v < 1e6, ">= 0")
_fraction = number(lambda v: 0 < v <= 1, "in (0, 1]")
_instance = int_in(0, 999)


def build_parser() -> argparse.ArgumentParser:
    doc = faults_mod.__doc__ or ""
    grammar = doc[doc.index("Grammar"):] if "Grammar" in doc else doc
    p = _Parser(prog=PROG, description="Simulated PX4/ArduPilot quadrotor speaking MAVLink 2 over UDP "
                "where PX4 SITL does: API link binds 14580+N and sends to 14540+N, ground-station link "
                "binds 18570+N and sends to 14550 (every instance); system id N+1.",
                epilog="Fault g" + grammar[1:], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", required=True, help="room map YAML (the vehicle starts under its dock)")
    p.add_argument("--vehicle", default=str(DEFAULT_VEHICLE_FILE), metavar="FILE",
                   help="vehicle model YAML: airframe, rotors, motors, battery (default config/vehicle.yaml)")
    p.add_argument("--battery", type=_fraction, default=1.0, metavar="FRACTION",
                   help="state of charge of the pack at start, 0..1 (default 1: full)")
    p.add_argument("--instance", type=_instance, default=0, help="port offset N as PX4 (default 0)")
    p.add_argument("--sysid", type=int_in(1, 255), default=None, metavar="ID",
                   help="MAVLink system id (default N+1, as PX4 SITL)")
    p.add_argument("--gcs-port", type=int_in(1, 65535), default=None, metavar="PORT",
                   help="send the ground-station link here instead of 14550 (tests running side by side)")
    p.add_argument("--speedup", type=_positive, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--dialect", choices=sorted(DIALECTS), default="px4")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC", help="inject a fault (below)")
    p.add_argument("--fault-control", action="store_true",
                   help="accept STATUSTEXT 'fault:SPEC' from clients to add faults at runtime (@T from now)")
    p.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key file (64 hex, mode 0600)")
    p.add_argument("--bind", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--seed", type=int, default=0, help="random seed (noise, packet loss)")
    p.add_argument("--estimator-delay", type=_nonneg, default=2.0, metavar="S",
                   help="simulated seconds until the position estimate is valid (default 2)")
    p.add_argument("--duration", type=_nonneg, default=None, metavar="S",
                   help="exit after S simulated seconds (default: run until SIGINT/SIGTERM)")
    p.add_argument("--realism", choices=["off", "px4-sih"], default="off",
                   help="px4-sih: respond and estimate like PX4 SIH (setpoint lag, takeoff overshoot, a "
                   "drifting estimate seeded from --seed; see docs/px4-sih.md). Default off")
    p.add_argument("--log-level", default="warning", choices=["debug", "info", "warning", "error"])
    sensing.add_arguments(p)
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C before the signal handlers are installed
        sys.stderr.write(f"{PROG}: interrupted\n")
        return 130


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.sysid is None and args.instance > 254:
        parser.error(f"--instance {args.instance} has no default system id (N+1 > 255): give --sysid")
    system_id = args.sysid if args.sysid is not None else args.instance + 1
    logging.basicConfig(level=getattr(logging, args.log_level.upper()), stream=sys.stderr,
                        format=f"{PROG}: %(levelname)s %(name)s: %(message)s")
    try:
        plan = FaultPlan.parse(args.fault)
        room_map = load_map(args.map)
        vehicle_model = load_vehicle(args.vehicle)
        dock = room_map.dock
        world = sensing.load_world_option(args, room_map)
        key = load_key(args.signing_key) if args.signing_key else None
    except (MapError, FaultSpecError, SigningKeyError) as exc:
        sys.stderr.write(f"{PROG}: {exc}\n")
        return 2
    from .physics.params import QuadrotorParams  # the physics is only needed to fly
    from .physics.vehicle import QuadrotorVehicle

    rng = np.random.default_rng(args.seed)
    true_map = with_extras(displaced_map(room_map, *plan.map_offset_m()), world)
    physics = QuadrotorVehicle(params=QuadrotorParams.from_vehicle(vehicle_model, args.battery),
                               room_map=true_map, start_position_m=(dock[0], dock[1], 0.0),
                               rng=np.random.default_rng(args.seed + 1))
    vehicle: VehicleModel = physics
    if args.realism != "off":
        from .estimator import REALISMS, RealisticVehicle

        vehicle = RealisticVehicle(physics, REALISMS[args.realism], np.random.default_rng(args.seed + 3))
    commander = Commander(vehicle, CommanderConfig(dialect=DIALECTS[args.dialect],
                                                   estimator_init_s=args.estimator_delay, system_id=system_id))
    suite = sensing.build_suite(args, world, true_map, physics, np.random.default_rng(args.seed + 2))  # the truth
    endpoint = Endpoint(commander, plan, rng, key, signing_timestamp_now() if key else 0,
                        fault_control=args.fault_control, sensing=suite)
    ports = Ports.for_instance(args.instance, args.gcs_port)
    try:
        udp = UdpEndpoint(endpoint, ports, args.bind, args.speedup)
    except OSError as exc:
        sys.stderr.write(f"{PROG}: cannot bind {args.bind} ports {ports.api_bind}/{ports.gcs_bind}: "
                         f"{exc.strerror or exc}\n")
        return 1
    udp.install_signal_handlers()
    sensors = f"; {suite.describe()}" if suite else ""
    sys.stderr.write(f"{PROG}: ready, API udp {args.bind}:{ports.api_bind} -> {ports.api_peer}, GCS udp "
                     f"{args.bind}:{ports.gcs_bind} -> {ports.gcs_peer}, system {system_id} ({args.dialect}, "
                     f"speedup {args.speedup:g}{', signed' if key else ''}){sensors}\n")
    sys.stderr.flush()
    gc.collect()
    gc.freeze()  # the model, world and dialects: not walked by every full collection while it runs
    udp.run(args.duration)
    logging.getLogger(__name__).info("stats %s", endpoint.stats())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
