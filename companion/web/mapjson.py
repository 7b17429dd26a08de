"""The room map as the page draws it: a JSON object with sizes, obstacles and places (pure).

Room frame ENU in metres, the page flips y for the screen. ``{"name", "size_m": [x, y, z], "dock": [x, y, z],
"places": [{"name", "words", "position_m"}], "obstacles": [{"shape": "box", "center_xy_m", "size_xy_m",
"yaw_deg", "base_m", "top_m"} | {"shape": "cylinder", "center_xy_m", "radius_m", "base_m", "top_m"}]}``.
"""

from __future__ import annotations

import math
from typing import Any

from companion.status_words import place_words
from mission.geometry import Box, Cylinder
from mission.roommap import RoomMap

DOCK_NAMES = ("dock",)


def map_json(room_map: RoomMap) -> dict[str, Any]:
    obstacles: list[dict[str, Any]] = []
    for o in room_map.obstacles:
        if isinstance(o, Box):
            obstacles.append({"shape": "box", "center_xy_m": list(o.center_xy_m), "size_xy_m": list(o.size_xy_m),
                              "yaw_deg": math.degrees(o.yaw_rad), "base_m": o.base_m, "top_m": o.top_m})
        elif isinstance(o, Cylinder):
            obstacles.append({"shape": "cylinder", "center_xy_m": list(o.center_xy_m), "radius_m": o.radius_m,
                              "base_m": o.base_m, "top_m": o.top_m})
    places = [{"name": name, "words": place_words(name), "position_m": list(p)}
              for name, p in room_map.places.items() if name not in DOCK_NAMES]
    return {"name": room_map.name, "size_m": list(room_map.size_m), "dock": list(room_map.dock),
            "places": places, "obstacles": obstacles}
