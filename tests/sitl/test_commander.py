"""Pure tests of the PX4 / ArduPilot commander on a kinematic vehicle double (no sockets, no clock)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl_sim import telemetry as tm
from sitl_sim.commander import Commander, CommanderConfig, LinkSession
from sitl_sim.handlers import handle_message
from sitl_sim.modes import ARDUPILOT, PX4, Mode, px4_custom_mode
from sitl_sim.params import int_to_bytewise_float
from sitl_sim.telemetry import StreamScheduler
from tests.helpers.kinematic_vehicle import KinematicVehicle

ACCEPTED, TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED = 0, 1, 2, 3, 4
OFFBOARD, TAKEOFF, LOITER, LAND = 393216, 33816576, 50593792, 100925440
NAN = math.nan


class Harness:
    """Commander + kinematic vehicle + a client codec (messages round-trip through real bytes)."""

    def __init__(self, dialect=PX4, estimator_init_s: float = 1.0) -> None:
        self.vehicle = KinematicVehicle((2.0, 2.0, 0.0))
        self.c = Commander(self.vehicle, CommanderConfig(dialect=dialect, estimator_init_s=estimator_init_s))
        self.link = LinkSession("api", StreamScheduler({}))
        self.now = 0.0
        self.client = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = mavlink.MAVLink(None)
        self.replies: list[mavlink.MAVLink_message] = []

    def send(self, msg: mavlink.MAVLink_message) -> list[mavlink.MAVLink_message]:
        decoded = self.parser.parse_buffer(msg.pack(self.client))
        assert decoded and len(decoded) == 1
        out = handle_message(self.c, decoded[0], self.now, self.link)
        self.replies.extend(out)
        return out

    def command(self, cmd: int, *params: float, target=(1, 1), use_int: bool = False) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        if use_int:
            msg = mavlink.MAVLink_command_int_message(*target, 1, cmd, 0, 0, *p[:4], int(p[4]), int(p[5]), p[6])
        else:
            msg = mavlink.MAVLink_command_long_message(*target, cmd, 0, *p)
        acks = [m for m in self.send(msg) if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1 and acks[0].command == cmd
        assert (acks[0].target_system, acks[0].target_component) == (255, 190)  # addressed to the sender
        return int(acks[0].result)

    def setpoint(self, n: float, e: float, d: float, mask: int = 2496, frame: int = 1, yaw: float = 0.0,
                 vel=(0.0, 0.0, 0.0), target=(1, 1)) -> None:
        self.send(mavlink.MAVLink_set_position_target_local_ned_message(
            int(self.now * 1000), *target, frame, mask, n, e, d, *vel, 0.0, 0.0, 0.0, yaw, 0.0))

    def run(self, seconds: float, dt: float = 0.02, stream=None) -> None:
        """Advance; ``stream`` (n, e, d) sends a setpoint every step (50 Hz)."""
        for _ in range(int(round(seconds / dt))):
            if stream is not None:
                self.setpoint(*stream)
            self.c.tick(self.now)
            self.vehicle.step(dt)
            self.now += dt

    def heartbeat(self) -> mavlink.MAVLink_message:
        return tm.heartbeat(self.c.status(self.now))

    def ned(self) -> np.ndarray:
        p = self.vehicle.position_m
        return np.array([p[1], p[0], -p[2]])

    def texts(self) -> list[str]:
        return [m.text for m in self.c.drain_broadcast() if m.get_type() == "STATUSTEXT"]

    def take_off(self, alt: float = 1.0) -> None:
        self.run(1.2)
        assert self.command(400, 1) == ACCEPTED
        assert self.command(22, 0, 0, 0, NAN, NAN, NAN, alt) == ACCEPTED
        self.run(4.0)
        assert self.heartbeat().custom_mode == LOITER

    def enter_offboard(self) -> None:
        here = tuple(self.ned())
        self.run(0.2, stream=here)
        assert self.command(176, 1, 6, 0) == ACCEPTED


def test_custom_mode_numbers_match_px4() -> None:
    assert px4_custom_mode(6) == OFFBOARD
    assert px4_custom_mode(4, 2) == TAKEOFF
    assert px4_custom_mode(4, 3) == LOITER
    assert px4_custom_mode(4, 6) == LAND
    assert PX4.mode_from_request(4, 3) == Mode.HOLD
    assert PX4.mode_from_request(6, 0) == Mode.OFFBOARD
    assert PX4.mode_from_request(9, 0) is None


def test_modes_decode_as_pymavlink_names_them_and_round_trip() -> None:
    """What MAVProxy / pymavlink clients print for our HEARTBEAT.custom_mode, and requests parsed back."""
    px4_names = {Mode.HOLD: "LOITER", Mode.TAKEOFF: "TAKEOFF", Mode.LAND: "LAND", Mode.RTL: "RTL",
                 Mode.OFFBOARD: "OFFBOARD", Mode.POSCTL: "POSCTL", Mode.ALTCTL: "ALTCTL",
                 Mode.STABILIZED: "STABILIZED"}
    for mode, name in px4_names.items():
        word = PX4.custom_mode(mode)
        assert mavutil.interpret_px4_mode(0, word) == name
        assert PX4.mode_from_request((word >> 16) & 0xFF, word >> 24) == mode
    assert PX4.custom_mode(Mode.READY) == (4 << 16) | (1 << 24)  # AUTO.READY, not in pymavlink's table
    ap_names = {Mode.STABILIZED: "STABILIZE", Mode.ALTCTL: "ALT_HOLD", Mode.OFFBOARD: "GUIDED",
                Mode.HOLD: "LOITER", Mode.RTL: "RTL", Mode.LAND: "LAND"}
    for mode, name in ap_names.items():
        number = ARDUPILOT.custom_mode(mode)
        assert mavutil.mode_mapping_acm[number] == name
        assert ARDUPILOT.mode_from_request(number, 0) == mode
    assert ARDUPILOT.mode_from_request(17, 0) == Mode.HOLD  # BRAKE
    assert ARDUPILOT.custom_mode(Mode.HOLD, 17) == 17
    assert ARDUPILOT.mode_from_request(1, 0) is None  # ACRO is not emulated


def test_heartbeat_and_sys_status_as_px4_indoors() -> None:
    h = Harness()
    hb = h.heartbeat()
    assert (hb.type, hb.autopilot, hb.base_mode, hb.system_status) == (2, 12, 1, 3)
    sys0 = tm.sys_status(h.vehicle.state, h.c.status(h.now))
    assert not sys0.onboard_control_sensors_health & tm.SENSOR_VISION_POSITION  # estimator not ready
    assert not sys0.onboard_control_sensors_health & tm.PREARM_CHECK
    h.run(1.2)
    s = tm.sys_status(h.vehicle.state, h.c.status(h.now))
    for mask in (s.onboard_control_sensors_present, s.onboard_control_sensors_enabled,
                 s.onboard_control_sensors_health):
        assert mask & (1 | 2 | 4 | tm.SENSOR_VISION_POSITION | tm.PREARM_CHECK) == (
            1 | 2 | 4 | tm.SENSOR_VISION_POSITION | tm.PREARM_CHECK)
        assert not mask & 32  # no GPS indoors
    assert s.battery_remaining == 100
    assert h.command(400, 1) == ACCEPTED
    hb = h.heartbeat()
    assert hb.base_mode == 129 and hb.system_status == 4


def test_arming_checks() -> None:
    h = Harness()
    assert h.command(400, 1) == TEMPORARILY_REJECTED  # no position estimate yet
    assert any("no position estimate" in t for t in h.texts())
    assert h.command(400, 1, 21196) == ACCEPTED  # forced
    assert h.command(400, 0) == ACCEPTED
    assert h.command(400, 7) == DENIED  # absurd param1
    assert h.command(400, NAN) == DENIED
    h.run(1.2)
    h.vehicle.battery_remaining = 0.10  # below BAT_LOW_THR
    h.run(0.1)
    assert h.command(400, 1) == TEMPORARILY_REJECTED
    assert any("Low battery" in t for t in h.texts())


def test_arm_denied_in_the_air_and_disarm_denied_in_the_air() -> None:
    h = Harness()
    h.take_off()
    assert h.command(400, 0) == DENIED
    h.c.armed = False  # pretend a spurious disarm: arming while flying is refused
    assert h.command(400, 1) == DENIED
    h.c.armed = True
    assert h.command(400, 0, 21196) == ACCEPTED


def test_takeoff_to_param7_then_loiter_and_to_mis_takeoff_alt() -> None:
    h = Harness()
    h.take_off(1.4)
    assert h.vehicle.position_m[2] == pytest.approx(1.4, abs=0.1)
    h2 = Harness()
    h2.run(1.2)
    assert h2.command(400, 1) == ACCEPTED
    pv = h2.send(mavlink.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 1.7, 9))
    assert pv[0].param_value == pytest.approx(1.7)
    assert h2.command(22, 0, 0, 0, NAN, NAN, NAN, NAN) == ACCEPTED
    h2.run(0.3)
    assert h2.heartbeat().custom_mode == TAKEOFF
    assert tm.extended_sys_state(h2.c.status(h2.now)).landed_state == tm.LANDED_TAKEOFF
    h2.run(4.0)
    assert h2.vehicle.position_m[2] == pytest.approx(1.7, abs=0.1)
    assert h2.heartbeat().custom_mode == LOITER
    assert tm.extended_sys_state(h2.c.status(h2.now)).landed_state == tm.LANDED_IN_AIR


def test_offboard_accepted_once_a_setpoint_is_fresh_as_px4() -> None:
    """PX4's offboard check: the latest setpoint younger than COM_OF_LOSS_T, nothing about the stream's
    history, so MAVSDK's set_position_ned() + offboard.start() at once is accepted."""
    h = Harness()
    h.take_off()
    assert h.command(176, 1, 6, 0) == TEMPORARILY_REJECTED  # no setpoint yet
    assert h.heartbeat().custom_mode == LOITER
    h.setpoint(*h.ned())  # one setpoint, no time in between
    assert h.command(176, 1, 6, 0) == ACCEPTED
    assert h.heartbeat().custom_mode == OFFBOARD
    h.run(3.0, stream=(3.0, 2.5, -1.2))
    assert h.ned() == pytest.approx([3.0, 2.5, -1.2], abs=0.05)


def test_offboard_rejected_once_the_latest_setpoint_is_com_of_loss_t_old() -> None:
    h = Harness()
    h.take_off()
    h.setpoint(*h.ned())
    h.run(1.04)  # COM_OF_LOSS_T = 1 s: the setpoint is stale now
    assert h.command(176, 1, 6, 0) == TEMPORARILY_REJECTED
    assert h.heartbeat().custom_mode == LOITER
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 3.0, 9))
    assert h.command(176, 1, 6, 0) == ACCEPTED  # the same setpoint, 1 s old, is fresh for 3 s
    assert h.heartbeat().custom_mode == OFFBOARD


def test_offboard_on_the_ground_then_arm_needs_a_fresh_setpoint() -> None:
    h = Harness()
    h.run(1.2)
    h.setpoint(*h.ned())
    assert h.command(176, 1, 6, 0) == ACCEPTED  # OFFBOARD while disarmed, as PX4
    h.run(1.04)
    assert h.command(400, 1) == TEMPORARILY_REJECTED  # armed in OFFBOARD needs the signal
    assert any("no offboard signal" in t for t in h.texts())
    h.setpoint(*h.ned())
    assert h.command(400, 1) == ACCEPTED


def test_offboard_setpoint_before_the_position_estimate_is_refused() -> None:
    h = Harness(estimator_init_s=1.0)
    h.setpoint(2.0, 2.0, -1.0)
    assert not h.c.offboard_signal_ok(h.now)  # a position setpoint needs the local position estimate
    assert h.command(176, 1, 6, 0) == DENIED
    h.run(1.04)
    h.setpoint(2.0, 2.0, -1.0)
    assert h.c.offboard_signal_ok(h.now)


@pytest.mark.parametrize(("action", "mode", "armed"), [
    (0, px4_custom_mode(3), True),  # Position
    (1, px4_custom_mode(2), True),  # Altitude
    (5, LOITER, True),  # Hold
    (6, None, False),  # Terminate
    (7, None, False),  # Disarm
])
def test_offboard_loss_immediate_actions(action: int, mode: int | None, armed: bool) -> None:
    h = Harness()
    h.take_off()
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", int_to_bytewise_float(action), 6))
    h.enter_offboard()
    h.run(0.9)  # within COM_OF_LOSS_T (1 s)
    assert h.heartbeat().custom_mode == OFFBOARD
    h.run(0.3)
    hb = h.heartbeat()
    assert bool(hb.base_mode & 128) == armed
    if mode is not None:
        assert hb.custom_mode == mode
        assert hb.system_status == tm.MAV_STATE_CRITICAL
    assert any("no offboard" in t for t in h.texts())


def test_offboard_loss_land_after_hold_delay_then_auto_disarm() -> None:
    h = Harness()
    h.take_off()
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", int_to_bytewise_float(4), 6))
    h.enter_offboard()
    h.run(1.5)
    assert h.heartbeat().custom_mode == LOITER  # COM_FAIL_ACT_T hold first
    h.run(5.0)
    assert h.heartbeat().custom_mode == LAND
    h.run(6.0)
    assert not h.c.armed
    assert h.vehicle.position_m[2] == pytest.approx(0.0, abs=1e-6)


def test_offboard_loss_return_lands_at_home() -> None:
    h = Harness()
    h.take_off()
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", int_to_bytewise_float(3), 6))
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_FAIL_ACT_T", 0.0, 9))
    h.enter_offboard()
    h.run(3.0, stream=(4.0, 3.0, -1.0))
    h.run(1.2)
    assert h.heartbeat().custom_mode == px4_custom_mode(4, 5)  # AUTO.RTL
    h.run(20.0)
    assert not h.c.armed
    assert h.vehicle.position_m == pytest.approx([2.0, 2.0, 0.0], abs=0.25)


def test_land_disarms_after_com_disarm_land_and_preflight_disarm() -> None:
    h = Harness()
    h.take_off()
    assert h.command(21) == ACCEPTED
    assert h.heartbeat().custom_mode == LAND
    h.run(1.6)  # 1 m at 0.7 m/s
    assert h.vehicle.landed and h.c.armed
    h.run(2.2)
    assert not h.c.armed
    h2 = Harness()
    h2.run(1.2)
    assert h2.command(400, 1) == ACCEPTED
    h2.run(9.5)
    assert h2.c.armed
    h2.run(1.0)
    assert not h2.c.armed  # COM_DISARM_PRFLT 10 s without takeoff
    assert any("no takeoff" in t for t in h2.texts())


def test_battery_critical_lands() -> None:
    h = Harness()
    h.take_off()
    h.vehicle.battery_remaining = 0.06
    h.run(0.1)
    assert h.heartbeat().custom_mode == LOITER  # COM_FAIL_ACT_T hold first
    assert h.heartbeat().system_status == tm.MAV_STATE_CRITICAL
    h.run(5.0)
    assert h.heartbeat().custom_mode == LAND
    assert any("Critical battery" in t for t in h.texts())


@pytest.mark.parametrize(("mask", "frame", "fields"), [
    (2496, 1, {"position", "velocity", "yaw"}),
    (2048, 1, {"position", "velocity", "acceleration", "yaw"}),
    (2552, 1, {"position", "yaw"}),
    (2503, 1, {"velocity", "yaw"}),
    (2503, 8, {"velocity", "yaw"}),
])
def test_position_target_masks(mask: int, frame: int, fields: set[str]) -> None:
    h = Harness()
    h.take_off()
    h.setpoint(3.0, 2.0, -1.0, mask=mask, frame=frame, vel=(0.5, 0.0, 0.0))
    sp = h.c._offboard_sp
    assert sp is not None
    got = {name for name, v in (("position", sp.position_m), ("velocity", sp.velocity_m_s),
                                 ("acceleration", sp.acceleration_m_s2), ("yaw", sp.yaw_rad)) if v is not None}
    assert got == fields
    if sp.velocity_m_s is not None:  # 0.5 m/s north = +y in the room frame (yaw 0, body = local)
        # 0.5 m/s along x: north (+y in the room) in LOCAL_NED; forward = east (+x) in BODY_NED, yaw 0
        expected = [0.5, 0.0, 0.0] if frame == 8 else [0.0, 0.5, 0.0]
        assert sp.velocity_m_s == pytest.approx(expected, abs=1e-9)


def test_position_target_rejections_are_counted() -> None:
    h = Harness()
    h.take_off()
    h.setpoint(3.0, 2.0, -1.0, frame=7)  # LOCAL_OFFSET_NED: not accepted by PX4
    h.setpoint(3.0, 2.0, -1.0, mask=2496 | 512)  # force
    h.setpoint(NAN, 2.0, -1.0)  # NaN in a used field
    h.setpoint(math.inf, 2.0, -1.0)
    assert h.c.counters.bad_setpoints == 4
    assert h.c._offboard_sp is None
    h.setpoint(3.0, 2.0, -1.0, target=(2, 1))  # another system
    h.setpoint(3.0, 2.0, -1.0, target=(1, 5))  # another component
    assert h.c.counters.foreign_target == 2
    assert h.c._offboard_sp is None
    h.setpoint(3.0, 2.0, -1.0, mask=2552, vel=(NAN, NAN, NAN))  # NaN only in ignored fields: fine
    assert h.c._offboard_sp is not None


def test_commands_get_one_ack_each() -> None:
    h = Harness()
    assert h.command(183, 1, 1500) == UNSUPPORTED  # DO_SET_SERVO
    assert h.command(400, 1, target=(0, 0)) == TEMPORARILY_REJECTED  # broadcast is for us too
    assert h.command(22, 0, 0, 0, 0, 0, 0, 1.0, use_int=True) == TEMPORARILY_REJECTED  # COMMAND_INT
    before = len(h.replies)
    h.send(mavlink.MAVLink_command_long_message(2, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))  # other system
    assert len(h.replies) == before and h.c.counters.foreign_target == 1


def test_request_message_capabilities_home_and_intervals() -> None:
    h = Harness()
    h.run(1.2)
    assert h.command(512, 148) == ACCEPTED
    av = h.replies[-1]
    assert av.get_type() == "AUTOPILOT_VERSION"
    for cap in (mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT):
        assert av.capabilities & cap
    assert h.command(520, 1) == ACCEPTED and h.replies[-1].get_type() == "AUTOPILOT_VERSION"
    assert h.command(410) == ACCEPTED
    home = h.replies[-1]
    assert home.get_type() == "HOME_POSITION" and (home.x, home.y, home.z) == pytest.approx((2.0, 2.0, 0.0))
    assert h.command(512, 242) == ACCEPTED and h.replies[-1].get_type() == "HOME_POSITION"
    assert h.command(512, 9999) == DENIED
    assert h.command(511, 32, 100000) == ACCEPTED  # LOCAL_POSITION_NED at 10 Hz
    assert h.link.scheduler.interval_s(32) == pytest.approx(0.1)
    assert h.command(511, 32, -1) == ACCEPTED
    assert h.link.scheduler.interval_s(32) is None
    assert h.command(511, NAN, 1000) == DENIED


def test_parameter_protocol() -> None:
    h = Harness()
    values = h.send(mavlink.MAVLink_param_request_list_message(1, 1))
    names = [v.param_id for v in values]
    for required in ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DISARM_LAND", "COM_DISARM_PRFLT", "MIS_TAKEOFF_ALT",
                     "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN", "MPC_LAND_SPEED", "NAV_DLL_ACT",
                     "COM_DL_LOSS_T", "BAT_LOW_THR", "BAT_CRIT_THR"):
        assert required in names
    assert all(v.param_count == len(values) for v in values)
    assert [v.param_index for v in values] == list(range(len(values)))
    obl = h.send(mavlink.MAVLink_param_request_read_message(1, 1, b"COM_OBL_RC_ACT", -1))[0]
    assert obl.param_type == 6 and obl.param_value == int_to_bytewise_float(0)  # INT32 bytewise, as PX4
    by_index = h.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", obl.param_index))[0]
    assert by_index.param_id == "COM_OBL_RC_ACT"
    echo = h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 2.5, 9))[0]
    assert echo.param_value == 2.5 and h.c.params.get("COM_OF_LOSS_T") == 2.5
    echo = h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", int_to_bytewise_float(4), 6))[0]
    assert h.c.params.get("COM_OBL_RC_ACT") == 4 and echo.param_value == int_to_bytewise_float(4)
    for absurd in (NAN, math.inf, -5.0, 1e9):
        echo = h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", absurd, 9))[0]
        assert echo.param_value == 2.5  # unchanged value echoed
    assert h.send(mavlink.MAVLink_param_set_message(1, 1, b"NO_SUCH_PARAM", 1.0, 9)) == []
    assert h.c.params.rejected == 5
    assert h.send(mavlink.MAVLink_param_request_read_message(1, 1, b"NO_SUCH_PARAM", -1)) == []


def test_timesync_reply() -> None:
    h = Harness()
    h.run(0.5)
    r = h.send(mavlink.MAVLink_timesync_message(0, 123456789))
    assert r[0].ts1 == 123456789 and r[0].tc1 == pytest.approx(0.5e9, rel=1e-6)
    assert h.send(mavlink.MAVLink_timesync_message(5, 1)) == []


def test_datalink_loss_action_when_enabled() -> None:
    h = Harness()
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"NAV_DLL_ACT", int_to_bytewise_float(3), 6))
    h.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    h.take_off()
    h.send(mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    h.run(9.0)
    assert h.heartbeat().custom_mode == LOITER
    h.run(1.5)  # COM_DL_LOSS_T 10 s, then hold COM_FAIL_ACT_T, then land
    assert any("data link lost" in t for t in h.texts())
    h.run(6.0)
    assert h.heartbeat().custom_mode == LAND


# ---------------------------------------------------------------------------------------------------
# ArduPilot dialect


def test_ardupilot_guided_takeoff_and_guid_timeout() -> None:
    h = Harness(ARDUPILOT)
    assert h.heartbeat().autopilot == 3 and h.heartbeat().custom_mode == 0  # STABILIZE
    h.run(1.2)
    assert h.command(176, 1, 4, 0) == ACCEPTED
    assert h.heartbeat().custom_mode == 4  # GUIDED
    assert h.command(22, 0, 0, 0, 0, 0, 0, 1.2) == FAILED  # not armed
    assert h.command(400, 1) == ACCEPTED
    assert h.command(22, 0, 0, 0, 0, 0, 0, 1.2) == ACCEPTED
    h.run(3.0)
    assert h.vehicle.position_m[2] == pytest.approx(1.2, abs=0.1)
    assert h.heartbeat().custom_mode == 4  # stays GUIDED
    vel_only = 0b0000_1100_0111  # 3527: velocity only, yaw ignored
    h.setpoint(0, 0, 0, mask=vel_only, vel=(0.5, 0.0, 0.0))
    h.run(2.0)
    assert h.vehicle.velocity_m_s[1] == pytest.approx(0.5, abs=0.05)  # north = +y
    h.run(1.5)  # GUID_TIMEOUT 3 s after the last velocity target
    assert np.linalg.norm(h.vehicle.velocity_m_s) < 0.05
    stopped = h.vehicle.position_m.copy()
    h.setpoint(2.0, 3.0, -1.0, mask=3576)  # position target persists
    h.run(6.0)
    assert h.vehicle.position_m == pytest.approx([3.0, 2.0, 1.0], abs=0.05)
    assert stopped[1] > 3.0
    h.setpoint(2.0, 3.0, -1.0, frame=7)  # LOCAL_OFFSET_NED is accepted by ArduPilot
    assert h.c.counters.bad_setpoints == 0
    assert h.command(176, 1, 9, 0) == ACCEPTED  # LAND
    h.run(3.0)
    assert not h.c.armed


def test_ardupilot_params_and_modes() -> None:
    h = Harness(ARDUPILOT)
    names = [v.param_id for v in h.send(mavlink.MAVLink_param_request_list_message(1, 1))]
    assert {"GUID_TIMEOUT", "FS_GCS_ENABLE", "WPNAV_SPEED", "LAND_SPEED"} <= set(names)
    fs = h.send(mavlink.MAVLink_param_request_read_message(1, 1, b"FS_GCS_ENABLE", -1))[0]
    assert fs.param_value == 0.0  # C cast, not bytewise
    h.run(1.2)
    for number in (0, 2, 4, 5, 6, 9, 17):
        h.send(mavlink.MAVLink_set_mode_message(1, 1, number))
        assert h.heartbeat().custom_mode == number
    assert h.command(176, 1, 3, 0) == DENIED  # AUTO (missions) is not emulated


def test_px4_param_type_must_match_and_absurd_takeoff_altitude_is_denied() -> None:
    h = Harness()
    echo = h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", 4.0, 9))[0]  # REAL32 for INT32
    assert h.c.params.get("COM_OBL_RC_ACT") == 0 and echo.param_value == int_to_bytewise_float(0)
    h.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", 4.0, 6))  # c-cast 4.0: absurd bytewise
    assert h.c.params.get("COM_OBL_RC_ACT") == 0
    h.run(1.2)
    assert h.command(400, 1) == ACCEPTED
    assert h.command(22, 0, 0, 0, NAN, NAN, NAN, 1e9) == DENIED
    assert h.c.counters.bad_commands == 1
    assert h.command(511, 30, 1) == ACCEPTED  # 1 us asked: capped at 200 Hz
    assert h.link.scheduler.interval_s(30) == pytest.approx(0.005)


def test_ardupilot_params_are_c_cast() -> None:
    h = Harness(ARDUPILOT)
    echo = h.send(mavlink.MAVLink_param_set_message(1, 1, b"FS_GCS_ENABLE", 1.0, 2))[0]
    assert echo.param_value == 1.0 and h.c.params.get("FS_GCS_ENABLE") == 1


def test_return_to_launch_command_lands_at_home() -> None:
    h = Harness()
    h.take_off()
    h.enter_offboard()
    h.run(3.0, stream=(4.0, 3.5, -1.2))
    assert h.command(20) == ACCEPTED  # NAV_RETURN_TO_LAUNCH
    assert h.heartbeat().custom_mode == px4_custom_mode(4, 5)
    h.run(25.0)
    assert not h.c.armed
    assert h.vehicle.position_m == pytest.approx([2.0, 2.0, 0.0], abs=0.25)
    assert h.heartbeat().custom_mode == LOITER  # back in Hold, ready for the next flight
    assert h.command(400, 1) == ACCEPTED


def test_landing_on_a_table_is_detected_and_disarms() -> None:
    h = Harness()
    h.take_off(1.2)
    h.vehicle.surface_m = 0.75  # flew over a table
    assert h.command(21) == ACCEPTED
    h.run(2.0)
    assert h.vehicle.position_m[2] == pytest.approx(0.75) and not h.vehicle.landed
    assert h.c.armed
    h.run(3.5)  # 1 s stalled -> landed, then COM_DISARM_LAND
    assert not h.c.armed


def test_takeoff_sent_while_disarmed_starts_when_armed() -> None:
    h = Harness()
    h.run(1.2)
    assert h.command(22, 0, 0, 0, NAN, NAN, NAN, 1.3) == ACCEPTED
    assert h.heartbeat().custom_mode == TAKEOFF and not h.c.armed
    assert h.command(400, 1) == ACCEPTED
    h.run(4.0)
    assert h.vehicle.position_m[2] == pytest.approx(1.3, abs=0.1)
    assert h.heartbeat().custom_mode == LOITER


def test_auto_disarm_after_landing_in_any_mode_and_disabled_by_zero() -> None:
    h = Harness()
    h.take_off()
    h.vehicle.position_m[2] = 0.0  # e.g. a motor failure put it on the floor while in Hold
    h.c.task = type(h.c.task)(h.vehicle.position_m.copy(), 0.0)  # Hold there
    h.run(1.5)
    assert h.c.armed
    h.run(1.0)
    assert not h.c.armed  # COM_DISARM_LAND 2 s, also in Hold
    h2 = Harness()
    h2.send(mavlink.MAVLink_param_set_message(1, 1, b"COM_DISARM_LAND", 0.0, 9))  # 0 disables (PX4)
    h2.take_off()
    assert h2.command(21) == ACCEPTED
    h2.run(6.0)
    assert h2.vehicle.landed and h2.c.armed


def test_ardupilot_arms_without_position_but_takeoff_fails_and_disarms() -> None:
    h = Harness(ARDUPILOT, estimator_init_s=5.0)
    h.send(mavlink.MAVLink_set_mode_message(1, 1, 4))  # GUIDED is accepted only with a position...
    assert h.heartbeat().custom_mode == 0
    assert h.command(400, 1) == ACCEPTED  # ...but arming is (as ArduPilot SITL does)
    assert h.command(22, 0, 0, 0, 0, 0, 0, 1.0) == FAILED
    assert not h.c.armed
