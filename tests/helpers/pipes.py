"""Drive a sitl_sim :class:`~sitl_sim.endpoint.Endpoint` through in-memory pipes (no sockets).

A :class:`PipeClient` has its own pymavlink codec (system 255, component 190 by default) on one link of the
endpoint; :meth:`PipeClient.run` steps the simulation and collects what the SITL sent on that link.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.roommap import load_map
from sitl_sim.commander import Commander, CommanderConfig
from sitl_sim.endpoint import Endpoint
from sitl_sim.faults import FaultPlan, displaced_map
from sitl_sim.modes import PX4, Dialect

OPEN_ROOM = Path(__file__).resolve().parents[1] / "sitl" / "rooms" / "open.yaml"
FRAME_S = 0.004


def make_endpoint(faults: FaultPlan | None = None, dialect: Dialect = PX4, signing_key: bytes | None = None,
                  room: Path = OPEN_ROOM, seed: int = 0, estimator_init_s: float = 1.0,
                  vehicle_factory: Callable[..., object] | None = None) -> Endpoint:
    """An endpoint with the real physics (or ``vehicle_factory(room_map, start)``) in ``room``."""
    plan = faults or FaultPlan()
    room_map = load_map(room)
    true_map = displaced_map(room_map, *plan.map_offset_m())
    start = (room_map.dock[0], room_map.dock[1], 0.0)
    if vehicle_factory is None:
        from sitl_sim.physics.vehicle import QuadrotorVehicle

        vehicle = QuadrotorVehicle(room_map=true_map, start_position_m=start)
    else:
        vehicle = vehicle_factory(true_map, start)
    commander = Commander(vehicle, CommanderConfig(dialect=dialect, estimator_init_s=estimator_init_s))  # type: ignore[arg-type]
    return Endpoint(commander, plan, np.random.default_rng(seed), signing_key, 1_000_000)


class _Sink:
    def __init__(self) -> None:
        self.data = b""

    def write(self, b: bytes) -> None:
        self.data += bytes(b)


class PipeClient:
    """A MAVLink client on link ``link_index`` (0 API, 1 GCS) of an in-memory endpoint."""

    def __init__(self, endpoint: Endpoint, link_index: int = 0, system_id: int = 255, component_id: int = 190,
                 key: bytes | None = None) -> None:
        self.ep = endpoint
        self.link_index = link_index
        self._sink = _Sink()
        self.mav = mavlink.MAVLink(self._sink, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = 2_000_000
        self.received: list[tuple[float, mavlink.MAVLink_message]] = []
        self.raw: list[bytes] = []

    def encode(self, msg: mavlink.MAVLink_message) -> bytes:
        self._sink.data = b""
        self.mav.send(msg)
        return self._sink.data

    def send(self, msg: mavlink.MAVLink_message) -> None:
        self.ep.receive(self.link_index, self.encode(msg))

    def send_raw(self, data: bytes) -> None:
        self.ep.receive(self.link_index, data)

    def command(self, cmd: int, *params: float, target: tuple[int, int] = (1, 1)) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(*target, cmd, 0, *p))

    def run(self, seconds: float, every: Callable[[], None] | None = None, every_s: float = 0.05) -> None:
        """Step the endpoint for ``seconds`` of simulated time; call ``every`` each ``every_s``."""
        next_call = self.ep.now_s
        end = self.ep.now_s + seconds - 1e-9
        while self.ep.now_s < end:
            if every is not None and self.ep.now_s >= next_call:
                every()
                next_call += every_s
            self.ep.step(FRAME_S)
            self._collect()

    def _collect(self) -> None:
        for link_index, data in self.ep.take_outgoing():
            if link_index != self.link_index:
                continue
            self.raw.append(data)
            for m in self.mav.parse_buffer(data) or []:
                self.received.append((self.ep.now_s, m))

    def of_type(self, kind: str, since_s: float = -1.0) -> list[mavlink.MAVLink_message]:
        return [m for t, m in self.received if m.get_type() == kind and t >= since_s]

    def last(self, kind: str) -> mavlink.MAVLink_message:
        msgs = self.of_type(kind)
        assert msgs, f"no {kind} received"
        return msgs[-1]

    def acks(self, cmd: int) -> list[int]:
        return [int(m.result) for m in self.of_type("COMMAND_ACK") if m.command == cmd]

    def texts(self) -> list[str]:
        return [m.text for m in self.of_type("STATUSTEXT")]

    def position_setpoints(self, target: list[float], type_mask: int = 2496) -> Callable[[], None]:
        """For ``run(every=...)``: send SET_POSITION_TARGET_LOCAL_NED to ``target`` (NED, metres; a list the
        test may change in place), velocity and acceleration fields zero, with ``type_mask``."""

        def send() -> None:
            self.send(mavlink.MAVLink_set_position_target_local_ned_message(
                0, 1, 1, 1, type_mask, *target, 0.0, 0.0, 0.0, 0, 0, 0, 0.0, 0.0))

        return send
