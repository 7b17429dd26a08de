"""Safe endings: land at the dock, land where it is after an abort, or yield to the flight controller.

The landing protocol: hold the last position, command the land mode (retrying), stop streaming once it is
in (or when it cannot be confirmed, so the flight controller's own setpoint-loss action takes over), then
wait until landed and disarmed, asking again for the land mode when the link comes back and for a
disarm after a few seconds on the ground. Every command goes through the vehicle actions.

A stop (SIGTERM, Ctrl-C) does not end that wait while the link is up: the vehicle is still ours to land.
With the link lost it does: nothing the companion sends arrives, and the flight controller's own link-loss
failsafe has the vehicle. Measured (17 Dec): with the SITL killed, ``companion fly`` went on asking a dead
link for a disarm, on the last (stale) ON_GROUND it had heard, and exited 67 s after its SIGTERM.
"""

from __future__ import annotations

from companion import failsafe as fs
from companion.dialects.base import DialectError
from companion.failsafe_supervisor import Phase
from companion.flight_context import Flight, MissionAbort
from companion.link import CommandError
from companion.mission_state import MissionState
from companion.setpoints import HoldSource
from companion.status import FailsafeStatus
from companion.telemetry import Snapshot

DISARM_AFTER_ON_GROUND_S = 3.0  # ask for a disarm when the autopilot has not disarmed by itself by then
LAND_RESEND_S = 2.0  # ask for the land mode again this often while the HEARTBEAT shows another mode
MODE_CONFIRM_MAX_S = 15.0


def land_at_dock(f: Flight) -> None:
    f.set_state(MissionState.LANDING, "landing at the dock")
    land(f, f.parts.cfg.mission.land_deadline_s)


def land(f: Flight, deadline_s: float) -> None:
    """Hold, command the land mode (retrying), stop streaming once it is in, wait landed + disarmed."""
    act, streamer = f.parts.actions, f.parts.streamer
    streamer.set_source(HoldSource(f.position(), f.yaw_rad))
    f.expected_modes.add(act.land_mode)
    deadline = f.now() + deadline_s
    if _stopping_with_the_link_lost(f, f.snapshot()):
        streamer.stop()
        return
    try:
        act.land(min(MODE_CONFIRM_MAX_S, deadline_s))
        f.emit("command", f"mode {act.land_mode}")
    except (DialectError, CommandError) as exc:
        f.emit("error", f"land mode not confirmed ({exc}); stopping the stream so the flight "
               "controller's own setpoint-loss action takes over")
    streamer.stop()
    f.set_state(MissionState.LANDING, "landing")
    wait_disarmed(f, max(1.0, deadline - f.now()), command_disarm=True)


def _stopping_with_the_link_lost(f: Flight, snap: Snapshot) -> bool:
    """True (and said in the log) when a stop was asked for and the link is lost: give up the landing wait."""
    if not f.parts.stop.is_set() or snap.connected:
        return False
    f.emit("error", f"stopping with the link lost: landing not confirmed (last heard: mode {snap.mode}, "
           f"{snap.landed_state}); the flight controller's own link-loss failsafe has the vehicle")
    return True


def wait_disarmed(f: Flight, timeout_s: float, command_disarm: bool) -> None:
    act = f.parts.actions
    deadline = f.now() + timeout_s
    on_ground_since: float | None = None
    land_sent = f.now()
    while True:
        snap = f.snapshot()
        f.record(snap, Phase.LANDING)
        if not snap.armed and snap.connected:
            f.in_flight = False
            f.emit("state", "landed and disarmed", position_m=list(snap.position_m or ()))
            f.recorder.landed_position_m = snap.position_m
            return
        now = f.now()
        if _stopping_with_the_link_lost(f, snap):
            return
        if snap.landed_state == "ON_GROUND" and snap.connected:  # a stale ON_GROUND asks a dead link
            on_ground_since = on_ground_since or now
            if command_disarm and now - on_ground_since > DISARM_AFTER_ON_GROUND_S:
                try:
                    act.request_disarm()
                except CommandError as exc:
                    f.emit("error", f"disarm: {exc}")
        else:
            on_ground_since = None
        if command_disarm and snap.connected and snap.mode != act.land_mode and now - land_sent > LAND_RESEND_S:
            land_sent = now  # the link came back (or the command was lost): ask again
            try:
                act.request_land()
            except CommandError:
                pass  # no ACK yet: retried in 2 s; the link's error counter has it
        if now >= deadline:
            f.emit("error", f"not disarmed within {timeout_s:.0f} s (mode {snap.mode}, {snap.landed_state})")
            return
        f.sleep(0.1)


def handle_abort(f: Flight, exc: MissionAbort) -> None:
    """Act on an abort: land where it is, or yield to the flight controller (and watch it land)."""
    streamer = f.parts.streamer
    f.emit("failsafe", f"abort: {exc.detail} -> {exc.action.value}",
           reason=exc.reason.value if exc.reason else None, action=exc.action.value)
    f.set_failsafe(FailsafeStatus(reason=exc.reason.value if exc.reason else None, action=exc.action.value,
                                  detail=exc.detail))
    if not f.snapshot().armed and not f.in_flight:
        streamer.stop()
        return
    if exc.action is fs.Action.YIELD:
        streamer.stop()
        f.set_state(MissionState.ABORTED, f"yielded control: {exc.detail}")
        f.emit("state", "stopped streaming; the flight controller has control")
        if exc.reason is fs.Reason.FC_FAILSAFE:
            wait_disarmed(f, f.parts.cfg.mission.land_deadline_s, command_disarm=False)
        return
    f.set_state(MissionState.LANDING, f"landing: {exc.detail}")
    try:
        land(f, f.parts.cfg.mission.land_deadline_s)
    except MissionAbort as again:  # e.g. a pilot takes over during the landing: yield
        if again.action is fs.Action.YIELD:
            streamer.stop()
            f.emit("state", f"yielded during landing: {again.detail}")
