"""The flight history for the page: the flight folders of the log directory, their summaries and plots.

A flight folder is ``<logs.dir>/<YYYYmmdd-HHMMSS>-<map>-<place>/`` (:mod:`companion.flightlog`) with its
``summary.json`` and, once ``companion report`` has run on it, ``plots/*.png`` (:data:`companion.report.PLOTS`).
Names coming from a request are matched against :data:`FLIGHT_NAME` and looked up in the listing, never
joined to a path as they are, so ``../`` cannot leave the log directory.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.report import PLOTS

FLIGHT_NAME = re.compile(r"^(\d{8})-(\d{6})-[A-Za-z0-9_.-]+$")
MAX_FLIGHTS = 100
MAX_SUMMARY_BYTES = 1 << 20
SUMMARY_KEYS = ("result", "exit_reason", "place", "map", "duration_s", "flown_length_m", "planned_length_m",
                "energy_j", "battery_pct_end", "max_tracking_error_m", "min_clearance_m", "replans", "failsafes",
                "final_state")


@dataclass(frozen=True)
class FlightEntry:
    name: str
    started: str  # "YYYY-mm-dd HH:MM:SS" local time, from the folder name
    summary: dict[str, Any]  # the SUMMARY_KEYS of summary.json ({} while the flight is in progress)
    plots: tuple[str, ...]  # the PLOTS present in plots/

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "started": self.started, "summary": self.summary, "plots": list(self.plots)}


def _summary(folder: Path) -> dict[str, Any]:
    path = folder / "summary.json"
    try:
        if path.stat().st_size > MAX_SUMMARY_BYTES:
            return {"result": "unreadable", "exit_reason": "summary.json too large"}
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        return {"result": "unreadable", "exit_reason": "summary.json is not JSON"}
    if not isinstance(data, dict):
        return {"result": "unreadable", "exit_reason": "summary.json is not an object"}
    return {k: data[k] for k in SUMMARY_KEYS if k in data}


def _entry(folder: Path) -> FlightEntry:
    m = FLIGHT_NAME.match(folder.name)
    assert m is not None
    d, t = m.group(1), m.group(2)
    started = f"{d[:4]}-{d[4:6]}-{d[6:]} {t[:2]}:{t[2:4]}:{t[4:]}"
    plots = tuple(p for p in PLOTS if (folder / "plots" / p).is_file())
    return FlightEntry(folder.name, started, _summary(folder), plots)


def list_flights(logs_dir: str | Path) -> list[FlightEntry]:
    """The newest :data:`MAX_FLIGHTS` flight folders, newest first ([] when there is no log directory)."""
    try:
        folders = [p for p in Path(logs_dir).iterdir() if p.is_dir() and FLIGHT_NAME.match(p.name)]
    except OSError:
        return []
    folders.sort(key=lambda p: p.name, reverse=True)
    return [_entry(p) for p in folders[:MAX_FLIGHTS]]


def find_flight(logs_dir: str | Path, name: str) -> Path | None:
    """The folder of flight ``name`` if it is one of the listed flights."""
    if not FLIGHT_NAME.match(name):
        return None
    folder = Path(logs_dir) / name
    return folder if folder.is_dir() and folder.resolve().parent == Path(logs_dir).resolve() else None


def plot_path(logs_dir: str | Path, name: str, plot: str) -> Path | None:
    """The PNG ``plot`` (one of PLOTS) of flight ``name``, if it exists."""
    folder = find_flight(logs_dir, name)
    if folder is None or plot not in PLOTS:
        return None
    path = folder / "plots" / plot
    return path if path.is_file() else None
