"""Link quality figures: the :class:`LinkStats` value and the sequence-gap loss counter behind it."""

from __future__ import annotations

import collections
from dataclasses import dataclass


@dataclass(frozen=True)
class LinkStats:
    connected: bool
    received: int
    lost: int
    loss_pct: float  # over the last ``window`` seconds, from sequence gaps
    latency_s: float | None  # half the TIMESYNC round trip
    heartbeat_age_s: float | None
    errors: int
    last_error: str
    signing: bool
    bad_signatures: int


class LossCounter:
    """Counts received and lost packets from MAVLink sequence numbers, per sender, in 1 s buckets."""

    def __init__(self, window_s: float = 5.0):
        self.window_s = window_s
        self.received = 0
        self.lost = 0
        self._last_seq: dict[tuple[int, int], int] = {}
        # per-second buckets [second, received, lost] for the windowed loss figure (cheap to read at 20 Hz)
        self._buckets: collections.deque[list[int]] = collections.deque(maxlen=64)

    def count(self, src: tuple[int, int], seq: int, now_s: float) -> None:
        last = self._last_seq.get(src)
        self._last_seq[src] = seq
        self.received += 1
        gap = 0
        if last is not None:
            gap = (seq - last - 1) % 256
            if gap > 128:  # reordering or a restarted sender, not loss
                gap = 0
        self.lost += gap
        second = int(now_s)
        buckets = self._buckets
        if buckets and buckets[-1][0] == second:
            buckets[-1][1] += 1
            buckets[-1][2] += gap
        else:
            buckets.append([second, 1, gap])

    def loss_pct(self, now_s: float) -> float:
        """Lost / (received + lost) over the last ``window_s`` seconds, percent."""
        recent = [b for b in list(self._buckets) if now_s - b[0] <= self.window_s]
        lost = sum(b[2] for b in recent)
        total = sum(b[1] for b in recent) + lost
        return 100.0 * lost / total if total else 0.0
