"""The MAVLink link: pymavlink codec on an injected transport, with a reader thread.

What a companion computer needs from its link to a PX4/ArduPilot flight controller:

- its own HEARTBEAT as ``MAV_TYPE_ONBOARD_CONTROLLER`` at 1 Hz (component 191),
- the target found from the autopilot's HEARTBEAT (component 1, addressed explicitly),
- MAVLink 2 signing from a 32-byte key (unsigned HEARTBEAT/RADIO_STATUS accepted, as PX4 does),
- commands with ACK matching, timeout and retries (MAVSDK: 0.5 s, 3 retries), parameter reads,
  SET_MESSAGE_INTERVAL stream requests,
- link quality: loss % from sequence numbers, latency from TIMESYNC,
- reconnection: a failed transport is reopened; when heartbeats come back after a loss the
  ``on_reconnect`` callbacks run (re-request streams),
- a .tlog of everything, both ways (big-endian u64 Unix microseconds + raw packet).

Socket errors are never swallowed: they are logged, counted and reported in :class:`LinkStats`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from companion.clock import Clock, MonotonicClock
from companion.link_stats import LinkStats, LossCounter
from companion.signing import enable_signing, load_signing_key
from companion.tlog import TlogWriter
from companion.transport import LinkError, Transport

log = logging.getLogger(__name__)

MessageListener = Callable[[Any, float], None]

class CommandError(Exception):
    """A command was rejected or never acknowledged (one-line ``str``)."""


class _Writer:
    """File-like object pymavlink's codec writes packed messages to."""

    def __init__(self, link: MavLink):
        self._link = link

    def write(self, data: bytes) -> None:
        self._link._write_raw(bytes(data))


class MavLink:
    """One MAVLink connection to one flight controller."""

    def __init__(
        self,
        transport_factory: Callable[[], Transport],
        *,
        clock: Clock | None = None,
        url: str = "",
        system_id: int = 1,
        component_id: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER,
        signing_key: bytes | None = None,
        signing_link_id: int = 1,
        heartbeat_period_s: float = 1.0,
        heartbeat_timeout_s: float = 3.0,
        loss_window_s: float = 5.0,
    ):
        self.url = url
        self.clock: Clock = clock or MonotonicClock()
        self._factory = transport_factory
        self._transport: Transport | None = None
        self.mav = mavlink.MAVLink(_Writer(self), srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.signing = signing_key is not None
        if signing_key is not None:
            enable_signing(self.mav, signing_key, signing_link_id)
        self.target_system: int | None = None
        self.target_component = 1
        self.autopilot: int | None = None
        self._heartbeat_period_s = heartbeat_period_s
        self._heartbeat_timeout_s = heartbeat_timeout_s
        self._send_lock = threading.Lock()
        self._listeners: list[MessageListener] = []
        self._reconnect_callbacks: list[Callable[[], None]] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._tlog: TlogWriter | None = None
        self._cond = threading.Condition()
        self._acks: dict[int, tuple[int, float]] = {}
        self._params: dict[str, tuple[float, float]] = {}
        self._loss = LossCounter(loss_window_s)
        self._errors = 0
        self._last_error = ""
        self._last_heartbeat_s: float | None = None
        self._heartbeat_lost = False
        self._timesync_sent: dict[int, float] = {}
        self._latency_s: float | None = None

    # ---------------------------------------------------------------- lifecycle

    def start(self) -> None:
        self._open()
        for name, fn in (("mavlink-rx", self._reader), ("mavlink-hb", self._service)):
            t = threading.Thread(target=fn, name=name, daemon=True)
            t.start()
            self._threads.append(t)

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)
        if self._transport is not None:
            self._transport.close()
        if self._tlog is not None:
            self._tlog.close()

    def set_tlog(self, path: str | Path | None) -> None:
        """Start (or stop, with None) recording every packet, both ways, to a .tlog file."""
        old, self._tlog = self._tlog, (TlogWriter(path) if path is not None else None)
        if old is not None:
            old.close()

    def add_listener(self, listener: MessageListener) -> None:
        self._listeners.append(listener)

    def on_reconnect(self, callback: Callable[[], None]) -> None:
        self._reconnect_callbacks.append(callback)

    def _open(self) -> None:
        try:
            self._transport = self._factory()
        except LinkError as exc:
            self._note_error(str(exc))
            self._transport = None

    def _note_error(self, text: str) -> None:
        self._errors += 1
        if text != self._last_error:
            log.warning("link %s: %s", self.url, text)
        self._last_error = text

    # ---------------------------------------------------------------- sending

    def _write_raw(self, data: bytes) -> None:
        if self._tlog is not None:
            self._tlog.write(data)
        transport = self._transport
        if transport is None:
            raise LinkError(f"{self.url}: not connected")
        transport.send(data)

    def send(self, msg: Any) -> bool:
        """Pack and send one message. Returns False (and records the error) if the transport failed."""
        if isinstance(msg, mavlink.MAVLink_setup_signing_message):
            raise ValueError("refusing to send SETUP_SIGNING: keys never travel over the link")
        with self._send_lock:
            try:
                self.mav.send(msg)
                return True
            except LinkError as exc:
                self._note_error(str(exc))
                return False

    def _target(self) -> tuple[int, int]:
        return (self.target_system or 1, self.target_component)

    def command_long(self, command: int, *params: float, timeout_s: float = 0.5, retries: int = 3) -> int:
        """Send COMMAND_LONG to the autopilot and wait for its COMMAND_ACK; returns MAV_RESULT.

        Raises :class:`CommandError` when no ACK arrives after ``retries`` attempts. IN_PROGRESS
        answers extend the wait.
        """
        p = list(params) + [0.0] * (7 - len(params))
        sysid, compid = self._target()
        for attempt in range(retries + 1):
            sent_at = self.clock.now()
            self.send(mavlink.MAVLink_command_long_message(sysid, compid, command, attempt, *p[:7]))
            deadline = sent_at + timeout_s
            with self._cond:
                while True:
                    ack = self._acks.get(command)
                    if ack is not None and ack[1] >= sent_at:
                        if ack[0] != mavlink.MAV_RESULT_IN_PROGRESS:
                            return ack[0]
                        deadline = max(deadline, self.clock.now() + 3 * timeout_s)
                    remaining = deadline - self.clock.now()
                    if remaining <= 0 or self._stop.is_set():
                        break
                    self._cond.wait(min(remaining, 0.05))
        raise CommandError(f"command {_command_name(command)} not acknowledged after {retries + 1} attempts")

    def set_message_interval(self, msg_id: int, rate_hz: float) -> int:
        interval_us = int(1e6 / rate_hz) if rate_hz > 0 else -1
        return self.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), float(interval_us))

    def read_param(self, name: str, timeout_s: float = 1.0, retries: int = 2) -> float | None:
        """Read one parameter by name (PARAM_REQUEST_READ -> PARAM_VALUE); None if it never came."""
        sysid, compid = self._target()
        for _ in range(retries + 1):
            sent_at = self.clock.now()
            self.send(mavlink.MAVLink_param_request_read_message(sysid, compid, name.encode(), -1))
            deadline = sent_at + timeout_s
            with self._cond:
                while True:
                    got = self._params.get(name)
                    if got is not None and got[1] >= sent_at:
                        return got[0]
                    remaining = deadline - self.clock.now()
                    if remaining <= 0 or self._stop.is_set():
                        break
                    self._cond.wait(min(remaining, 0.05))
        return None

    def wait_heartbeat(self, timeout_s: float) -> bool:
        deadline = self.clock.now() + timeout_s
        with self._cond:
            while self.target_system is None or self._heartbeat_lost:
                remaining = deadline - self.clock.now()
                if remaining <= 0 or self._stop.is_set():
                    return False
                self._cond.wait(min(remaining, 0.05))
        return True

    # ---------------------------------------------------------------- threads

    def _service(self) -> None:
        """1 Hz: our HEARTBEAT, a TIMESYNC probe, heartbeat-loss bookkeeping."""
        next_s = self.clock.now()
        while not self._stop.is_set():
            if self._transport is not None:
                self.send(mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                    mavlink.MAV_STATE_ACTIVE, 3))
                ts = time.monotonic_ns()
                self._timesync_sent[ts] = self.clock.now()
                if len(self._timesync_sent) > 10:
                    self._timesync_sent.pop(min(self._timesync_sent))
                self.send(mavlink.MAVLink_timesync_message(0, ts))
            last = self._last_heartbeat_s
            if last is not None and not self._heartbeat_lost and self.clock.now() - last > self._heartbeat_timeout_s:
                self._heartbeat_lost = True
                log.warning("link %s: heartbeat lost", self.url)
            next_s += self._heartbeat_period_s
            self.clock.sleep_until(next_s, self._stop)

    def _reader(self) -> None:
        while not self._stop.is_set():
            transport = self._transport
            if transport is None:
                if self._stop.wait(1.0):
                    return
                self._open()
                continue
            try:
                data = transport.recv(0.1)
            except LinkError as exc:
                self._note_error(str(exc))
                if self._stop.wait(0.5):
                    return
                transport.close()  # reopen: a re-plugged serial device, a restarted TCP server
                self._open()
                continue
            if not data:
                continue
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception as exc:  # pymavlink raises bare MAVError on some corrupt input
                self._note_error(f"parse error: {exc}")
                continue
            now = self.clock.now()
            for msg in msgs:
                self._handle(msg, now)

    def _handle(self, msg: Any, now: float) -> None:
        msg_type = msg.get_type()
        if msg_type == "BAD_DATA":
            if "signature" in str(getattr(msg, "reason", "")).lower():
                self._note_error("message with a bad or missing signature rejected")
            return
        if self._tlog is not None:
            self._tlog.write(bytes(msg.get_msgbuf()))
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self._loss.count(src, msg.get_seq(), now)
        if msg_type == "HEARTBEAT":
            if msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID and msg.type not in (
                mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER
            ):
                if self.target_system is None:
                    self.target_system = src[0]
                    self.autopilot = msg.autopilot
                    log.info("link %s: autopilot %d on system %d", self.url, msg.autopilot, src[0])
                if src == (self.target_system, self.target_component):
                    was_lost = self._heartbeat_lost
                    self._last_heartbeat_s = now
                    self._heartbeat_lost = False
                    if was_lost:
                        log.info("link %s: heartbeat back", self.url)
                        for cb in self._reconnect_callbacks:
                            threading.Thread(target=cb, name="mavlink-reconnect", daemon=True).start()
                    with self._cond:
                        self._cond.notify_all()
        elif msg_type == "COMMAND_ACK":
            with self._cond:
                self._acks[msg.command] = (msg.result, now)
                self._cond.notify_all()
        elif msg_type == "PARAM_VALUE":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode(errors="replace")
            with self._cond:
                self._params[name.rstrip("\x00")] = (float(msg.param_value), now)
                self._cond.notify_all()
        elif msg_type == "TIMESYNC":
            if msg.tc1 == 0:  # a request from the autopilot: answer it
                self.send(mavlink.MAVLink_timesync_message(time.monotonic_ns(), msg.ts1))
            else:
                sent = self._timesync_sent.pop(msg.ts1, None)
                if sent is not None:
                    self._latency_s = max(0.0, (now - sent) / 2.0)
        for listener in self._listeners:
            try:
                listener(msg, now)
            except Exception:  # a broken listener must not kill the link; it is a bug, so log it loudly
                log.exception("link listener failed on %s", msg_type)

    # ---------------------------------------------------------------- status

    def stats(self) -> LinkStats:
        now = self.clock.now()
        hb_age = None if self._last_heartbeat_s is None else now - self._last_heartbeat_s
        return LinkStats(
            connected=self._last_heartbeat_s is not None and not self._heartbeat_lost,
            received=self._loss.received,
            lost=self._loss.lost,
            loss_pct=self._loss.loss_pct(now),
            latency_s=self._latency_s,
            heartbeat_age_s=hb_age,
            errors=self._errors,
            last_error=self._last_error,
            signing=self.signing,
            bad_signatures=self.mav.signing.badsig_count + self.mav.signing.reject_count,
        )


def _command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else str(command)


def connect(url: str, *, clock: Clock | None = None, signing_key: bytes | None = None,
            system_id: int = 1, component_id: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER) -> MavLink:
    """Build (not start) a link for a connection string; raises :class:`LinkError` on a bad string."""
    from companion.transport import open_transport, parse_url

    endpoint = parse_url(url)
    link = MavLink(lambda: open_transport(endpoint), clock=clock, url=url, signing_key=signing_key,
                   system_id=system_id, component_id=component_id)
    return link


__all__ = ["CommandError", "LinkStats", "MavLink", "TlogWriter", "connect", "load_signing_key"]
