"""Per-flight log folder: ``flight.tlog``, ``events.jsonl``, ``summary.json``, ``plan-*.json``.

``logs/<YYYYmmdd-HHMMSS>-<map>-<place>/``. Every record is flushed at once, so a killed daemon leaves
readable files. Event record: ``{"time_s": monotonic since start, "wall_time": ISO-8601, "kind":
"state|failsafe|command|link|plan|preflight|summary|error", "message": "...", ...extra}``.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import math
import re
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

EVENT_KINDS = ("state", "failsafe", "command", "link", "plan", "preflight", "summary", "error", "sensing")


def flight_dir_name(map_name: str, place: str, when: _dt.datetime | None = None) -> str:
    when = when or _dt.datetime.now()
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", place).strip("_") or "place"
    return f"{when:%Y%m%d-%H%M%S}-{re.sub(r'[^A-Za-z0-9_.-]+', '_', map_name)}-{safe}"


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    if hasattr(value, "value") and hasattr(value, "name"):  # enums
        return value.value
    return value


class EventLog:
    """JSON-lines event log (optional file) that also fans records out to subscribers."""

    def __init__(self, clock: Any, path: str | Path | None = None):
        self._clock = clock
        self._t0 = clock.now()
        self._lock = threading.Lock()
        self._file: Any = None
        self._subscribers: list[Callable[[dict[str, Any]], None]] = []
        self.recent: list[dict[str, Any]] = []
        if path is not None:
            self.open(path)

    def open(self, path: str | Path) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            self._file = open(path, "a", encoding="utf-8")  # noqa: SIM115 - closed by close()

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None

    def subscribe(self, fn: Callable[[dict[str, Any]], None]) -> None:
        with self._lock:
            self._subscribers.append(fn)

    def unsubscribe(self, fn: Callable[[dict[str, Any]], None]) -> None:
        with self._lock:
            if fn in self._subscribers:
                self._subscribers.remove(fn)

    def emit(self, kind: str, message: str, **extra: Any) -> dict[str, Any]:
        if kind not in EVENT_KINDS:
            raise ValueError(f"unknown event kind {kind!r}")
        record = {
            "time_s": round(self._clock.now() - self._t0, 4),
            "wall_time": _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds"),
            "kind": kind,
            "message": message,
            **_jsonable(extra),
        }
        line = json.dumps(record)
        log.info("%s: %s", kind, message)
        with self._lock:
            if self._file is not None:
                self._file.write(line + "\n")
                self._file.flush()
            self.recent = (self.recent + [record])[-200:]
            subscribers = list(self._subscribers)
        for fn in subscribers:
            try:
                fn(record)
            except Exception:  # a subscriber is a socket client; its failure is its own
                log.exception("event subscriber failed")
        return record


def write_json(path: str | Path, data: Any) -> None:
    """Write JSON atomically-enough (temp file + rename), so a reader never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(_jsonable(data), indent=2) + "\n")
    tmp.replace(path)
