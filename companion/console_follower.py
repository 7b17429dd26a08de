"""The console's reader thread: follows the daemon's event stream, fetches the plan and map, reconnects."""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from companion.console_client import ControlError, request, subscribe
from companion.status import MissionStatus
from mission.errors import MapError
from mission.roommap import RoomMap, load_map

MAX_TRACK_POINTS = 20000


@dataclass
class _View:
    status: MissionStatus = field(default_factory=MissionStatus)
    received_at: float | None = None
    attached: bool = False
    error: str = "connecting"
    planned_path: list[tuple[float, float, float]] = field(default_factory=list)
    track: list[tuple[float, float, float]] = field(default_factory=list)
    room_map: RoomMap | None = None
    map_path: str = ""
    events: deque[str] = field(default_factory=lambda: deque(maxlen=50))


class Follower:
    """Reader thread: follows the daemon's stream, fetches the plan and map, reconnects."""

    def __init__(self, socket_path: str, stop: threading.Event, clock: Any = time.monotonic):
        self.socket_path = socket_path
        self.stop = stop
        self.clock = clock
        self.lock = threading.Lock()
        self.view = _View()
        self._thread = threading.Thread(target=self._run, name="console-reader", daemon=True)
        self._leg = ""

    def start(self) -> Follower:
        self._thread.start()
        return self

    def join(self, timeout_s: float = 2.0) -> None:
        self._thread.join(timeout_s)

    def note(self, line: str) -> None:
        """Add a line to the events panel (the console's own notes and captured log records)."""
        with self.lock:
            self.view.events.append(line)

    def snapshot(self) -> tuple[_View, float | None]:
        with self.lock:
            v = self.view
            copy = _View(v.status, v.received_at, v.attached, v.error, list(v.planned_path), list(v.track),
                         v.room_map, v.map_path, deque(v.events, maxlen=50))
        age = None if copy.received_at is None else self.clock() - copy.received_at
        return copy, age

    def _run(self) -> None:
        while not self.stop.is_set():
            stream = None
            try:
                stream = subscribe(self.socket_path)
                fresh = True
                for event in stream:
                    if self.stop.is_set():
                        break
                    if fresh:
                        fresh = False
                        self._fetch_plan()
                    self._on_event(event)
            except ControlError as exc:
                with self.lock:
                    self.view.attached = False
                    self.view.error = str(exc)
            finally:
                if stream is not None:
                    stream.close()
            self.stop.wait(1.0)

    def _fetch_plan(self) -> None:
        try:
            reply = request(self.socket_path, {"cmd": "plan"})
        except ControlError as exc:
            with self.lock:
                self.view.events.append(f"plan: {exc}")
            return
        with self.lock:
            self.view.attached, self.view.error = True, ""
            if not reply.get("ok", False):
                return
            self.view.planned_path = _points(reply.get("planned_path"))
            track = _points(reply.get("track"))
            if track:
                self.view.track = track
        self._load_map(str(reply.get("map_path") or ""))

    def _load_map(self, path: str) -> None:
        if not path or path == self.view.map_path:
            return
        try:
            room_map: RoomMap | None = load_map(path)
        except MapError as exc:
            room_map = None
            note = f"map: {exc}"
        else:
            note = f"map {path} loaded"
        with self.lock:
            self.view.map_path, self.view.room_map = path, room_map
            self.view.events.append(note)

    def _on_event(self, event: dict[str, Any]) -> None:
        kind = event.get("event")
        if kind == "status" and isinstance(event.get("status"), dict):
            try:
                status = MissionStatus.from_dict(event["status"])
            except (TypeError, ValueError) as exc:
                with self.lock:
                    self.view.events.append(f"bad status from daemon: {exc}")
                return
            refetch = status.leg != self._leg
            self._leg = status.leg
            with self.lock:
                self.view.status, self.view.received_at = status, self.clock()
                self.view.attached, self.view.error = True, ""
                _extend_track(self.view.track, status.vehicle.position_m)
            if refetch:
                self._fetch_plan()
            if status.map_path and status.map_path != self.view.map_path:
                self._load_map(status.map_path)
        elif kind == "log":
            line = f"{_num(event.get('time_s'))} {event.get('kind', '')}: {event.get('message', '')}"
            with self.lock:
                self.view.events.append(line)


def _num(value: Any) -> str:
    return f"{value:7.1f}" if isinstance(value, int | float) else "      ?"


def _points(raw: Any) -> list[tuple[float, float, float]]:
    out: list[tuple[float, float, float]] = []
    if not isinstance(raw, list):
        return out
    for p in raw:
        if isinstance(p, list | tuple) and len(p) >= 3 and all(isinstance(c, int | float) for c in p[:3]):
            out.append((float(p[0]), float(p[1]), float(p[2])))
    return out


def _extend_track(track: list[tuple[float, float, float]], position: Any) -> None:
    if position is None or len(position) < 3 or not all(math.isfinite(float(c)) for c in position):
        return
    p = (float(position[0]), float(position[1]), float(position[2]))
    if track and math.dist(track[-1], p) < 0.05:
        return
    track.append(p)
    if len(track) > MAX_TRACK_POINTS:
        del track[1:len(track) // 2:2]  # thin the older half, keep the start
