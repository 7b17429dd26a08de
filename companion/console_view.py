"""The mission console's picture: a pure function of the status (no sockets, no clock, no keyboard).

:func:`render` turns one :class:`~companion.status.MissionStatus` plus the room map, the planned path and
the flown track into a rich renderable sized for ``width`` x ``height`` terminal cells (legible from
100 x 30 up). The console shell (:mod:`companion.console`) only feeds it and shows the result.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from rich.console import Group, RenderableType
from rich.layout import Layout
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from mission.roommap import RoomMap

from . import topview
from .status import MissionStatus

Point3 = Sequence[float]

_STATE_STYLE = {
    "idle": "bold white", "connecting": "bold yellow", "preflight": "bold yellow",
    "waiting_armable": "bold yellow", "arming": "bold yellow", "takeoff": "bold cyan",
    "outbound": "bold cyan", "hover": "bold cyan", "return": "bold cyan", "landing": "bold cyan",
    "holding": "bold magenta", "completed": "bold green", "aborted": "bold red", "failed": "bold red",
}

KEYS_HELP = "[b]h[/b] hold  [b]l[/b] land  [b]a[/b] abort  [b]q[/b] quit console (the flight goes on)"


@dataclass(frozen=True)
class Connection:
    """What the console shell knows about its link to the daemon (not the vehicle's link)."""

    attached: bool = True
    socket_path: str = ""
    data_age_s: float | None = None  # since the last status arrived
    error: str = ""  # why we are not attached, one line


def _num(value: float | None, fmt: str, unit: str = "", missing: str = "—") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return missing
    return f"{value:{fmt}}{unit}"


def _vec(values: Point3 | None, fmt: str = "+6.2f", unit: str = "") -> str:
    if values is None:
        return "—"
    return " ".join(_num(float(v), fmt) for v in values) + unit


def _bar(fraction: float, width: int = 14) -> str:
    f = min(1.0, max(0.0, fraction if math.isfinite(fraction) else 0.0))
    full = round(f * width)
    return "█" * full + "░" * (width - full)


def _section(table: Table, title: str) -> None:
    table.add_row(Text(title, style="bold underline"), "")


def _link_rows(table: Table, s: MissionStatus) -> None:
    link = s.link
    _section(table, "LINK")
    if link.connected:
        state = Text("connected", style="green")
    else:
        state = Text("LINK LOST" if link.url or link.heartbeat_age_s is not None else "not connected",
                     style="bold white on red")
    state.append(f"  {link.dialect or '?'}  {link.url}", style="dim")
    table.add_row("link", state)
    loss_style = "red" if link.loss_pct >= 10 else "yellow" if link.loss_pct >= 2 else "green"
    lat = Text(f"{link.loss_pct:.1f} %", style=loss_style)
    lat.append(f"   latency {_num(link.latency_ms, '.0f', ' ms')}")
    table.add_row("loss", lat)
    sig = Text("signed", style="green") if link.signing else Text("unsigned", style="yellow")
    hb_style = "red" if (link.heartbeat_age_s or 0.0) > 1.5 else ""
    sig.append("   heartbeat ")
    sig.append(_num(link.heartbeat_age_s, ".1f", " s ago"), style=hb_style)
    table.add_row("signing", sig)


def _vehicle_rows(table: Table, s: MissionStatus) -> None:
    v = s.vehicle
    _section(table, "VEHICLE")
    mode = Text(v.mode, style="bold")
    mode.append("  ")
    mode.append("ARMED" if v.armed else "disarmed", style="bold red" if v.armed else "green")
    mode.append(f"  {v.landed_state.lower().replace('_', ' ')}", style="dim")
    table.add_row("mode", mode)
    pct = v.battery_pct
    bat_style = "red" if pct is not None and pct < 20 else "yellow" if pct is not None and pct < 40 else ""
    bat = Text(_num(pct, ".0f", " %"), style=bat_style)
    bat.append(f"   {_num(v.battery_v, '.2f', ' V')}")
    table.add_row("battery", bat)
    table.add_row("position", _vec(v.position_m, unit=" m"))
    speed = math.hypot(*v.velocity_m_s) if v.velocity_m_s is not None else None
    table.add_row("velocity", _vec(v.velocity_m_s) + f"  |{_num(speed, '.2f')}| m/s")
    att = v.attitude_deg
    table.add_row("attitude", "—" if att is None else
                  f"r {att[0]:+5.1f}  p {att[1]:+5.1f}  yaw {att[2]:+6.1f} °")
    if v.telemetry_age_s is not None and v.telemetry_age_s > 1.0:
        table.add_row("", Text(f"telemetry {v.telemetry_age_s:.1f} s old", style="bold red"))


def _mission_rows(table: Table, s: MissionStatus) -> None:
    _section(table, "MISSION")
    state = Text(s.state.upper(), style=_STATE_STYLE.get(s.state, "bold"))
    if s.target:
        state.append(f"  → {s.target}")
    if s.leg:
        state.append(f"  ({s.leg})", style="dim")
    table.add_row("state", state)
    table.add_row("progress", f"{_bar(s.progress)} {100 * s.progress:3.0f} %")
    sp_style = "red" if (s.setpoint_age_s or 0.0) > 0.5 else ""
    table.add_row("setpoint", Text(f"age {_num(s.setpoint_age_s, '.2f', ' s')}", style=sp_style))
    err_style = "red" if (s.tracking_error_m or 0.0) > 0.5 else "yellow" if (s.tracking_error_m or 0) > 0.25 \
        else ""
    track = Text(f"err {_num(s.tracking_error_m, '.2f', ' m')}", style=err_style)
    clr = s.clearance_m
    track.append("   clearance ")
    track.append(_num(clr, ".2f", " m"), style="red" if clr is not None and clr < 0.35 else "")
    table.add_row("tracking", track)


def _failsafe_rows(table: Table, s: MissionStatus) -> None:
    f = s.failsafe
    _section(table, "FAILSAFE")
    if f.reason is None:
        table.add_row("state", Text("ok", style="green"))
        return
    line = Text(f.reason.upper(), style="bold white on red")
    if f.action:
        line.append(f" → {f.action}", style="bold red")
    if f.countdown_s is not None:
        line.append(f"  in {max(0.0, f.countdown_s):.1f} s", style="bold yellow")
    table.add_row("state", line)
    if f.detail:
        table.add_row("", Text(f.detail, style="red"))


def telemetry_table(s: MissionStatus, events: Sequence[str] = (), rows: int = 0) -> Table:
    """The left column; the newest ``events`` fill what is left of ``rows`` lines."""
    table = Table.grid(padding=(0, 1), expand=True)
    table.add_column("k", style="dim", no_wrap=True, width=8)
    table.add_column("v", no_wrap=True, overflow="ellipsis", ratio=1)
    _link_rows(table, s)
    _vehicle_rows(table, s)
    _mission_rows(table, s)
    _failsafe_rows(table, s)
    if s.message:
        table.add_row("message", Text(s.message, style="italic"))
    room = rows - table.row_count - 1
    if events and room > 0:
        _section(table, "EVENTS")
        for line in list(events)[-room:]:
            table.add_row("", Text(line, style="dim"))
    return table


def header(s: MissionStatus, conn: Connection) -> Text:
    text = Text(no_wrap=True, overflow="ellipsis")
    text.append(" companion ", style="bold black on cyan")
    text.append(f" {s.map_name or '?'} ", style="bold")
    text.append(f" t={s.time_s:7.1f} s ")
    text.append(f" {s.state.upper()} ", style=_STATE_STYLE.get(s.state, "bold"))
    if not conn.attached and conn.data_age_s is None:
        text.append("  connecting to the daemon …", style="bold black on yellow")
    elif not conn.attached:
        text.append("  NO DAEMON — data stale", style="bold white on red")
    elif conn.data_age_s is not None and conn.data_age_s > 2.0:
        text.append(f"  STALE: no status for {conn.data_age_s:.0f} s", style="bold white on red")
    return text


def footer(conn: Connection, prompt: str | None, notice: str = "") -> Text:
    if prompt:
        return Text.from_markup(f"[bold black on yellow] {prompt} [/] [b]y[/b] yes  any other key: no")
    if not conn.attached:
        return Text(f"{conn.error or 'not connected to ' + conn.socket_path} · retrying · q quits",
                    style="bold red", no_wrap=True, overflow="ellipsis")
    text = Text.from_markup(KEYS_HELP)
    if notice:
        text.append(f"   {notice}", style="italic yellow")
    text.no_wrap = True
    text.overflow = "ellipsis"
    return text


def status_line(s: MissionStatus) -> str:
    """One plain line for logs and pipes (the console without a terminal)."""
    v = s.vehicle
    parts = [f"t={s.time_s:7.1f} s", s.state.upper()]
    if s.target:
        parts.append(f"-> {s.target}")
    parts.append(f"{100 * s.progress:3.0f} %")
    parts.append(f"{v.mode} {'armed' if v.armed else 'disarmed'}")
    parts.append(f"pos {_vec(v.position_m, '+.2f')}")
    parts.append(f"err {_num(s.tracking_error_m, '.2f', ' m')}")
    parts.append(f"bat {_num(v.battery_pct, '.0f', ' %')}")
    parts.append("link ok" if s.link.connected else "LINK LOST")
    if s.sensing and not s.sensing.startswith("clear"):
        parts.append(f"SENSING {s.sensing}")
    f = s.failsafe
    if f.reason:
        parts.append(f"FAILSAFE {f.reason} -> {f.action or '?'}"
                     + (f" in {f.countdown_s:.1f} s" if f.countdown_s is not None else ""))
    return "  ".join(parts)


def render(status: MissionStatus, room_map: RoomMap | None, planned_path: Sequence[Point3] | None,
           track: Sequence[Point3] | None, width: int, height: int, *,
           connection: Connection | None = None, prompt: str | None = None,
           notice: str = "", events: Sequence[str] = ()) -> RenderableType:
    """The whole console frame for ``width`` x ``height`` cells.

    ``connection`` says whether the data is live (default: attached and fresh); ``prompt`` replaces the
    key help with a yes/no question; ``notice`` is a short line shown after the key help (e.g. a reply);
    ``events`` are recent daemon log lines, newest last, shown as room allows.
    """
    conn = connection or Connection()
    stale = not conn.attached or (conn.data_age_s is not None and conn.data_age_s > 2.0)
    left_w = min(48, max(40, width // 2 - 4))
    body_h = max(8, height - 2)

    border = "red" if stale else "blue"
    left = Panel(telemetry_table(status, events, body_h - 2), title="status", border_style=border,
                 padding=(0, 1))
    if room_map is None:
        view: RenderableType = Text("no room map (waiting for the daemon's plan)", style="dim")
        title = "top view"
    else:
        inner_w, inner_h = max(8, width - left_w - 4), max(4, body_h - 3)
        target = room_map.places.get(status.target) if status.target else None
        pos = status.vehicle.position_m
        att = status.vehicle.attitude_deg
        view = Group(
            topview.draw(room_map, inner_w, inner_h, planned_path=planned_path, track=track,
                         vehicle_m=pos, yaw_deg=att[2] if att is not None else None, target_m=target,
                         vehicle_stale=stale, returns_m=status.sensor_returns_m, people_m=status.people_m),
            topview.legend(),
        )
        sx, sy, _ = room_map.size_m
        scale = topview.Grid.fit(sx, sy, inner_w, inner_h).scale_m
        title = f"{room_map.name} {sx:g} × {sy:g} m · 1 cell = {scale:.2f} m"
    right = Panel(view, title=title, border_style=border, padding=(0, 0))

    layout = Layout(size=height)
    layout.split_column(Layout(header(status, conn), size=1, name="header"),
                        Layout(name="body", size=body_h),
                        Layout(footer(conn, prompt, notice), size=1, name="footer"))
    layout["body"].split_row(Layout(left, size=left_w), Layout(right))
    return layout
