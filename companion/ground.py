"""The daemon's answers to ``teach`` and ``frame_check`` (control thread; never queued for the mission).

Both read the telemetry store and the map flown (:class:`~companion.map_updates.MapHolder`) and keep the
ground frame (:class:`~companion.frame_check.FrameKeeper`). A taught place is written to the map file
(:mod:`companion.teach`) and put into the map flown at once, so ``goto NAME`` works right after.
"""

from __future__ import annotations

from collections.abc import Callable

from companion.clock import Clock
from companion.commands import FrameCheck, GroundCommand, Reply, Teach
from companion.config import Config
from companion.flightlog import EventLog
from companion.frame_check import FrameKeeper, FrameOffset, dock_offset, landmark_offset
from companion.interfaces import TelemetrySource
from companion.map_updates import MapHolder
from companion.teach import TeachError, check_name, taught_position, write_place
from mission.errors import MapError
from mission.frames import FrameAlignment

FlightFrame = Callable[[], "tuple[FrameAlignment, float] | None"]


class GroundTools:
    def __init__(self, cfg: Config, telemetry: TelemetrySource, maps: MapHolder, clock: Clock, events: EventLog,
                 flight_frame: FlightFrame):
        self.cfg = cfg
        self.telemetry = telemetry
        self.maps = maps
        self.clock = clock
        self.events = events
        self.flight_frame = flight_frame
        origin = cfg.frame.origin_m
        self.keeper = FrameKeeper(None if origin is None else FrameAlignment(origin, cfg.frame.yaw_deg))

    def handle(self, cmd: GroundCommand) -> Reply:
        if isinstance(cmd, Teach):
            return self.teach(cmd)
        return self.frame_check(cmd)

    def teach(self, cmd: Teach) -> Reply:
        room_map = self.maps.room_map
        profile = self.maps.profile
        try:
            check_name(cmd.name, room_map.places, cmd.replace)
            frame = self.keeper.current(self.flight_frame())
            point = taught_position(self.telemetry.snapshot(), frame, self.cfg.safety.telemetry_timeout_s, cmd.z_m)
            room_map.check_point(f"places.{cmd.name}", point, profile)
            _, backup = write_place(self.maps.map_path, cmd.name, point, profile)
            self.maps.set_place(cmd.name, point)
        except (TeachError, MapError) as exc:
            return Reply.refused(f"teach {cmd.name}: {exc}")
        assert frame is not None
        self.events.emit("command", f"taught place {cmd.name} at {list(point)} ({frame.kind})", place=cmd.name,
                         position_m=list(point), frame=frame.kind)
        return Reply.accepted({"place": cmd.name, "position_m": list(point), "frame": frame.kind,
                               "map_path": self.maps.map_path, "backup": str(backup)})

    def frame_check(self, cmd: FrameCheck) -> Reply:
        what = f"frame_check {cmd.landmark}" if cmd.landmark else "frame_check"
        snap = self.telemetry.snapshot()
        if snap.armed or snap.in_air:
            return Reply.refused(f"{what}: the vehicle is {'armed' if snap.armed else 'in the air'}; check it on the "
                                 "ground before anyone flies")
        if snap.position_ned_m is None or snap.age_s("LOCAL_POSITION_NED") > self.cfg.safety.telemetry_timeout_s:
            return Reply.refused(f"{what}: no fresh position estimate from the flight controller")
        room_map = self.maps.room_map
        yaw_ned = None if snap.attitude_rad is None else snap.attitude_rad[2]
        try:
            dock = room_map.dock
            if cmd.landmark is None:
                if self.keeper.pinned:
                    frame = self.keeper.current()
                else:
                    frame = self.keeper.align_at_dock(dock, snap.position_ned_m, self.cfg.frame.yaw_deg,
                                                      self.clock.now())
                assert frame is not None
                offset = dock_offset(frame, snap.position_ned_m, yaw_ned, dock, cmd.dock_yaw_deg)
            else:
                if cmd.landmark not in room_map.places:
                    known = ", ".join(sorted(room_map.places)) or "none"
                    return Reply.refused(f"{what}: no place named {cmd.landmark!r}; places are {known}")
                frame = self.keeper.current(self.flight_frame())
                if frame is None:
                    return Reply.refused(f"{what}: no frame to check in: run `companion frame check` with the drone "
                                         "on the dock first (or pin frame.origin in the config)")
                offset = landmark_offset(frame, snap.position_ned_m, cmd.landmark, room_map.places[cmd.landmark],
                                         dock)
        except MapError as exc:
            return Reply.refused(f"{what}: {exc}")
        self.events.emit("command", f"frame check: {describe(offset)}", **offset.to_dict())
        return Reply.accepted(offset.to_dict())


def describe(offset: FrameOffset) -> str:
    """One line for people: reported vs map and the error."""
    ex, ey, ez = offset.error_m
    yaw = "" if offset.yaw_error_deg is None else f", yaw {offset.yaw_error_deg:+.1f} deg ({offset.yaw_source})"
    rep = ", ".join(f"{c:.2f}" for c in offset.reported_m)
    exp = ", ".join(f"{c:.2f}" for c in offset.expected_m)
    return (f"{offset.reference} ({offset.frame}): reported [{rep}] vs map [{exp}]: off by x {ex:+.3f}, y {ey:+.3f}, "
            f"z {ez:+.3f} m ({offset.horizontal_m:.3f} m horizontally){yaw}")


