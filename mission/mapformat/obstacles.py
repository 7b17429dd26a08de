"""Obstacle entries of a map: ``{shape: box|cylinder, name?, no_overfly?, ...}`` -> geometry primitives."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..geometry import Box, Cylinder, Obstacle
from .fields import Problems

CYLINDER_KEYS = {"shape", "name", "no_overfly", "center", "radius", "height", "base"}
BOX_KEYS = {"shape", "name", "no_overfly", "center", "size", "height", "base", "yaw_deg"}


@dataclass(frozen=True)
class ParsedObstacle:
    obstacle: Obstacle
    label: str  # the name, or ``obstacles[i]`` when unnamed
    no_overfly: bool


def entry_label(collection: str, index: int, raw: Any) -> tuple[str, str]:
    """The key of entry ``index`` of ``collection`` in messages: ``obstacles[sofa]`` when the entry has a
    name, else ``obstacles[7]``; and the label used in prose (``sofa`` / ``obstacles[7]``)."""
    name = raw.get("name") if isinstance(raw, dict) else None
    if isinstance(name, str) and name.strip():
        return f"{collection}[{name}]", name
    return f"{collection}[{index}]", f"{collection}[{index}]"


def parse_obstacle(p: Problems, key: str, raw: Any, label: str | None = None) -> ParsedObstacle | None:
    """One obstacle entry; every bad field is recorded in ``p``; None if the entry is unusable."""
    label = label or key
    if not isinstance(raw, dict):
        p.add(key, f"must be a mapping, not {type(raw).__name__}", raw)
        return None
    shape = raw.get("shape")
    if "shape" not in raw:
        p.add(f"{key}.shape", "is required (cylinder or box)", has_value=False)
        return None
    if shape not in ("cylinder", "box"):
        p.add(f"{key}.shape", "unknown shape; expected cylinder or box", shape)
        return None
    allowed = CYLINDER_KEYS if shape == "cylinder" else BOX_KEYS
    required = {"shape", "center", "height", "radius" if shape == "cylinder" else "size"}
    d = p.keys(key, raw, allowed, required)
    if d is None:
        return None
    before = len(p.errors)
    if "name" in d:
        p.attempt(p.text, f"{key}.name", d["name"])
    no_overfly = bool(p.attempt(p.flag, f"{key}.no_overfly", d["no_overfly"])) if "no_overfly" in d else False
    center = p.attempt(p.vector, f"{key}.center", d.get("center"), 2) if "center" in d else None
    height = p.attempt(p.positive, f"{key}.height", d["height"]) if "height" in d else None
    base = p.attempt(p.number, f"{key}.base", d.get("base", 0.0))
    obstacle: Obstacle | None = None
    if shape == "cylinder":
        radius = p.attempt(p.positive, f"{key}.radius", d["radius"]) if "radius" in d else None
        if len(p.errors) == before and None not in (center, height, base, radius):
            obstacle = Cylinder((center[0], center[1]), radius, height, base)  # type: ignore[arg-type,index]
    else:
        size = p.attempt(p.vector, f"{key}.size", d["size"], 2) if "size" in d else None
        if size is not None:
            for i, s in enumerate(size):
                if s <= 0.0:
                    p.add(f"{key}.size[{i}]", "must be > 0", s)
        yaw = p.attempt(p.number, f"{key}.yaw_deg", d.get("yaw_deg", 0.0))
        if len(p.errors) == before and None not in (center, height, base, size, yaw):
            obstacle = Box((center[0], center[1]), (size[0], size[1]), height,  # type: ignore[index,arg-type]
                           math.radians(yaw), base)  # type: ignore[arg-type]
    return None if obstacle is None else ParsedObstacle(obstacle, label, no_overfly)
