"""MAVLink 2 signing for the SITL's links (design section 7 (docs/design.md)), on top of pymavlink's signing support.

The key file holds the 32-byte secret as 64 hex characters on one line and must not be readable by group
or others (mode 0600). With a key every outgoing message is signed, and incoming messages must carry a
valid signature, except HEARTBEAT and RADIO_STATUS (as PX4). Keys are never logged.
"""

from __future__ import annotations

import os
import stat
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RADIO_STATUS})
_EPOCH_2015 = 1420070400


class SigningKeyError(ValueError):
    """The key file is missing, malformed or too open; ``str()`` is one line (without the key)."""


def parse_key(text: str, source: str = "<key>") -> bytes:
    """The 32-byte secret from 64 hex characters on one line."""
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) != 1:
        raise SigningKeyError(f"{source}: signing key must be one line of 64 hex characters")
    hex_text = lines[0].strip()
    if len(hex_text) != 64:
        raise SigningKeyError(f"{source}: signing key must be 64 hex characters (got {len(hex_text)})")
    try:
        return bytes.fromhex(hex_text)
    except ValueError:
        raise SigningKeyError(f"{source}: signing key is not hexadecimal") from None


def load_key(path: str | Path) -> bytes:
    """Read and validate a key file (refuses files readable or writable by group or others)."""
    source = str(path)
    try:
        st = os.stat(path)
        text = Path(path).read_text(encoding="ascii")
    except FileNotFoundError:
        raise SigningKeyError(f"{source}: no such signing key file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(f"{source}: cannot read signing key: {exc.__class__.__name__}") from None
    if not stat.S_ISREG(st.st_mode):
        raise SigningKeyError(f"{source}: signing key is not a regular file")
    if st.st_mode & 0o077:
        raise SigningKeyError(f"{source}: signing key file is accessible by group/others "
                              f"(mode {stat.S_IMODE(st.st_mode):04o}); chmod 600 it")
    return parse_key(text, source)


def signing_timestamp_now(wall_time_s: float | None = None) -> int:
    """Signing timestamp (10 us units since 2015-01-01 UTC) for a wall-clock time (default: now)."""
    now = time.time() if wall_time_s is None else wall_time_s
    return int(max(now - _EPOCH_2015, 0.0) * 100_000)


def _allow_unsigned(_mav: object, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ALLOWED


def enable_signing(mav: mavlink.MAVLink, key: bytes, link_id: int, initial_timestamp: int) -> None:
    """Sign what ``mav`` sends and reject unsigned / badly signed input except the allowed ids."""
    if len(key) != 32:
        raise SigningKeyError("signing key must be 32 bytes")
    mav.signing.secret_key = key
    mav.signing.sign_outgoing = True
    mav.signing.link_id = link_id & 0xFF
    mav.signing.timestamp = max(int(initial_timestamp), mav.signing.timestamp)
    mav.signing.allow_unsigned_callback = _allow_unsigned


def rejected_count(mav: mavlink.MAVLink) -> int:
    """Messages dropped by signing on this codec: unsigned-and-not-allowed plus bad signatures."""
    return int(mav.signing.reject_count)
