"""PX4-like cascaded multicopter controller (pure: state and setpoint in, motor voltages out).

Cascade (room frame ENU, body FLU)::

    position P  -> velocity setpoint (+ velocity feed-forward, limited)
    velocity PID -> acceleration setpoint (+ acceleration feed-forward, + drag feed-forward; the D term
                    acts on feed-forward minus measured acceleration)
    -> thrust vector m (a + g e3), vertical first, tilt limit, thrust limits  -> attitude setpoint (yaw)
    attitude P on the quaternion error, roll/pitch before yaw as PX4's reduced-attitude mix
                    (+ yaw-rate feed-forward) -> body-rate setpoint (limited)
    body-rate PID -> torques (x inertia) -> mixer (torques + collective -> rotor speed^2, airmode-like
    desaturation, yaw last) -> motor voltage = inverse steady-state rotor model + rotor-speed feedback

The outer loops (position, velocity, attitude) run every ``outer_decimation`` physics steps (250 Hz at
1 kHz, like PX4's attitude/position modules), the rate loop, mixer and motor loop every step. Integrators
stop while their output saturates and while the velocity error is large (conditional integration, so
that a step does not wind them up), and are clamped. Everything is plain floats.

Setpoint axes are independent as in PX4's trajectory setpoint: a NaN (or ``None``) position component
leaves that axis to the velocity component; NaN position and velocity leave it to the acceleration
feed-forward (velocity loop open on that axis).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from math import sqrt

from .controller_params import ControllerParams, quat_from_rotation, yaw_of
from .params import QuadrotorParams

NAN = math.nan
__all__ = ["CascadedController", "ControllerParams", "quat_from_rotation", "yaw_of"]


def _finite(v: float) -> bool:
    return v == v and v not in (math.inf, -math.inf)


class CascadedController:
    """Stateful (integrators, last outputs) but pure: no clocks, no I/O."""

    def __init__(self, params: QuadrotorParams, gains: ControllerParams | None = None):
        self.params = params
        self.gains = gains or ControllerParams()
        p = params
        self._m = p.mass_kg
        self._g = p.gravity_m_s2
        self._b = p.lift_coefficient_n_s2
        self._ix, self._iy, self._iz = p.inertia_kg_m2
        self._inv_2lb = 1.0 / (2.0 * p.arm_length_m * p.lift_coefficient_n_s2)
        self._inv_4d = 1.0 / (4.0 * p.drag_coefficient_n_m_s2)
        self._inv_4b = 1.0 / (4.0 * p.lift_coefficient_n_s2)
        self._drag = tuple(k / p.mass_kg for k in p.translational_drag_n_s_m)
        self._bv_inv = 1.0 / p.b_v
        self._b0, self._b1, self._b2 = p.beta0, p.beta1, p.beta2
        self._kw = p.motor.speed_feedback_v_s_rad
        self._hover_thrust_n = p.mass_kg * p.gravity_m_s2
        w_idle = p.steady_speed_rad_s(p.motor.idle_voltage_v)
        self._w2_min = w_idle * w_idle
        self._vbatt_cached = -1.0
        self._w2_max = 0.0
        self._tan_tilt = math.tan(self.gains.tilt_max_rad)
        gn = self.gains
        self._rate_p_rp, self._rate_p_yaw = gn.rate_p_rp, gn.rate_p_yaw
        self._rate_i_rp, self._rate_i_yaw = gn.rate_i_rp, gn.rate_i_yaw
        self._rate_d_rp = gn.rate_d_rp
        self._rate_int_max = gn.rate_int_max_rad_s2
        # yaw weight of the reduced-attitude mix; the yaw gain is divided by it (as PX4 does) so that the
        # effective yaw gain near the setpoint is att_p_yaw
        self._yaw_w = min(max(gn.att_p_yaw / gn.att_p_rp, 0.0), 1.0)
        self._att_p_yaw_eff = gn.att_p_yaw / self._yaw_w if self._yaw_w > 1e-4 else gn.att_p_yaw
        self.reset()
        # setpoint (NaN = not controlled)
        self.pos_sp = [NAN, NAN, NAN]
        self.vel_sp = [NAN, NAN, NAN]
        self.acc_sp = [NAN, NAN, NAN]
        self.yaw_sp = 0.0
        self.yaw_rate_ff = 0.0
        self.yaw_integrate = False

    def reset(self) -> None:
        """Clear integrators and derivative memories (on arming, on the ground)."""
        self.vel_int = [0.0, 0.0, 0.0]
        self.rate_int = [0.0, 0.0, 0.0]
        self.last_rates: tuple[float, float] | None = None
        self.last_vel: tuple[float, float, float] | None = None
        self.rate_sp = (0.0, 0.0, 0.0)
        self.thrust_sp_n = 0.0
        self.thrust_vector_n = (0.0, 0.0, 0.0)
        self.saturated_xy = False
        self.saturated_z = False
        self.mixer_saturated = False
        self.q_sp = (1.0, 0.0, 0.0, 0.0)

    # -- setpoint -----------------------------------------------------------------------------------
    def set_targets(self, position: Iterable[float] | None, velocity: Iterable[float] | None,
                    acceleration: Iterable[float] | None, yaw_rad: float | None, yaw_rate_rad_s: float | None,
                    current_yaw_rad: float) -> None:
        """Install a setpoint; ``None`` or NaN components are not controlled (see module docstring)."""

        def vec(v: Iterable[float] | None) -> list[float]:
            if v is None:
                return [NAN, NAN, NAN]
            out = [float(c) if _finite(float(c)) else NAN for c in v]
            if len(out) != 3:
                raise ValueError(f"setpoint vectors have 3 components, got {len(out)}")
            return out

        self.pos_sp = vec(position)
        self.vel_sp = vec(velocity)
        self.acc_sp = vec(acceleration)
        rate = float(yaw_rate_rad_s) if yaw_rate_rad_s is not None and _finite(yaw_rate_rad_s) else NAN
        if yaw_rad is not None and _finite(yaw_rad):
            self.yaw_sp = float(yaw_rad)
            self.yaw_rate_ff = rate if rate == rate else 0.0
            self.yaw_integrate = False
        elif rate == rate:
            if not self.yaw_integrate:  # entering yaw-rate mode: start from the present heading
                self.yaw_sp = current_yaw_rad
            self.yaw_rate_ff = rate
            self.yaw_integrate = True
        else:
            if self.yaw_integrate or self.yaw_rate_ff != 0.0:
                self.yaw_sp = current_yaw_rad
            self.yaw_rate_ff = 0.0
            self.yaw_integrate = False

    def hold(self, position: Sequence[float], current_yaw_rad: float) -> None:
        """Hold ``position`` and the current heading."""
        self.set_targets(position, None, None, current_yaw_rad, None, current_yaw_rad)

    # -- outer loops --------------------------------------------------------------------------------
    def update_outer(self, s: Sequence[float], dt: float) -> None:
        """Position, velocity and attitude loops on state ``s`` (see dynamics); ``dt`` = outer period."""
        gn = self.gains
        x, y, z, vx, vy, vz, qw, qx, qy, qz = s[0:10]
        pos = (x, y, z)
        vel = (vx, vy, vz)
        psp, vsp_in, asp = self.pos_sp, self.vel_sp, self.acc_sp
        kp = (gn.pos_p_xy, gn.pos_p_xy, gn.pos_p_z)
        vsp = [0.0, 0.0, 0.0]
        vel_loop = [True, True, True]
        for i in range(3):
            if psp[i] == psp[i]:
                vsp[i] = kp[i] * (psp[i] - pos[i]) + (vsp_in[i] if vsp_in[i] == vsp_in[i] else 0.0)
            elif vsp_in[i] == vsp_in[i]:
                vsp[i] = vsp_in[i]
            elif asp[i] == asp[i]:
                vel_loop[i] = False
        # velocity limits (horizontal norm, vertical up/down)
        hn = math.hypot(vsp[0], vsp[1])
        if hn > gn.vel_max_xy_m_s:
            k = gn.vel_max_xy_m_s / hn
            vsp[0] *= k
            vsp[1] *= k
        vsp[2] = min(max(vsp[2], -gn.vel_max_down_m_s), gn.vel_max_up_m_s)

        # velocity PID -> acceleration
        lv = self.last_vel
        if lv is None:
            acc_meas = (0.0, 0.0, 0.0)
        else:
            acc_meas = ((vx - lv[0]) / dt, (vy - lv[1]) / dt, (vz - lv[2]) / dt)
        self.last_vel = vel
        kvp = (gn.vel_p_xy, gn.vel_p_xy, gn.vel_p_z)
        kvd = (gn.vel_d_xy, gn.vel_d_xy, gn.vel_d_z)
        a = [0.0, 0.0, 0.0]
        err = [0.0, 0.0, 0.0]
        for i in range(3):
            ff = asp[i] if asp[i] == asp[i] else 0.0
            if vel_loop[i]:
                e = vsp[i] - vel[i]
                err[i] = e
                # D acts on the acceleration error (feed-forward minus measured), so it damps without
                # fighting the acceleration feed-forward
                a[i] = kvp[i] * e + self.vel_int[i] + kvd[i] * (ff - acc_meas[i]) + ff
                if gn.drag_feedforward:
                    a[i] += self._drag[i] * vsp[i]
            else:
                a[i] = ff
        ah = math.hypot(a[0], a[1])
        if ah > gn.acc_max_xy_m_s2:
            k = gn.acc_max_xy_m_s2 / ah
            a[0] *= k
            a[1] *= k

        # thrust vector, vertical priority, tilt and thrust limits
        m = self._m
        t_max = gn.thrust_max_fraction * self._b * 4.0 * self._w2_max
        t_min = gn.thrust_min_fraction * self._hover_thrust_n
        fz = m * (a[2] + self._g)
        sat_z = fz > t_max or fz < t_min
        fz = min(max(fz, t_min), t_max)
        fx, fy = m * a[0], m * a[1]
        fh = math.hypot(fx, fy)
        fh_max = min(fz * self._tan_tilt, math.sqrt(max(t_max * t_max - fz * fz, 0.0)))
        sat_xy = fh > fh_max
        if sat_xy:
            k = fh_max / fh
            fx *= k
            fy *= k
        self.saturated_xy, self.saturated_z = sat_xy, sat_z
        # anti-windup: integrate unless the output is saturated in the direction of the error
        kvi = (gn.vel_i_xy, gn.vel_i_xy, gn.vel_i_z)
        lim = gn.vel_int_max_m_s2
        band = gn.vel_int_band_m_s
        for i in range(3):
            if not vel_loop[i]:
                continue
            if (i < 2 and sat_xy) or (i == 2 and sat_z and (fz >= t_max) == (err[2] > 0.0)):
                continue
            if abs(err[i]) > band:
                continue
            self.vel_int[i] = min(max(self.vel_int[i] + kvi[i] * err[i] * dt, -lim), lim)
        thrust = math.sqrt(fx * fx + fy * fy + fz * fz)
        self.thrust_vector_n = (fx, fy, fz)
        self.thrust_sp_n = thrust

        # attitude setpoint: body z along the thrust vector, heading from the yaw setpoint
        if self.yaw_integrate:
            self.yaw_sp = math.remainder(self.yaw_sp + self.yaw_rate_ff * dt, math.tau)
        b3x, b3y, b3z = fx / thrust, fy / thrust, fz / thrust
        cy, sy = math.cos(self.yaw_sp), math.sin(self.yaw_sp)
        # b2 = b3 x (cos, sin, 0)
        b2x, b2y, b2z = -b3z * sy, b3z * cy, b3x * sy - b3y * cy
        n = 1.0 / math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x * n, b2y * n, b2z * n
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
        dw, dx, dy, dz = quat_from_rotation(b1x, b2x, b3x, b1y, b2y, b3y, b1z, b2z, b3z)
        self.q_sp = (dw, dx, dy, dz)
        # PX4's roll/pitch priority: the reduced setpoint turns the present body z onto the desired one by
        # the shortest rotation; only a fraction yaw_w of the remaining (pure yaw) rotation is mixed back in
        ezx, ezy, ezz = 2.0 * (qx * qz + qw * qy), 2.0 * (qy * qz - qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        cw = ezx * b3x + ezy * b3y + ezz * b3z + 1.0
        if cw > 1e-6:
            cx, cy_, cz = ezy * b3z - ezz * b3y, ezz * b3x - ezx * b3z, ezx * b3y - ezy * b3x
            n = 1.0 / math.sqrt(cw * cw + cx * cx + cy_ * cy_ + cz * cz)
            cw, cx, cy_, cz = cw * n, cx * n, cy_ * n, cz * n
            # q_red = q_rot * q
            rw = cw * qw - cx * qx - cy_ * qy - cz * qz
            rx = cw * qx + cx * qw + cy_ * qz - cz * qy
            ry = cw * qy - cx * qz + cy_ * qw + cz * qx
            rz = cw * qz + cx * qy - cy_ * qx + cz * qw
            # q_mix = conj(q_red) * q_d: a rotation about body z
            mw = rw * dw + rx * dx + ry * dy + rz * dz
            mz = rw * dz - rx * dy + ry * dx - rz * dw
            if mw < 0.0:
                mw, mz = -mw, -mz
            mw = min(max(mw, -1.0), 1.0)
            mz = min(max(mz, -1.0), 1.0)
            yaw_w = self._yaw_w
            tw, tz = math.cos(yaw_w * math.acos(mw)), math.sin(yaw_w * math.asin(mz))
            # q_d = q_red * (tw, 0, 0, tz)
            dw, dx, dy, dz = rw * tw - rz * tz, rx * tw + ry * tz, ry * tw - rx * tz, rz * tw + rw * tz
        # error quaternion q_e = conj(q) * q_d (body frame)
        ew = qw * dw + qx * dx + qy * dy + qz * dz
        ex = qw * dx - qx * dw - qy * dz + qz * dy
        ey = qw * dy + qx * dz - qy * dw - qz * dx
        ez = qw * dz - qx * dy + qy * dx - qz * dw
        sgn = 2.0 if ew >= 0.0 else -2.0
        rmax, ymax = gn.rate_max_rp_rad_s, gn.rate_max_yaw_rad_s
        # yaw-rate feed-forward: world z rate expressed in the body frame (third row of R)
        yr = self.yaw_rate_ff
        r31 = 2.0 * (qx * qz - qw * qy)
        r32 = 2.0 * (qy * qz + qw * qx)
        r33 = 1.0 - 2.0 * (qx * qx + qy * qy)
        p_sp = min(max(sgn * gn.att_p_rp * ex + yr * r31, -rmax), rmax)
        q_sp = min(max(sgn * gn.att_p_rp * ey + yr * r32, -rmax), rmax)
        r_sp = min(max(sgn * self._att_p_yaw_eff * ez + yr * r33, -ymax), ymax)
        self.rate_sp = (p_sp, q_sp, r_sp)

    # -- inner loops --------------------------------------------------------------------------------
    def set_battery_voltage(self, voltage_v: float) -> None:
        """Update the rotor-speed ceiling from the battery's terminal voltage (cached on 0.01 V)."""
        if abs(voltage_v - self._vbatt_cached) > 0.01:
            self._vbatt_cached = voltage_v
            w = self.params.steady_speed_rad_s(voltage_v)
            self._w2_max = w * w

    def update_inner(self, s: Sequence[float], dt: float, volts_out: list[float]) -> None:
        """Rate PID, mixer and motor loop; writes the four motor voltages into ``volts_out``."""
        p, q, r, w1, w2, w3, w4 = s[10:17]
        psp, qsp, rsp = self.rate_sp
        ep, eq, er = psp - p, qsp - q, rsp - r
        ri = self.rate_int
        kp_rp, kp_y = self._rate_p_rp, self._rate_p_yaw
        ix, iy, iz = self._ix, self._iy, self._iz
        # torques: inertia x angular-acceleration demand + rigid-body gyroscopic compensation
        kd = self._rate_d_rp
        lr = self.last_rates
        self.last_rates = (p, q)
        if kd and lr is not None:  # derivative on measurement (no kick on setpoint changes)
            dp_meas, dq_meas = (p - lr[0]) / dt, (q - lr[1]) / dt
        else:
            dp_meas = dq_meas = 0.0
        tx = ix * (kp_rp * ep + ri[0] - kd * dp_meas) + (iz - iy) * q * r
        ty = iy * (kp_rp * eq + ri[1] - kd * dq_meas) + (ix - iz) * p * r
        tz = iz * (kp_y * er + ri[2])
        # mixer: rotor speed^2 for collective thrust + torques (numbering in params)
        w2max, w2min = self._w2_max, self._w2_min
        base = self.thrust_sp_n * self._inv_4b
        rx = tx * self._inv_2lb
        py = ty * self._inv_2lb
        yz = tz * self._inv_4d
        arx = rx if rx >= 0.0 else -rx
        apy = py if py >= 0.0 else -py
        half = arx if arx > apy else apy
        sat = False
        if 2.0 * half > w2max - w2min:  # roll/pitch alone do not fit: scale them, centre the collective
            k = (w2max - w2min) / (2.0 * half)
            rx *= k
            py *= k
            half *= k
            base = 0.5 * (w2max + w2min)
            sat = True
        if base + half > w2max:
            base = w2max - half
        elif base - half < w2min:
            base = w2min + half
        u1, u2, u3, u4 = base - py, base - rx, base + py, base + rx
        # yaw last, within the remaining headroom (u1, u3 get +yz; u2, u4 get -yz)
        if yz > 0.0:
            lim = min(w2max - u1, w2max - u3, u2 - w2min, u4 - w2min)
            if yz > lim:
                yz = lim if lim > 0.0 else 0.0
                sat = True
        elif yz < 0.0:
            lim = -min(u1 - w2min, u3 - w2min, w2max - u2, w2max - u4)
            if yz < lim:
                yz = lim if lim < 0.0 else 0.0
                sat = True
        self.mixer_saturated = sat
        if not sat:  # rate integrators only while the mixer has authority
            lim = self._rate_int_max
            a = ri[0] + self._rate_i_rp * ep * dt
            ri[0] = lim if a > lim else (-lim if a < -lim else a)
            a = ri[1] + self._rate_i_rp * eq * dt
            ri[1] = lim if a > lim else (-lim if a < -lim else a)
            a = ri[2] + self._rate_i_yaw * er * dt
            ri[2] = lim if a > lim else (-lim if a < -lim else a)
        # motor loop: inverse steady-state rotor model + rotor-speed feedback, clamped to [0, battery]
        vmax = self._vbatt_cached
        bvi, b0, b1, b2, kw = self._bv_inv, self._b0, self._b1, self._b2, self._kw
        uk = u1 + yz
        wd = sqrt(uk) if uk > 0.0 else 0.0
        v = (b0 + b1 * wd + b2 * uk) * bvi + kw * (wd - w1)
        volts_out[0] = vmax if v > vmax else (v if v > 0.0 else 0.0)
        uk = u2 - yz
        wd = sqrt(uk) if uk > 0.0 else 0.0
        v = (b0 + b1 * wd + b2 * uk) * bvi + kw * (wd - w2)
        volts_out[1] = vmax if v > vmax else (v if v > 0.0 else 0.0)
        uk = u3 + yz
        wd = sqrt(uk) if uk > 0.0 else 0.0
        v = (b0 + b1 * wd + b2 * uk) * bvi + kw * (wd - w3)
        volts_out[2] = vmax if v > vmax else (v if v > 0.0 else 0.0)
        uk = u4 - yz
        wd = sqrt(uk) if uk > 0.0 else 0.0
        v = (b0 + b1 * wd + b2 * uk) * bvi + kw * (wd - w4)
        volts_out[3] = vmax if v > vmax else (v if v > 0.0 else 0.0)

    def idle(self, volts_out: list[float], voltage_v: float) -> None:
        """Armed on the ground with nothing to do: every motor at the idle voltage."""
        v = min(self.params.motor.idle_voltage_v, voltage_v)
        for k in range(4):
            volts_out[k] = v
