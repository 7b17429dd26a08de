"""Flight-mode names and numbers, from pymavlink's own tables (``mavutil``), plus the few entries they lack.

PX4 packs its mode into HEARTBEAT ``custom_mode`` as ``main << 16 | sub << 24`` (px4_custom_mode.h);
mavutil ships the main/sub numbers (``PX4_CUSTOM_MAIN_MODE_*``, ``PX4_CUSTOM_SUB_MODE_AUTO_*``) and the
name table ``px4_map``. We name PX4 modes the way QGroundControl and MAVSDK show them: ``OFFBOARD``,
``POSCTL``, and ``AUTO.<SUB>`` for the auto sub-modes (``AUTO.LOITER``, ``AUTO.LAND``). mavutil lacks
AUTO.READY (1) and AUTO.PRECLAND (9); they are added here, once.

ArduPilot Copter puts its mode number straight into ``custom_mode``; ``mavutil.mode_mapping_acm`` is the
table.
"""

from __future__ import annotations

from pymavlink import mavutil

# (main, sub) -> our name, built from mavutil's PX4 table.
_PX4_BY_NUMBERS: dict[tuple[int, int], str] = {}
for _name, (_base, _main, _sub) in mavutil.px4_map.items():
    _PX4_BY_NUMBERS[(_main, _sub)] = f"AUTO.{_name}" if _main == mavutil.PX4_CUSTOM_MAIN_MODE_AUTO else _name
# what mavutil's table lacks (px4_custom_mode.h: PX4_CUSTOM_SUB_MODE_AUTO_READY / _PRECLAND)
_PX4_BY_NUMBERS[(mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, mavutil.PX4_CUSTOM_SUB_MODE_AUTO_READY)] = "AUTO.READY"
_PX4_BY_NUMBERS[(mavutil.PX4_CUSTOM_MAIN_MODE_AUTO, 9)] = "AUTO.PRECLAND"
PX4_MODES: dict[str, tuple[int, int]] = {name: numbers for numbers, name in _PX4_BY_NUMBERS.items()}

ARDUPILOT_COPTER_MODES: dict[int, str] = dict(mavutil.mode_mapping_acm)
_ARDUPILOT_BY_NAME: dict[str, int] = {name: number for number, name in ARDUPILOT_COPTER_MODES.items()}


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT ``custom_mode`` of a PX4 main/sub mode."""
    return (main << 16) | (sub << 24)


def px4_split(custom_mode: int) -> tuple[int, int]:
    """(main, sub) of a PX4 HEARTBEAT ``custom_mode``."""
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def px4_mode_name(custom_mode: int) -> str:
    main, sub = px4_split(custom_mode)
    if main != mavutil.PX4_CUSTOM_MAIN_MODE_AUTO:
        sub = 0  # only the auto modes have sub-modes
    name = _PX4_BY_NUMBERS.get((main, sub))
    if name is not None:
        return name
    return f"AUTO.SUB{sub}" if main == mavutil.PX4_CUSTOM_MAIN_MODE_AUTO else f"MAIN{main}"


def px4_mode_numbers(name: str) -> tuple[int, int]:
    """(main, sub) of a PX4 mode name such as ``"AUTO.LAND"``; KeyError for a name PX4 does not have."""
    return PX4_MODES[name]


def px4_is_offboard(custom_mode: int) -> bool:
    return px4_split(custom_mode)[0] == mavutil.PX4_CUSTOM_MAIN_MODE_OFFBOARD


def ardupilot_mode_name(custom_mode: int) -> str:
    return ARDUPILOT_COPTER_MODES.get(custom_mode, f"MODE{custom_mode}")


def ardupilot_mode_number(name: str) -> int:
    """Copter mode number of ``name`` (``"GUIDED"`` -> 4); KeyError for a name Copter does not have."""
    return _ARDUPILOT_BY_NAME[name]
