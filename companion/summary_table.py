"""The flight summary as a table: (label, value) rows, and one function that prints them with rich.

Used by ``companion report`` (the summary file plus what the tlog says) and at the end of ``companion fly``
(the summary alone). Reads the ``summary.json`` object that :class:`companion.recorder.FlightSummary`
writes; older files with fewer keys print the rows they have.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import IO, Any

import numpy as np

from companion.flight_analysis import flight_tracking_error, path_length_m
from companion.flight_record import FlightRecord

_SUMMARY_ROWS = (
    ("result", "result", "{}"), ("map", "map", "{}"), ("place", "place", "{}"), ("dialect", "dialect", "{}"),
    ("planned_length_m", "planned length", "{:.2f} m"), ("flown_length_m", "flown length", "{:.2f} m"),
    ("max_tracking_error_m", "max tracking error", "{:.3f} m"),
    ("min_clearance_m", "min clearance", "{:.3f} m"), ("duration_s", "duration", "{:.1f} s"),
    ("energy_j", "energy", "{:.0f} J"),
)


def summary_file_rows(s: dict[str, Any]) -> list[tuple[str, str]]:
    """(label, value) pairs of a ``summary.json`` object."""
    rows: list[tuple[str, str]] = []
    for key, label, fmt in _SUMMARY_ROWS:
        if key in s and s[key] is not None:
            try:
                rows.append((label, fmt.format(s[key])))
            except (ValueError, TypeError):
                rows.append((label, str(s[key])))
    if s.get("energy_j") is not None:
        with_wh = float(s["energy_j"]) / 3600.0
        rows[-1] = ("energy", f"{float(s['energy_j']):.0f} J ({with_wh:.2f} Wh)")
    if s.get("battery_energy_used_j") is not None:
        used = float(s["battery_energy_used_j"])
        rows.append(("battery energy used", f"{used:.0f} J ({used / 3600.0:.2f} Wh)"))
    if s.get("exit_reason") and s.get("exit_reason") != s.get("result"):
        rows.insert(1, ("reason", str(s["exit_reason"])))
    failsafes = s.get("failsafes")
    if isinstance(failsafes, list):
        names = [str(f.get("reason", f)) if isinstance(f, dict) else str(f) for f in failsafes]
        rows.append(("failsafes", ", ".join(names) if names else "none"))
    if isinstance(s.get("replans"), int):
        rows.append(("replans", str(s["replans"])))
    rows.extend(sensing_rows(s.get("sensing")))
    frame = s.get("frame")
    if isinstance(frame, dict):
        try:
            origin = ", ".join(f"{float(c):.3f}" for c in frame.get("origin_m") or ())
            rows.append(("frame", f"origin ({origin}) m, yaw {float(frame.get('yaw_deg', 0.0)):.1f} deg"))
        except (TypeError, ValueError):
            rows.append(("frame", str(frame)))
    return rows


def sensing_rows(sensing: Any) -> list[tuple[str, str]]:
    """The sensing rows of a summary (none when sensing was off)."""
    if not isinstance(sensing, dict):
        return []

    def dist(key: str) -> str:
        v = sensing.get(key)
        return "none seen" if v is None else f"{float(v):.2f} m"

    counts = ", ".join(f"{sensing.get(k, 0)} {k}" for k in ("holds", "slows", "creeps", "retreats", "replans"))
    return [("closest person", dist("min_person_m")), ("closest unmapped", dist("min_unmapped_m")),
            ("sensing", counts)]


def summary_rows(record: FlightRecord) -> list[tuple[str, str]]:
    """(label, value) pairs: the summary file's numbers, then what the tlog says."""
    rows = summary_file_rows(record.summary)
    if len(record.position_m):
        rows.append(("tlog: path incl. takeoff, landing",
                     f"{path_length_m(record.position_m.values):.2f} m"))
        err = flight_tracking_error(record)
        if len(err):
            rows.append(("tlog: max / rms tracking error", f"{err.values.max():.3f} / "
                         f"{math.sqrt(float(np.mean(err.values ** 2))):.3f} m"))
    if len(record.battery) and np.isfinite(record.battery.values[:, 0]).any():
        v = record.battery.values[:, 0]
        rows.append(("tlog: battery", f"{np.nanmax(v):.2f} V -> {v[np.isfinite(v)][-1]:.2f} V"))
    return rows


def print_summary(rows: Sequence[tuple[str, str]], title: str, warnings: Sequence[str] = (),
                  file: IO[str] | None = None) -> Any:
    """Print ``rows`` as a two-column rich table (the result green or red); returns the rich Console."""
    from rich.console import Console
    from rich.table import Table

    console = Console(file=file)
    table = Table(title=title, show_header=False, title_justify="left")
    table.add_column("what", style="bold")
    table.add_column("value")
    for label, value in rows:
        style = "" if label != "result" else "green" if value == "completed" else "red"
        table.add_row(label, value, style=style)
    console.print(table)
    for w in warnings:
        console.print(f"[yellow]warning:[/] {w}")
    return console
