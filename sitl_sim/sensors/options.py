"""``sitl-sim`` options for the world and the sensors, and building the suite from them.

Defaults: with ``--world`` the depth camera and the downward rangefinder are on; without it both are
off (``--sensor depth`` turns them on against the map alone), so runs without a world send exactly
what they sent before.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from mission.roommap import RoomMap

from ..argtypes import int_in, number_in
from ..world import World, load_world
from .model import MAV_COMP_ID_PERIPHERAL, ProximityConfig, RangefinderConfig
from .suite import SensorSuite

SENSORS = ("auto", "depth", "lidar360", "none")
RANGEFINDERS = ("auto", "down", "down+up", "none")


_component = int_in(1, 255)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("world and sensors (docs/sensing-sitl.md)")
    g.add_argument("--world", metavar="WORLD.yaml", help="extra obstacles and actors the map does not show")
    g.add_argument("--sensor", choices=SENSORS, default="auto",
                   help="OBSTACLE_DISTANCE source: depth (87 deg forward, 15 Hz), lidar360, none; "
                   "auto = depth with --world, else none")
    g.add_argument("--rangefinder", choices=RANGEFINDERS, default="auto",
                   help="DISTANCE_SENSOR down (and up); auto = down when a proximity sensor is on")
    g.add_argument("--sensor-rate", type=number_in(0.1, 100.0), metavar="HZ",
                   help="proximity scans per simulated second (default 15 depth, 10 lidar360)")
    g.add_argument("--sensor-latency", type=number_in(0.0, 2.0), default=0.05, metavar="S",
                   help="capture to delivery, simulated seconds (default 0.05)")
    g.add_argument("--sensor-noise", type=number_in(0.0, 10.0), default=0.02, metavar="STD",
                   help="Gaussian range noise std, m (default 0.02)")
    g.add_argument("--sensor-dropout", type=number_in(0.0, 1.0), default=0.01, metavar="P",
                   help="probability that a ray returns unknown (65535) (default 0.01)")
    g.add_argument("--sensor-compid", type=_component, default=MAV_COMP_ID_PERIPHERAL, metavar="ID",
                   help="MAVLink component id of the sensors (default 158, MAV_COMP_ID_PERIPHERAL)")


def load_world_option(args: argparse.Namespace, room_map: RoomMap) -> World:
    """The ``--world`` file validated against the map (raises MapError), or an empty world."""
    return load_world(args.world, room_map) if args.world else World()


def build_suite(args: argparse.Namespace, world: World, true_map: RoomMap, vehicle: Any,
                rng: np.random.Generator) -> SensorSuite | None:
    """The sensor suite the options ask for, or None when there is nothing to simulate."""
    sensor = args.sensor
    if sensor == "auto":
        sensor = "depth" if args.world else "none"
    proximity = None
    if sensor != "none":
        common: dict[str, float] = dict(latency_s=args.sensor_latency, noise_std_m=args.sensor_noise,
                                        dropout=args.sensor_dropout)
        if args.sensor_rate is not None:
            common["rate_hz"] = args.sensor_rate
        proximity = (ProximityConfig.depth(**common) if sensor == "depth"
                     else ProximityConfig.lidar360(**common))
    finder = args.rangefinder
    if finder == "auto":
        finder = "down" if proximity is not None else "none"
    rangefinder = None if finder == "none" else RangefinderConfig(up=finder == "down+up")
    if proximity is None and rangefinder is None and not world.actors:
        return None
    names = world.obstacle_names()
    if names:  # the extras follow the map's obstacles in the true map: name their collisions
        vehicle.world.names[len(vehicle.world.names) - len(names):] = names
    return SensorSuite(world, true_map, vehicle, rng, proximity, rangefinder, args.sensor_compid)
