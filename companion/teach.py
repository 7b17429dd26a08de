"""Teaching places: where the drone is now becomes place NAME in the map file.

The position is the latest LOCAL_POSITION_NED in the ground frame (:mod:`companion.frame_check`): the
pinned ``frame.origin``, else the dock alignment of the last ``companion frame check`` on the dock or of
the last flight. Refused (one line) without such a frame, without a fresh estimate, outside the room,
inside an (inflated) obstacle, or for a bad or taken name. The map file is edited with ruamel.yaml's
round trip, so its comments and layout stay; the old file is kept as ``MAP.bak`` and the new one
replaces it atomically (temporary file + ``os.replace``).
"""

from __future__ import annotations

import re
import shutil
from collections.abc import Mapping
from io import StringIO
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from companion.frame_check import GroundFrame
from companion.telemetry import Snapshot
from mission.imports.output import write_atomic
from mission.roommap import RoomMap, parse_map
from mission.safety import SafetyProfile

Vec3 = tuple[float, float, float]
PLACE_NAME = re.compile(r"^[a-z][a-z0-9_-]{0,39}$")
RESERVED = frozenset({"start", "goal"})  # map keys that `resolve` reads as places too
DECIMALS = 3  # millimetres


class TeachError(Exception):
    """A refused teach; ``str`` is the one-line reason."""


def check_name(name: str, places: Mapping[str, Any], replace: bool) -> None:
    if not PLACE_NAME.match(name):
        raise TeachError(f"{name!r} is not a place name: lower-case letters, digits, '-' and '_', starting with "
                         "a letter, at most 40")
    if name in RESERVED:
        raise TeachError(f"{name!r} is reserved (the map's {name} point)")
    if name in places and not replace:
        p = places[name]
        raise TeachError(f"place {name!r} exists at [{p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}]; give --replace to move it")


def taught_position(snap: Snapshot, frame: GroundFrame | None, max_age_s: float, z_m: float | None) -> Vec3:
    """The room position to store (raises :class:`TeachError` when it is not valid)."""
    if frame is None:
        raise TeachError("the room frame is not aligned yet: run `companion frame check` with the drone on the dock "
                         "(or pin frame.origin in the config)")
    if snap.position_ned_m is None:
        raise TeachError("no position estimate from the flight controller (no LOCAL_POSITION_NED yet)")
    age = snap.age_s("LOCAL_POSITION_NED")
    if age > max_age_s:
        raise TeachError(f"the position estimate is {age:.1f} s old (at most {max_age_s:g} s)")
    p = frame.alignment.local_ned_to_room(np.asarray(snap.position_ned_m))
    z = float(p[2]) if z_m is None else float(z_m)
    return (round(float(p[0]), DECIMALS), round(float(p[1]), DECIMALS), round(z, DECIMALS))


def _round_trip() -> Any:
    from ruamel.yaml import YAML

    y = YAML(typ="rt")
    y.preserve_quotes = True
    y.width = 4096
    return y


def with_place(text: str, name: str, point: Vec3) -> str:
    """The map file's text with place ``name`` set to ``point`` (comments, order and layout kept)."""
    from ruamel.yaml.comments import CommentedMap, CommentedSeq

    y = _round_trip()
    data = y.load(text)
    if not isinstance(data, dict):
        raise TeachError("the map file is not a mapping")
    places = data.get("places")
    if places is None:
        places = CommentedMap()
        places.fa.set_flow_style()
        data["places"] = places
    seq = CommentedSeq(list(point))
    seq.fa.set_flow_style()
    places[name] = seq
    out = StringIO()
    y.dump(data, out)
    return out.getvalue()


def write_place(map_path: str | Path, name: str, point: Vec3, profile: SafetyProfile) -> tuple[RoomMap, Path]:
    """Store the place in the file: validated as a map first, the old file kept as ``MAP.bak``."""
    path = Path(map_path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TeachError(f"{path}: cannot read: {exc.strerror}") from None
    new_text = with_place(text, name, point)
    new_map = parse_map(yaml.safe_load(new_text), str(path), profile)  # MapError: one line, nothing written
    backup = path.with_name(path.name + ".bak")
    try:
        shutil.copy2(path, backup)
    except OSError as exc:
        raise TeachError(f"{backup}: cannot write the backup: {exc.strerror}") from None
    write_atomic(path, new_text)
    return new_map, backup


