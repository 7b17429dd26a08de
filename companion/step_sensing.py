"""Acting on the sensing decision of a tick (the perception core's :class:`~companion.perception.Decision`).

Called by :func:`companion.step_flight.follow` after every monitoring tick. GO / SLOW / CREEP / HOLD set the
speed limit of the leg's :class:`~companion.governed.GovernedSource` (a smooth change along the planned path;
HOLD is a stop on the path, GO the planned speed); RETREAT, REPLAN and a blocked RETURN_TO_DOCK / LAND raise
to the leg, hover and mission loops (:class:`Retreat`, :class:`SenseReplan`, :class:`Blocked`). FAILSAFE
(sensor timeout) is not handled here: the failsafe supervisor trips ``sensor_timeout`` in the same tick
(hold, then land).
"""

from __future__ import annotations

import math

from companion.failsafe_supervisor import Phase
from companion.flight_context import Blocked, Flight, PreflightError, Retreat, SenseReplan
from companion.governed import GovernedSource
from companion.perception import Reaction
from companion.setpoints import Source

SAME_RETREAT_M = 0.5  # a new retreat setpoint this close to the one flown to is the same retreat
SPEED_ACTIONS = (Reaction.GO, Reaction.SLOW, Reaction.CREEP, Reaction.HOLD, Reaction.FAILSAFE)


def act_on_decision(f: Flight, source: Source, phase: Phase, retreating_to: tuple[float, float] | None = None
                    ) -> None:
    """Apply ``f.decision`` to ``source`` or raise to change course (see the module text)."""
    d = f.decision
    rt = f.parts.sensing
    if rt is not None:
        watch = None if d is None or f.sensing_paused else d.look_at_xy_m
        # holding for, backing away from or crawling toward someone: keep them in view
        f.parts.streamer.set_look_at(watch, 0.0 if watch is None or d is None else d.look_off_travel_max_rad)
    if d is None or rt is None or f.sensing_paused:
        return
    if d.action in SPEED_ACTIONS:
        if isinstance(source, GovernedSource):
            limit = (math.inf if d.action is Reaction.GO
                     else 0.0 if d.action in (Reaction.HOLD, Reaction.FAILSAFE) else d.speed_m_s)
            source.set_speed_limit(limit, f.now())
        return
    if d.action is Reaction.RETREAT and d.setpoint_m is not None:
        target = (d.setpoint_m[0], d.setpoint_m[1])
        if retreating_to is not None and math.dist(target, retreating_to) <= SAME_RETREAT_M:
            return
        raise Retreat(d.setpoint_m, d.detail)
    if d.action is Reaction.REPLAN:
        obstacles = rt.new_obstacles(d.obstacles)
        if phase is Phase.LEG and obstacles:
            raise SenseReplan(obstacles, d.detail)
        return
    if d.action is Reaction.RETURN_TO_DOCK:
        raise Blocked(d.detail, None)
    if d.action is Reaction.LAND:
        raise Blocked(d.detail, d.setpoint_m)


def sensing_ready(f: Flight) -> None:
    """Before arming, with sensing on: a fresh perception in the aligned room frame, and a first scan
    within ``sensing.timeout_s`` (else refused: exit 2, nothing armed)."""
    rt = f.parts.sensing
    if rt is None:
        return
    rt.start_flight(f.parts.telemetry.alignment)
    timeout_s = f.parts.cfg.sensing.perception.timeout_s
    deadline = f.now() + max(timeout_s, 1.0)
    while not rt.has_scan():
        if f.now() >= deadline:
            raise PreflightError(f"sensing.enabled: no obstacle scan (OBSTACLE_DISTANCE) within {timeout_s:g} s")
        f.snapshot()
        f.sleep(0.05)
    f.emit("sensing", "sensor data flowing: obstacle scans received")
