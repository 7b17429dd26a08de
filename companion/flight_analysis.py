"""Arithmetic on a :class:`~companion.flight_record.FlightRecord` (pure: no files, no printing)."""

from __future__ import annotations

import datetime as _dt

import numpy as np

from companion.flight_record import FlightRecord, FloatArray, Series


def tracking_error(position: Series, setpoint: Series, max_age_s: float = 1.0,
                   offboard: Series | None = None) -> Series:
    """Distance (m) from each flown position to the setpoint in force at that time.

    The setpoint in force is the latest one sent at or before the position's time, and no older than
    ``max_age_s``; with ``offboard`` (the flight controller's mode from its HEARTBEATs, 1 = following
    the companion) only times between two heartbeats in that mode count: outside it (arming,
    AUTO.LAND) no setpoint is in force.
    Returns (M, 1).
    """
    if len(position) == 0 or len(setpoint) == 0:
        return Series.empty(1)
    idx = np.searchsorted(setpoint.t_s, position.t_s, side="right") - 1
    valid = idx >= 0
    valid[valid] &= position.t_s[valid] - setpoint.t_s[idx[valid]] <= max_age_s
    if offboard is not None and len(offboard):
        # HEARTBEATs come at about 1 Hz: a time counts only when the heartbeats before and after it
        # both say OFFBOARD/GUIDED (the switch may have happened anywhere between two of them)
        on = offboard.values[:, 0] > 0.5
        before = np.searchsorted(offboard.t_s, position.t_s, side="right") - 1
        after = np.minimum(before + 1, len(on) - 1)
        valid &= (before >= 0) & on[np.maximum(before, 0)] & (on[after] | (before == len(on) - 1))
    err = np.linalg.norm(position.values[valid] - setpoint.values[idx[valid]], axis=1)
    return Series(position.t_s[valid], err[:, None])


def flight_tracking_error(record: FlightRecord) -> Series:
    """:func:`tracking_error` of a flight, counted while the flight controller follows the companion."""
    return tracking_error(record.position_m, record.setpoint_m, offboard=record.offboard)


def path_length_m(points: FloatArray) -> float:
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def event_times(record: FlightRecord, kind: str = "state") -> list[tuple[float, str]]:
    """(seconds on the tlog clock, label) of mission state changes (wall_time aligns the clocks).

    For ``kind="state"`` only records that carry a new ``state`` count, labelled with it; other kinds
    are labelled with their message.
    """
    if record.t0_unix_s is None:
        return []
    out: list[tuple[float, str]] = []
    last_state = None
    for e in record.events:
        if e.get("kind") != kind or not isinstance(e.get("wall_time"), str):
            continue
        if kind == "state":
            state = e.get("state")
            if not isinstance(state, str) or state == last_state:
                continue
            last_state, label = state, state
        else:
            label = str(e.get("message", ""))
        try:
            wall = _dt.datetime.fromisoformat(e["wall_time"].replace("Z", "+00:00"))
        except ValueError:
            continue
        if wall.tzinfo is None:
            wall = wall.replace(tzinfo=_dt.UTC)
        out.append((wall.timestamp() - record.t0_unix_s, label))
    return out
