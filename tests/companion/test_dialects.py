"""Conformance of every dialect adapter to the same checks, plus the facts each autopilot documents."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.dialects import DIALECTS, DialectError, detect_dialect, make_dialect
from companion.dialects.px4 import px4_custom_mode

CUSTOM = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


class RecordingLink:
    def __init__(self) -> None:
        self.commands: list[tuple[int, tuple[float, ...]]] = []
        self.sent: list = []  # type: ignore[type-arg]
        self.target_system = 1

    def command_long(self, command, *params, timeout_s=0.5, retries=3):  # type: ignore[no-untyped-def]
        self.commands.append((command, params))
        return 0

    def send(self, msg):  # type: ignore[no-untyped-def]
        self.sent.append(msg)
        return True

    def read_param(self, name, timeout_s=1.0):  # type: ignore[no-untyped-def]
        return None


@pytest.mark.parametrize("name", sorted(DIALECTS))
def test_conformance(name):  # type: ignore[no-untyped-def]
    d = make_dialect(name)
    assert d.name == name and detect_dialect(d.autopilot_id).name == name
    for mode in (d.control_mode, d.hold_mode, d.land_mode):
        link = RecordingLink()
        d.command_mode(link, mode)
        (cmd, params), = link.commands
        assert cmd == mavlink.MAV_CMD_DO_SET_MODE and params[0] == CUSTOM
    assert d.setpoint_type_mask & 1024 == 0, "yaw must never be ignored (ArduPilot auto-yaws, PX4 NaN yaw)"
    assert d.setpoint_type_mask & (1 | 2 | 4 | 8 | 16 | 32) == 0, "position and velocity both commanded"
    assert len(d.failsafe_params) == 2
    reports = d.read_failsafe_params(RecordingLink())
    assert [r.name for r in reports] == list(d.failsafe_params)
    link = RecordingLink()
    assert d.request_streams(link) == []
    assert any(c == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL and int(p[0]) == 32 for c, p in link.commands)


def test_px4_custom_modes_match_the_reference_numbers():
    d = make_dialect("px4")
    assert px4_custom_mode(6) == 393216
    assert px4_custom_mode(4, 3) == 50593792 and px4_custom_mode(4, 6) == 100925440
    assert d.mode_name(CUSTOM, 393216) == "OFFBOARD"
    assert d.mode_name(CUSTOM, 50593792) == "AUTO.LOITER"
    assert d.mode_name(CUSTOM, 100925440) == "AUTO.LAND"
    assert d.mode_name(CUSTOM, 33816576) == "AUTO.TAKEOFF"
    assert d.mode_name(0, 393216) == "UNKNOWN"  # flight mode only with CUSTOM_MODE_ENABLED
    link = RecordingLink()
    d.command_mode(link, "AUTO.LOITER")
    assert link.commands[0][1][:3] == (1.0, 4.0, 3.0)


def test_px4_param_verdicts():
    d = make_dialect("px4")
    ok = d.check_params({"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 5})
    assert all(r.ok for r in ok)
    bad = d.check_params({"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 7})
    assert not bad[1].ok and "Disarm" in bad[1].note


def test_ardupilot_modes_and_streams():
    d = make_dialect("ardupilot")
    assert d.mode_name(CUSTOM, 4) == "GUIDED" and d.mode_name(CUSTOM, 17) == "BRAKE"
    assert d.mode_name(CUSTOM, 9) == "LAND"
    link = RecordingLink()
    d.request_streams(link)
    assert {m.get_type() for m in link.sent} == {"REQUEST_DATA_STREAM"}
    assert all(m.target_component == 1 for m in link.sent)
    assert not d.takeoff_with_setpoints
    notes = d.check_params({"GUID_TIMEOUT": 3.0, "FS_GCS_ENABLE": 0})
    assert "disabled" in notes[1].note


def test_unknown_dialects():
    with pytest.raises(DialectError):
        make_dialect("inav")
    with pytest.raises(DialectError, match="--dialect"):
        detect_dialect(8)


def test_mode_tables_come_from_pymavlink():
    from pymavlink import mavutil

    from companion.dialects.modes import (
        ardupilot_mode_name,
        ardupilot_mode_number,
        px4_is_offboard,
        px4_mode_name,
        px4_mode_numbers,
    )

    for name, (_base, main, sub) in mavutil.px4_map.items():
        ours = f"AUTO.{name}" if main == mavutil.PX4_CUSTOM_MAIN_MODE_AUTO else name
        assert px4_mode_numbers(ours) == (main, sub)
        assert px4_mode_name(px4_custom_mode(main, sub)) == ours
    # the two PX4 auto modes mavutil lacks, and unknown numbers
    assert px4_mode_name(px4_custom_mode(4, 1)) == "AUTO.READY"
    assert px4_mode_name(px4_custom_mode(4, 9)) == "AUTO.PRECLAND"
    assert px4_mode_name(px4_custom_mode(4, 42)) == "AUTO.SUB42" and px4_mode_name(px4_custom_mode(99)) == "MAIN99"
    assert px4_is_offboard(px4_custom_mode(6)) and not px4_is_offboard(px4_custom_mode(4, 3))
    for number, name in mavutil.mode_mapping_acm.items():
        assert ardupilot_mode_name(number) == name and ardupilot_mode_number(name) == number
    assert ardupilot_mode_name(250) == "MODE250"
    with pytest.raises(KeyError):
        px4_mode_numbers("GUIDED")
