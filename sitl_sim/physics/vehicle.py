"""The pure simulated vehicle: dynamics + controller + battery + ground contact + collisions.

:class:`QuadrotorVehicle` implements :class:`sitl_sim.types.VehicleModel`. Simulated time only; no
sockets, no clocks, no printing. Room frame ENU, body FLU (see :mod:`.params` for the rotor layout).

Behaviour the MAVLink endpoint relies on:

- Disarmed: the ESCs apply 0 V (active braking), rotors stop within ~0.1 s, the vehicle falls and rests
  on the floor. A failed motor (efficiency 0) is open: its rotor coasts down against drag and friction.
- Armed: the controller tracks the last :class:`~sitl_sim.types.Setpoint`. With no setpoint (or one with
  no position, velocity or acceleration) it holds the position where that started. On the ground and not
  asked to climb (position z setpoint not above the vehicle, no upward velocity/acceleration) the motors
  idle and the vehicle stays landed; the controller's integrators are reset there.
- ``landed``: resting on the floor (z = 0) or on top of an obstacle (the collision sphere sitting on it):
  no speed, vertical thrust not above the weight.
  Landing: stream a downward velocity (e.g. ``velocity_m_s=(nan, nan, -0.5)`` with the horizontal position)
  or a position setpoint that descends below the surface, until ``landed``, then disarm.
- The ESC limits each motor's current to ``max_current_a`` (the voltage across the winding to
  ``R i_max``): a full-throttle step does not draw hundreds of amps from the pack.
- ``electrical_power_w`` is the pack's load: the motors' ``V i`` through the ESCs (``esc_efficiency``)
  while armed, plus the avionics always (the pack is connected).
- ``motor_efficiency`` scales the voltage reaching each motor (a weak motor/ESC; the loops compensate
  while they have headroom); 0 is a failed motor whose ESC is open.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from mission.roommap import RoomMap
from sitl_sim.types import CollisionEvent, Disturbances, Setpoint, VehicleState

from .battery import Battery
from .collision import CollisionWorld
from .controller import CascadedController, ControllerParams, yaw_of
from .dynamics import make_step
from .params import QuadrotorParams, default_params


def _euler(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx))))
    return roll, pitch, yaw_of(qw, qx, qy, qz)


class QuadrotorVehicle:
    """Simulated quadrotor; advance with :meth:`step`.

    ``start_position_m`` defaults to the floor under the map's dock (or the origin without a map).
    ``physics_hz`` is the fixed RK4 integration rate (>= 500). ``rng`` is accepted for the interface; the
    model itself is deterministic (noise faults belong to the endpoint). ``controller_params`` is an
    optional extra (gains and limits, e.g. the tilt limit).
    """

    def __init__(self, params: QuadrotorParams | None = None, room_map: RoomMap | None = None,
                 start_position_m: Sequence[float] | None = None, start_yaw_rad: float = 0.0,
                 rng: np.random.Generator | None = None, physics_hz: float = 1000.0,
                 controller_params: ControllerParams | None = None):
        if not physics_hz >= 500.0:
            raise ValueError(f"physics_hz must be >= 500, got {physics_hz}")
        self.params = params or default_params()
        self.room_map = room_map
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.physics_hz = float(physics_hz)
        self._h = 1.0 / self.physics_hz
        self.disturbances = Disturbances()
        if start_position_m is None:
            start_position_m = (room_map.dock[0], room_map.dock[1], 0.0) if room_map else (0.0, 0.0, 0.0)
        x, y, z = (float(c) for c in start_position_m)
        z = max(z, 0.0)
        cy, sy = math.cos(0.5 * start_yaw_rad), math.sin(0.5 * start_yaw_rad)
        self._s: list[float] = [x, y, z, 0.0, 0.0, 0.0, cy, 0.0, 0.0, sy, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        self._integrate = make_step(self.params)
        self.controller = CascadedController(self.params, controller_params)
        self.battery = Battery(self.params.battery)
        self.controller.set_battery_voltage(self.battery.voltage_v)
        self.world = CollisionWorld(room_map, self.params.radius_m)
        self._events: list[CollisionEvent] = []
        self._n_collisions = 0
        self._time_s = 0.0
        self._step_count = 0
        self._debt_s = 0.0
        self._armed = False
        self._volts = [0.0, 0.0, 0.0, 0.0]
        self._applied = (0.0, 0.0, 0.0, 0.0)
        self._power_w = 0.0
        self._acc = (0.0, 0.0, 0.0)
        self._resting = z <= 0.0
        self._holding = True
        self._idle = False
        self._state: VehicleState | None = None
        self.controller.hold((x, y, z), start_yaw_rad)
        p = self.params
        self._weight_n = p.mass_kg * p.gravity_m_s2
        self._b = p.lift_coefficient_n_s2
        self._ke = p.motor.ke_v_s_rad
        self._inv_r = 1.0 / p.motor.resistance_ohm
        self._inv_esc = 1.0 / p.motor.esc_efficiency
        self._avionics_w = p.avionics_power_w
        self._ir_max = p.motor.resistance_ohm * p.motor.max_current_a
        self.rest_fast_path = True  # skip integrating a vehicle at rest (see _at_rest); tests compare both
        self._rest_verified = False  # the last full step ended disarmed, resting, touching nothing

    # -- VehicleModel ---------------------------------------------------------------------------------
    @property
    def physics_dt_s(self) -> float:
        return self._h

    @property
    def collision_events(self) -> list[CollisionEvent]:
        return self._events

    @property
    def state(self) -> VehicleState:
        if self._state is None:
            self._state = self._snapshot()
        return self._state

    @property
    def commanded_motor_voltages_v(self) -> tuple[float, ...]:
        """The controller's last motor voltages before the motor-efficiency fault (extra, for tests)."""
        return tuple(self._volts)

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def landed(self) -> bool:
        return self._resting

    def set_setpoint(self, setpoint: Setpoint) -> None:
        """Track ``setpoint`` from now on (see the module docstring for empty setpoints)."""
        s = self._s
        yaw_now = yaw_of(s[6], s[7], s[8], s[9])
        sp = setpoint
        if sp.position_m is None and sp.velocity_m_s is None and sp.acceleration_m_s2 is None:
            if not self._holding:
                self.controller.hold((s[0], s[1], s[2]), yaw_now)
                self._holding = True
            if setpoint.yaw_rad is not None or setpoint.yaw_rate_rad_s is not None:
                self.controller.set_targets(self.controller.pos_sp, None, None, setpoint.yaw_rad,
                                            setpoint.yaw_rate_rad_s, yaw_now)
            return
        self._holding = False
        self.controller.set_targets(setpoint.position_m, setpoint.velocity_m_s, setpoint.acceleration_m_s2,
                                    setpoint.yaw_rad, setpoint.yaw_rate_rad_s, yaw_now)

    def arm(self) -> None:
        """Start the motors. A setpoint given since the last disarm is kept (offboard setpoints may
        stream before arming); otherwise the vehicle holds where it is."""
        if self._armed:
            return
        self._armed = True
        self.controller.reset()
        if self._holding:
            s = self._s
            self.controller.hold((s[0], s[1], s[2]), yaw_of(s[6], s[7], s[8], s[9]))
        self._state = None

    def disarm(self) -> None:
        """Stop the motors (0 V) and forget the setpoint."""
        self._armed = False
        self._holding = True
        self._state = None

    def step(self, dt_s: float) -> VehicleState:
        """Advance by ``dt_s`` seconds of simulated time (whole physics steps; a remainder carries over)."""
        if not dt_s >= 0.0 or math.isinf(dt_s):
            raise ValueError(f"dt_s must be finite and >= 0, got {dt_s}")
        self._debt_s += dt_s
        n = int(self._debt_s * self.physics_hz + 1e-6)
        self._debt_s = max(self._debt_s - n * self._h, 0.0)
        if n:
            self._run(n)
            self._state = None
        return self.state

    # -- internals ------------------------------------------------------------------------------------
    def _takeoff_intent(self) -> bool:
        c = self.controller
        z = self._s[2]
        pz, vz, az = c.pos_sp[2], c.vel_sp[2], c.acc_sp[2]
        if pz == pz:
            return pz > z + 0.05 or (vz == vz and vz > 0.05)
        if vz == vz:
            return vz > 0.05
        return az == az and az > 0.1

    def _run(self, n: int) -> None:
        # disturbances, sanitised: non-finite values mean "no disturbance"
        dist = self.disturbances
        wind = tuple(float(w) if math.isfinite(w) else 0.0
                     for w in np.asarray(dist.wind_m_s, dtype=float).reshape(3))
        eff_raw = np.asarray(dist.motor_efficiency, dtype=float).reshape(4)
        e1, e2, e3, e4 = (min(max(float(e), 0.0), 1.0) if math.isfinite(e) else 1.0 for e in eff_raw)
        sag = float(dist.battery_sag_v)
        self.battery.sag_v = sag if math.isfinite(sag) and sag > 0.0 else 0.0
        h = self._h
        ctrl = self.controller
        dec = max(int(ctrl.gains.outer_decimation), 1)
        h_outer = dec * h
        if self._at_rest(wind):
            self._run_at_rest(n, dec, h)
            return
        volts = self._volts
        integrate = self._integrate
        battery_step = self.battery.step
        set_vbatt = ctrl.set_battery_voltage
        update_outer, update_inner = ctrl.update_outer, ctrl.update_inner
        ke_r, inv_r, inv_esc = self._ke, self._inv_r, self._inv_esc
        avionics_w = self._avionics_w
        ir = self._ir_max
        armed = self._armed
        zero4 = (0.0, 0.0, 0.0, 0.0)
        # the ESCs drive (and brake: disarmed means 0 V, i.e. active braking) every motor but a failed one
        drive = (1.0 if e1 > 0.0 else 0.0, 1.0 if e2 > 0.0 else 0.0,
                 1.0 if e3 > 0.0 else 0.0, 1.0 if e4 > 0.0 else 0.0)
        world = self.world
        walls = world.size_m is not None
        if walls:
            assert world.size_m is not None
            margin = self.params.radius_m + world.release_m
            lo_x = lo_y = margin
            hi_x, hi_y, hi_z = (c - margin for c in world.size_m)
        s = self._s
        count = self._step_count
        applied = zero4
        power = self._power_w
        energy_j = 0.0  # electrical energy drawn since the last battery update, over nb steps
        nb = 0
        for _ in range(n):
            if armed:
                if self._resting and not self._takeoff_intent():
                    if not self._idle:
                        ctrl.reset()
                        self._idle = True
                    ctrl.idle(volts, self.battery.voltage_v)
                else:
                    if self._idle or count % dec == 0:
                        update_outer(s, h_outer)
                    self._idle = False
                    update_inner(s, h, volts)
                # the ESC limits the motor current: |V - Ke w| <= R i_max
                a1, a2, a3, a4 = volts[0] * e1, volts[1] * e2, volts[2] * e3, volts[3] * e4
                bemf = ke_r * s[13]
                a1 = bemf + ir if a1 > bemf + ir else (bemf - ir if a1 < bemf - ir else a1)
                bemf = ke_r * s[14]
                a2 = bemf + ir if a2 > bemf + ir else (bemf - ir if a2 < bemf - ir else a2)
                bemf = ke_r * s[15]
                a3 = bemf + ir if a3 > bemf + ir else (bemf - ir if a3 < bemf - ir else a3)
                bemf = ke_r * s[16]
                a4 = bemf + ir if a4 > bemf + ir else (bemf - ir if a4 < bemf - ir else a4)
                applied = (a1, a2, a3, a4)
            x0, y0 = s[0], s[1]
            vx0, vy0, vz0 = s[3], s[4], s[5]
            s = integrate(s, applied, drive, wind, h)
            if s[2] <= 0.0 or self._resting:
                self._time_s = count * h
                self._contacts(s, h, x0, y0)
            elif walls:
                # fast path: well inside the walls and inside the cached obstacle-free ball
                x, y, z = s[0], s[1], s[2]
                c = world.free_center
                if (lo_x < x < hi_x and lo_y < y < hi_y and z < hi_z
                        and (x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2 < world.free_radius_sq):
                    if world.in_contact:
                        world.in_contact.clear()
                else:
                    self._time_s = count * h
                    self._contacts(s, h, x0, y0)
            # pack power: motor V i (i = (V - Ke w) / R, no regeneration) through the ESCs, plus avionics
            if armed:
                v1, v2, v3, v4 = applied
                i1 = (v1 - ke_r * s[13]) * inv_r
                i2 = (v2 - ke_r * s[14]) * inv_r
                i3 = (v3 - ke_r * s[15]) * inv_r
                i4 = (v4 - ke_r * s[16]) * inv_r
                power = ((v1 * i1 if i1 > 0.0 else 0.0) + (v2 * i2 if i2 > 0.0 else 0.0)
                         + (v3 * i3 if i3 > 0.0 else 0.0) + (v4 * i4 if i4 > 0.0 else 0.0)) * inv_esc + avionics_w
            else:
                power = avionics_w
            energy_j += power * h
            count += 1
            nb += 1
            if nb == dec:  # the pack is slow: update it at the outer-loop rate with the mean power
                set_vbatt(battery_step(energy_j / h_outer, h_outer))
                energy_j = 0.0
                nb = 0
        if nb:  # settle a partial battery period now
            set_vbatt(battery_step(energy_j / (nb * h), nb * h))
        self._acc = ((s[3] - vx0) / h, (s[4] - vy0) / h, (s[5] - vz0) / h)
        self._rest_verified = not armed and self._resting and not world.in_contact
        self._power_w = power
        self._applied = applied
        self._step_count = count
        self._time_s = count * h
        self._s = s

    def _at_rest(self, wind: tuple[float, ...]) -> bool:
        """Disarmed, resting, rotors stopped, no motion, no wind, and the last full step found it touching
        nothing (so a contact present from the start is still reported once): a fixed point of the
        integration (the floor contact returns every step to where it began), so nothing but the battery's
        avionics draw and the clock changes. Saves the 1 kHz integration while the vehicle waits on the
        ground (most of a test's life before arming and after landing)."""
        s = self._s
        return (self.rest_fast_path and self._rest_verified and not self._armed and self._resting
                and not self.world.in_contact
                and wind[0] == 0.0 and wind[1] == 0.0 and wind[2] == 0.0
                and s[3] == 0.0 and s[4] == 0.0 and s[5] == 0.0 and s[10] == 0.0 and s[11] == 0.0
                and s[12] == 0.0 and s[13] == 0.0 and s[14] == 0.0 and s[15] == 0.0 and s[16] == 0.0)

    def _run_at_rest(self, n: int, dec: int, h: float) -> None:
        """``n`` steps at rest: what :meth:`_run`'s loop does there, without integrating (same battery
        updates: one per outer period, a partial period settled at the end)."""
        set_vbatt, battery_step = self.controller.set_battery_voltage, self.battery.step
        avionics_w = self._avionics_w
        for _ in range(n // dec):
            set_vbatt(battery_step(avionics_w, dec * h))
        if n % dec:
            set_vbatt(battery_step(avionics_w, (n % dec) * h))
        self._acc = (0.0, 0.0, 0.0)
        self._power_w = avionics_w
        self._applied = (0.0, 0.0, 0.0, 0.0)
        self._step_count += n
        self._time_s = self._step_count * h

    def _contacts(self, s: list[float], h: float, x0: float, y0: float) -> None:
        """Floor contact (no sinking), walls/obstacles, and resting (static friction, level on the legs)
        on the floor or on top of an obstacle, all in place. ``self._time_s`` is the step's start time."""
        supported = False
        if s[2] <= 0.0:
            vz = s[5]
            if -vz > self.params.hard_landing_speed_m_s and not self._resting:
                self._record("floor", math.sqrt(s[3] ** 2 + s[4] ** 2 + vz * vz), s)
            s[2] = 0.0
            if vz < 0.0:
                s[5] = 0.0
            supported = True
        if self.world.size_m is not None:
            pos = [s[0], s[1], s[2]]
            vel = [s[3], s[4], s[5]]
            hits = self.world.resolve(pos, vel, h)
            s[0], s[1], s[2] = pos
            s[3], s[4], s[5] = vel
            for name, speed in hits:
                self._record(name, speed, s)
            supported = supported or self.world.support
        resting = False
        if supported:
            w1, w2, w3, w4 = s[13:17]
            qx, qy = s[7], s[8]
            thrust_z = self._b * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4) * (1.0 - 2.0 * (qx * qx + qy * qy))
            if thrust_z <= self._weight_n:
                resting = True
                if self._resting:  # static friction: a resting vehicle does not slide
                    s[0], s[1] = x0, y0
                s[3] = s[4] = s[5] = 0.0
                s[10] = s[11] = s[12] = 0.0
                if qx != 0.0 or qy != 0.0:  # settle level on the legs, keeping the heading
                    yaw = yaw_of(s[6], s[7], s[8], s[9])
                    s[6], s[7], s[8], s[9] = math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
        self._resting = resting

    def record_collision(self, what: str, speed_m_s: float) -> None:
        """Record a contact found outside the physics (a moving actor of the SITL's world) now."""
        self._record(what, speed_m_s, self._s)
        self._state = None

    def _record(self, what: str, speed: float, s: Sequence[float]) -> None:
        self._events.append(CollisionEvent(time_s=self._time_s + self._h,
                                           position_m=np.array(s[0:3], dtype=float), what=what,
                                           speed_m_s=float(speed)))
        self._n_collisions += 1

    def _snapshot(self) -> VehicleState:
        s = self._s
        qw, qx, qy, qz = s[6:10]
        # one array per snapshot, the vectors are views into it (cheaper than nine small arrays)
        a = np.array([*s, *self._acc, *_euler(qw, qx, qy, qz), *self._applied], dtype=float)
        return VehicleState(
            time_s=self._time_s,
            position_m=a[0:3],
            velocity_m_s=a[3:6],
            acceleration_m_s2=a[17:20],
            quaternion_wxyz=a[6:10],
            euler_rad=a[20:23],
            body_rates_rad_s=a[10:13],
            rotor_speeds_rad_s=a[13:17],
            motor_voltages_v=a[23:27],
            electrical_power_w=self._power_w,
            armed=self._armed,
            landed=self._resting,
            battery=self.battery.snapshot(),
            collisions=self._n_collisions,
        )
