"""Flight modes and how each autopilot dialect encodes them in HEARTBEAT.custom_mode.

The commander works with :class:`Mode` (what the vehicle does); a :class:`Dialect` turns it into the
numbers a PX4 or ArduPilot client expects and parses DO_SET_MODE / SET_MODE requests back. The numbers
come from pymavlink's own tables (``mavutil.px4_map`` and ``mavutil.mode_mapping_acm``, the ones
MAVProxy and pymavlink clients decode with). Written here only what those tables lack: PX4's AUTO.READY
sub mode and the packing of PX4's main / sub mode into the custom_mode word.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from pymavlink import mavutil


class Mode(enum.Enum):
    """Behaviour of the commander. PX4 names; the pymavlink names of each dialect are below."""

    HOLD = "hold"  # PX4 AUTO.LOITER, ArduPilot LOITER / BRAKE
    TAKEOFF = "takeoff"  # PX4 AUTO.TAKEOFF
    LAND = "land"  # PX4 AUTO.LAND, ArduPilot LAND
    RTL = "rtl"  # PX4 AUTO.RTL, ArduPilot RTL
    OFFBOARD = "offboard"  # PX4 OFFBOARD, ArduPilot GUIDED
    POSCTL = "posctl"  # PX4 POSCTL (held position without RC input)
    ALTCTL = "altctl"  # PX4 ALTCTL, ArduPilot ALT_HOLD (holds position here)
    STABILIZED = "stabilized"  # PX4 STABILIZED, ArduPilot STABILIZE (holds position here)
    READY = "ready"  # PX4 AUTO.READY


# Mode -> the key of pymavlink's mavutil.px4_map
_PX4_NAMES: dict[Mode, str] = {
    Mode.HOLD: "LOITER", Mode.TAKEOFF: "TAKEOFF", Mode.LAND: "LAND", Mode.RTL: "RTL",
    Mode.OFFBOARD: "OFFBOARD", Mode.POSCTL: "POSCTL", Mode.ALTCTL: "ALTCTL", Mode.STABILIZED: "STABILIZED",
}
# px4_map has no AUTO.READY (px4_custom_mode.h: main mode AUTO, sub mode READY)
_PX4_READY = (mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_READY)
PX4_MAIN_AUTO = mavutil.PX4_CUSTOM_MAIN_MODE_AUTO


def px4_main_sub(mode: Mode) -> tuple[int, int]:
    """PX4's (main mode, sub mode) for ``mode``, from pymavlink's px4_map."""
    if mode == Mode.READY:
        return _PX4_READY
    _base_mode, main, sub = mavutil.px4_map[_PX4_NAMES[mode]]
    return int(main), int(sub)


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """PX4's custom_mode word: main mode in byte 2, sub mode in byte 3 (px4_custom_mode.h)."""
    return ((main & 0xFF) << 16) | ((sub & 0xFF) << 24)


def px4_split(custom_mode: int) -> tuple[int, int]:
    """The (main mode, sub mode) packed in a PX4 custom_mode word."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


_PX4_BY_MAIN_SUB: dict[tuple[int, int], Mode] = {px4_main_sub(m): m for m in Mode}

# Mode <-> ArduPilot Copter mode names of pymavlink's mavutil.mode_mapping_acm
_AP_NUMBER_OF_NAME = {name: number for number, name in mavutil.mode_mapping_acm.items()}
_AP_NAMES: dict[Mode, str] = {
    Mode.STABILIZED: "STABILIZE", Mode.ALTCTL: "ALT_HOLD", Mode.OFFBOARD: "GUIDED",
    Mode.TAKEOFF: "GUIDED",  # ArduPilot takes off inside GUIDED
    Mode.HOLD: "LOITER", Mode.POSCTL: "LOITER", Mode.READY: "STABILIZE", Mode.RTL: "RTL", Mode.LAND: "LAND",
}
ARDUPILOT_MODES: dict[int, Mode] = {  # the Copter modes a client may ask for
    _AP_NUMBER_OF_NAME[name]: mode for name, mode in (
        ("STABILIZE", Mode.STABILIZED), ("ALT_HOLD", Mode.ALTCTL), ("GUIDED", Mode.OFFBOARD),
        ("LOITER", Mode.HOLD), ("RTL", Mode.RTL), ("LAND", Mode.LAND), ("BRAKE", Mode.HOLD))
}


@dataclass(frozen=True)
class Dialect:
    """What distinguishes the emulated autopilots on the wire."""

    name: str  # "px4" or "ardupilot"
    autopilot_id: int  # MAV_AUTOPILOT_PX4 12 or MAV_AUTOPILOT_ARDUPILOTMEGA 3
    accepted_frames: frozenset[int]  # SET_POSITION_TARGET_LOCAL_NED coordinate frames
    streams_by_default: bool  # PX4 streams at once; ArduPilot only when asked

    @property
    def is_px4(self) -> bool:
        return self.name == "px4"

    def custom_mode(self, mode: Mode, ap_mode: int | None = None) -> int:
        """HEARTBEAT.custom_mode for ``mode`` (``ap_mode`` keeps ArduPilot's BRAKE vs LOITER apart)."""
        if self.is_px4:
            return px4_custom_mode(*px4_main_sub(mode))
        return ap_mode if ap_mode is not None else _AP_NUMBER_OF_NAME[_AP_NAMES[mode]]

    def mode_from_request(self, custom_main: int, custom_sub: int) -> Mode | None:
        """The mode a DO_SET_MODE (param2 main, param3 sub) or SET_MODE asks for; None if unknown.

        For ArduPilot ``custom_main`` is the Copter mode number and ``custom_sub`` is ignored.
        """
        if not self.is_px4:
            return ARDUPILOT_MODES.get(custom_main)
        if custom_main == PX4_MAIN_AUTO:
            if custom_sub == 0:
                return Mode.HOLD  # PX4 treats AUTO without a sub mode as loiter
            return _PX4_BY_MAIN_SUB.get((custom_main, custom_sub))
        return _PX4_BY_MAIN_SUB.get((custom_main, 0))  # other main modes: the sub mode is not used


PX4 = Dialect("px4", 12, frozenset({1, 8}), True)
ARDUPILOT = Dialect("ardupilot", 3, frozenset({1, 7, 8, 9}), False)
DIALECTS = {"px4": PX4, "ardupilot": ARDUPILOT}
