"""Teaching and the frame check without a vehicle: names, refusals, the file edit, the two-point yaw."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from companion.commands import FrameCheck, RequestError, Teach, parse_request
from companion.frame_check import FrameKeeper, FrameKind, GroundFrame, dock_offset, landmark_offset, two_point_yaw_deg
from companion.teach import TeachError, check_name, taught_position, with_place, write_place
from companion.telemetry import Snapshot
from mission.errors import MapError
from mission.frames import FrameAlignment
from mission.roommap import load_map
from mission.safety import NORMAL

MAP = """\
# the test flat: hand-measured
name: flat
room: {size: [6.0, 4.0, 2.5]}   # x, y, z
places: {dock: [1.0, 2.0, 1.0]}  # the dock
obstacles:
  - {shape: box, center: [4.0, 2.0], size: [1.0, 1.0], height: 2.0}  # shelf
"""
PINNED = GroundFrame(FrameAlignment(), FrameKind.PINNED)


def _snap(ned: tuple[float, float, float] | None, age_s: float = 0.05, yaw_ned: float = 0.0) -> Snapshot:
    return Snapshot(time_s=10.0, position_ned_m=ned, attitude_rad=(0.0, 0.0, yaw_ned),
                    stream_ages_s=(("LOCAL_POSITION_NED", age_s),) if ned is not None else ())


def test_requests_parse_into_typed_commands() -> None:
    assert parse_request({"cmd": "teach", "name": "bedside"}) == Teach("bedside")
    assert parse_request({"cmd": "teach", "name": "b", "z_m": 1, "replace": True}) == Teach("b", 1.0, True)
    assert parse_request({"cmd": "frame_check", "landmark": "b"}) == FrameCheck("b")
    for bad in ({"cmd": "teach"}, {"cmd": "teach", "name": "b", "z_m": "high"}, {"cmd": "teach", "name": "b",
                "replace": 1}, {"cmd": "frame_check", "landmark": 3}, {"cmd": "frame_check", "dock_yaw_deg": True}):
        with pytest.raises(RequestError):
            parse_request(bad)


@pytest.mark.parametrize(("name", "needle"), [("Bedside", "not a place name"), ("bed side", "not a place name"),
                                              ("", "not a place name"), ("x" * 41, "not a place name"),
                                              ("start", "reserved"), ("dock", "exists at [1.00, 2.00, 1.00]")])
def test_bad_or_taken_names_are_refused(name: str, needle: str) -> None:
    with pytest.raises(TeachError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        check_name(name, {"dock": (1.0, 2.0, 1.0)}, replace=False)
    check_name("dock", {"dock": (1.0, 2.0, 1.0)}, replace=True)
    check_name("bedside-2", {}, replace=False)


def test_the_position_must_exist_be_fresh_and_have_a_frame() -> None:
    with pytest.raises(TeachError, match="not aligned yet"):
        taught_position(_snap((2.0, 1.0, -1.0)), None, 1.0, None)
    with pytest.raises(TeachError, match="no position estimate"):
        taught_position(_snap(None), PINNED, 1.0, None)
    with pytest.raises(TeachError, match="2.5 s old"):
        taught_position(_snap((2.0, 1.0, -1.0), age_s=2.5), PINNED, 1.0, None)
    # NED (north 2, east 1, down -1) is room (x 1, y 2, z 1) with the origin at the room's
    assert taught_position(_snap((2.0, 1.0, -1.0)), PINNED, 1.0, None) == (1.0, 2.0, 1.0)
    moved = GroundFrame(FrameAlignment((0.5, 0.0, 0.0), 90.0), FrameKind.PINNED)
    # local ENU (1, 2) turned by 90 deg -> (-2, 1), plus the origin (0.5, 0)
    assert taught_position(_snap((2.0, 1.0, -1.0)), moved, 1.0, 1.2) == (-1.5, 1.0, 1.2)


def test_the_file_edit_keeps_comments_and_a_backup(tmp_path: Path) -> None:
    path = tmp_path / "flat.yaml"
    path.write_text(MAP)
    new_map, backup = write_place(path, "bedside", (2.0, 3.0, 1.1), NORMAL)
    assert backup.read_text() == MAP
    text = path.read_text()
    assert "# the test flat: hand-measured" in text and "# shelf" in text and "# x, y, z" in text
    assert load_map(path).places["bedside"] == (2.0, 3.0, 1.1) == new_map.places["bedside"]
    assert load_map(path).places["dock"] == (1.0, 2.0, 1.0)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert "places:" in with_place("room: {size: [1, 1, 1]}\n", "a", (0.5, 0.5, 0.5))


def test_a_place_inside_an_obstacle_is_refused_and_the_file_untouched(tmp_path: Path) -> None:
    path = tmp_path / "flat.yaml"
    path.write_text(MAP)
    with pytest.raises(MapError, match=r"places.shelf: lies inside obstacles\[0\]"):
        write_place(path, "shelf", (4.0, 2.0, 1.0), NORMAL)
    with pytest.raises(MapError, match="places.out: lies outside the room"):
        write_place(path, "out", (7.0, 2.0, 1.0), NORMAL)
    assert path.read_text() == MAP and not (tmp_path / "flat.yaml.bak").exists()


def test_dock_and_landmark_offsets_and_the_two_point_yaw() -> None:
    dock = (1.0, 2.0, 1.0)
    # pinned frame, the drone 0.3 m east of the dock's floor point, heading north (NED yaw 0 = room 90 deg)
    off = dock_offset(PINNED, (2.0, 1.3, 0.0), 0.0, dock, 90.0)
    assert off.error_m == pytest.approx((0.3, 0.0, 0.0)) and off.horizontal_m == pytest.approx(0.3)
    assert off.yaw_error_deg == pytest.approx(0.0)
    keeper = FrameKeeper(None)
    assert keeper.current() is None
    # dock alignment from a reading, then the map's landmark rotated 10 degrees from where the drone is
    frame = keeper.align_at_dock(dock, (0.0, 0.0, 0.0), 0.0, now_s=5.0)
    assert dock_offset(frame, (0.0, 0.0, 0.0), None, dock, None).horizontal_m == pytest.approx(0.0)
    landmark_map = (4.0, 2.0, 0.0)  # 3 m east of the dock
    a = math.radians(10.0)
    reported_local_enu = (3.0 * math.cos(a), 3.0 * math.sin(a), 0.0)
    lm = landmark_offset(frame, (reported_local_enu[1], reported_local_enu[0], 0.0), "desk", landmark_map, dock)
    assert lm.yaw_error_deg == pytest.approx(10.0) and lm.horizontal_m == pytest.approx(2 * 3.0 * math.sin(a / 2))
    assert two_point_yaw_deg((0, 0, 0), (0.1, 0, 0), (0, 0, 0), (0, 0.1, 0)) is None  # baseline too short
    # a flight's alignment newer than the dock check wins; a pinned frame always wins
    later = FrameAlignment((1.0, 2.0, 0.0))
    assert keeper.current((later, 9.0)).alignment == later  # type: ignore[union-attr]
    assert keeper.current((later, 1.0)).alignment == frame.alignment  # type: ignore[union-attr]
    pinned = FrameKeeper(FrameAlignment((0.0, 0.0, 0.0)))
    assert pinned.current((later, 9.0)).kind == FrameKind.PINNED  # type: ignore[union-attr]
    assert np.allclose(pinned.current().alignment.origin_m, (0, 0, 0))  # type: ignore[union-attr]
