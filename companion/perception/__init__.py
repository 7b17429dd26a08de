"""Sensing what the map does not show: the companion's pure perception and reaction core.

Pipeline (each stage a small module, all pure: time comes in as arguments):

``decode``     OBSTACLE_DISTANCE / DISTANCE_SENSOR -> :class:`ObstacleScan` / :class:`RangeReading`
``pose``       LOCAL_POSITION_NED + ATTITUDE -> :class:`PoseHistory`, interpolated at a scan's time
``placement``  scan + pose -> :class:`PlacedScan` (room frame); :class:`MapExplainer` splits off what the map explains
``tracking``   unexplained returns -> clusters -> :class:`Track` (velocity, person / person-sized / object)
``governor``   free distance along the path -> allowed speed (closed form)
``escape``     retreat setpoint, nearest landing spot (checked on the map)
``reaction``   :func:`decide` -> :class:`Decision` (action, reason, detail, speed, setpoint, obstacles)
``pipeline``   :class:`Perception`: the executor's one object (``on_message``, ``react``)

The names below load lazily (PEP 562): ``companion.config`` needs only ``settings``, and importing the whole
pipeline (scipy and all) for every ``companion`` command cost about a second of CPU per process.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_WHERE = {
    "BinState": "decode", "DecodeError": "decode", "ObstacleScan": "decode", "RangeReading": "decode",
    "ScanFrame": "decode", "decode_distance_sensor": "decode", "decode_obstacle_distance": "decode",
    "allowed_speed_m_s": "governor", "stopping_distance_m": "governor",
    "Perception": "pipeline", "ScanResult": "pipeline",
    "MapExplainer": "placement", "PlacedScan": "placement", "place_scan": "placement",
    "Pose": "pose", "PoseHistory": "pose",
    "ACTIONS": "reaction", "Decision": "reaction", "Reaction": "reaction", "ReactionState": "reaction",
    "SenseReason": "reaction", "Situation": "reaction", "as_map_update": "reaction", "decide": "reaction",
    "sensor_timeout": "reaction",
    "SensingConfig": "settings", "SensingConfigError": "settings",
    "ObstacleKind": "tracking", "Track": "tracking", "Tracker": "tracking",
}

__all__ = [
    "ACTIONS", "BinState", "DecodeError", "Decision", "MapExplainer", "ObstacleKind", "ObstacleScan", "Perception",
    "PlacedScan", "Pose", "PoseHistory", "RangeReading", "Reaction", "ReactionState", "ScanFrame", "ScanResult",
    "SenseReason", "SensingConfig", "SensingConfigError", "Situation", "Track", "Tracker", "allowed_speed_m_s",
    "as_map_update", "decide", "decode_distance_sensor", "decode_obstacle_distance", "place_scan", "sensor_timeout",
    "stopping_distance_m",
]
assert sorted(__all__) == sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


if TYPE_CHECKING:
    from companion.perception.decode import (
        BinState,
        DecodeError,
        ObstacleScan,
        RangeReading,
        ScanFrame,
        decode_distance_sensor,
        decode_obstacle_distance,
    )
    from companion.perception.governor import allowed_speed_m_s, stopping_distance_m
    from companion.perception.pipeline import Perception, ScanResult
    from companion.perception.placement import MapExplainer, PlacedScan, place_scan
    from companion.perception.pose import Pose, PoseHistory
    from companion.perception.reaction import (
        ACTIONS,
        Decision,
        Reaction,
        ReactionState,
        SenseReason,
        Situation,
        as_map_update,
        decide,
        sensor_timeout,
    )
    from companion.perception.settings import SensingConfig, SensingConfigError
    from companion.perception.tracking import ObstacleKind, Track, Tracker
