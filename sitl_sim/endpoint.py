"""The SITL's MAVLink endpoint: the vehicle, its commander and two links, stepped in simulated time.

:class:`Endpoint` has no sockets: datagrams go in with :meth:`Endpoint.receive` and come out of
:meth:`Endpoint.take_outgoing`, so tests drive it through in-memory pipes. :class:`sitl_sim.udp.UdpEndpoint` is the
thin shell that binds the UDP ports exactly where PX4 SITL has them and paces the simulation against the
wall clock (``speedup`` times faster than real time; every timestamp on the wire is simulated time).

Links: 0 "api" (binds 14580+N, sends to 14540+N, PX4's onboard stream profile), 1 "gcs" (binds 18570+N,
sends to 14550 for every instance as PX4 does, or to the port given; PX4's normal profile). Each replies
to whoever last wrote a valid message to it.
"""

from __future__ import annotations

import heapq
import logging
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from . import telemetry as tm
from .commander import Commander
from .faults import FaultPlan, FaultSpecError, parse_fault
from .handlers import handle_message
from .link import Link

log = logging.getLogger(__name__)

API_BIND_PORT, API_PEER_PORT, GCS_BIND_PORT, GCS_PEER_PORT = 14580, 14540, 18570, 14550
SEV_WARNING, SEV_NOTICE = 4, 5


@dataclass(frozen=True)
class Ports:
    api_bind: int
    api_peer: int
    gcs_bind: int
    gcs_peer: int

    @classmethod
    def for_instance(cls, instance: int, gcs_peer: int | None = None) -> Ports:
        """PX4 SITL's UDP ports of instance N: API 14580+N -> 14540+N, GCS 18570+N -> 14550 (shared by
        every instance; ``gcs_peer`` overrides it)."""
        return cls(API_BIND_PORT + instance, API_PEER_PORT + instance, GCS_BIND_PORT + instance,
                   GCS_PEER_PORT if gcs_peer is None else gcs_peer)


class Endpoint:
    """Vehicle + commander + links + faults; advanced by :meth:`step` (no sockets, no clock)."""

    def __init__(self, commander: Commander, faults: FaultPlan | None = None,
                 rng: np.random.Generator | None = None, signing_key: bytes | None = None,
                 signing_timestamp: int = 0, fault_control: bool = False, sensing: Any = None) -> None:
        self.commander = commander
        self.sensing = sensing  # sitl_sim.sensors.suite.SensorSuite: world actors and sensors (optional)
        self.fault_control = fault_control  # accept STATUSTEXT "fault:SPEC" from clients (debug hook)
        self.fault_texts_rejected = 0
        self.vehicle = commander.vehicle
        self.faults = faults or FaultPlan()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        px4 = commander.dialect.is_px4
        ids = {"system_id": commander.config.system_id, "component_id": commander.config.component_id}
        self.links = [
            Link("api", tm.ONBOARD_RATES_HZ if px4 else tm.ARDUPILOT_RATES_HZ, link_id=0, **ids),
            Link("gcs", tm.NORMAL_RATES_HZ if px4 else tm.ARDUPILOT_RATES_HZ, link_id=1, **ids),
        ]
        if signing_key is not None:
            for link in self.links:
                link.enable_signing(signing_key, signing_timestamp)
        self.now_s = 0.0
        self._seq = 0
        self._inbox: list[tuple[float, int, int, bytes]] = []
        self._outbox: list[tuple[float, int, int, bytes]] = []
        self._announced_collisions = 0
        self._setup_signing_refused = 0
        self._physical_faults = any(f.kind in ("wind", "gust", "sag", "motor") for f in self.faults.faults)
        self._injected_before = False
        self._greeted: set[int] = set()
        self._announce_faults(-1.0, 0.0)

    # ------------------------------------------------------------------------------------------------
    # datagrams in and out

    def receive(self, link_index: int, datagram: bytes) -> None:
        """A datagram arrived on a link now (faults may drop or delay it)."""
        if self._faulted(link_index):
            return
        latency = self.faults.latency_s(self.now_s)
        if latency > 0:
            self._push(self._inbox, self.now_s + latency, link_index, datagram)
        else:
            self._process(link_index, datagram)

    def take_outgoing(self) -> list[tuple[int, bytes]]:
        """Datagrams due to leave now, as (link index, bytes)."""
        out = []
        while self._outbox and self._outbox[0][0] <= self.now_s + 1e-9:
            _, _, link_index, data = heapq.heappop(self._outbox)
            out.append((link_index, data))
        return out

    def _faulted(self, link_index: int) -> bool:
        if not self.faults.faults:
            return False
        if self.faults.link_cut(self.now_s):
            self.links[link_index].stats.dropped_by_fault += 1
            return True
        loss = self.faults.loss_fraction(self.now_s)
        if loss > 0 and self.rng.random() < loss:
            self.links[link_index].stats.dropped_by_fault += 1
            return True
        return False

    def _push(self, queue: list[tuple[float, int, int, bytes]], at_s: float, link: int, data: bytes) -> None:
        self._seq += 1
        heapq.heappush(queue, (at_s, self._seq, link, data))

    def _process(self, link_index: int, datagram: bytes) -> bool:
        link = self.links[link_index]
        msgs = link.decode(datagram)
        if msgs and link_index not in self._greeted:
            self._greeted.add(link_index)  # a client appeared: tell it about the faults already active
            for f in self.faults.faults:
                if f.active(self.now_s) or f.kind == "maperr":
                    self.send(link_index, tm.statustext(SEV_WARNING, f"fault: {f.describe()}"))
        debug = log.isEnabledFor(logging.DEBUG)
        for msg in msgs:
            if debug:
                log.debug("%s rx %s from %d/%d", link.name, msg.get_type(), msg.get_srcSystem(),
                          msg.get_srcComponent())
            if msg.get_type() == "SETUP_SIGNING":
                self._setup_signing(msg)
                continue
            if msg.get_type() == "STATUSTEXT" and str(msg.text).startswith("fault:"):
                self._fault_text(str(msg.text))
                continue
            try:
                replies = handle_message(self.commander, msg, self.now_s, link.session)
            except Exception:  # a bug must not take the vehicle down with it
                log.exception("%s: error handling %s", link.name, msg.get_type())
                link.stats.malformed += 1
                continue
            for reply in replies:
                self.send(link_index, reply)
        return bool(msgs)

    def _setup_signing(self, msg: Any) -> None:
        """SETUP_SIGNING: honoured only while disarmed; the key is never logged or forwarded."""
        if self.commander.armed or msg.target_system not in (0, self.commander.config.system_id):
            self._setup_signing_refused += 1
            self.commander.announce(SEV_WARNING, "signing: SETUP_SIGNING refused")
            return
        key = bytes(msg.secret_key)
        for link in self.links:
            link.enable_signing(key, int(msg.initial_timestamp))
        self.commander.announce(SEV_NOTICE, "signing: key installed")

    def _fault_text(self, text: str) -> None:
        """STATUSTEXT "fault:SPEC" (``--fault-control``): add a fault; its @T counts from now."""
        spec = text[len("fault:"):].strip()
        if not self.fault_control:
            self.fault_texts_rejected += 1
            return
        try:
            fault = parse_fault(spec)
            if fault.kind == "maperr":
                raise FaultSpecError("maperr cannot be added at runtime")
        except FaultSpecError as exc:
            self.fault_texts_rejected += 1
            self.commander.announce(SEV_WARNING, f"fault rejected: {str(exc)[:35]}")
            return
        shifted = replace(fault, start_s=fault.start_s + self.now_s)
        self.faults = FaultPlan(self.faults.faults + (shifted,))
        self._physical_faults = any(f.kind in ("wind", "gust", "sag", "motor") for f in self.faults.faults)

    def send(self, link_index: int, msg: mavlink.MAVLink_message) -> None:
        """Encode on a link and queue (through the faults)."""
        link = self.links[link_index]
        data = link.encode(msg)
        if self._faulted(link_index):
            return
        self._push(self._outbox, self.now_s + self.faults.latency_s(self.now_s), link_index, data)

    def broadcast(self, msg: mavlink.MAVLink_message) -> None:
        for i in range(len(self.links)):
            self.send(i, msg)

    # ------------------------------------------------------------------------------------------------
    # simulation step

    def step(self, dt_s: float) -> None:
        """Advance the simulation by ``dt_s`` and queue the telemetry that falls due."""
        while self._inbox and self._inbox[0][0] <= self.now_s + 1e-9:
            _, _, link_index, data = heapq.heappop(self._inbox)
            self._process(link_index, data)
        self._apply_physical_faults()
        self.commander.tick(self.now_s)
        self.vehicle.step(dt_s)
        t0, self.now_s = self.now_s, self.now_s + dt_s
        self._announce_faults(t0, self.now_s)
        if self.sensing is not None:
            self.sensing.step(self)
        self._announce_collisions()
        for msg in self.commander.drain_broadcast():
            self.broadcast(msg)
        self._stream()

    def _apply_physical_faults(self) -> None:
        injected = self.commander.motors_off
        if not self._physical_faults and not injected and not self._injected_before:
            return
        self._injected_before = bool(injected)
        d = self.vehicle.disturbances
        d.wind_m_s = self.faults.wind_m_s(self.now_s)
        d.battery_sag_v = self.faults.sag_v(self.now_s)
        eff = self.faults.motor_efficiency(self.now_s)
        for i in injected:
            eff[i] = 0.0
        d.motor_efficiency = eff

    def add_faults(self, *specs: str) -> None:
        """Add faults at runtime (simulated times in the specs are absolute), e.g. from a test."""
        extra = FaultPlan.parse(list(specs)).faults
        if any(f.kind == "maperr" for f in extra):
            raise ValueError("maperr is built into the world at start; it cannot be added at runtime")
        self.faults = FaultPlan(self.faults.faults + extra)
        self._physical_faults = any(f.kind in ("wind", "gust", "sag", "motor") for f in self.faults.faults)
        for f in extra:
            if f.start_s < self.now_s:  # later starts are announced by step()
                self.commander.announce(SEV_WARNING, f"fault: {f.describe()}")

    def _announce_faults(self, t0_s: float, t1_s: float) -> None:
        """STATUSTEXT "fault: ..." when a fault starts (at boot for those starting at 0) and ends."""
        if t0_s < 0:
            started = [f for f in self.faults.faults if f.start_s == 0]
        else:
            started = [f for f in self.faults.started_between(t0_s, t1_s) if f.start_s > 0]
            for f in self.faults.ended_between(t0_s, t1_s):
                self.commander.announce(SEV_NOTICE, f"fault: {f.kind} ended")
        for f in started:
            self.commander.announce(SEV_WARNING, f"fault: {f.describe()}")

    def _announce_collisions(self) -> None:
        events = self.vehicle.collision_events
        while self._announced_collisions < len(events):
            e = events[self._announced_collisions]
            self._announced_collisions += 1
            actor = e.what.split(" ", 1)[0] in ("person", "pet", "object")  # world actors: "collision person"
            parked = "" if self.commander.armed else " (disarmed)"  # e.g. a person walking into the parked vehicle
            self.commander.announce(SEV_WARNING, f"collision {'' if actor else 'with '}{e.what} at "
                                    f"{e.speed_m_s:.1f} m/s{parked}")

    def _stream(self) -> None:
        state = self.vehicle.state
        status = None
        reported = None
        for i, link in enumerate(self.links):
            due = link.session.scheduler.due(self.now_s)
            if not due:
                continue
            if status is None:
                status = self.commander.status(self.now_s, self._drop_rate())
                std = self.faults.noise_std_m(self.now_s)
                reported = state.position_m + self.rng.normal(0.0, std, 3) if std > 0 else state.position_m
            for msg_id in due:
                if msg_id == tm.NAMED_VALUE_INT:
                    self.send(i, tm.rx_drop_counter(self.now_s, self.stats()["dropped_total"]))
                    if self.commander.counters.proximity_received:
                        self.send(i, tm.proximity_counter(self.now_s, self.commander.counters.proximity_received))
                    continue
                msg = tm.build(msg_id, self.now_s, state, status, reported)
                if msg is not None:
                    self.send(i, msg)

    def _drop_rate(self) -> int:
        return int(round(min(self.faults.loss_fraction(self.now_s), 1.0) * 10000))

    # ------------------------------------------------------------------------------------------------
    # counters

    def stats(self) -> dict[str, Any]:
        c = self.commander.counters
        per_link = {link.name: vars(link.stats).copy() for link in self.links}
        dropped = sum(s["malformed"] + s["truncated"] + s["signature_rejected"] for s in per_link.values())
        counted = ("foreign_target", "bad_setpoints", "bad_commands", "unsupported_commands", "proximity_received")
        return {
            "time_s": self.now_s,
            "links": per_link,
            **{name: getattr(c, name) for name in counted},
            "params_rejected": self.commander.params.rejected,
            "setup_signing_refused": self._setup_signing_refused,
            "fault_texts_rejected": self.fault_texts_rejected,
            "dropped_total": (dropped + c.foreign_target + c.bad_setpoints + c.bad_commands
                              + self.commander.params.rejected + self.fault_texts_rejected),
            "collisions": len(self.vehicle.collision_events),
        }
