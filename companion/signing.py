"""MAVLink 2 signing: the key file, and switching a pymavlink codec to signed traffic.

Unsigned HEARTBEAT and RADIO_STATUS are accepted, as PX4 does; everything else must carry a valid signature.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

from companion.transport import LinkError

# MAVLink 2 signing epoch: 2015-01-01T00:00:00Z, 10 microsecond units.
_SIGNING_EPOCH_S = 1420070400
_UNSIGNED_OK = {mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS}


def load_signing_key(path: str | Path) -> bytes:
    """Read a key file: the 32-byte secret as 64 hex characters on one line. Raises :class:`LinkError`."""
    try:
        text = Path(path).read_text().strip()
    except OSError as exc:
        raise LinkError(f"{path}: cannot read signing key: {exc.strerror}") from exc
    if len(text) != 64:
        raise LinkError(f"{path}: signing key must be 64 hex characters (got {len(text)} characters)")
    try:
        return bytes.fromhex(text)
    except ValueError:
        raise LinkError(f"{path}: signing key is not hexadecimal") from None


def enable_signing(mav: Any, key: bytes, link_id: int) -> None:
    """Sign everything ``mav`` (a pymavlink ``MAVLink`` codec) sends and check what it receives."""
    if len(key) != 32:
        raise LinkError("signing key must be 32 bytes")
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.timestamp = int((time.time() - _SIGNING_EPOCH_S) * 100_000)
    mav.signing.sign_outgoing = True
    mav.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id in _UNSIGNED_OK
