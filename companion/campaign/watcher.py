"""The campaign's independent watcher: a ground station on the SITL's ground-station link (``--gcs-port``).

It never talks to the companion. It records LOCAL_POSITION_NED (which sitl-sim puts at the room origin with
yaw 0: room x = NED y, room y = NED x, room z = -NED z) with the SITL's ``time_boot_ms``, the armed bit of
the vehicle's HEARTBEAT and the SITL's collision STATUSTEXTs. Its HEARTBEAT (a GCS, system 254) keeps the
ground-station link alive, and it asks for LOCAL_POSITION_NED at 25 Hz.
"""

from __future__ import annotations

import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from .classify import WatcherRecord

LOCAL_POSITION_NED_ID = 32
MAV_CMD_SET_MESSAGE_INTERVAL = 511


_TAKEOFF = re.compile(r"world: actors start at takeoff, t=([0-9.]+) s")  # sitl_sim.world.TAKEOFF_TEXT


def takeoff_s(texts: list[str]) -> float | None:
    """The SITL's time of the first takeoff, from its STATUSTEXT for actors that start then; None without."""
    for t in texts:
        m = _TAKEOFF.fullmatch(t)
        if m:
            return float(m.group(1))
    return None


@dataclass
class Watcher:
    port: int
    conn: Any = None
    boot_s: list[float] = field(default_factory=list)
    position_m: list[tuple[float, float, float]] = field(default_factory=list)
    armed_at: list[bool] = field(default_factory=list)
    texts: list[str] = field(default_factory=list)
    armed: bool = False
    ever_armed: bool = False
    heartbeats: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _stop: threading.Event = field(default_factory=threading.Event)
    _thread: threading.Thread | None = None

    def start(self) -> Watcher:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{self.port}", source_system=254,
                                               source_component=190)
        self._thread = threading.Thread(target=self._run, name="campaign-watcher", daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        last_hb = 0.0
        asked = False
        while not self._stop.is_set():
            try:
                msg = self.conn.recv_match(blocking=True, timeout=0.2)
            except OSError:
                return
            now = time.monotonic()
            if now - last_hb > 1.0 and self.conn.target_system:
                self.conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID
                last_hb = now
                if not asked:
                    self.conn.mav.command_long_send(self.conn.target_system, 1, MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                    LOCAL_POSITION_NED_ID, 40000, 0, 0, 0, 0, 0)
                    asked = True
            if msg is None:
                continue
            kind = msg.get_type()
            with self._lock:
                if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    self.armed = bool(msg.base_mode & 128)
                    self.ever_armed |= self.armed
                    self.heartbeats += 1
                elif kind == "LOCAL_POSITION_NED":
                    self.boot_s.append(msg.time_boot_ms * 1e-3)
                    self.position_m.append((msg.y, msg.x, -msg.z))
                    self.armed_at.append(self.armed)
                elif kind == "STATUSTEXT":
                    self.texts.append(str(msg.text))

    def landed_and_disarmed(self) -> bool:
        with self._lock:
            return not self.armed and bool(self.position_m) and self.position_m[-1][2] <= 0.15

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        if self.conn is not None:
            self.conn.close()

    def record(self, sitl_exit: int | None = None) -> WatcherRecord:
        with self._lock:
            pos = np.asarray(self.position_m, dtype=float).reshape(-1, 3)
            return WatcherRecord(np.asarray(self.boot_s, dtype=float), pos, np.asarray(self.armed_at, dtype=bool),
                                 tuple(t for t in self.texts if t.startswith("collision")), self.ever_armed,
                                 self.armed, sitl_exit, takeoff_s(self.texts))

    def write(self, folder: Path) -> None:
        """The track (watcher-samples.csv) and every STATUSTEXT (watcher-texts.txt) into ``folder``."""
        with self._lock:
            rows = [f"{t:.3f},{p[0]:.3f},{p[1]:.3f},{p[2]:.3f},{int(a)}"
                    for t, p, a in zip(self.boot_s, self.position_m, self.armed_at, strict=True)]
            texts = list(self.texts)
        (folder / "watcher-samples.csv").write_text("boot_s,x_m,y_m,z_m,armed\n" + "\n".join(rows) + "\n")
        (folder / "watcher-texts.txt").write_text("\n".join(texts) + "\n")
