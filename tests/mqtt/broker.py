"""A real Mosquitto broker for one test, and an MQTT client that records what it hears.

    with start_broker(tmp_path) as broker:             # anonymous, a free loopback port
    with start_broker(tmp_path, users={"drone": "pw"}):  # password file (mosquitto_passwd), no anonymous

The broker runs from a generated config (no persistence, no service), in its own process group, and is
killed on the way out even when the test fails. Its log is ``tmp_path / "mosquitto.log"``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import paho.mqtt.client as paho
from paho.mqtt.enums import CallbackAPIVersion

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
MOSQUITTO_PASSWD = shutil.which("mosquitto_passwd") or "/usr/bin/mosquitto_passwd"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Broker:
    proc: subprocess.Popen[bytes]
    port: int
    log_path: Path

    def log_text(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def stop(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)


def make_tls_files(folder: Path) -> tuple[Path, Path, Path]:
    """A throw-away CA and a server certificate for 127.0.0.1 signed by it (openssl): (ca, cert, key)."""
    folder.mkdir(parents=True, exist_ok=True)
    ca, ca_key, cert, key, csr = (folder / n for n in ("ca.pem", "ca.key", "server.pem", "server.key", "server.csr"))
    ext = folder / "san.ext"
    ext.write_text("subjectAltName=IP:127.0.0.1\n")

    def run(*args: str) -> None:
        subprocess.run(["openssl", *args], check=True, capture_output=True)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(ca_key), "-out", str(ca), "-days", "2",
        "-subj", "/CN=test CA")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(csr), "-subj", "/CN=127.0.0.1")
    run("x509", "-req", "-in", str(csr), "-CA", str(ca), "-CAkey", str(ca_key), "-CAcreateserial", "-out", str(cert),
        "-days", "2", "-extfile", str(ext))
    return ca, cert, key


@contextlib.contextmanager
def start_broker(tmp_path: Path, users: dict[str, str] | None = None, port: int | None = None,
                 tls: tuple[Path, Path, Path] | None = None) -> Iterator[Broker]:
    """Mosquitto on ``port`` (default: a free one, tried up to five times) of 127.0.0.1; with ``tls`` (ca, cert,
    key from :func:`make_tls_files`) the listener speaks TLS only."""
    assert os.path.exists(MOSQUITTO), "mosquitto is not installed (make test installs it: apt-get install mosquitto)"
    tmp_path.mkdir(parents=True, exist_ok=True)
    lines = ["persistence false", "log_dest stderr", "log_type error", "log_type warning", "log_type notice",
             "log_type information", "user root" if os.geteuid() == 0 else ""]
    if users:
        pw = tmp_path / "mosquitto.passwd"
        pw.write_text("")
        for user, password in users.items():
            subprocess.run([MOSQUITTO_PASSWD, "-b", str(pw), user, password], check=True, capture_output=True)
        lines += ["allow_anonymous false", f"password_file {pw}"]
    else:
        lines += ["allow_anonymous true"]
    if tls is not None:
        lines += [f"cafile {tls[0]}", f"certfile {tls[1]}", f"keyfile {tls[2]}"]
    wanted = port
    for attempt in range(5):
        port = wanted or free_port()
        conf = tmp_path / "mosquitto.conf"
        conf.write_text("\n".join([f"listener {port} 127.0.0.1", *lines]) + "\n")
        log_path = tmp_path / "mosquitto.log"
        with open(log_path, "wb") as log:
            proc = subprocess.Popen([MOSQUITTO, "-c", str(conf)], stdout=log, stderr=log, start_new_session=True)
        broker = Broker(proc, port, log_path)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and proc.poll() is None:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        if proc.poll() is None:
            break
        if attempt == 4 or wanted:
            raise RuntimeError(f"mosquitto did not start: {broker.log_text()}")
    try:
        yield broker
    finally:
        broker.stop()


@dataclass
class Heard:
    topic: str
    payload: str
    retain: bool


@dataclass
class Listener:
    """A plain paho client subscribed to ``topics``; records every message (retained ones included)."""

    port: int
    topics: tuple[str, ...] = ("#",)
    username: str | None = None
    password: str | None = None
    heard: list[Heard] = field(default_factory=list)
    client: Any = None
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _ready: threading.Event = field(default_factory=threading.Event)

    def start(self) -> Listener:
        self.client = paho.Client(CallbackAPIVersion.VERSION2, client_id=f"test-listener-{id(self)}")
        if self.username:
            self.client.username_pw_set(self.username, self.password)
        self.client.on_connect = lambda c, *_: (c.subscribe([(t, 1) for t in self.topics]), self._ready.set())
        self.client.on_message = self._on_message
        self.client.connect("127.0.0.1", self.port, 30)
        self.client.loop_start()
        assert self._ready.wait(10), "the test listener did not connect"
        return self

    def _on_message(self, _c: Any, _u: Any, msg: Any) -> None:
        with self._lock:
            self.heard.append(Heard(msg.topic, msg.payload.decode(), bool(msg.retain)))

    def messages(self, topic: str) -> list[Heard]:
        with self._lock:
            return [h for h in self.heard if h.topic == topic]

    def last(self, topic: str) -> str | None:
        got = self.messages(topic)
        return got[-1].payload if got else None

    def events(self, topic: str) -> list[dict[str, Any]]:
        return [json.loads(h.payload) for h in self.messages(topic)]

    def publish(self, topic: str, payload: str, retain: bool = False) -> None:
        self.client.publish(topic, payload, qos=1, retain=retain).wait_for_publish(5)

    def close(self) -> None:
        if self.client is not None:
            self.client.disconnect()
            self.client.loop_stop()


def retained(port: int, topic_filter: str, settle_s: float = 1.0, **auth: str) -> dict[str, str]:
    """What a fresh subscriber to ``topic_filter`` receives as retained messages (what Home Assistant would
    read on its next start): topic -> payload. Reads until ``settle_s`` passes without a new one."""
    got: dict[str, str] = {}
    last = [time.monotonic()]
    done = threading.Event()

    def on_message(_c: Any, _u: Any, msg: Any) -> None:
        if msg.retain:
            got[msg.topic] = msg.payload.decode()
            last[0] = time.monotonic()

    c = paho.Client(CallbackAPIVersion.VERSION2, client_id=f"test-retained-{time.monotonic_ns()}")
    if auth:
        c.username_pw_set(auth["username"], auth["password"])
    c.on_connect = lambda cl, *_: (cl.subscribe(topic_filter, 1), done.set())
    c.on_message = on_message
    c.connect("127.0.0.1", port, 30)
    c.loop_start()
    try:
        assert done.wait(10), "the retained reader did not connect"
        last[0] = time.monotonic()
        while time.monotonic() - last[0] < settle_s:
            time.sleep(0.05)
    finally:
        c.disconnect()
        c.loop_stop()
    return got
