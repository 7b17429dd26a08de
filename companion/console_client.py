"""The console's client of the daemon's control socket: JSON lines, one request per line, one reply each.

The protocol is in docs/control-protocol.md. Errors reach the operator as one-line :class:`ControlError`.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import Any

SOCKET_NAME = "control.sock"


def default_socket_path() -> str:
    """Where the daemon's control socket is, as the daemon decides it (``companion.config``).

    ``$COMPANION_SOCKET``; else ``$RUNTIME_DIRECTORY/control.sock`` (inside the systemd unit); else the
    service's ``/run/companion/control.sock`` if it exists; else ``/tmp/companion-<uid>/control.sock``,
    where ``companion fly`` run by this user puts it.
    """
    if os.environ.get("COMPANION_SOCKET"):
        return os.environ["COMPANION_SOCKET"]
    runtime = os.environ.get("RUNTIME_DIRECTORY", "").split(":")[0]
    if runtime:
        return str(Path(runtime) / SOCKET_NAME)
    service = Path("/run/companion") / SOCKET_NAME
    if service.exists():
        return str(service)
    return f"/tmp/companion-{os.getuid()}/{SOCKET_NAME}"


class ControlError(Exception):
    """The daemon could not be reached or answered nonsense; the text is one line for the operator."""


def _connect(socket_path: str, timeout_s: float) -> socket.socket:
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(timeout_s)
    try:
        sock.connect(socket_path)
    except FileNotFoundError:
        sock.close()
        raise ControlError(f"no daemon socket at {socket_path}") from None
    except PermissionError:
        sock.close()
        raise ControlError(f"permission denied on {socket_path} (are you in the companion group?)") from None
    except OSError as exc:
        sock.close()
        raise ControlError(f"cannot connect to {socket_path}: {exc.strerror or exc}") from None
    return sock


def _lines(sock: socket.socket) -> Iterator[dict[str, Any]]:
    buffer = b""
    while True:
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            raise ControlError("the daemon stopped answering (timeout)") from None
        except OSError as exc:
            raise ControlError(f"daemon connection lost: {exc.strerror or exc}") from None
        if not chunk:
            raise ControlError("the daemon closed the connection")
        buffer += chunk
        while b"\n" in buffer:
            line, buffer = buffer.split(b"\n", 1)
            if not line.strip():
                continue
            try:
                message = json.loads(line)
            except (UnicodeDecodeError, json.JSONDecodeError):
                raise ControlError(f"the daemon sent a line that is not JSON: {line[:60]!r}") from None
            if not isinstance(message, dict):
                raise ControlError("the daemon sent a JSON value that is not an object")
            yield message


def request(socket_path: str, message: dict[str, Any], timeout_s: float = 2.0) -> dict[str, Any]:
    """Send one request and return the daemon's reply object (``{"ok": ...}``). Raises ControlError."""
    with _connect(socket_path, timeout_s) as sock:
        try:
            sock.sendall((json.dumps(message) + "\n").encode())
        except OSError as exc:
            raise ControlError(f"cannot send to {socket_path}: {exc.strerror or exc}") from None
        return next(_lines(sock))


def command(socket_path: str, cmd: str, timeout_s: float = 2.0, **args: Any) -> str:
    """Send a command (hold, land, abort, goto) and return a one-line result for the operator."""
    try:
        reply = request(socket_path, {"cmd": cmd, **args}, timeout_s)
    except ControlError as exc:
        return f"{cmd}: {exc}"
    if reply.get("ok"):
        return f"{cmd}: accepted"
    return f"{cmd}: refused: {reply.get('error', 'no reason given')}"


def subscribe(socket_path: str, timeout_s: float = 5.0) -> Generator[dict[str, Any], None, None]:
    """Events from the daemon's stream (``{"event": "status"|"log", ...}``) until the connection ends.

    Raises ControlError when the daemon cannot be reached, refuses, or goes away. The socket is closed
    when the generator is closed.
    """
    sock = _connect(socket_path, timeout_s)
    try:
        sock.sendall(b'{"cmd": "subscribe"}\n')
        lines = _lines(sock)
        first = next(lines)
        if not first.get("ok", False):
            raise ControlError(f"subscribe refused: {first.get('error', 'no reason given')}")
        yield from lines
    except OSError as exc:
        raise ControlError(f"daemon connection lost: {exc.strerror or exc}") from None
    finally:
        sock.close()
