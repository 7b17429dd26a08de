"""systemd notification protocol (``sd_notify``), without libsystemd.

Type=notify services tell systemd they are ready (``READY=1``), that they are alive (``WATCHDOG=1``, at half
of ``WatchdogSec``, which systemd passes as ``$WATCHDOG_USEC``) and what they are doing (``STATUS=...``).
Each message is one AF_UNIX datagram to ``$NOTIFY_SOCKET``; a leading ``@`` names a socket in the abstract
namespace. Outside systemd (``NOTIFY_SOCKET`` unset) every call is a cheap no-op that returns False.

The :class:`Watchdog` feeds systemd from a thread, but only while the main loop keeps calling
:meth:`Watchdog.kick`: a stalled main loop stops the pings and systemd restarts the service.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import time
from collections.abc import Callable, Mapping

log = logging.getLogger(__name__)


def _address(env: Mapping[str, str]) -> str | None:
    path = env.get("NOTIFY_SOCKET", "")
    if not path:
        return None
    if path.startswith("@"):
        return "\0" + path[1:]
    return path


def notify(state: str, env: Mapping[str, str] | None = None) -> bool:
    """Send ``state`` (e.g. ``"READY=1"``, ``"WATCHDOG=1"``, ``"STATUS=flying"``) to systemd.

    Returns True when the datagram was sent, False when ``NOTIFY_SOCKET`` is unset or the send failed
    (the failure is logged, never raised: the service keeps flying without its supervisor).
    """
    address = _address(os.environ if env is None else env)
    if address is None:
        return False
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM | socket.SOCK_CLOEXEC) as sock:
            sock.connect(address)
            sock.sendall(state.encode("utf-8"))
    except OSError as exc:
        log.warning("sd_notify %r to %r failed: %s", state.split("=", 1)[0], address.lstrip("\0"), exc)
        return False
    return True


def ready(env: Mapping[str, str] | None = None) -> bool:
    return notify("READY=1", env)


def status(text: str, env: Mapping[str, str] | None = None) -> bool:
    """Human-readable one-liner shown by ``systemctl status`` (newlines are flattened)."""
    return notify("STATUS=" + " ".join(text.splitlines()), env)


def stopping(env: Mapping[str, str] | None = None) -> bool:
    return notify("STOPPING=1", env)


def watchdog_interval_s(env: Mapping[str, str] | None = None) -> float | None:
    """Half of ``$WATCHDOG_USEC`` in seconds, or None when systemd asked for no watchdog.

    ``$WATCHDOG_PID``, when set, must be this process (systemd's own rule).
    """
    env = os.environ if env is None else env
    raw = env.get("WATCHDOG_USEC", "")
    try:
        usec = int(raw)
    except ValueError:
        return None
    if usec <= 0:
        return None
    pid = env.get("WATCHDOG_PID", "")
    if pid and pid != str(os.getpid()):
        return None
    return usec / 2e6


class Watchdog:
    """Sends ``WATCHDOG=1`` every ``interval_s`` while the main loop keeps kicking.

    The thread pings only if :meth:`kick` was called within the last ``stall_after_s`` (default: two
    intervals). systemd's watchdog runs from the moment the service starts, so a start-up that blocks
    longer than that (waiting for the flight controller's first heartbeat) either kicks while it waits or
    passes ``startup_grace_s``: until the first :meth:`kick` the pings continue for that long after
    :meth:`start`. ``send`` and ``clock`` are injectable for tests.
    """

    def __init__(self, interval_s: float | None = None, *, stall_after_s: float | None = None,
                 startup_grace_s: float = 0.0, send: Callable[[str], bool] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.interval_s = watchdog_interval_s() if interval_s is None else interval_s
        self.stall_after_s = stall_after_s if stall_after_s is not None else 2.0 * (self.interval_s or 0.0)
        self.startup_grace_s = startup_grace_s
        self._send = send or notify
        self._clock = clock
        self._last_kick = clock()
        self._kicked = False
        self._lock = threading.Lock()
        self._tick_lock = threading.Lock()  # one decision at a time: a tick that returned saw every earlier one
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.pings = 0
        self.decisions = 0  # ticks taken (pinged or not), for tests that wait for the thread's next decisions

    @property
    def enabled(self) -> bool:
        return self.interval_s is not None and self.interval_s > 0

    def kick(self) -> None:
        """Called from the main loop on every iteration: "I am still making progress"."""
        with self._lock:
            self._last_kick = self._clock()
            self._kicked = True

    def alive(self) -> bool:
        with self._lock:
            allowed = self.stall_after_s if self._kicked else max(self.stall_after_s, self.startup_grace_s)
            return self._clock() - self._last_kick <= allowed

    def tick(self) -> bool:
        """One watchdog decision: ping if the main loop kicked recently. Returns whether it pinged."""
        with self._tick_lock:
            self.decisions += 1
            if not self.alive():
                return False
            if self._send("WATCHDOG=1"):
                self.pings += 1
                return True
            return False

    def start(self) -> Watchdog:
        """Start the pinging thread (no-op when systemd asked for no watchdog)."""
        if not self.enabled or self._thread is not None:
            return self
        with self._lock:
            self._last_kick = self._clock()  # the grace (if any) counts from here
        self._thread = threading.Thread(target=self._run, name="sd-watchdog", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        assert self.interval_s is not None
        while not self._stop.wait(self.interval_s):
            if not self.tick():
                log.debug("watchdog: main loop stalled, not pinging")

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def __enter__(self) -> Watchdog:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
