"""One MAVLink link of the SITL: a pymavlink codec on an in-memory buffer, its peer and its counters.

Datagrams go in as bytes and messages come out; messages go in and datagrams (bytes) come out. No
sockets here, so unit tests drive a link through in-memory pipes. Each datagram is parsed on its own:
bytes left over from a truncated frame are dropped and counted, so one bad datagram cannot wedge the
parser for the next.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from .protocol import LinkSession
from .signing import enable_signing
from .telemetry import StreamScheduler

log = logging.getLogger(__name__)


class _Collector:
    """The ``file`` pymavlink writes encoded frames to."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.chunks.append(bytes(data))

    def take(self) -> list[bytes]:
        out, self.chunks = self.chunks, []
        return out


@dataclass
class LinkStats:
    rx_datagrams: int = 0
    rx_messages: int = 0
    tx_messages: int = 0
    malformed: int = 0  # garbage, bad CRC, unknown ids
    truncated: int = 0  # datagrams ending inside a frame
    signature_rejected: int = 0  # unsigned or wrongly signed (with a key)
    dropped_by_fault: int = 0  # loss / cut faults, both directions
    send_errors: int = 0


class Link:
    """A MAVLink 2 link with its own sequence numbers, stream schedule and optional signing."""

    def __init__(self, name: str, rates_hz: dict[int, float], system_id: int = 1, component_id: int = 1,
                 link_id: int = 0) -> None:
        self.name = name
        self.link_id = link_id
        self._out = _Collector()
        self.mav = mavlink.MAVLink(self._out, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.session = LinkSession(name, StreamScheduler(rates_hz))
        self.stats = LinkStats()
        self.signed = False

    def enable_signing(self, key: bytes, initial_timestamp: int) -> None:
        enable_signing(self.mav, key, self.link_id, initial_timestamp)
        self.signed = True

    def decode(self, datagram: bytes) -> list[mavlink.MAVLink_message]:
        """Messages in one datagram; malformed parts are counted and skipped."""
        self.stats.rx_datagrams += 1
        before_reject = self.mav.signing.reject_count
        try:
            msgs = self.mav.parse_buffer(datagram) or []
        except Exception as exc:  # pymavlink raises odd things on odd input; never let it escape
            log.debug("%s: parser error %s", self.name, exc.__class__.__name__)
            msgs = []
            self.stats.malformed += 1
        if self.mav.buf_len() > 0:
            self.stats.truncated += 1
            self._reset_parser()
        good = []
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                reason = str(getattr(m, "reason", ""))
                if "signature" in reason.lower():
                    continue  # counted below from pymavlink's reject counter
                self.stats.malformed += 1
                continue
            good.append(m)
        self.stats.signature_rejected += self.mav.signing.reject_count - before_reject
        self.stats.rx_messages += len(good)
        return good

    def _reset_parser(self) -> None:
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        self.mav.have_prefix_error = False

    def encode(self, msg: mavlink.MAVLink_message) -> bytes:
        """One message as a datagram (signed if the link signs)."""
        self.mav.send(msg)
        self.stats.tx_messages += 1
        return b"".join(self._out.take())
