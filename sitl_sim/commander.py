"""The flight controller's commander: arming, modes, failsafes and takeoff/land/RTL tasks (pure).

No sockets and no clock: every entry point takes the simulated time ``now_s``. The commander reads the
vehicle's state and drives it with :class:`~sitl_sim.types.Setpoint` values (room frame, ENU);
:mod:`sitl_sim.handlers` (above it) turns MAVLink messages into its calls. PX4 behaviour by default;
``Dialect`` ARDUPILOT switches to ArduPilot Copter's (GUIDED, GUID_TIMEOUT, its parameter names).
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mission.frames import FrameAlignment

from . import telemetry as tm
from .failsafe import FailsafeAction, battery_level, datalink_failsafe, obl_action
from .limits import climb_speed_m_s, cruise_speed_m_s, disarm_delays, land_speed_m_s, limit_velocity
from .modes import Mode
from .offboard import LocalNedTarget, TargetRejected, decode_target
from .params import ARDUPILOT_PARAMS, PX4_PARAMS, ParamStore
from .protocol import (
    ACCEPTED,
    DENIED,
    FAILED,
    SEV_CRITICAL,
    SEV_INFO,
    SEV_NOTICE,
    SEV_WARNING,
    TEMPORARILY_REJECTED,
    CommanderConfig,
    Counters,
    LinkSession,
)
from .tasks import GotoTask, HoldTask, LandTask, TakeoffTask, Task
from .types import Setpoint, VehicleModel, VehicleState

_IDENTITY = FrameAlignment()


class Commander:
    """PX4 (or ArduPilot) commander driving one :class:`VehicleModel`."""

    def __init__(self, vehicle: VehicleModel, config: CommanderConfig | None = None) -> None:
        self.vehicle = vehicle
        self.config = config or CommanderConfig()
        self.dialect = self.config.dialect
        px4 = self.dialect.is_px4
        self.params = ParamStore(PX4_PARAMS if px4 else ARDUPILOT_PARAMS, bytewise=px4)
        self.counters = Counters()
        state = vehicle.state
        self.mode = Mode.HOLD if px4 else Mode.STABILIZED
        self.ap_mode: int | None = None
        self.armed = False
        self.home_m = np.array(state.position_m, dtype=float)
        self.failsafe: str | None = None
        self.task: Task = HoldTask(state.position_m, float(state.euler_rad[2]))
        self._broadcast: list[mavlink.MAVLink_message] = []
        self._last_tick_s: float | None = None
        self._armed_at_s = 0.0
        self._took_off = False
        self._landed_since_s: float | None = None
        self._pending: tuple[float, FailsafeAction, str] | None = None
        self._battery_level = 0
        # offboard / GUIDED setpoint stream
        self._offboard_sp: Setpoint | None = None
        self.active_setpoint: Setpoint | None = None  # what the vehicle was last told to track
        self._sp_last_s: float | None = None
        self._guided_target_s: float | None = None
        self._dll_lost = False
        self._last_gcs_s: float | None = None
        self._land_detected_s = 0.0
        self.pending_takeoff_alt_m: float = math.nan
        # failures injected at runtime with MAV_CMD_INJECT_FAILURE (PX4, SYS_FAILURE_EN = 1)
        self.position_lost = False
        self.motors_off: set[int] = set()  # 0-based motor indices

    # ------------------------------------------------------------------------------------------------
    # status

    def position_valid(self, now_s: float) -> bool:
        return now_s >= self.config.estimator_init_s and not self.position_lost

    def on_ground(self) -> bool:
        """The vehicle's ground contact, or PX4-style land detection (stalled descent on a surface)."""
        return bool(self.vehicle.state.landed) or self._land_detected_s >= 1.0

    def offboard_signal_ok(self, now_s: float) -> bool:
        """PX4's offboard check: the latest setpoint is younger than COM_OF_LOSS_T (s) and the estimate
        it needs (local position / velocity) is valid. One fresh setpoint is enough to enter OFFBOARD;
        the stream (PX4 asks for > 2 Hz) keeps the signal alive, its loss is COM_OBL_RC_ACT."""
        if self._sp_last_s is None:
            return False
        return now_s - self._sp_last_s < self._p("COM_OF_LOSS_T") and self.position_valid(now_s)

    def arming_denial(self, now_s: float) -> str | None:
        """Why arming is refused now (pre-arm checks), or None."""
        if self.failsafe is not None:
            return f"failsafe active ({self.failsafe})"
        if self.dialect.is_px4 and not self.position_valid(now_s):
            return "no position estimate"
        if self._battery_level >= 1 and self.dialect.is_px4:
            return "battery low"
        if self.dialect.is_px4 and self.mode == Mode.OFFBOARD and not self.offboard_signal_ok(now_s):
            return "no offboard signal"
        if self.mode in (Mode.LAND, Mode.RTL):
            return f"mode {self.mode.value} is not armable"
        return None

    def landed_state(self) -> int:
        if self.on_ground():
            return tm.LANDED_ON_GROUND
        if self.mode == Mode.TAKEOFF or isinstance(self.task, TakeoffTask):
            return tm.LANDED_TAKEOFF
        if self.mode == Mode.LAND or isinstance(self.task, LandTask):
            return tm.LANDED_LANDING
        return tm.LANDED_IN_AIR

    def status(self, now_s: float, drop_rate_comm: int = 0) -> tm.FlightStatus:
        if self.failsafe is not None:
            sys_state = tm.MAV_STATE_CRITICAL
        else:
            sys_state = tm.MAV_STATE_ACTIVE if self.armed else tm.MAV_STATE_STANDBY
        home = tuple(float(c) for c in _IDENTITY.room_to_local_ned(self.home_m))
        return tm.FlightStatus(
            autopilot_id=self.dialect.autopilot_id,
            custom_mode=self.dialect.custom_mode(self.mode, self.ap_mode),
            armed=self.armed, system_status=sys_state,
            armable=not self.armed and self.arming_denial(now_s) is None,
            position_valid=self.position_valid(now_s), landed_state=self.landed_state(),
            home_ned_m=home if self.position_valid(now_s) else None,  # type: ignore[arg-type]
            battery_charge_state=1 + self._battery_level, drop_rate_comm=drop_rate_comm,
            target=self.active_setpoint if self.armed else None)

    def drain_broadcast(self) -> list[mavlink.MAVLink_message]:
        out, self._broadcast = self._broadcast, []
        return out

    def announce(self, severity: int, text: str) -> None:
        self._broadcast.append(tm.statustext(severity, text))

    def _p(self, name: str) -> float:
        return self.params.get(name)

    # ------------------------------------------------------------------------------------------------
    # arming and modes

    def arm(self, now_s: float) -> None:
        state = self.vehicle.state
        self.armed = True
        self._armed_at_s = now_s
        self._took_off = False
        self._landed_since_s = None
        self.home_m = np.array(state.position_m, dtype=float)
        self.vehicle.arm()
        if self.mode == Mode.TAKEOFF:
            alt, self.pending_takeoff_alt_m = self.pending_takeoff_alt_m, math.nan
            self._start_takeoff(now_s, alt if math.isfinite(alt) else None)
        elif self.mode != Mode.OFFBOARD:
            self.task = HoldTask(state.position_m, float(state.euler_rad[2]))
        self.announce(SEV_INFO, "Armed by external command")

    def disarm(self, reason: str) -> None:
        if not self.armed:
            return
        self.armed = False
        self.vehicle.disarm()
        self._pending = None
        if self.failsafe is not None and self.failsafe.startswith("offboard"):
            self.failsafe = None
        state = self.vehicle.state
        self.task = HoldTask(state.position_m, float(state.euler_rad[2]))
        self.announce(SEV_INFO, f"Disarmed ({reason})")

    def set_mode(self, mode: Mode, now_s: float, ap_mode: int | None = None) -> int:
        """Switch modes as commanded; returns the MAV_RESULT."""
        state = self.vehicle.state
        yaw = float(state.euler_rad[2])
        if mode in (Mode.OFFBOARD, Mode.TAKEOFF, Mode.RTL, Mode.HOLD) and not self.position_valid(now_s):
            return DENIED if self.dialect.is_px4 else FAILED
        if mode == Mode.OFFBOARD and self.dialect.is_px4 and not self.offboard_signal_ok(now_s):
            return TEMPORARILY_REJECTED
        if mode == Mode.TAKEOFF:
            self.mode = mode
            if self.armed:
                self._start_takeoff(now_s, None)
            return ACCEPTED
        self.mode, self.ap_mode = mode, ap_mode
        self._pending = None
        self.failsafe = None if self.failsafe and self._battery_level < 2 else self.failsafe
        if mode == Mode.LAND:
            if self.armed:
                self.task = LandTask(state.position_m, self._land_speed(), yaw)
        elif mode == Mode.RTL:
            self._start_rtl()
        elif mode == Mode.OFFBOARD:
            self._guided_target_s = None
            if self.dialect.is_px4:
                self._offboard_sp = self._offboard_sp  # keep the streamed setpoint
            else:
                self._offboard_sp = None
            self.task = HoldTask(state.position_m, yaw)
        else:
            self.task = HoldTask(state.position_m, yaw)
        return ACCEPTED

    def _land_speed(self) -> float:
        return land_speed_m_s(self.params, self.dialect)

    def _start_takeoff(self, now_s: float, altitude_m: float | None) -> None:
        state = self.vehicle.state
        if altitude_m is None or not math.isfinite(altitude_m):
            altitude_m = float(self.home_m[2]) + self._p("MIS_TAKEOFF_ALT")
        climb = climb_speed_m_s(self.params, self.dialect)
        self.task = TakeoffTask(state.position_m, altitude_m, climb, float(state.euler_rad[2]))

    def _start_rtl(self) -> None:
        state = self.vehicle.state
        target = np.array([self.home_m[0], self.home_m[1], max(float(state.position_m[2]), 0.5)])
        if self.on_ground():
            self.task = HoldTask(state.position_m, float(state.euler_rad[2]))
            return
        self.task = GotoTask(state.position_m, target, min(cruise_speed_m_s(self.params, self.dialect), 1.0), 0.5,
                             float(state.euler_rad[2]))

    # ------------------------------------------------------------------------------------------------
    # the periodic step

    def tick(self, now_s: float) -> None:
        """Advance the state machine to ``now_s`` and give the vehicle its setpoint for the next step."""
        dt = 0.0 if self._last_tick_s is None else max(now_s - self._last_tick_s, 0.0)
        self._last_tick_s = now_s
        state = self.vehicle.state
        self._detect_land(dt, state)
        self._check_failsafes(now_s, state)
        self._check_landing(now_s, state)
        if not self.armed:
            return
        if not self.on_ground():
            self._took_off = True
        if self.mode == Mode.OFFBOARD and self._offboard_sp is not None and not isinstance(
                self.task, TakeoffTask):
            self.active_setpoint = limit_velocity(self._offboard_sp, self.params, self.dialect)
            self.vehicle.set_setpoint(self.active_setpoint)
            return
        sp = self.active_setpoint = self.task.update(dt, state.position_m)
        self.vehicle.set_setpoint(sp)
        if self.task.done(state.position_m):
            if isinstance(self.task, TakeoffTask):
                end = self.task.ramp.target_m
                self.task = HoldTask(end, self.task.yaw_rad)
                if self.dialect.is_px4:
                    self.mode = Mode.HOLD
                self.announce(SEV_INFO, "Takeoff complete")
            elif isinstance(self.task, GotoTask) and self.mode == Mode.RTL:
                self.task = LandTask(state.position_m, self._land_speed(), self.task.yaw_rad)

    def _detect_land(self, dt: float, state: VehicleState) -> None:
        """Landing on something that is not the floor (a table): descending but not moving for 1 s."""
        task = self.task
        stalled = (self.armed and isinstance(task, LandTask) and float(np.linalg.norm(state.velocity_m_s)) < 0.1
                   and task.ramp.position_m[2] < float(state.position_m[2]) - 0.3)
        self._land_detected_s = self._land_detected_s + dt if stalled else 0.0

    def _check_landing(self, now_s: float, state: VehicleState) -> None:
        if not self.armed:
            self._landed_since_s = None
            return
        if not self.on_ground():
            self._landed_since_s = None
            return
        if self._landed_since_s is None:
            self._landed_since_s = now_s
        landed_for = now_s - self._landed_since_s
        delays = disarm_delays(self.params, self.dialect, self.mode == Mode.LAND)
        if (self._took_off and delays.enabled and landed_for >= delays.after_land_s
                and not isinstance(self.task, TakeoffTask)):
            self.disarm("landed")
            if self.dialect.is_px4 and self.failsafe is None:
                self.mode = Mode.HOLD  # ready for the next arm + takeoff (arming in AUTO.LAND is refused)
        elif (not self._took_off and delays.preflight_s > 0 and now_s - self._armed_at_s >= delays.preflight_s
              and not isinstance(self.task, TakeoffTask)):
            self.disarm("no takeoff")

    def _check_failsafes(self, now_s: float, state: VehicleState) -> None:
        # battery
        level = battery_level(state.battery.remaining, self.params, self.dialect, state.battery.voltage_v)
        if level > self._battery_level:
            self._battery_level = level
            if level == 1:
                self.announce(SEV_WARNING, "Low battery level! Return advised")
            elif level >= 2:
                self.announce(SEV_CRITICAL, "Critical battery level! Landing")
                act = FailsafeAction.LAND
                if self.dialect.is_px4 and self._p("COM_LOW_BAT_ACT") == 0:
                    act = FailsafeAction.WARN
                if self.armed and act != FailsafeAction.WARN:
                    self._apply_failsafe(act, "battery critical", now_s)
        # offboard / guided setpoint loss
        if self.armed and self.mode == Mode.OFFBOARD and self._offboard_sp is not None:
            age = math.inf if self._sp_last_s is None else now_s - self._sp_last_s
            if self.dialect.is_px4 and age >= self._p("COM_OF_LOSS_T"):
                act = obl_action(int(self._p("COM_OBL_RC_ACT")))
                self.announce(SEV_CRITICAL, "Failsafe: no offboard")
                self._offboard_sp = None
                self._apply_failsafe(act, "offboard loss", now_s)
            elif (not self.dialect.is_px4 and self._offboard_sp.position_m is None
                  and age > self._p("GUID_TIMEOUT")):
                pos = state.position_m
                self._offboard_sp = Setpoint(position_m=np.array(pos), velocity_m_s=np.zeros(3),
                                             yaw_rad=float(state.euler_rad[2]))
                self.announce(SEV_NOTICE, "GUIDED: velocity target timed out, stopping")
        # position estimate lost (injected VIO/GPS failure): descend and land
        if (self.position_lost and self.armed and not self.on_ground() and self.mode != Mode.LAND
                and self.failsafe != "position lost"):
            self.announce(SEV_CRITICAL, "Failsafe: no local position, landing")
            self.failsafe = "position lost"
            self._pending = None
            self._execute(FailsafeAction.LAND, "position lost", now_s)
        # data link loss (GCS heartbeats on any link)
        self._check_datalink(now_s)
        # delayed failsafe actions
        if self._pending is not None and now_s >= self._pending[0]:
            _, act, reason = self._pending
            self._pending = None
            self._execute(act, reason, now_s)

    def _check_datalink(self, now_s: float) -> None:
        last = self._last_gcs_s
        if last is None or not self.armed:
            return
        act, timeout = datalink_failsafe(self.params, self.dialect)
        if act is None:
            return
        if now_s - last > timeout and not self._dll_lost:
            self._dll_lost = True
            self.announce(SEV_CRITICAL, "Failsafe: data link lost")
            self._apply_failsafe(act, "data link lost", now_s)
        elif now_s - last <= timeout:
            self._dll_lost = False

    def _apply_failsafe(self, act: FailsafeAction, reason: str, now_s: float) -> None:
        self.failsafe = reason
        delayed = act in (FailsafeAction.LAND, FailsafeAction.RTL) and self.dialect.is_px4
        delay = self._p("COM_FAIL_ACT_T") if delayed else 0.0
        if delay > 0:
            self._execute(FailsafeAction.HOLD, reason, now_s)
            self._pending = (now_s + delay, act, reason)
        else:
            self._execute(act, reason, now_s)

    def _execute(self, act: FailsafeAction, reason: str, now_s: float) -> None:
        state = self.vehicle.state
        yaw = float(state.euler_rad[2])
        if act == FailsafeAction.WARN:
            return
        if act in (FailsafeAction.DISARM, FailsafeAction.TERMINATE):
            self.disarm(f"failsafe: {reason}")
            self.failsafe = reason
            return
        mode = {FailsafeAction.HOLD: Mode.HOLD, FailsafeAction.POSITION: Mode.POSCTL,
                FailsafeAction.ALTITUDE: Mode.ALTCTL, FailsafeAction.STABILIZED: Mode.STABILIZED,
                FailsafeAction.LAND: Mode.LAND, FailsafeAction.RTL: Mode.RTL}[act]
        self.mode = mode
        self.ap_mode = None
        if mode == Mode.LAND:
            self.task = LandTask(state.position_m, self._land_speed(), yaw)
        elif mode == Mode.RTL:
            self._start_rtl()
        else:
            self.task = HoldTask(state.position_m, yaw)
        self.announce(SEV_WARNING, f"Failsafe action: {mode.value} ({reason})")

    # ------------------------------------------------------------------------------------------------
    # incoming messages

    def note_gcs_heartbeat(self, now_s: float, link: LinkSession) -> None:
        link.last_gcs_heartbeat_s = now_s
        self._last_gcs_s = now_s

    def position_target(self, target: LocalNedTarget, now_s: float) -> TargetRejected | None:
        """Accept a SET_POSITION_TARGET_LOCAL_NED (already addressed to us)."""
        state = self.vehicle.state
        pos_ned = _IDENTITY.room_to_local_ned(state.position_m)
        yaw_ned = _IDENTITY.room_yaw_to_ned(float(state.euler_rad[2]))
        sp = decode_target(target, self.dialect.accepted_frames, pos_ned, yaw_ned)
        if isinstance(sp, TargetRejected):
            self.counters.bad_setpoints += 1
            self.counters.by_reason[sp.name] = self.counters.by_reason.get(sp.name, 0) + 1
            return sp
        self._sp_last_s = now_s
        if not self.dialect.is_px4:
            if self.mode != Mode.OFFBOARD or not self.armed or self.on_ground() and not self._took_off:
                return None  # GUIDED targets only act when flying in GUIDED
            if isinstance(self.task, TakeoffTask) and not self.task.done(state.position_m):
                return None
        self._offboard_sp = sp
        return None
