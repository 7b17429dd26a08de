"""The optional heights file of a grid import: which occupied cells are low furniture, not full-height walls.

::

  frame: map            # the coordinates below: map (default: the nav2 map frame, as RViz shows it) or room
  ceiling_m: 2.5        # the room's height (default 2.5)
  default_height_m: 2.5 # occupied cells no rule claims reach from the floor up to here (default: the ceiling)
  rules:                # the first rule that claims a cell sets its prism
    - {name: table, region: [[1.0, 2.0], [2.2, 2.8]], height_m: 0.75}          # two corners: a rectangle
    - {name: shelf, region: [[4, 1], [5, 1], [5, 1.4]], height_m: 1.8}         # three or more: a polygon
    - {name: lamp, region: [[3, 3], [3.3, 3.3]], base_m: 1.7, height_m: 0.8}   # hanging: 1.7 .. 2.5 m
    - {name: sofa, at: [6.1, 3.4], height_m: 0.9}   # the connected occupied cells around this point

A region claims the occupied cells whose centre lies inside it; ``at`` claims the 8-connected component
of occupied cells that holds the point (a sofa drawn touching a wall joins the wall: use a region).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mission.errors import MapError
from mission.roommap import FieldParser, read_yaml_file

DEFAULT_CEILING_M = 2.5
_TOP_KEYS = {"frame", "ceiling_m", "default_height_m", "rules"}
_RULE_KEYS = {"name", "region", "at", "height_m", "base_m"}

Transform = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class Level:
    """A prism's vertical extent and the name its boxes get."""

    name: str
    base_m: float
    top_m: float


@dataclass(frozen=True)
class Rule:
    level: Level
    region_xy_m: tuple[tuple[float, float], ...] = ()  # polygon (>= 3 points) in the file's frame
    at_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class Heights:
    ceiling_m: float = DEFAULT_CEILING_M
    default_top_m: float = DEFAULT_CEILING_M
    rules: tuple[Rule, ...] = ()
    frame: str = "map"
    source: str = "<defaults>"

    def levels(self) -> list[Level]:
        """Class 0 is the default (unclaimed occupied cells), class k + 1 is rule k."""
        return [Level("occupied", 0.0, self.default_top_m), *(r.level for r in self.rules)]


def default_heights(ceiling_m: float = DEFAULT_CEILING_M) -> Heights:
    return Heights(ceiling_m, ceiling_m)


def read_heights(path: str | Path, ceiling_m: float | None = None) -> Heights:
    """Parse a heights file (raises :class:`MapError`). ``ceiling_m`` (the CLI's) wins over the file's."""
    source = str(path)
    p = FieldParser(source)
    top = p.mapping("", read_yaml_file(path, "heights file"), _TOP_KEYS, set())
    frame = p.text("frame", top.get("frame", "map"))
    if frame not in ("map", "room"):
        raise p.fail("frame", "must be map or room", frame)
    ceiling = ceiling_m if ceiling_m is not None else p.positive("ceiling_m", top.get("ceiling_m", DEFAULT_CEILING_M))
    default_top = p.positive("default_height_m", top.get("default_height_m", ceiling))
    if default_top > ceiling:
        raise p.fail("default_height_m", f"is above the ceiling ({ceiling:g} m)", default_top)
    raw_rules = top.get("rules", []) or []
    if not isinstance(raw_rules, list):
        raise p.fail("rules", "must be a list", raw_rules)
    rules = tuple(_rule(p, f"rules[{i}]", r, ceiling) for i, r in enumerate(raw_rules))
    return Heights(ceiling, default_top, rules, frame, source)


def _rule(p: FieldParser, key: str, raw: object, ceiling_m: float) -> Rule:
    d = p.mapping(key, raw, _RULE_KEYS, {"name", "height_m"})
    name = p.text(f"{key}.name", d["name"])
    height = p.positive(f"{key}.height_m", d["height_m"])
    base = p.number(f"{key}.base_m", d.get("base_m", 0.0))
    if base < 0.0:
        raise p.fail(f"{key}.base_m", "must be >= 0", base)
    if base + height > ceiling_m + 1e-9:
        raise p.fail(f"{key}.height_m", f"base_m + height_m goes through the ceiling ({ceiling_m:g} m)", height)
    if ("region" in d) == ("at" in d):
        raise p.fail(key, "needs exactly one of region or at", has_value=False)
    level = Level(name, base, base + height)
    if "at" in d:
        return Rule(level, at_xy_m=p.vector(f"{key}.at", d["at"], 2))  # type: ignore[arg-type]
    region = d["region"]
    if not isinstance(region, list) or len(region) < 2:
        raise p.fail(f"{key}.region", "must be two corners or a polygon of [x, y] points", region)
    pts = [p.vector(f"{key}.region[{i}]", v, 2) for i, v in enumerate(region)]
    if len(pts) == 2:
        (x0, y0), (x1, y1) = pts
        if x0 == x1 or y0 == y1:
            raise p.fail(f"{key}.region", "the two corners span no area", region)
        pts = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return Rule(level, region_xy_m=tuple(pts))  # type: ignore[arg-type]


def inside_polygon(points: NDArray[np.float64], polygon: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Even-odd rule: which of the points (n, 2) lie inside the polygon (m, 2)."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    for (xa, ya), (xb, yb) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        crosses = (ya > y) != (yb > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = xa + (y - ya) * (xb - xa) / (yb - ya)
        inside ^= crosses & (x < x_cross)
    return inside


def cell_classes(blocked: NDArray[np.bool_], resolution_m: float, heights: Heights,
                 map_to_room: Transform) -> NDArray[np.int32]:
    """Per cell: -1 free, 0 the default level, k + 1 claimed by rule k (row 0 = lowest row, y = 0)."""
    classes = np.where(blocked, 0, -1).astype(np.int32)
    if not heights.rules:
        return classes
    rows, cols = np.nonzero(blocked)
    centres = np.stack([(cols + 0.5) * resolution_m, (rows + 0.5) * resolution_m], axis=-1)
    unclaimed = np.ones(len(rows), dtype=bool)
    labels = None
    for k, rule in enumerate(heights.rules):
        if rule.at_xy_m is not None:
            if labels is None:
                from scipy import ndimage

                labels, _ = ndimage.label(blocked, structure=np.ones((3, 3), dtype=int))
            at = _to_room(np.asarray([rule.at_xy_m], dtype=float), heights, map_to_room)[0]
            r, c = int(np.floor(at[1] / resolution_m)), int(np.floor(at[0] / resolution_m))
            if not (0 <= r < blocked.shape[0] and 0 <= c < blocked.shape[1]) or not blocked[r, c]:
                raise MapError(heights.source, f"rules[{k}].at", "is not on an occupied cell of the grid",
                               list(rule.at_xy_m))
            claim = labels[rows, cols] == labels[r, c]
        else:
            polygon = _to_room(np.asarray(rule.region_xy_m, dtype=float), heights, map_to_room)
            claim = inside_polygon(centres, polygon)
        claim &= unclaimed
        classes[rows[claim], cols[claim]] = k + 1
        unclaimed &= ~claim
    return classes


def _to_room(xy: NDArray[np.float64], heights: Heights, map_to_room: Transform) -> NDArray[np.float64]:
    return map_to_room(xy) if heights.frame == "map" else xy
