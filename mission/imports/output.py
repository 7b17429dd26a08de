"""Writing an imported room: the normal map YAML, a header comment saying how it was made (pure text +
one atomic write)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from mission.errors import MissionError

DECIMALS = 4  # 0.1 mm: far below any grid or column size


@dataclass(frozen=True)
class Prism:
    """An axis-aligned box obstacle of the imported room: footprint ``[x0, x1] x [y0, y1]``, ``base_m`` to
    ``top_m`` (room frame, metres)."""

    name: str
    x0_m: float
    y0_m: float
    x1_m: float
    y1_m: float
    base_m: float
    top_m: float

    def to_yaml(self) -> dict[str, Any]:
        r = round
        return {"shape": "box", "name": self.name,
                "center": [r(0.5 * (self.x0_m + self.x1_m), DECIMALS), r(0.5 * (self.y0_m + self.y1_m), DECIMALS)],
                "size": [r(self.x1_m - self.x0_m, DECIMALS), r(self.y1_m - self.y0_m, DECIMALS)],
                "height": r(self.top_m - self.base_m, DECIMALS), "base": r(self.base_m, DECIMALS)}


def _flow(value: Any) -> str:
    text = str(yaml.safe_dump(value, default_flow_style=True, width=10_000, sort_keys=False)).strip()
    return text.removesuffix("...").strip()  # a plain scalar ends its document with "..."


def room_text(header: Sequence[str], name: str, size_m: Sequence[float], prisms: Sequence[Prism],
              places: Mapping[str, Sequence[float]], imported_from: Mapping[str, Any]) -> str:
    """The map file's text: ``# header`` lines, then name, room, places, imported_from and obstacles."""
    lines = [f"# {h}" for h in header]
    lines.append(f"name: {_flow(name)}")
    lines.append(f"room: {{size: {_flow([round(float(s), DECIMALS) for s in size_m])}}}")
    if places:
        lines.append("places:")
        lines.extend(f"  {_flow(k)}: {_flow([round(float(c), DECIMALS) for c in v])}" for k, v in places.items())
    else:
        lines.append("places: {}  # teach them: companion teach NAME (docs/map-import.md)")
    lines.append(f"imported_from: {_flow(dict(imported_from))}")
    if prisms:
        lines.append("obstacles:")
        lines.extend(f"  - {_flow(p.to_yaml())}" for p in prisms)
    else:
        lines.append("obstacles: []")
    return "\n".join(lines) + "\n"


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and ``os.replace``."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise MissionError(f"{target}: cannot write: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise MissionError(f"{target}: cannot write: {exc.strerror}") from None
