"""The room map the mission flies in, and operator map updates (``map_update``) applied to it.

A map update adds obstacles to (or replaces one of) the map's raw YAML mapping and parses the result
again with :func:`mission.roommap.parse_map`, so an update is checked exactly like a map file. Each
accepted update bumps :attr:`MapHolder.version`; the mission compares versions to know its plan was
made on an older map.
"""

from __future__ import annotations

import copy
import math
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from mission.errors import MapError
from mission.roommap import RoomMap, parse_map
from mission.safety import SafetyProfile


class MapHolder:
    """Thread-safe current map (the control thread updates it, the mission thread reads it)."""

    def __init__(self, room_map: RoomMap, map_path: str, profile: SafetyProfile):
        self._map = room_map
        self.map_path = map_path
        self.profile = profile
        self._raw: dict[str, Any] | None = None
        self._lock = threading.Lock()
        self.version = 0

    @property
    def room_map(self) -> RoomMap:
        with self._lock:
            return self._map

    def candidate(self, obstacles: Sequence[Any]) -> RoomMap:
        """The map :meth:`apply_sensed` would make, without making it current (to plan on before committing)."""
        return parse_map(self._sensed_raw(obstacles), source=f"{self.map_path} (+sensed)", profile=self.profile)

    def apply_sensed(self, obstacles: Sequence[Any]) -> RoomMap:
        """Add sensed cylinders: places they cover are left out of the map (unreachable while the obstacle
        stands there; the dock never is). Raises MapError like :meth:`apply`."""
        new_raw = self._sensed_raw(obstacles)
        new_map = parse_map(new_raw, source=f"{self.map_path} (+sensed)", profile=self.profile)
        with self._lock:
            self._map, self._raw = new_map, new_raw
            self.version += 1
        return new_map

    def _sensed_raw(self, obstacles: Sequence[Any]) -> dict[str, Any]:
        with self._lock:
            raw = self._raw
        if raw is None:
            raw = self._reload()
        size = (raw.get("room") or {}).get("size") if isinstance(raw, dict) else None
        fitted = fitted_in_room(obstacles, size) if isinstance(size, list | tuple) and len(size) == 3 else obstacles
        new_raw = updated_raw(raw, fitted)
        new_raw["places"] = uncovered_places(new_raw.get("places") or {}, obstacles, self.profile.clearance_m)
        return new_raw

    def _reload(self) -> Any:
        try:
            return yaml.safe_load(Path(self.map_path).read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise MapError(self.map_path, "", f"cannot reload for map_update: {exc}", has_value=False) from None

    def apply(self, obstacles: Sequence[Any]) -> RoomMap:
        """Add or replace obstacles; returns the new map. Raises MapError (file, key, value) when invalid."""
        with self._lock:
            raw = self._raw
        if raw is None:
            try:
                raw = yaml.safe_load(Path(self.map_path).read_text())
            except (OSError, yaml.YAMLError) as exc:
                raise MapError(self.map_path, "", f"cannot reload for map_update: {exc}", has_value=False) from None
        new_raw = updated_raw(raw, obstacles)
        new_map = parse_map(new_raw, source=f"{self.map_path} (+map_update)", profile=self.profile)
        with self._lock:
            self._map, self._raw = new_map, new_raw
            self.version += 1
        return new_map


    def set_place(self, name: str, point: Sequence[float]) -> RoomMap:
        """Add or move place ``name`` (a taught place) in the map flown; raises MapError. A place changes
        no plan, so the version stays."""
        with self._lock:
            raw = self._raw
        if raw is None:
            raw = _reload(self.map_path)
        new_raw = copy.deepcopy(raw)
        new_raw["places"] = {**(new_raw.get("places") or {}), name: [float(c) for c in point]}
        new_map = parse_map(new_raw, source=self.map_path, profile=self.profile)
        with self._lock:
            self._map, self._raw = new_map, new_raw
        return new_map


def _reload(map_path: str) -> Any:
    try:
        return yaml.safe_load(Path(map_path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise MapError(map_path, "", f"cannot reload: {exc}", has_value=False) from None


def updated_raw(raw: Any, obstacles: Sequence[Any]) -> dict[str, Any]:
    """A copy of the raw map mapping with ``obstacles`` appended (or put at their ``index``) (pure)."""
    new_raw = copy.deepcopy(raw)
    new_raw.setdefault("obstacles", [])
    new_raw["obstacles"] = list(new_raw["obstacles"] or [])
    for i, ob in enumerate(obstacles):
        if not isinstance(ob, dict):
            raise MapError("map_update", f"obstacles[{i}]", "must be a mapping", ob)
        ob = dict(ob)
        index = ob.pop("index", None)
        if index is None:
            new_raw["obstacles"].append(ob)
        elif isinstance(index, int) and 0 <= index < len(new_raw["obstacles"]):
            new_raw["obstacles"][index] = ob
        else:
            raise MapError("map_update", f"obstacles[{i}].index", "no such obstacle", index)
    return new_raw  # type: ignore[no-any-return]


def fitted_in_room(cylinders: Sequence[Any], size_m: Sequence[float]) -> list[dict[str, Any]]:
    """Sensed cylinders made to fit the room (pure): one that reaches through a wall or the ceiling (a person by
    the wall, inflated by the clearance) becomes the box of its bounding square cut at the walls, its top cut
    at the ceiling: larger than the cylinder inside the room, so nothing is given up, and a valid map
    obstacle. A cylinder wholly inside is kept as it is; one wholly outside is left out."""
    X, Y, Z = (float(v) for v in size_m)
    out = []
    for c in cylinders:
        (cx, cy), r = (float(v) for v in c["center"]), float(c["radius"])
        base = float(c.get("base", 0.0))
        top = min(base + float(c["height"]), Z)
        x0, x1, y0, y1 = max(cx - r, 0.0), min(cx + r, X), max(cy - r, 0.0), min(cy + r, Y)
        if x1 - x0 <= 1e-3 or y1 - y0 <= 1e-3 or top - base <= 1e-3:
            continue
        if (x0, x1, y0, y1) == (cx - r, cx + r, cy - r, cy + r) and top == base + float(c["height"]):
            out.append(dict(c))
            continue
        box = {k: v for k, v in c.items() if k not in ("shape", "center", "radius", "height", "base")}
        box.update(shape="box", center=[round(0.5 * (x0 + x1), 3), round(0.5 * (y0 + y1), 3)],
                   size=[round(x1 - x0, 3), round(y1 - y0, 3)], height=round(top - base, 3), base=round(base, 3))
        out.append(box)
    return out


def uncovered_places(places: dict[str, Any], cylinders: Sequence[Any], clearance_m: float) -> dict[str, Any]:
    """``places`` without those (other than the dock) within ``clearance_m`` of a cylinder's surface (pure)."""
    out = {}
    for name, p in places.items():
        covered = any(isinstance(p, list | tuple) and len(p) >= 2
                      and math.hypot(float(p[0]) - c["center"][0], float(p[1]) - c["center"][1])
                      <= float(c["radius"]) + clearance_m for c in cylinders)
        if name == "dock" or not covered:
            out[name] = p
    return out
