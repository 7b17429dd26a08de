"""The flight history read from the log folder: listing, summaries, plots, names that cannot escape it."""

from __future__ import annotations

import json
from pathlib import Path

from companion.web.flights import MAX_FLIGHTS, find_flight, list_flights, plot_path


def flight(logs: Path, name: str, summary: object | None = None, plots: tuple[str, ...] = ()) -> Path:
    d = logs / name
    (d / "plots").mkdir(parents=True)
    if summary is not None:
        (d / "summary.json").write_text(summary if isinstance(summary, str) else json.dumps(summary))
    for p in plots:
        (d / "plots" / p).write_bytes(b"\x89PNG")
    return d


def test_newest_first_with_summaries_and_present_plots(tmp_path: Path) -> None:
    flight(tmp_path, "20261216-090000-apartment-armchair", {"result": "completed", "place": "armchair",
                                                             "duration_s": 25.0, "secret_extra": 1},
           plots=("path_top.png", "battery.png"))
    flight(tmp_path, "20261216-100000-apartment-kitchen")  # in progress: no summary yet
    flight(tmp_path, "20261216-080000-apartment-fridge", "{broken")
    (tmp_path / "notes").mkdir()  # not a flight folder
    (tmp_path / "20261216-070000-apartment-x.txt").write_text("a file, not a folder")
    entries = list_flights(tmp_path)
    assert [e.name for e in entries] == ["20261216-100000-apartment-kitchen", "20261216-090000-apartment-armchair",
                                         "20261216-080000-apartment-fridge"]
    kitchen, armchair, fridge = entries
    assert kitchen.summary == {} and kitchen.started == "2026-12-16 10:00:00"
    assert armchair.summary == {"result": "completed", "place": "armchair", "duration_s": 25.0}
    assert armchair.plots == ("path_top.png", "battery.png")
    assert fridge.summary == {"result": "unreadable", "exit_reason": "summary.json is not JSON"}
    assert list_flights(tmp_path / "missing") == []


def test_at_most_max_flights(tmp_path: Path) -> None:
    for i in range(MAX_FLIGHTS + 5):
        flight(tmp_path, f"20261216-{i:06d}-apartment-armchair")
    entries = list_flights(tmp_path)
    assert len(entries) == MAX_FLIGHTS and entries[0].name == f"20261216-{MAX_FLIGHTS + 4:06d}-apartment-armchair"


def test_names_from_requests_stay_inside_the_log_folder(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    good = flight(logs, "20261216-090000-apartment-armchair", {"result": "completed"}, plots=("battery.png",))
    flight(tmp_path, "20261216-090000-outside-armchair", {"result": "completed"}, plots=("battery.png",))
    assert find_flight(logs, good.name) == good
    assert plot_path(logs, good.name, "battery.png") == good / "plots" / "battery.png"
    assert plot_path(logs, good.name, "velocity.png") is None  # not drawn
    assert plot_path(logs, good.name, "../summary.json") is None  # not one of the report's plots
    for name in ("..", "../20261216-090000-outside-armchair", "20261216-090000-x/../../etc", "/etc", ""):
        assert find_flight(logs, name) is None, name
