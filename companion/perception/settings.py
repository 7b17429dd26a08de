"""Sensing parameters: one frozen :class:`SensingConfig`, validated once from a mapping.

Every problem is a :class:`SensingConfigError` whose text is one line naming the source, the key and the
value (``companion.yaml: sensing.timeout_s: must be > 0 (got -1)``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any


class SensingConfigError(ValueError):
    """A bad sensing parameter; ``str`` is one line: source, key, what is wrong, the value."""


@dataclass(frozen=True)
class SensingConfig:
    """Perception and reaction parameters (SI units; angles in the names).

    Timing: ``timeout_s`` without any scan is a failsafe (hold, then land); a scan older than ``stale_s``
    no longer counts as data for the direction of travel (creep). Governor: the free distance ahead ``d``
    must stay above ``stop_margin_m + v (sensor_delay_s + control_delay_s) + v^2 / (2 brake_accel_m_s2)``.
    """

    timeout_s: float = 2.0
    stale_s: float = 0.5
    blocked_timeout_s: float = 30.0
    blocked_action: str = "dock"  # dock | land: what to do after blocked_timeout_s
    person_clearance_m: float = 0.5  # beyond the vehicle's own clearance (0.35 m)
    stop_margin_m: float = 0.2
    sensor_delay_s: float = 0.2
    control_delay_s: float = 0.2
    brake_accel_m_s2: float = 1.0
    creep_speed_m_s: float = 0.2
    hold_speed_m_s: float = 0.05  # a governed speed below this is a hold
    resume_clear_s: float = 1.0  # the way must stay clear this long before going on after a hold
    resume_margin_m: float = 0.3  # ... with this much free distance beyond the stopping distance
    explained_tolerance_m: float = 0.15  # a return this close to a mapped surface is the map's (the floor)
    explained_tolerance_max_m: float = 0.3  # ... widened by the measured residual noise at most to this
    noise_sigmas: float = 4.0  # the widened tolerance: |median| + this many sigmas of the residuals
    vertical_band_m: float = 0.5  # mapped obstacles this far above/below the scan plane still explain
    cluster_gap_m: float = 0.4  # returns closer than this belong to one obstacle
    min_cluster_points: int = 1
    confirm_scans: int = 3  # a track counts (for reactions) once seen in this many scans in a row
    gate_m: float = 0.6  # association distance beyond the predicted position
    alpha: float = 0.5  # alpha-beta filter gains
    beta: float = 0.17
    moving_speed_m_s: float = 0.5  # faster than this (filtered) is moving
    moving_confirm_updates: int = 3  # consecutive moving updates before a track counts as seen moving
    person_max_width_m: float = 0.9  # a never-moved cluster this narrow may be a standing person
    person_radius_m: float = 0.3  # a person-like track is at least this big (a scan sees less than all of it)
    static_confirm_s: float = 2.0  # a never-moved obstacle seen this long is replanned around
    miss_margin_m: float = 0.3  # the sensor sees this far past a predicted obstacle: a miss
    expire_misses: int = 3  # consecutive misses in view before a track is dropped
    memory_s: float = 10.0  # a track out of view is kept this long after it was last seen
    coast_s: float = 2.0  # a moving track out of view is extrapolated at most this long
    person_horizon_s: float = 2.0  # a moving person's path is swept this far ahead in time
    retreat_distance_m: float = 1.0
    retreat_closing_m_s: float = 0.2  # a person approaching faster than this triggers a retreat
    replan_inflation_m: float = 0.1  # added to a cluster's radius (position uncertainty) when replanning
    lookahead_m: float = 8.0  # how far along the path the governor looks
    watch_range_m: float = 3.0  # holding or backing away: the nose turns to the nearest person this close (0: off)
    sensor_forward_m: float = 0.0  # sensor position ahead of the vehicle centre, body frame
    pose_max_extrapolation_s: float = 0.2

    @property
    def reaction_time_s(self) -> float:
        return self.sensor_delay_s + self.control_delay_s

    @staticmethod
    def from_dict(data: Any, source: str = "<memory>", section: str = "sensing") -> SensingConfig:
        """Validate a mapping (the ``sensing:`` section of a config) into a :class:`SensingConfig`."""
        if data is None:
            return SensingConfig()
        if not isinstance(data, dict):
            raise SensingConfigError(f"{source}: {section}: must be a mapping (got {data!r})")
        types = {f.name: str(f.type) for f in fields(SensingConfig)}
        values: dict[str, Any] = {}
        for key, value in data.items():
            where = f"{source}: {section}.{key}"
            if key not in types:
                raise SensingConfigError(f"{where}: unknown key (expected one of {', '.join(types)})")
            if types[key] == "str":
                if value not in _CHOICES[key]:
                    raise SensingConfigError(f"{where}: must be one of {', '.join(_CHOICES[key])} (got {value!r})")
                values[key] = value
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(float(value)):
                raise SensingConfigError(f"{where}: must be a finite number (got {value!r})")
            if types[key] == "int":
                if not isinstance(value, int) or value < 1:
                    raise SensingConfigError(f"{where}: must be an integer >= 1 (got {value!r})")
                values[key] = value
                continue
            number = float(value)
            low, high, low_open = _RANGES.get(key, (0.0, math.inf, True))
            if number < low or number > high or (low_open and number <= low):
                bound = f"> {low:g}" if low_open else f">= {low:g}"
                text = f"must be {bound}" + (f" and <= {high:g}" if math.isfinite(high) else "")
                raise SensingConfigError(f"{where}: {text} (got {value!r})")
            values[key] = number
        config = replace(SensingConfig(), **values)
        if config.explained_tolerance_max_m < config.explained_tolerance_m:
            raise SensingConfigError(f"{source}: {section}.explained_tolerance_max_m: must be >= "
                                     f"explained_tolerance_m ({config.explained_tolerance_m:g}) "
                                     f"(got {config.explained_tolerance_max_m!r})")
        if config.stale_s > config.timeout_s:
            raise SensingConfigError(f"{source}: {section}.stale_s: must be <= timeout_s "
                                     f"({config.timeout_s:g}) (got {config.stale_s!r})")
        return config


_CHOICES = {"blocked_action": ("dock", "land")}
# key -> (low, high, low bound open)
_RANGES: dict[str, tuple[float, float, bool]] = {
    "person_clearance_m": (0.0, 5.0, False),
    "stop_margin_m": (0.0, 5.0, False),
    "sensor_delay_s": (0.0, 5.0, False),
    "control_delay_s": (0.0, 5.0, False),
    "creep_speed_m_s": (0.0, 0.2, True),  # the rule: creep at most 0.2 m/s without data ahead
    "hold_speed_m_s": (0.0, 0.2, True),
    "explained_tolerance_m": (0.0, 1.0, False),
    "explained_tolerance_max_m": (0.0, 1.0, False),
    "noise_sigmas": (0.0, 10.0, False),
    "vertical_band_m": (0.0, 5.0, False),
    "alpha": (0.0, 1.0, True),
    "beta": (0.0, 2.0, True),
    "resume_margin_m": (0.0, 5.0, False),
    "person_radius_m": (0.0, 2.0, False),
    "replan_inflation_m": (0.0, 2.0, False),
    "sensor_forward_m": (-1.0, 1.0, False),
    "pose_max_extrapolation_s": (0.0, 2.0, False),
    "watch_range_m": (0.0, 20.0, False),  # 0: the nose never turns to a person
}
