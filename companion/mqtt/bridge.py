"""The MQTT bridge: a paho-mqtt client in its own threads, between a broker and a control Handler.

It talks only to a :class:`companion.control.Handler` (the daemon gives it the executor wrapped in the
command gate): a button press becomes ``commands.parse_request(...)`` -> ``handler.submit(cmd)``; the
sensors come from ``handler.status()``; notifications from ``handler.events`` (the flight-log records).
The map it is given (a callable, read on every tick) names the places: when they change (a place taught,
the map reloaded) the buttons follow without a restart.

Threads: paho's network thread (``loop_start``; it reconnects by itself, waiting 1 s, 2 s, 4 s ... up to
:data:`RECONNECT_MAX_S` between tries) runs the callbacks; the ``mqtt-publish`` thread polls the status
every ``period_s`` and publishes what changed. The mission loop and the setpoint streamer never wait for
either: ``submit`` only queues, event subscribers only put into a bounded queue.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import socket
import ssl
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

from companion.command_gate import HOUSEHOLD_COMMANDS, CommandLog, GatedHandler, TokenBucket
from companion.commands import MissionCommand, RequestError, parse_request
from companion.config import MqttConfig
from companion.control import Handler
from companion.mqtt import discovery, values
from companion.mqtt.topics import PAYLOAD_OFFLINE, PAYLOAD_ONLINE, PAYLOAD_PRESS, Topics, Value, place_id
from companion.status import MissionStatus
from companion.status_words import describe as describe_status
from mission.roommap import RoomMap

log = logging.getLogger(__name__)

RECONNECT_MAX_S = 30
KEEPALIVE_S = 30
QOS = 1
START_TIMEOUT_S = 5.0  # the daemon waits this long for the broker before it goes on without it


class MqttError(Exception):
    """A bridge that cannot start (bad credentials, unreadable password file); ``str`` is one line."""


@dataclass(frozen=True)
class BridgeSettings:
    host: str
    port: int
    topics: Topics
    username: str | None = None
    password: str | None = None
    tls: bool = False
    ca_file: str | None = None

    @property
    def where(self) -> str:
        return f"mqtt {self.host}:{self.port}"


def settings_from_config(cfg: MqttConfig) -> BridgeSettings:
    """The config's ``mqtt:`` section -> settings, with the password read from its file."""
    if cfg.host is None:
        raise MqttError("mqtt.host: not set (the bridge is off)")
    password = None
    if cfg.password_file is not None:
        try:
            lines = Path(cfg.password_file).read_text().splitlines()
        except OSError as exc:
            raise MqttError(f"{cfg.password_file}: mqtt.password_file: cannot read: {exc.strerror}") from None
        if not lines or not lines[0].strip():
            raise MqttError(f"{cfg.password_file}: mqtt.password_file: empty (the password is its first line)")
        password = lines[0].strip()
    return BridgeSettings(cfg.host, cfg.port, Topics(cfg.base_topic, cfg.discovery_prefix), cfg.username,
                          password, cfg.tls or cfg.ca_file is not None, cfg.ca_file)


class MqttBridge:
    def __init__(self, settings: BridgeSettings, handler: Handler, room_map: Callable[[], RoomMap], *,
                 describe: Callable[[MissionStatus], str] = describe_status, period_s: float = 0.5):
        self.settings = settings
        self.topics = settings.topics
        self.handler = handler
        self._room_map = room_map
        self._describe = describe
        self._period_s = period_s
        self._version = discovery.software_version()
        self._records: queue.Queue[dict[str, Any]] = queue.Queue(maxsize=1000)
        self._lock = threading.Lock()
        self._latest: dict[str, str] = {}  # retained value topic -> its value now
        self._published: dict[str, str] = {}  # retained value topic -> last payload sent (cleared on connect)
        self._announced: tuple[str, ...] = ()  # the places whose buttons the broker holds
        self._watch = values.Watch()
        self._stop = threading.Event()
        self._first_connack = threading.Event()
        self._refusal: str | None = None
        self._connected = False
        self._thread: threading.Thread | None = None
        self.client = self._make_client()

    # ------------------------------------------------------------------ life cycle

    def _make_client(self) -> paho.Client:
        s = self.settings
        client = paho.Client(CallbackAPIVersion.VERSION2, client_id=f"{self.topics.node_id}-companion",
                             clean_session=True)
        client.will_set(self.topics.availability, PAYLOAD_OFFLINE, qos=QOS, retain=True)
        if s.username is not None:
            client.username_pw_set(s.username, s.password)
        if s.tls:
            try:
                client.tls_set(ca_certs=s.ca_file, cert_reqs=ssl.CERT_REQUIRED)
            except (OSError, ssl.SSLError) as exc:
                raise MqttError(f"{s.ca_file}: mqtt.ca_file: cannot load: {exc}") from None
        client.reconnect_delay_set(1, RECONNECT_MAX_S)
        client.on_connect = self._on_connect
        client.on_disconnect = self._on_disconnect
        client.on_message = self._on_message
        client.on_connect_fail = self._on_connect_fail
        return client

    def start(self, timeout_s: float = 10.0) -> None:
        """Connect and start the threads. Raises :class:`MqttError` when the broker refuses the login; a broker
        that cannot be reached within ``timeout_s`` is only logged (it is retried in the background)."""
        s = self.settings
        if s.tls:
            check_tls(s, timeout_s)
        try:
            self.client.connect_async(s.host, s.port, KEEPALIVE_S)
        except (OSError, ValueError) as exc:
            raise MqttError(f"{s.where}: {exc}") from None
        self.handler.events.subscribe(self._on_record)
        self.client.loop_start()
        if not self._first_connack.wait(timeout_s):
            log.warning("%s: broker not reachable within %g s; retrying in the background", s.where, timeout_s)
        elif self._refusal is not None:
            self.close()
            raise MqttError(f"{s.where}: the broker refused the connection: {self._refusal}"
                            + (f" (user {s.username!r}; check mqtt.username and mqtt.password_file)"
                               if s.username else " (does it need mqtt.username and mqtt.password_file?)"))
        self._thread = threading.Thread(target=self._run, name="mqtt-publish", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Say ``offline`` (a clean exit does not fire the last will) and disconnect."""
        self._stop.set()
        self.handler.events.unsubscribe(self._on_record)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._connected:
            info = self.client.publish(self.topics.availability, PAYLOAD_OFFLINE, qos=QOS, retain=True)
            with contextlib.suppress(RuntimeError, ValueError):
                info.wait_for_publish(timeout=3.0)
        self.client.disconnect()
        self.client.loop_stop()

    @property
    def connected(self) -> bool:
        return self._connected

    # ------------------------------------------------------------------ paho callbacks (network thread)

    def _on_connect(self, client: paho.Client, _userdata: Any, _flags: Any, reason: Any, _props: Any) -> None:
        if reason.is_failure:
            self._refusal = str(reason)
            log.error("%s: connection refused: %s", self.settings.where, reason)
            self._first_connack.set()
            return
        self._refusal = None
        log.info("%s: connected", self.settings.where)
        client.subscribe([(self.topics.command_filter, QOS), (self._buttons_filter, QOS)])
        places = tuple(self._room_map().places)
        with self._lock:
            old, self._announced = self._announced, places
            self._published.clear()  # the publisher thread sends every value again
        removals = [m for m in discovery.place_changes(self.topics, old, places, self._version) if not m.payload]
        for msg in discovery.discovery_messages(self.topics, places, self._version) + removals:
            client.publish(msg.topic, msg.payload, qos=QOS, retain=msg.retain)
        client.publish(self.topics.availability, PAYLOAD_ONLINE, qos=QOS, retain=True)
        self._connected = True  # announced: the publisher thread may send values now
        self._first_connack.set()

    def _on_connect_fail(self, _client: paho.Client, _userdata: Any) -> None:
        log.warning("%s: cannot connect; retrying", self.settings.where)

    def _on_disconnect(self, _client: paho.Client, _userdata: Any, _flags: Any, reason: Any, _props: Any) -> None:
        self._connected = False
        if not self._stop.is_set():
            log.warning("%s: disconnected (%s); reconnecting", self.settings.where, reason)

    @property
    def _buttons_filter(self) -> str:
        """The retained button configs of this device, read back on connect to remove stale places (a place
        that went away while the daemon was not running)."""
        return self.topics.config("button", "+")

    def _on_message(self, client: paho.Client, _userdata: Any, msg: paho.MQTTMessage) -> None:
        if not msg.topic.startswith(self.topics.base + "/"):
            self._on_config(client, msg)
            return
        payload = msg.payload.decode(errors="replace").strip()
        if payload != PAYLOAD_PRESS:
            log.info("%s: ignored %r on %s (a button sends %s)", self.settings.where, payload, msg.topic,
                     PAYLOAD_PRESS)
            return
        what, reply = self._press(msg.topic)
        log.info("%s: %s -> %s", self.settings.where, what, reply)
        self._set_value(Value.LAST_COMMAND, f"{what}: {reply}"[:255])
        self._flush()

    def _on_config(self, client: paho.Client, msg: paho.MQTTMessage) -> None:
        """A retained button config: cleared when its place is no longer in the map."""
        if not msg.payload:
            return
        current = {f"goto_{place_id(p)}" for p in discovery.goto_places(self._room_map().places)}
        object_id = msg.topic.split("/")[-2]
        if object_id.startswith("goto_") and object_id not in current:
            log.info("%s: removing the button %s (no such place any more)", self.settings.where, object_id)
            client.publish(msg.topic, "", qos=QOS, retain=True)

    def _press(self, topic: str) -> tuple[str, str]:
        """A button's topic -> (what it asked for, "accepted" | "refused: why"); submits through the handler."""
        obj: dict[str, Any]
        if topic == self.topics.return_command:
            obj = {"cmd": "abort"}
        elif topic == self.topics.land_command:
            obj = {"cmd": "land"}
        elif topic.startswith(self.topics.goto_prefix):
            wanted = topic[len(self.topics.goto_prefix):]
            names = {place_id(p): p for p in self._room_map().places}
            if wanted not in names:
                return f"goto {wanted}", "refused: no such place in the map"
            obj = {"cmd": "goto", "place": names[wanted]}
        else:
            return topic, "refused: unknown command topic"
        what = obj["cmd"] + (f" {obj['place']}" if "place" in obj else "")
        try:
            cmd = parse_request(obj)
        except RequestError as exc:
            return what, f"refused: {exc}"
        if not isinstance(cmd, MissionCommand):  # parse_request of these objects gives a command
            return what, "refused: not a mission command"
        reply = self.handler.submit(cmd)
        return what, "accepted" if reply.ok else f"refused: {reply.error}"

    def _on_record(self, record: dict[str, Any]) -> None:  # the emitting thread: never block it
        with contextlib.suppress(queue.Full):
            self._records.put_nowait(record)

    # ------------------------------------------------------------------ the publisher thread

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                self.tick()
            except Exception:  # a bug here must not end the bridge (nor the daemon)
                log.exception("mqtt publisher tick failed")
            self._stop.wait(self._period_s)

    def tick(self) -> None:
        """One round: places, notifications from the new records, the sensors. The status is read after the
        records are taken, so every record taken happened before it."""
        room_map = self._room_map()
        self._sync_places(tuple(room_map.places))
        dock = room_map.dock
        dock_m = (float(dock[0]), float(dock[1]), float(dock[2]))
        happenings = []
        while True:
            try:
                seen = values.read_record(self._records.get_nowait())
            except queue.Empty:
                break
            if seen is not None:
                happenings.append(seen)
        status = self.handler.status()
        if status.target is not None and self._watch.target is None:  # the first mission's place
            self._watch = replace(self._watch, target=status.target)
        for seen in happenings:
            if isinstance(seen, values.Ended):  # a summary comes after the landing: landed_away first
                self._notify(values.step(self._watch, status, dock_m))
                # the result is on the broker before the event that announces it: an automation woken by
                # "aborted" reads the new Last result, not the one before
                self._set_value(Value.LAST_RESULT, values.last_result(seen))
                self._flush()
            self._notify(values.step(self._watch, seen, dock_m))
        self._notify(values.step(self._watch, status, dock_m))
        for which, text in values.sensor_values(status, room_map.places, self._describe).items():
            self._set_value(which, text)
        self._flush()

    def _notify(self, stepped: tuple[values.Watch, tuple[values.Notification, ...]]) -> None:
        self._watch, notifications = stepped
        for n in notifications:
            log.info("%s: event %s: %s", self.settings.where, n.notice.value, n.message)
            self.client.publish(self.topics.event, n.payload(), qos=QOS, retain=False)

    def _sync_places(self, places: tuple[str, ...]) -> None:
        """New buttons for new places, removed ones for places gone (while connected; on_connect does the
        same on every (re)connection)."""
        with self._lock:
            if not self._connected or set(self._announced) == set(places):
                return
            old, self._announced = self._announced, places
        for msg in discovery.place_changes(self.topics, old, places, self._version):
            log.info("%s: place buttons: %s", self.settings.where, msg.topic if msg.payload else f"{msg.topic} removed")
            self.client.publish(msg.topic, msg.payload, qos=QOS, retain=msg.retain)

    def _set_value(self, which: Value, text: str) -> None:
        with self._lock:
            self._latest[self.topics.value(which)] = text

    def _flush(self) -> None:
        """Publish every value that differs from what the broker was last sent (all of them after a connect)."""
        with self._lock:
            if not self._connected:
                return
            changed = {t: v for t, v in self._latest.items() if self._published.get(t) != v}
            self._published.update(changed)
        for topic, text in changed.items():
            self.client.publish(topic, text, qos=QOS, retain=True)


def check_tls(settings: BridgeSettings, timeout_s: float) -> None:
    """One TLS handshake with the broker before paho's thread takes over: a certificate that does not verify
    is a configuration error (``mqtt.ca_file``), reported as one line, not retried for ever in the background
    as an unreachable broker is. A broker that cannot be reached is left to the background retries."""
    s = settings
    context = ssl.create_default_context(cafile=s.ca_file)
    try:
        with socket.create_connection((s.host, s.port), timeout=timeout_s) as raw, \
                context.wrap_socket(raw, server_hostname=s.host):
            return
    except ssl.SSLCertVerificationError as exc:
        raise MqttError(f"{s.where}: TLS: the broker's certificate does not verify ({exc.verify_message}); "
                        f"mqtt.ca_file: {s.ca_file or 'the system CA store'}") from None
    except ssl.SSLError as exc:
        raise MqttError(f"{s.where}: TLS handshake failed ({exc.reason or exc}); is port {s.port} a TLS "
                        "listener (mqtt.tls)?") from None
    except OSError:
        return  # not reachable now: paho retries in the background, and says so


def start_for_daemon(cfg: MqttConfig, inner: Handler, room_map: Callable[[], RoomMap], limiter: TokenBucket,
                     log: CommandLog) -> MqttBridge | None:
    """``companion run``: the bridge on the executor behind the command gate (source ``mqtt``, household
    commands only, the daemon's shared limiter), connected; None when ``mqtt.host`` is not set. Raises
    :class:`MqttError`."""
    if cfg.host is None:
        return None
    gate = GatedHandler(inner, "mqtt", limiter, log, allowed=HOUSEHOLD_COMMANDS)
    bridge = MqttBridge(settings_from_config(cfg), gate, room_map)
    bridge.start(timeout_s=START_TIMEOUT_S)
    return bridge
