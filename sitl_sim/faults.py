"""Faults on demand: a schedule parsed from ``--fault`` specs or built in Python (pure, simulated time).

Grammar (one fault per spec; ``T`` start and ``D`` duration in simulated seconds)::

    loss:PCT[@T[+D]]         drop PCT % of datagrams, both directions
    latency:MS[@T[+D]]       delay every datagram by MS milliseconds, both directions
    cut:D@T                  link cut (nothing in or out) for D seconds from T
    gust:VX,VY,VZ@T+D        wind gust (room frame ENU, m/s) from T for D seconds
    wind:VX,VY,VZ[@T[+D]]    steady wind (m/s)
    sag:V[@T[+D]]            extra battery voltage drop (V)
    noise:STD[@T[+D]]        Gaussian noise (std, m) on the reported position only
    maperr:DX,DY             true obstacles displaced by (DX, DY) m from the map the companion has
    motor:I[@T[+D]]          motor I (0..3) fails at T (for D seconds, default for ever)
    sensor:silent[@T[+D]]    the sensor component sends nothing
    sensor:frozen[@T[+D]]    the sensor component repeats its last messages (same time stamps)
    sensor:noisy,STD[@T[+D]] extra Gaussian range noise (std, m) on every sensor reading

Without ``@T`` a fault starts at 0; without ``+D`` it lasts for ever. Each fault announces itself with a
STATUSTEXT "fault: ..." when it starts (and "fault: KIND ended").

At runtime: ``Endpoint.add_faults(SPEC, ...)`` from Python; with ``--fault-control`` a client's STATUSTEXT
"fault:SPEC" (its @T counts from receipt); PX4's MAV_CMD_INJECT_FAILURE (420) once SYS_FAILURE_EN = 1:
unit 101 motor (instance 1..4, 0 all), unit 4/6 GPS/VIO (position estimate), type 1 off / 0 restore.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from mission.roommap import RoomMap

KINDS = ("loss", "latency", "cut", "gust", "wind", "sag", "noise", "maperr", "motor", "sensor")
_ARITY = {"loss": 1, "latency": 1, "cut": 1, "gust": 3, "wind": 3, "sag": 1, "noise": 1, "maperr": 2,
          "motor": 1, "sensor": 2}
SENSOR_MODES = ("silent", "frozen", "noisy")  # a sensor fault's values: (mode index, noise std m)


class FaultSpecError(ValueError):
    """A ``--fault`` spec does not follow the grammar; ``str()`` is one line."""


@dataclass(frozen=True)
class Fault:
    kind: str
    values: tuple[float, ...]
    start_s: float = 0.0
    duration_s: float = math.inf

    def active(self, now_s: float) -> bool:
        return self.start_s <= now_s < self.start_s + self.duration_s

    def describe(self) -> str:
        v = ",".join(f"{x:g}" for x in self.values)
        when = f" at t={self.start_s:g}s" if self.start_s > 0 else ""
        dur = f" for {self.duration_s:g}s" if math.isfinite(self.duration_s) else ""
        unit = {"loss": "%", "latency": " ms", "cut": " s", "gust": " m/s", "wind": " m/s", "sag": " V",
                "noise": " m", "maperr": " m", "motor": "", "sensor": ""}[self.kind]
        if self.kind == "cut":
            return f"link cut{when}{dur}"
        if self.kind == "motor":
            return f"motor {int(self.values[0])} failed{when}{dur}"
        if self.kind == "sensor":
            mode = SENSOR_MODES[int(self.values[0])]
            return f"sensor {mode}{f' {self.values[1]:g} m' if mode == 'noisy' else ''}{when}{dur}"
        return f"{self.kind} {v}{unit}{when}{dur}"


def parse_fault(spec: str) -> Fault:
    """Parse one spec (see the module docstring). Raises :class:`FaultSpecError`."""
    kind, sep, rest = spec.strip().partition(":")
    if not sep or kind not in KINDS:
        raise FaultSpecError(f"--fault {spec!r}: expected KIND:VALUES[@T[+D]] with KIND one of "
                             f"{', '.join(KINDS)}")
    values_text, at, when = rest.partition("@")
    if kind == "sensor":
        values_text = _sensor_values(spec, values_text)
    try:
        values = tuple(float(v) for v in values_text.split(","))
        start_s, duration_s = 0.0, math.inf
        if at:
            start_text, plus, dur_text = when.partition("+")
            start_s = float(start_text)
            if plus:
                duration_s = float(dur_text)
    except ValueError:
        raise FaultSpecError(f"--fault {spec!r}: numbers expected") from None
    if len(values) != _ARITY[kind]:
        raise FaultSpecError(f"--fault {spec!r}: {kind} takes {_ARITY[kind]} value(s)")
    if not all(math.isfinite(v) for v in values) or not math.isfinite(start_s) or start_s < 0:
        raise FaultSpecError(f"--fault {spec!r}: values and start time must be finite, start >= 0")
    if not duration_s > 0:
        raise FaultSpecError(f"--fault {spec!r}: duration must be > 0")
    if kind == "cut":
        if not at:
            raise FaultSpecError(f"--fault {spec!r}: cut needs D@T (duration at start time)")
        duration_s = values[0]
        if duration_s <= 0:
            raise FaultSpecError(f"--fault {spec!r}: cut duration must be > 0")
    if kind == "gust" and not (at and math.isfinite(duration_s)):
        raise FaultSpecError(f"--fault {spec!r}: gust needs VX,VY,VZ@T+D")
    if kind == "loss" and not 0 <= values[0] <= 100:
        raise FaultSpecError(f"--fault {spec!r}: loss is a percentage 0..100")
    if kind in ("latency", "noise", "sag") and values[0] < 0:
        raise FaultSpecError(f"--fault {spec!r}: {kind} must be >= 0")
    if kind == "latency" and values[0] > 10000:
        raise FaultSpecError(f"--fault {spec!r}: latency above 10000 ms")
    if kind == "motor" and (values[0] not in (0.0, 1.0, 2.0, 3.0)):
        raise FaultSpecError(f"--fault {spec!r}: motor index is 0..3")
    if kind == "maperr" and at:
        raise FaultSpecError(f"--fault {spec!r}: maperr is static (no @T)")
    if kind == "sensor" and values[1] < 0:
        raise FaultSpecError(f"--fault {spec!r}: sensor noise must be >= 0")
    return Fault(kind, values, start_s, duration_s)


def _sensor_values(spec: str, text: str) -> str:
    """``silent`` / ``frozen`` / ``noisy,STD`` as the numbers ``MODE,STD``."""
    mode, _, std = text.partition(",")
    if mode not in SENSOR_MODES or (mode == "noisy") != bool(std):
        raise FaultSpecError(f"--fault {spec!r}: expected sensor:silent, sensor:frozen or sensor:noisy,STD")
    return f"{SENSOR_MODES.index(mode)},{std or 0}"


@dataclass(frozen=True)
class FaultPlan:
    """All faults of a run; queried with the simulated time."""

    faults: tuple[Fault, ...] = ()

    @classmethod
    def parse(cls, specs: list[str] | tuple[str, ...]) -> FaultPlan:
        return cls(tuple(parse_fault(s) for s in specs))

    def _active(self, kind: str, now_s: float) -> list[Fault]:
        return [f for f in self.faults if f.kind == kind and f.active(now_s)]

    def loss_fraction(self, now_s: float) -> float:
        survive = 1.0
        for f in self._active("loss", now_s):
            survive *= 1.0 - f.values[0] / 100.0
        return 1.0 - survive

    def latency_s(self, now_s: float) -> float:
        return sum(f.values[0] for f in self._active("latency", now_s)) / 1000.0

    def link_cut(self, now_s: float) -> bool:
        return bool(self._active("cut", now_s))

    def wind_m_s(self, now_s: float) -> np.ndarray:
        w = np.zeros(3)
        for f in self._active("wind", now_s) + self._active("gust", now_s):
            w += np.array(f.values)
        return w

    def sag_v(self, now_s: float) -> float:
        return sum(f.values[0] for f in self._active("sag", now_s))

    def noise_std_m(self, now_s: float) -> float:
        return math.sqrt(sum(f.values[0] ** 2 for f in self._active("noise", now_s)))

    def motor_efficiency(self, now_s: float) -> np.ndarray:
        eff = np.ones(4)
        for f in self._active("motor", now_s):
            eff[int(f.values[0])] = 0.0
        return eff

    def sensor_state(self, now_s: float) -> tuple[bool, bool, float]:
        """(silent, frozen, extra range noise std in m) of the sensor component at ``now_s``."""
        active = self._active("sensor", now_s)
        if not active:
            return False, False, 0.0
        modes = {SENSOR_MODES[int(f.values[0])] for f in active}
        std = math.sqrt(sum(f.values[1] ** 2 for f in active))
        return "silent" in modes, "frozen" in modes, std

    def map_offset_m(self) -> tuple[float, float]:
        dx = sum(f.values[0] for f in self.faults if f.kind == "maperr")
        dy = sum(f.values[1] for f in self.faults if f.kind == "maperr")
        return dx, dy

    def started_between(self, t0_s: float, t1_s: float) -> list[Fault]:
        """Faults whose start lies in [t0, t1) (for the "fault: ..." announcement)."""
        return [f for f in self.faults if t0_s <= f.start_s < t1_s]

    def ended_between(self, t0_s: float, t1_s: float) -> list[Fault]:
        return [f for f in self.faults if math.isfinite(f.duration_s)
                and t0_s <= f.start_s + f.duration_s < t1_s]


def displaced_map(room_map: RoomMap, dx_m: float, dy_m: float) -> RoomMap:
    """A copy of ``room_map`` whose obstacles are moved by (dx, dy): the true world under ``maperr``."""
    if dx_m == 0 and dy_m == 0:
        return room_map
    moved = tuple(dataclasses.replace(o, center_xy_m=(o.center_xy_m[0] + dx_m, o.center_xy_m[1] + dy_m))
                  for o in room_map.obstacles)
    return RoomMap(name=room_map.name, size_m=room_map.size_m, obstacles=moved, places=room_map.places,
                   start=room_map.start, goal=room_map.goal, description=room_map.description,
                   source=room_map.source)
