"""A place's heading (``{position, yaw_deg}``): the companion holds it while hovering there (fake FC)."""

from __future__ import annotations

import math

import numpy as np

from .test_executor_fake import make

ROOM = """
name: small
room: {size: [6.0, 4.0, 2.5]}
places: {dock: [1.0, 2.0, 1.0], shelf: {position: [4.5, 2.0, 1.0], yaw_deg: YAW}}
obstacles:
  - {shape: cylinder, center: [3.0, 0.5], radius: 0.3, height: 2.0}
"""


def _hover_yaws(tmp_path, fast_config, yaw_deg):  # type: ignore[no-untyped-def]
    path = tmp_path / f"small-{yaw_deg}.yaml"
    path.write_text(ROOM.replace("YAW", str(yaw_deg)))
    fc, link, ex = make(path, fast_config)
    try:
        out = ex.fly("shelf", tmp_path)
    finally:
        link.close()
        fc.close()
    assert out.result == "completed", out
    # the shelf in the FC's local NED frame (origin at the dock): north 0, east 3.5, at the dock's height
    at_shelf = [m for m in fc.setpoints if math.hypot(m.x - 0.0, m.y - 3.5) < 0.02
                and math.hypot(m.vx, m.vy) < 1e-9]
    assert len(at_shelf) > 3
    return np.array([m.yaw for m in at_shelf])


def test_hover_holds_the_places_heading(tmp_path, fast_config):
    # room yaw 90 deg (north) is NED yaw 0; 180 deg (west) is NED -pi/2 or +pi/2 wrapped: cos = 0, sin = -1
    north = _hover_yaws(tmp_path, fast_config, 90)
    assert np.allclose(np.cos(north[-3:]), 1.0, atol=1e-6)
    west = _hover_yaws(tmp_path, fast_config, 180)
    assert np.allclose(np.sin(west[-3:]), -1.0, atol=1e-6)
