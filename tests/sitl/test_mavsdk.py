"""MAVSDK 4.x (asyncio API) flights against sitl_sim.

1. Conformance, after PX4's test/mavsdk_tests checklist: connect -> local position ok and armable -> arm ->
   take off -> offboard position and velocity setpoints -> goto within 0.3 m before a deadline -> hold ->
   land -> disarmed -> home within 2 m; then a second flight ended by failure injection (position loss ->
   landed and disarmed).
2. MAVSDK's canonical offboard example (examples/offboard_position_ned.py): arm on the ground,
   set_position_ned(0, 0, 0, 0) and offboard.start() at once, a few setpoints, offboard.stop(), land.
MAVSDK's command timeouts are wall-clock, so these run at speedup 2.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any, TypeVar

import pytest
from mavsdk.asyncio import Configuration, Mavsdk  # a core dependency: fail, never skip, without it
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.failure import FailureAsync, FailureType, FailureUnit
from mavsdk.asyncio.plugins.info import InfoAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw, VelocityNedYaw
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync
from mavsdk.component_type import ComponentType

pytestmark = pytest.mark.sitl
ROOM = Path(__file__).parent / "rooms" / "open.yaml"
INSTANCE = 15
EXAMPLE_INSTANCE = 16
T = TypeVar("T")


async def first_match(stream: AsyncIterator[T], pred: Callable[[T], bool], timeout_s: float, what: str) -> T:
    """The first item of ``stream`` for which ``pred`` holds, or fail after ``timeout_s`` (wall clock)."""

    async def scan() -> T:
        try:
            async for item in stream:
                if pred(item):
                    return item
        finally:
            await stream.aclose()  # type: ignore[attr-defined]
        raise AssertionError(f"stream ended before {what}")

    try:
        return await asyncio.wait_for(scan(), timeout_s)
    except TimeoutError:
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}") from None


def dist(pv: Any, n: float, e: float, d: float) -> float:
    p = pv.position
    return math.sqrt((p.north_m - n) ** 2 + (p.east_m - e) ** 2 + (p.down_m - d) ** 2)


@asynccontextmanager
async def ready_autopilot(port: int) -> AsyncIterator[tuple[Any, TelemetryAsync, ActionAsync, OffboardAsync]]:
    """MAVSDK as a ground station on ``port``: the first autopilot, once its local position is ok and it
    is armable (PX4's test bar: connected within 25 s, healthy within 30 s)."""
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as sdk:
        await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await sdk.first_autopilot(25.0)
        assert system is not None, "no autopilot within 25 s"
        tel, action, offboard = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
        await first_match(tel.subscribe_health(), lambda h: h.is_local_position_ok and h.is_armable, 30,
                          "local position ok and armable")
        yield system, tel, action, offboard


async def fly(port: int) -> None:
    async with ready_autopilot(port) as (system, tel, action, offboard):
        start = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 10, "position")
        n0, e0 = start.position.north_m, start.position.east_m
        assert (n0, e0) == pytest.approx((2.0, 2.0), abs=0.05)  # under the dock, local NED = room
        assert start.position.down_m == pytest.approx(0.0, abs=0.05)

        version = await InfoAsync(system).get_version()  # AUTOPILOT_VERSION
        assert (version.flight_sw_major, version.flight_sw_minor) == (1, 15)
        params = ParamAsync(system)
        assert await params.get_param_float("COM_OF_LOSS_T") == pytest.approx(1.0)
        await params.set_param_int("COM_OBL_RC_ACT", 5)  # INT32, PX4's bytewise encoding
        assert await params.get_param_int("COM_OBL_RC_ACT") == 5
        await tel.set_rate_position_velocity_ned(20.0)  # SET_MESSAGE_INTERVAL

        await action.set_takeoff_altitude(1.0)
        await action.arm()
        await first_match(tel.subscribe_armed(), lambda a: a, 5, "armed")
        await action.takeoff()
        await first_match(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.down_m < -0.9, 20,
                          "takeoff to 1 m")
        await first_match(tel.subscribe_in_air(), lambda a: a, 5, "in air")
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 15, "hold after takeoff")

        # Offboard: seed with the current position and a finite yaw, let the stream run, then switch.
        here = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 5, "position")
        await offboard.set_position_ned(PositionNedYaw(here.position.north_m, here.position.east_m,
                                                       here.position.down_m, 0.0))
        await asyncio.sleep(1.5)  # a stream already running before the switch: MAVSDK resends at 20 Hz
        await offboard.start()
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5, "offboard")

        for n, e, d in ((3.5, 2.0, -1.2), (3.5, 3.5, -1.5), (2.0, 3.5, -1.0)):
            await offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            await first_match(tel.subscribe_position_velocity_ned(), lambda pv, n=n, e=e, d=d: dist(pv, n, e, d)
                              < 0.3, 10, f"goto ({n}, {e}, {d}) within 0.3 m")

        await offboard.set_velocity_ned(VelocityNedYaw(0.0, -0.4, 0.0, 0.0))  # west at 0.4 m/s
        await first_match(tel.subscribe_position_velocity_ned(), lambda pv: pv.velocity.east_m_s < -0.3, 10,
                          "velocity setpoint followed")
        await first_match(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.east_m < 2.6, 10,
                          "back over the dock")
        here = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 5, "position")
        await offboard.set_position_ned(PositionNedYaw(2.0, 2.0, -1.0, 0.0))
        await first_match(tel.subscribe_position_velocity_ned(), lambda pv: dist(pv, 2.0, 2.0, -1.0) < 0.3,
                          10, "over the dock within 0.3 m")

        await offboard.stop()  # PX4 goes to Hold
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 5, "hold")
        held = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 5, "position")

        await action.land()
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 5, "land mode")
        await first_match(tel.subscribe_armed(), lambda a: not a, 60, "disarmed after landing")
        await first_match(tel.subscribe_in_air(), lambda a: not a, 5, "on the ground")
        final = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 5, "position")
        assert math.hypot(final.position.north_m - held.position.north_m,
                          final.position.east_m - held.position.east_m) < 0.3  # landed straight down
        assert math.hypot(final.position.north_m - n0, final.position.east_m - e0) < 2.0  # home within 2 m
        home = await first_match(tel.subscribe_home(), lambda h: True, 10, "home position")
        assert math.isfinite(home.relative_altitude_m)

        # A second flight, then failure injection (PX4's test bar: position loss ends landed and disarmed).
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 5, "hold after landing")
        await params.set_param_int("SYS_FAILURE_EN", 1)
        await action.arm()
        await action.takeoff()
        await first_match(tel.subscribe_position_velocity_ned(), lambda pv: pv.position.down_m < -0.9, 20,
                          "second takeoff")
        await FailureAsync(system).inject(FailureUnit.SENSOR_VIO, FailureType.OFF, 0)
        await first_match(tel.subscribe_health(), lambda h: not h.is_local_position_ok, 10, "position lost")
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 10, "failsafe land")
        await first_match(tel.subscribe_armed(), lambda a: not a, 60, "landed and disarmed after the failure")


def test_mavsdk_conformance_flight(sitl: Callable[..., Any]) -> None:
    handle = sitl(INSTANCE, "--speedup", "2", map_path=ROOM)
    asyncio.run(asyncio.wait_for(fly(handle.api_port), 200))
    assert handle.alive(), handle.log_text()


async def offboard_example(port: int) -> None:
    """MAVSDK's offboard_position_ned example, in our room (local NED = room frame, the dock at 2, 2)."""
    async with ready_autopilot(port) as (system, tel, action, offboard):

        await action.arm()
        await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, 0.0, 0.0))  # the example's first setpoint
        await offboard.start()  # at once: PX4 accepts a setpoint younger than COM_OF_LOSS_T
        await offboard.set_position_ned(PositionNedYaw(2.0, 2.0, -1.0, 0.0))  # up over the dock
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.OFFBOARD, 5, "offboard")
        for n, e, d in ((2.0, 2.0, -1.0), (3.0, 2.0, -1.2), (3.0, 3.0, -1.2), (2.0, 2.0, -1.0)):
            await offboard.set_position_ned(PositionNedYaw(n, e, d, 0.0))
            await first_match(tel.subscribe_position_velocity_ned(), lambda pv, n=n, e=e, d=d: dist(pv, n, e, d)
                              < 0.3, 15, f"goto ({n}, {e}, {d}) within 0.3 m")
        assert await first_match(tel.subscribe_in_air(), lambda a: True, 5, "in air state")

        await offboard.stop()
        await first_match(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 5, "hold after stop")
        await action.land()
        await first_match(tel.subscribe_armed(), lambda a: not a, 60, "disarmed after landing")
        final = await first_match(tel.subscribe_position_velocity_ned(), lambda pv: True, 5, "position")
        assert dist(final, 2.0, 2.0, 0.0) < 0.3  # landed under the last setpoint


def test_mavsdk_offboard_example_sequence(sitl: Callable[..., Any]) -> None:
    handle = sitl(EXAMPLE_INSTANCE, "--speedup", "2", map_path=ROOM)
    asyncio.run(asyncio.wait_for(offboard_example(handle.api_port), 150))
    assert handle.alive(), handle.log_text()
