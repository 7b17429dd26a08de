"""The local control API: a Unix stream socket speaking JSON lines (one request, one reply line).

Requests: ``{"cmd": "status"}``, ``{"cmd": "plan"}``, ``{"cmd": "goto", "place": "armchair"}``,
``{"cmd": "hold"}``, ``{"cmd": "land"}``, ``{"cmd": "abort"}``,
``{"cmd": "map_update", "obstacles": [...]}``, ``{"cmd": "teach", "name": "bedside"}``,
``{"cmd": "frame_check", "landmark": null}``, ``{"cmd": "subscribe"}`` (then ``{"event": "status", ...}``
at about 5 Hz and ``{"event": "log", ...}`` records until the client closes). Errors are
``{"ok": false, "error": "one line"}``. The socket file is mode 0660: only the service's group commands
the drone. Each line is parsed once, here, into a typed request (:func:`companion.commands.parse_line`);
the handler only ever sees typed values. docs/control-protocol.md has every request, reply and event.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import queue
import socket
import stat
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

from companion.commands import (
    MissionCommand,
    PlanQuery,
    Reply,
    RequestError,
    StatusQuery,
    Subscribe,
    command_name,
    parse_line,
)
from companion.status import MissionStatus

UNIX_PATH_MAX_BYTES = 107  # sun_path holds 108 bytes with the terminating NUL (Linux)
log = logging.getLogger(__name__)

MAX_LINE_BYTES = 1 << 20
SUBSCRIBE_PERIOD_S = 0.2


class ControlError(Exception):
    pass


class EventSource(Protocol):
    def subscribe(self, fn: Callable[[dict[str, Any]], None]) -> None: ...

    def unsubscribe(self, fn: Callable[[dict[str, Any]], None]) -> None: ...


class Handler(Protocol):
    """What serves the requests (the executor; a stand-in in tests)."""

    @property
    def events(self) -> EventSource: ...

    def status(self) -> MissionStatus: ...

    def plan_view(self) -> dict[str, Any]: ...

    def submit(self, cmd: MissionCommand) -> Reply: ...


def dispatch(handler: Handler, line: bytes) -> tuple[dict[str, Any], bool]:
    """One request line -> (the reply object, whether the client subscribed). Never raises."""
    try:
        req = parse_line(line)
    except RequestError as exc:
        return {"ok": False, "error": str(exc)}, False
    name = command_name(req).value
    try:
        if isinstance(req, StatusQuery):
            return {"ok": True, "status": handler.status().to_dict()}, False
        if isinstance(req, PlanQuery):
            return handler.plan_view(), False
        if isinstance(req, Subscribe):
            return {"ok": True}, True
        return handler.submit(req).to_dict(), False
    except Exception as exc:  # a bug must not kill the daemon; the client gets one line
        log.exception("control command %s failed", name)
        return {"ok": False, "error": f"{name}: internal error: {exc}"}, False


class ControlServer:
    def __init__(self, path: str | Path, handler: Handler, mode: int = 0o660):
        self.path = str(path)
        self.handler = handler
        self._mode = mode
        self._stop = threading.Event()
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._clients: set[socket.socket] = set()
        self._lock = threading.Lock()

    def start(self) -> None:
        parent = Path(self.path).parent
        try:
            parent.mkdir(parents=True, exist_ok=True, mode=0o770)
        except OSError as exc:
            raise ControlError(f"{parent}: cannot create the control socket directory: {exc.strerror}") from None
        if os.path.lexists(self.path):
            if not stat.S_ISSOCK(os.lstat(self.path).st_mode):
                raise ControlError(f"{self.path}: exists and is not a socket")
            probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            try:
                probe.connect(self.path)
                probe.close()
                raise ControlError(f"{self.path}: another daemon is serving this control socket")
            except OSError:
                os.unlink(self.path)  # stale socket of a dead daemon
            finally:
                probe.close()
        size = len(os.fsencode(self.path))
        if size > UNIX_PATH_MAX_BYTES:
            raise ControlError(f"{self.path}: the control socket's path is {size} bytes, a Unix socket's may have "
                               f"{UNIX_PATH_MAX_BYTES}: set control.socket to a shorter path")
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.bind(self.path)
            os.chmod(self.path, self._mode)
            sock.listen(8)
        except OSError as exc:
            sock.close()
            raise ControlError(f"{self.path}: cannot serve the control socket: {exc.strerror or exc}") from None
        sock.settimeout(0.2)
        self._sock = sock
        self._thread = threading.Thread(target=self._accept, name="control-accept", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._sock is not None:
            self._sock.close()
        with self._lock:
            for c in list(self._clients):
                with contextlib.suppress(OSError):
                    c.shutdown(socket.SHUT_RDWR)
                c.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)

    def _accept(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except TimeoutError:
                continue
            except OSError as exc:
                if not self._stop.is_set():
                    log.error("control socket accept failed: %s", exc)
                return
            with self._lock:
                self._clients.add(conn)
            threading.Thread(target=self._serve, args=(conn,), name="control-client", daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        conn.settimeout(None)
        buf = b""
        try:
            while not self._stop.is_set():
                try:
                    chunk = conn.recv(65536)
                except OSError as exc:
                    log.info("control client dropped: %s", exc)
                    return
                if not chunk:
                    return
                buf += chunk
                if len(buf) > MAX_LINE_BYTES and b"\n" not in buf:
                    self._send(conn, {"ok": False, "error": "request line too long"})
                    return
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    if not line.strip():
                        continue
                    reply, subscribe = dispatch(self.handler, line)
                    if not self._send(conn, reply):
                        return
                    if subscribe:
                        self._stream(conn)
                        return
        finally:
            with self._lock:
                self._clients.discard(conn)
            conn.close()

    def _stream(self, conn: socket.socket) -> None:
        records: queue.Queue[dict[str, Any]] = queue.Queue(maxsize=1000)

        def on_event(record: dict[str, Any]) -> None:
            with contextlib.suppress(queue.Full):  # a slow client loses log lines, never blocks the daemon
                records.put_nowait(record)

        events = self.handler.events
        events.subscribe(on_event)
        try:
            while not self._stop.is_set():
                if not self._send(conn, {"event": "status", "status": self.handler.status().to_dict()}):
                    return
                try:
                    while True:
                        rec = records.get(timeout=SUBSCRIBE_PERIOD_S)
                        if not self._send(conn, {"event": "log", **rec}):
                            return
                        if records.empty():
                            break
                except queue.Empty:
                    pass
        finally:
            events.unsubscribe(on_event)

    def _send(self, conn: socket.socket, obj: dict[str, Any]) -> bool:
        try:
            conn.sendall((json.dumps(obj) + "\n").encode())
            return True
        except OSError as exc:
            log.info("control client gone: %s", exc)
            return False


def request(path: str, obj: dict[str, Any], timeout_s: float = 5.0) -> dict[str, Any]:
    """Client helper: one request, one reply (tests, scripts)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout_s)
        s.connect(path)
        s.sendall((json.dumps(obj) + "\n").encode())
        buf = b""
        while b"\n" not in buf:
            chunk = s.recv(65536)
            if not chunk:
                raise ControlError("daemon closed the connection")
            buf += chunk
        return json.loads(buf.split(b"\n", 1)[0])  # type: ignore[no-any-return]
