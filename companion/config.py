"""The companion configuration: parsed and validated once, at the edge, into frozen dataclasses.

Errors are :class:`ConfigError` with a one-line ``str`` naming the file, the key path and the value
(``config/companion.yaml: setpoints.rate_hz: must be between 2 and 100 (got 500)``); the CLI exits 2.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from companion.perception.settings import SensingConfig, SensingConfigError
from mission.safety import PROFILES, SafetyProfile
from mission.vehicle import Vehicle, VehicleError, default_vehicle, load_vehicle


class ConfigError(Exception):
    pass


@dataclass(frozen=True)
class LinkConfig:
    connect: str = "udpin:127.0.0.1:14540"
    dialect: str = "auto"  # px4 | ardupilot | auto (from the HEARTBEAT autopilot id)
    signing_key: str | None = None  # path of a file with 64 hex characters
    system_id: int = 1
    component_id: int = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
    connect_timeout_s: float = 30.0
    heartbeat_timeout_s: float = 3.0


@dataclass(frozen=True)
class FrameConfig:
    origin_m: tuple[float, float, float] | None = None  # pins the room position of the FC's local origin
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class MissionConfig:
    map: str | None = None  # default map for `companion run`
    hover_s: float = 3.0
    arrival_radius_m: float = 0.3
    armable_deadline_s: float = 60.0  # a real ArduPilot needs ~45 s after boot
    arm_deadline_s: float = 20.0
    takeoff_deadline_s: float = 30.0
    land_deadline_s: float = 60.0
    settle_deadline_s: float = 10.0  # to reach the place within arrival_radius_m after the trajectory ends
    takeoff_speed_m_s: float = 0.5
    land_speed_m_s: float = 0.4


@dataclass(frozen=True)
class SetpointConfig:
    rate_hz: float = 20.0
    yaw: str = "fixed"  # fixed | path
    yaw_deg: float | None = None  # fixed yaw, room frame CCW from east; None keeps the heading at takeoff
    pre_stream_s: float = 1.0
    realtime_priority: int = 10  # SCHED_FIFO priority of the streamer thread if permitted (0: never try)
    # how long a thread may hold the interpreter lock before another that waits gets it (CPython's
    # sys.setswitchinterval, 5 ms by default): the streamer and the reaction wait at most about this long.
    # Measured (bench/web_jitter.py --isolate, 17 Dec): setpoint interval p99 0.6-1.7 ms at 1 ms, 0.17-0.25 ms
    # at 0.2 ms, with the daemon's CPU no higher
    gil_switch_interval_ms: float = 0.2


@dataclass(frozen=True)
class PlannerSettings:
    algorithm: str = "wca-hs"
    population: int = 50
    iterations: int = 1000
    hs_iterations: int = 100
    waypoints: int | None = None
    seed: int = 0
    replan_iterations: int = 200  # in flight: must finish within ~1 s
    replan_hs_iterations: int = 50


@dataclass(frozen=True)
class SafetyConfig:
    profile: str = "normal"
    tracking_error_max_m: float = 1.0
    lookahead_s: float = 1.0
    breach_tolerance_m: float = 0.08  # of the 0.10 m buffer: a prediction this deep is a near-contact
    telemetry_timeout_s: float = 1.0
    battery_land_pct: float = 10.0  # in flight: below this, land now
    battery_min_v: float | None = None
    # the voltage must stay below battery_min_v this long (s) to trip: a full pack sags under the takeoff's
    # load for a moment (10.92 V on an 11.1 V pack at 10x). ArduPilot's BATT_LOW_TIMER is 10 s; PX4 filters it
    battery_low_hold_s: float = 2.0
    max_replans: int = 3
    person_clearance_m: float = 0.5  # beyond the vehicle's 0.35 m, around people (sensing)
    # from the vehicle file (vehicle.file), not settable here: one model for planner, SITL and companion
    battery_reserve_pct: float = field(default_factory=lambda: default_vehicle().battery.reserve_pct)
    battery_capacity_wh: float = field(default_factory=lambda: default_vehicle().battery.energy_j / 3600.0)
    hover_power_w: float = field(default_factory=lambda: default_vehicle().hover_power_w)

    @property
    def safety_profile(self) -> SafetyProfile:
        return PROFILES[self.profile]


@dataclass(frozen=True)
class SensingSettings:
    """The ``sensing:`` section: the switch, the optional extra sensor input, and the perception parameters.

    ``enabled`` false (the default) flies exactly as without a sensor. ``connect``: an extra MAVLink input
    (e.g. ``udpin:127.0.0.1:14600``) for a sensor process on the companion; its OBSTACLE_DISTANCE and
    DISTANCE_SENSOR messages (any component) are used and, with ``forward``, sent on to the flight controller.
    ``scan_clock``: ``message`` (a scan's ``time_usec`` is on the flight controller's boot clock) or
    ``arrival`` (stamp scans with their arrival time minus the sensor delay).
    """

    enabled: bool = False
    connect: str | None = None
    forward: bool = True
    scan_clock: str = "message"
    perception: SensingConfig = SensingConfig()  # every other key; person_clearance_m comes from safety


_SENSING_OWN = {"enabled": bool, "connect": str, "forward": bool, "scan_clock": str}


@dataclass(frozen=True)
class VehicleConfig:
    file: str | None = None  # the vehicle model (mission/vehicle.py); None: the project's config/vehicle.yaml


@dataclass(frozen=True)
class ControlConfig:
    socket: str | None = None


@dataclass(frozen=True)
class MqttConfig:
    """Home Assistant over MQTT (companion/mqtt/); off while ``host`` is None."""

    host: str | None = None
    port: int = 1883
    username: str | None = None
    password_file: str | None = None  # a file holding the password (first line), mode 0600
    tls: bool = False  # TLS to the broker, checked against the system's CA store (or ca_file)
    ca_file: str | None = None  # a PEM CA bundle for a broker with a private CA (implies tls)
    discovery_prefix: str = "homeassistant"
    base_topic: str = "assistant_drone"


@dataclass(frozen=True)
class LogsConfig:
    dir: str = "logs"


@dataclass(frozen=True)
class WebConfig:
    """The household's page (docs/web.md): ``listen: null`` turns it off; a LAN address must be written here."""

    listen: str | None = "127.0.0.1:8080"  # HOST:PORT
    token_file: str | None = None  # default: $STATE_DIRECTORY/web-token or ~/.local/state/companion/web-token


@dataclass(frozen=True)
class Config:
    link: LinkConfig = LinkConfig()
    frame: FrameConfig = FrameConfig()
    mission: MissionConfig = MissionConfig()
    setpoints: SetpointConfig = SetpointConfig()
    planner: PlannerSettings = PlannerSettings()
    safety: SafetyConfig = SafetyConfig()
    control: ControlConfig = ControlConfig()
    logs: LogsConfig = LogsConfig()
    vehicle: VehicleConfig = VehicleConfig()
    sensing: SensingSettings = SensingSettings()
    web: WebConfig = WebConfig()
    mqtt: MqttConfig = MqttConfig()
    source: str = "<defaults>"
    vehicle_model: Vehicle = field(default_factory=default_vehicle)  # loaded from vehicle.file

    def control_socket_path(self) -> str:
        if self.control.socket:
            return self.control.socket
        runtime = os.environ.get("RUNTIME_DIRECTORY")
        if runtime:
            return str(Path(runtime.split(":")[0]) / "control.sock")
        return f"/tmp/companion-{os.getuid()}/control.sock"

    def web_token_path(self) -> str:
        if self.web.token_file:
            return self.web.token_file
        state = os.environ.get("STATE_DIRECTORY")
        if state:
            return str(Path(state.split(":")[0]) / "web-token")
        return str(Path.home() / ".local" / "state" / "companion" / "web-token")


_SECTIONS: dict[str, type] = {
    "link": LinkConfig, "frame": FrameConfig, "mission": MissionConfig, "setpoints": SetpointConfig,
    "planner": PlannerSettings, "safety": SafetyConfig, "control": ControlConfig, "logs": LogsConfig,
    "vehicle": VehicleConfig, "web": WebConfig, "mqtt": MqttConfig,
}
# keys that now come from the vehicle file: a clear error instead of two disagreeing numbers
_MOVED = {("safety", "battery_reserve_pct"): "battery.reserve_pct",
          ("safety", "battery_capacity_wh"): "battery.capacity_mah and battery.voltage_curve",
          ("safety", "hover_power_w"): "the rotor, motor and avionics model"}
# YAML key -> dataclass field where they differ
_RENAMES = {("frame", "origin"): "origin_m"}

_RANGES: dict[tuple[str, str], tuple[float, float]] = {
    ("setpoints", "rate_hz"): (2.0, 100.0),
    ("setpoints", "pre_stream_s"): (1.0, 10.0),
    ("setpoints", "realtime_priority"): (0, 99),
    ("setpoints", "gil_switch_interval_ms"): (0.1, 10.0),
    ("link", "system_id"): (1, 255),
    ("link", "component_id"): (1, 255),
    ("safety", "battery_land_pct"): (0.0, 100.0),
    ("safety", "battery_low_hold_s"): (0.0, 60.0),
    ("planner", "population"): (2, 10000),
    ("planner", "iterations"): (1, 100000),
    ("planner", "hs_iterations"): (0, 100000),
    ("planner", "replan_iterations"): (1, 100000),
    ("planner", "replan_hs_iterations"): (0, 100000),
    ("mission", "arrival_radius_m"): (0.01, 5.0),
    ("safety", "person_clearance_m"): (0.0, 5.0),
    ("mqtt", "port"): (1, 65535),
}
_CHOICES = {
    ("link", "dialect"): ("auto", "px4", "ardupilot"),
    ("setpoints", "yaw"): ("fixed", "path"),
    ("safety", "profile"): tuple(PROFILES),
    ("planner", "algorithm"): ("wca-hs", "wca", "hs", "fa", "cs", "ga", "de", "aco", "abc"),
}


def load_config(path: str | Path) -> Config:
    source = str(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{source}: not valid YAML{where}") from None
    return parse_config(data or {}, source)


def parse_config(data: Any, source: str = "<memory>") -> Config:
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: top level must be a mapping (got {type(data).__name__})")
    sections: dict[str, Any] = {}
    for key, raw in data.items():
        if key == "sensing":
            continue
        if key not in _SECTIONS:
            raise ConfigError(f"{source}: {key}: unknown section (expected one of "
                              f"{', '.join([*_SECTIONS, 'sensing'])})")
        if raw is None:
            raw = {}
        if not isinstance(raw, dict):
            raise ConfigError(f"{source}: {key}: must be a mapping (got {raw!r})")
        sections[key] = _section(source, key, _SECTIONS[key], raw)
    if "mqtt" in sections:
        _check_mqtt(source, sections["mqtt"])
    vehicle_file = sections.get("vehicle", VehicleConfig()).file
    try:
        vehicle = default_vehicle() if vehicle_file is None else load_vehicle(vehicle_file)
    except VehicleError as exc:
        raise ConfigError(f"{source}: vehicle.file: {exc}") from None
    web = sections.get("web")
    if web is not None and web.listen is not None:
        parse_listen(web.listen, f"{source}: web.listen")
    safety = sections.get("safety", SafetyConfig())
    sections["safety"] = replace(safety, battery_reserve_pct=vehicle.battery.reserve_pct,
                                 battery_capacity_wh=vehicle.battery.energy_j / 3600.0,
                                 hover_power_w=vehicle.hover_power_w)
    sensing = parse_sensing(data.get("sensing"), source, sections["safety"].person_clearance_m)
    return Config(**sections, sensing=sensing, source=source, vehicle_model=vehicle)


def parse_sensing(raw: Any, source: str, person_clearance_m: float) -> SensingSettings:
    """The ``sensing:`` section: its own keys here, the perception keys through ``SensingConfig.from_dict``."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: sensing: must be a mapping (got {raw!r})")
    own: dict[str, Any] = {}
    rest: dict[str, Any] = {}
    for key, value in raw.items():
        if key == "person_clearance_m":
            raise ConfigError(f"{source}: sensing.person_clearance_m: set it as safety.person_clearance_m "
                              f"(got {value!r})")
        if key not in _SENSING_OWN:
            rest[key] = value
            continue
        where = f"sensing.{key}"
        if key == "connect" and value is None:
            continue
        own[key] = _coerce(source, where, _SENSING_OWN[key].__name__, value)
    if own.get("scan_clock", "message") not in ("message", "arrival"):
        raise ConfigError(f"{source}: sensing.scan_clock: must be one of message, arrival "
                          f"(got {own['scan_clock']!r})")
    try:
        perception = SensingConfig.from_dict({**rest, "person_clearance_m": person_clearance_m}, source)
    except SensingConfigError as exc:
        text = str(exc).replace("sensing.person_clearance_m", "safety.person_clearance_m")
        raise ConfigError(text) from None
    return SensingSettings(**own, perception=perception)


def parse_listen(text: str, where: str = "web.listen") -> tuple[str, int]:
    """``"127.0.0.1:8080"`` or ``"[::1]:8080"`` -> (host, port); :class:`ConfigError` (one line) otherwise."""
    host, sep, port_text = text.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not sep or not host or not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise ConfigError(f"{where}: must be HOST:PORT with a port 1..65535 (got {text!r})")
    return host, int(port_text)


def _section(source: str, section: str, cls: type, raw: dict[str, Any]) -> Any:
    defaults = cls()
    types = {f.name: f.type for f in fields(cls)}
    values: dict[str, Any] = {}
    for key, value in raw.items():
        name = _RENAMES.get((section, key), key)
        where = f"{section}.{key}"
        if (section, name) in _MOVED:
            raise ConfigError(f"{source}: {where}: moved to the vehicle file (vehicle.file): "
                              f"{_MOVED[(section, name)]} (got {value!r})")
        if name not in types:
            raise ConfigError(f"{source}: {where}: unknown key (expected one of "
                              f"{', '.join(k for k in types if (section, k) not in _MOVED)})")
        values[name] = _coerce(source, where, str(types[name]), value)
        rng = _RANGES.get((section, name))
        if rng is not None and values[name] is not None and not rng[0] <= values[name] <= rng[1]:
            raise ConfigError(f"{source}: {where}: must be between {rng[0]:g} and {rng[1]:g} (got {value!r})")
        choices = _CHOICES.get((section, name))
        if choices is not None and values[name] not in choices:
            raise ConfigError(f"{source}: {where}: must be one of {', '.join(choices)} (got {value!r})")
        if name.endswith(("_s", "_m", "_hz", "_wh", "_w", "_m_s")) and isinstance(values[name], float):
            if values[name] <= 0 and name not in ("yaw_deg",):
                raise ConfigError(f"{source}: {where}: must be > 0 (got {value!r})")
    return replace(defaults, **values)


def _check_mqtt(source: str, mqtt: MqttConfig) -> None:
    """Topic roots that MQTT can publish under, and a password only with a user name."""
    for key in ("discovery_prefix", "base_topic"):
        value = getattr(mqtt, key)
        if any(c in value for c in "+#\0") or value.startswith("/") or value.endswith("/") or "//" in value:
            raise ConfigError(f"{source}: mqtt.{key}: must be a topic without wildcards (+ #) and without "
                              f"leading, trailing or double slashes (got {value!r})")
    if mqtt.password_file is not None and mqtt.username is None:
        raise ConfigError(f"{source}: mqtt.password_file: needs mqtt.username (got {mqtt.password_file!r})")


def _coerce(source: str, where: str, type_text: str, value: Any) -> Any:
    def bad(expected: str) -> ConfigError:
        return ConfigError(f"{source}: {where}: must be {expected} (got {value!r})")

    optional = "None" in type_text
    if value is None:
        if optional:
            return None
        raise bad("set")
    if type_text.startswith("tuple"):
        if not isinstance(value, list | tuple) or len(value) != 3:
            raise bad("a list of 3 numbers")
        return tuple(_number(v, bad) for v in value)
    if type_text.startswith("float"):
        return _number(value, bad)
    if type_text.startswith("int"):
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        return value
    if type_text.startswith("str"):
        if not isinstance(value, str) or not value:
            raise bad("a non-empty string")
        return value
    if type_text.startswith("bool"):
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    raise bad(type_text)  # pragma: no cover


def _number(value: Any, bad: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise bad("a number")
    if not math.isfinite(float(value)):
        raise bad("a finite number")
    return float(value)
