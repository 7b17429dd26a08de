"""The SITL's UDP shell: the two links of an :class:`~sitl_sim.endpoint.Endpoint` on real sockets, paced
against the wall clock (``speedup`` times faster than real time; every timestamp on the wire is simulated
time). Ports as PX4 SITL has them (:class:`~sitl_sim.endpoint.Ports`)."""

from __future__ import annotations

import logging
import math
import selectors
import signal
import socket
import time

from .endpoint import Endpoint, Ports

log = logging.getLogger(__name__)
# behind by more than this (a loaded host) the pacing loop drops the backlog: simulated time runs slower rather
# than in bursts in which no setpoint can arrive (docs/simulated-time.md, "Stalls")
MAX_CATCH_UP_S = 0.1


class UdpEndpoint:
    """Binds the two UDP links and runs an :class:`Endpoint` against the wall clock."""

    def __init__(self, endpoint: Endpoint, ports: Ports, host: str = "127.0.0.1", speedup: float = 1.0,
                 frame_s: float = 0.004, stats_interval_s: float = 10.0) -> None:
        if not speedup > 0 or not math.isfinite(speedup):
            raise ValueError("speedup must be a positive number")
        self.endpoint = endpoint
        self.ports = ports
        self.speedup = speedup
        self.frame_s = frame_s
        self.stats_interval_s = stats_interval_s
        self._stop = False
        peer_host = host if host not in ("0.0.0.0", "") else "127.0.0.1"
        self.peers: list[tuple[str, int]] = [(peer_host, ports.api_peer), (peer_host, ports.gcs_peer)]
        self.socks: list[socket.socket] = []
        for port in (ports.api_bind, ports.gcs_bind):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind((host, port))
            except OSError:
                s.close()
                self.close()
                raise
            s.setblocking(False)
            self.socks.append(s)
        self._sel = selectors.DefaultSelector()
        for i, s in enumerate(self.socks):
            self._sel.register(s, selectors.EVENT_READ, i)
        self._send_error_logged = False

    def stop(self, *_args: object) -> None:
        self._stop = True

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGINT, self.stop)
        signal.signal(signal.SIGTERM, self.stop)

    def close(self) -> None:
        for s in self.socks:
            s.close()
        self.socks = []

    def _drain_sockets(self, timeout_s: float) -> None:
        for key, _ in self._sel.select(max(timeout_s, 0.0)):
            i = key.data
            sock = self.socks[i]
            for _ in range(256):
                try:
                    data, addr = sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError as exc:  # e.g. ICMP errors reported on the socket
                    log.debug("recv on %s: %s", self.endpoint.links[i].name, exc)
                    break
                ep = self.endpoint
                good_before = ep.links[i].stats.rx_messages
                ep.receive(i, data)
                if ep.links[i].stats.rx_messages > good_before:
                    self.peers[i] = addr  # reply to whoever writes to us

    def _flush(self) -> None:
        for i, data in self.endpoint.take_outgoing():
            try:
                self.socks[i].sendto(data, self.peers[i])
            except OSError as exc:
                self.endpoint.links[i].stats.send_errors += 1
                if not self._send_error_logged:
                    log.warning("send on %s to %s failed: %s (counted)", self.endpoint.links[i].name,
                                self.peers[i], exc)
                    self._send_error_logged = True

    def run(self, duration_s: float | None = None) -> None:
        """Step until stopped (or ``duration_s`` of simulated time), pacing at ``speedup``."""
        ep = self.endpoint
        wall0 = time.monotonic()
        sim0 = ep.now_s
        next_stats = ep.now_s + self.stats_interval_s
        try:
            while not self._stop and (duration_s is None or ep.now_s - sim0 < duration_s):
                target = sim0 + (time.monotonic() - wall0) * self.speedup
                if ep.now_s + self.frame_s <= target:
                    if target - ep.now_s > MAX_CATCH_UP_S:  # far behind (loaded host): drop the backlog
                        wall0 = time.monotonic() - (ep.now_s - sim0) / self.speedup
                    ep.step(self.frame_s)
                    self._flush()
                    self._drain_sockets(0.0)
                    if ep.now_s >= next_stats:
                        next_stats += self.stats_interval_s
                        log.debug("stats %s", ep.stats())
                else:
                    wait = (ep.now_s + self.frame_s - target) / self.speedup
                    self._drain_sockets(wait)
                    self._flush()
        finally:
            self.close()
