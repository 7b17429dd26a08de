"""The .tlog recorder: every MAVLink packet, both ways, as pymavlink's tlog format reads it."""

from __future__ import annotations

import struct
import threading
import time
from pathlib import Path
from typing import BinaryIO


class TlogWriter:
    """Writes packets as pymavlink's tlog: 8-byte big-endian Unix time in microseconds + the packet."""

    def __init__(self, path: str | Path):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        self._file: BinaryIO | None = open(path, "ab")  # noqa: SIM115 - closed by close()
        self._lock = threading.Lock()
        self.path = str(path)

    def write(self, packet: bytes) -> None:
        with self._lock:
            if self._file is None:
                return
            self._file.write(struct.pack(">Q", int(time.time() * 1e6)) + packet)
            self._file.flush()

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None
