"""A small pymavlink UDP client for SITL tests: waits with deadlines, commands with retries, a setpoint
streamer thread. Wall-clock deadlines; the SITL may run faster than real time."""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil


class UdpClient:
    def __init__(self, port: int, system_id: int = 255, component_id: int = 190) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=system_id,
                                               source_component=component_id)
        self.seen: list[Any] = []
        self._target: tuple[float, ...] | None = None
        self._mask = 2496
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    @property
    def sysid(self) -> int:
        """The vehicle's system id, learnt from its HEARTBEAT (pymavlink); 0 (broadcast) before that."""
        return int(self.conn.target_system)

    def close(self) -> None:
        self.stop_stream()
        self.conn.close()

    def wait(self, kind: str | list[str], pred: Callable[[Any], bool] = lambda m: True, timeout_s: float = 20,
             what: str = "") -> Any:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.conn.recv_match(type=kind, blocking=True, timeout=0.2)
            if m is None:
                continue
            if m.get_type() == "STATUSTEXT":
                self.seen.append(m)
            if pred(m):
                return m
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what or kind}")

    def texts(self) -> list[str]:
        return [m.text for m in self.seen]

    def command(self, cmd: int, *params: float, timeout_s: float = 10, retry_s: float = 1.0) -> int:
        """COMMAND_LONG to the vehicle (component 1) with retries until its COMMAND_ACK arrives; returns the result."""
        p = list(params) + [0.0] * (7 - len(params))
        deadline = time.monotonic() + timeout_s
        confirmation = 0
        while time.monotonic() < deadline:
            with self._lock:
                self.conn.mav.command_long_send(self.sysid, 1, cmd, confirmation, *p)
            confirmation = min(confirmation + 1, 255)
            try:
                ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, retry_s)
                return int(ack.result)
            except AssertionError:
                continue
        raise AssertionError(f"no COMMAND_ACK for {cmd} within {timeout_s} s")

    def until_accepted(self, cmd: int, *params: float, timeout_s: float = 15) -> None:
        """Repeat a command (e.g. DO_SET_MODE offboard during proof of life) until ACCEPTED."""
        deadline = time.monotonic() + timeout_s
        result = None
        while time.monotonic() < deadline:
            result = self.command(cmd, *params)
            if result == 0:
                return
            self.wait("HEARTBEAT", timeout_s=3)
        raise AssertionError(f"command {cmd} not accepted within {timeout_s} s (last result {result})")

    def param_set(self, name: str, value: float, int32: bool = False, timeout_s: float = 10) -> Any:
        import struct

        wire = struct.unpack("<f", struct.pack("<i", int(value)))[0] if int32 else float(value)
        ptype = 6 if int32 else 9
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                self.conn.mav.param_set_send(self.sysid, 1, name.encode(), wire, ptype)
            try:
                return self.wait("PARAM_VALUE", lambda m: m.param_id == name, 1.0)
            except AssertionError:
                continue
        raise AssertionError(f"no PARAM_VALUE for {name}")

    # -- setpoint stream ---------------------------------------------------------------------------
    def set_target(self, n: float, e: float, d: float, vn: float = 0.0, ve: float = 0.0, vd: float = 0.0,
                   yaw: float = 0.0, mask: int = 2496) -> None:
        with self._lock:
            self._target = (n, e, d, vn, ve, vd, yaw)
            self._mask = mask

    def start_stream(self, hz: float = 25.0) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, args=(1.0 / hz,), daemon=True)
        self._thread.start()

    def stop_stream(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
            self._thread = None

    def _run(self, period_s: float) -> None:
        while not self._stop.wait(period_s):
            with self._lock:
                if self._target is None:
                    continue
                n, e, d, vn, ve, vd, yaw = self._target
                self.conn.mav.set_position_target_local_ned_send(0, self.sysid, 1, 1, self._mask, n, e, d, vn, ve,
                                                                 vd, 0, 0, 0, yaw, 0)


def near(m: Any, n: float, e: float, d: float, tol_m: float) -> bool:
    return math.dist((m.x, m.y, m.z), (n, e, d)) < tol_m


NAN = math.nan
LOITER = 50593792  # PX4 AUTO.LOITER custom_mode


def armable(m: Any) -> bool:
    return bool(m.onboard_control_sensors_health & 0x10000000)


def take_off(c: UdpClient, alt: float = 1.0) -> None:
    """A PX4 SITL on ``c``: wait until armable, arm, MAV_CMD_NAV_TAKEOFF to ``alt`` m, holding in AUTO.LOITER."""
    c.wait("HEARTBEAT", lambda m: m.autopilot == 12, 20, "PX4 heartbeat")
    c.wait("SYS_STATUS", armable, 30, "armable")
    assert c.command(400, 1) == 0
    assert c.command(22, 0, 0, 0, NAN, NAN, NAN, alt) == 0
    c.wait("LOCAL_POSITION_NED", lambda m: m.z < -(alt - 0.1), 30, "takeoff altitude")
    c.wait("HEARTBEAT", lambda m: m.custom_mode == LOITER and m.base_mode & 128, 20, "AUTO.LOITER, armed")
