"""A campaign's results: ``--json FILE`` and ``--report DIR`` (report.md, clearance.png).

JSON: ``{missions: [{seed, home, outcome, reason, min_clearance_m, min_person_distance_m, duration_s, place,
faults, person, wall_s, folder, replay, attempts}], summary: {...}}``; the markdown report holds the outcome table,
failures by cause, the clearance histogram, every mission with its replay command, and a list of the replay
commands of every mission that did not complete.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .runner import MissionRecord

OUTCOMES = ("completed", "aborted_safe", "unsafe")


@dataclass(frozen=True)
class CampaignInfo:
    """How the campaign was run: for the summary and the report's header."""

    command: str
    seed: int
    homes: int
    workers: int
    speedup: float
    wall_s: float


def cause(reason: str) -> str:
    """The failure's cause: its reason up to the first colon (``collision``, ``aborted``, ...)."""
    return reason.split(":", 1)[0].strip() or "unknown"


def summary(records: Sequence[MissionRecord], info: CampaignInfo) -> dict[str, Any]:
    counts = Counter(r.outcome for r in records)
    per_min = len(records) / (info.wall_s / 60.0) if info.wall_s > 0 else 0.0
    clearances = [r.min_clearance_m for r in records if r.min_clearance_m is not None]
    return {"command": info.command, "seed": info.seed, "homes": info.homes, "workers": info.workers,
            "speedup": info.speedup, "missions": len(records), "wall_s": round(info.wall_s, 1),
            "missions_per_min": round(per_min, 2), "outcomes": {o: counts.get(o, 0) for o in OUTCOMES},
            "causes": dict(Counter(cause(r.reason) for r in records if r.outcome != "completed")),
            "min_clearance_m": min(clearances) if clearances else None}


def write_json(path: Path, records: Sequence[MissionRecord], info: CampaignInfo) -> None:
    doc = {"missions": [r.to_json() for r in records], "summary": summary(records, info)}
    path.write_text(json.dumps(doc, indent=1) + "\n")


def _histogram(path: Path, records: Sequence[MissionRecord], clearance_m: float, radius_m: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.5))
    for outcome, colour in zip(OUTCOMES, ("tab:green", "tab:orange", "tab:red"), strict=True):
        values = [r.min_clearance_m for r in records if r.outcome == outcome and r.min_clearance_m is not None]
        if values:
            ax.hist(values, bins=20, range=(0.0, 1.5), alpha=0.6, color=colour, label=outcome)
    ax.axvline(clearance_m, color="k", linestyle="--", label=f"clearance {clearance_m:g} m")
    ax.axvline(radius_m, color="r", linestyle=":", label=f"breach beyond the buffer ({radius_m:g} m)")
    ax.set_xlabel("least distance of the vehicle's centre to a surface, m (watcher)")
    ax.set_ylabel("missions")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _cell(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def write_report(folder: Path, records: Sequence[MissionRecord], info: CampaignInfo,
                 clearance_m: float = 0.35, radius_m: float = 0.25) -> Path:
    """report.md and clearance.png into ``folder``; returns the markdown's path."""
    folder.mkdir(parents=True, exist_ok=True)
    _histogram(folder / "clearance.png", records, clearance_m, radius_m)
    s = summary(records, info)
    lines = [f"# Campaign {info.seed}: {len(records)} missions", "", f"Command: `{info.command}`", "",
             f"Wall time {s['wall_s']} s, {s['missions_per_min']} missions per minute, {info.workers} workers, "
             f"SITL speed-up {info.speedup:g}.", "", "## Outcomes", "", "| outcome | missions |", "|---|---:|"]
    lines += [f"| {o} | {s['outcomes'][o]} |" for o in OUTCOMES]
    lines += ["", "## Failures by cause", ""]
    if s["causes"]:
        lines += ["| cause | missions |", "|---|---:|"]
        lines += [f"| {c} | {n} |" for c, n in sorted(s["causes"].items(), key=lambda kv: -kv[1])]
    else:
        lines.append("None: every mission completed.")
    lines += ["", "## Clearance", "", "![least clearance per mission](clearance.png)", "",
              "## Missions", "",
              "| seed | home | place | faults | person | outcome | reason | min clearance m | min person m "
              "| duration s | replay |", "|---:|---|---|---|---|---|---|---:|---:|---:|---|"]
    for r in sorted(records, key=lambda r: r.seed):
        lines.append(f"| {r.seed} | {r.home} | {r.place} | {' '.join(r.faults) or '-'} | "
                     f"{'yes' if r.person else 'no'} | {r.outcome} | {r.reason.replace('|', '/')} | "
                     f"{_cell(r.min_clearance_m)} | {_cell(r.min_person_distance_m)} | {r.duration_s:.1f} | "
                     f"`{r.replay}` |")
    lines += ["", "## Replay", ""]
    failed = [r for r in records if r.outcome != "completed"]
    if failed:
        lines += [f"- {r.seed} ({r.outcome}: {r.reason}): `{r.replay}`" for r in sorted(failed, key=lambda r: r.seed)]
    else:
        lines.append("Every mission completed; any one replays with `companion campaign replay SEED`.")
    path = folder / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
