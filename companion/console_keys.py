"""The console's keyboard: what a key means (pure) and single key presses from a cbreak terminal."""

from __future__ import annotations

import contextlib
import os
import select
import sys
import time
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class KeyResult:
    pending: str | None = None  # a command waiting for y/n
    send: str | None = None  # a command to send now
    quit: bool = False
    notice: str = ""


CONFIRM = {"l": "land", "a": "abort"}


def handle_key(pending: str | None, key: str) -> KeyResult:
    """What a key press means, given a command that may be waiting for confirmation."""
    key = key.lower()
    if pending is not None:
        if key == "y":
            return KeyResult(send=pending)
        return KeyResult(notice=f"{pending} cancelled")
    if key == "h":
        return KeyResult(send="hold")
    if key in CONFIRM:
        return KeyResult(pending=CONFIRM[key])
    if key == "q":
        return KeyResult(quit=True)
    return KeyResult()


def prompt_for(pending: str | None) -> str | None:
    if pending == "land":
        return "LAND here now?"
    if pending == "abort":
        return "ABORT the mission (stop and land)?"
    return None


class _Keys:
    """Single key presses from a terminal in cbreak mode; nothing when stdin is not a terminal."""

    def __init__(self) -> None:
        self.fd: int | None = None
        self._saved: Any = None

    def __enter__(self) -> _Keys:
        try:
            if sys.stdin.isatty():
                import termios
                import tty

                self.fd = sys.stdin.fileno()
                self._saved = termios.tcgetattr(self.fd)
                tty.setcbreak(self.fd)
        except (OSError, ValueError, ImportError):
            self.fd = None
        return self

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None and self._saved is not None:
            import termios

            with contextlib.suppress(OSError):
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)

    def read(self, timeout_s: float) -> str | None:
        if self.fd is None:
            time.sleep(timeout_s)
            return None
        ready, _, _ = select.select([self.fd], [], [], timeout_s)
        if not ready:
            return None
        data = os.read(self.fd, 1)
        return data.decode(errors="ignore") or None
