"""Four SITL instances side by side with PX4 SITL's ports and system ids, all flown at once.

Instance N (0..3): API bind 14580+N -> 14540+N, system id N+1, ground-station bind 18570+N. All four send
their ground-station link to one port, as PX4's instances all send to 14550; here that port is the test's
own (``--gcs-port``, see tests/helpers/sitl.py), so a concurrent test run's SITLs cannot mix in.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil

from tests.helpers.mavclient import UdpClient
from tests.helpers.sitl import private_gcs_port

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
INSTANCES = (0, 1, 2, 3)
SHARED_GCS_PORT = private_gcs_port(0)  # instances 1..3 send there too
NAN = math.nan
LOITER = 50593792


def armable(m: Any) -> bool:
    return bool(m.onboard_control_sensors_health & 0x10000000)


def gcs_heartbeats(gcs: Any, want: Callable[[Any], bool], systems: set[int], timeout_s: float,
                   what: str) -> None:
    """Wait until every system in ``systems`` sent a HEARTBEAT satisfying ``want`` to the shared port."""
    missing = set(systems)
    deadline = time.monotonic() + timeout_s
    while missing and time.monotonic() < deadline:
        m = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=0.2)
        if m is not None and m.get_srcComponent() == 1 and want(m):
            missing.discard(m.get_srcSystem())
    assert not missing, f"no {what} HEARTBEAT from systems {sorted(missing)} within {timeout_s} s"


def test_four_instances_side_by_side_with_px4_ports_and_system_ids(sitl: Callable[..., Any]) -> None:
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{SHARED_GCS_PORT}", source_system=254,
                                     source_component=190)
    clients: dict[int, UdpClient] = {}
    try:
        handles = {n: sitl(n, map_path=ROOM, gcs_port=SHARED_GCS_PORT) for n in INSTANCES}
        for n, h in handles.items():
            assert h.api_port == 14540 + n and h.api_bind_port == 14580 + n and h.gcs_bind_port == 18570 + n
            assert f"API udp 127.0.0.1:{14580 + n} -> {14540 + n}" in h.log_text()
            assert f"GCS udp 127.0.0.1:{18570 + n} -> {SHARED_GCS_PORT}, system {n + 1} " in h.log_text()
            clients[n] = UdpClient(h.api_port)
        gcs_heartbeats(gcs, lambda m: m.autopilot == 12, {n + 1 for n in INSTANCES}, 30, "PX4")
        for n, c in clients.items():
            c.wait("HEARTBEAT", lambda m: m.autopilot == 12, 20, f"instance {n} heartbeat")
            assert c.sysid == n + 1  # on its API port, each instance is its own system
            c.wait("SYS_STATUS", armable, 30, f"instance {n} armable")
        for n, c in clients.items():  # arm and take off all four, each to its own height
            assert c.command(400, 1) == 0, f"instance {n} arm"
            assert c.command(22, 0, 0, 0, NAN, NAN, NAN, 1.0 + 0.2 * n) == 0, f"instance {n} takeoff"
        for n, c in clients.items():
            alt = 1.0 + 0.2 * n
            c.wait("LOCAL_POSITION_NED", lambda m, alt=alt: m.z < -(alt - 0.1), 40, f"instance {n} at {alt} m")
        # all four in the air at once, as the shared ground station sees them
        gcs_heartbeats(gcs, lambda m: m.base_mode & 128 and m.custom_mode == LOITER,
                       {n + 1 for n in INSTANCES}, 30, "armed AUTO.LOITER")
        for n, c in clients.items():
            here = c.wait("LOCAL_POSITION_NED")
            assert here.z == pytest.approx(-(1.0 + 0.2 * n), abs=0.15), f"instance {n} holds its own height"
            assert c.command(21) == 0, f"instance {n} land"
        for n, c in clients.items():
            c.wait("HEARTBEAT", lambda m: not m.base_mode & 128, 60, f"instance {n} landed and disarmed")
        for n, c in clients.items():  # no cross-talk: each API port only ever heard its own instance
            assert set(c.conn.sysid_state) - {0} == {n + 1}, f"instance {n}'s API port heard others"
        assert set(gcs.sysid_state) - {0} == {n + 1 for n in INSTANCES}
        for h in handles.values():
            assert h.alive(), h.log_text()
    finally:
        for c in clients.values():
            c.close()
        gcs.close()
