"""The cascaded controller flying the pure vehicle model (simulated time only, no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl_sim.physics.controller import CascadedController, ControllerParams, quat_from_rotation
from sitl_sim.physics.params import default_params
from sitl_sim.physics.vehicle import QuadrotorVehicle
from sitl_sim.types import Setpoint

NAN = math.nan


def hovering(at=(0.0, 0.0, 1.0), **kwargs) -> QuadrotorVehicle:
    v = QuadrotorVehicle(start_position_m=at, **kwargs)
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array(at, dtype=float)))
    v.step(4.0)
    return v


def record(v: QuadrotorVehicle, seconds: float, dt: float = 0.01, setpoint=None):
    """States every ``dt``; ``setpoint(t)`` (optional) is sent before each step."""
    out = []
    for k in range(int(round(seconds / dt))):
        if setpoint is not None:
            v.set_setpoint(setpoint(k * dt))
        out.append(v.step(dt))
    return out


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_one_metre_position_step_settles_without_much_overshoot(axis):
    v = hovering()
    start = v.state.position_m.copy()
    target = start.copy()
    target[axis] += 1.0
    v.set_setpoint(Setpoint(position_m=target))
    states = record(v, 6.0)
    x = np.array([s.position_m[axis] for s in states]) - start[axis]
    t = np.array([s.time_s for s in states]) - states[0].time_s
    assert x.max() < 1.10  # < 10 % overshoot
    outside = np.nonzero(np.abs(x - 1.0) > 0.05)[0]
    assert t[outside[-1]] < 3.0  # inside the 5 % band from 3 s on
    assert abs(x[-1] - 1.0) < 0.02
    others = [i for i in range(3) if i != axis]
    cross = np.array([s.position_m[others] - start[others] for s in states])
    assert np.abs(cross).max() < 0.05


def test_position_hold_within_5_cm_for_10_s():
    v = QuadrotorVehicle(start_position_m=(2.0, 1.0, 0.0))
    v.arm()
    v.set_setpoint(Setpoint(position_m=np.array([2.0, 1.0, 1.2])))
    v.step(5.0)
    states = record(v, 10.0)
    err = np.array([np.linalg.norm(s.position_m - [2.0, 1.0, 1.2]) for s in states])
    assert err.max() < 0.05


def test_arming_in_the_air_without_a_setpoint_holds_where_it_is():
    v = QuadrotorVehicle(start_position_m=(0.0, 0.0, 1.5))
    v.arm()
    states = record(v, 6.0)
    assert min(s.position_m[2] for s in states) > 1.0  # caught after a short drop
    assert states[-1].position_m == pytest.approx([0.0, 0.0, 1.5], abs=0.05)


def test_velocity_only_setpoint_is_tracked():
    v = hovering()
    states = record(v, 4.0, setpoint=lambda t: Setpoint(velocity_m_s=np.array([1.0, -0.5, 0.0])))
    assert states[-1].velocity_m_s == pytest.approx([1.0, -0.5, 0.0], abs=0.03)
    assert abs(states[-1].position_m[2] - 1.0) < 0.1


def test_mixed_axes_velocity_xy_and_altitude_hold():
    v = hovering()
    sp = Setpoint(position_m=np.array([NAN, NAN, 1.5]), velocity_m_s=np.array([0.0, 0.8, NAN]))
    states = record(v, 5.0, setpoint=lambda t: sp)
    assert states[-1].velocity_m_s[1] == pytest.approx(0.8, abs=0.03)
    assert states[-1].position_m[2] == pytest.approx(1.5, abs=0.03)


def line(t: float):
    """Start at rest, 1 m/s^2 for 1 s, then 1 m/s along x and y/2."""
    d = np.array([1.0, 0.5, 0.0]) / math.hypot(1.0, 0.5)
    if t < 1.0:
        s, v, a = 0.5 * t * t, t, 1.0
    else:
        s, v, a = 0.5 + (t - 1.0), 1.0, 0.0
    return np.array([0.0, 0.0, 1.0]) + s * d, v * d, a * d


def test_one_metre_per_second_line_with_feed_forward_tracks_within_10_cm():
    v = hovering()
    errors = []
    for k in range(700):
        p, vel, acc = line(k * 0.01)
        v.set_setpoint(Setpoint(position_m=p, velocity_m_s=vel, acceleration_m_s2=acc))
        st = v.step(0.01)
        errors.append(np.linalg.norm(st.position_m - line((k + 1) * 0.01)[0]))
    assert max(errors) < 0.1


def test_position_and_velocity_setpoints_track_a_line_once_at_speed():
    v = hovering()
    errors = []
    for k in range(700):
        p, vel, _ = line(k * 0.01)
        v.set_setpoint(Setpoint(position_m=p, velocity_m_s=vel))  # no acceleration feed-forward
        errors.append(np.linalg.norm(v.step(0.01).position_m - line((k + 1) * 0.01)[0]))
    assert max(errors[300:]) < 0.05  # at constant speed the velocity feed-forward is enough
    assert max(errors) < 0.3  # the unannounced 1 m/s^2 start costs a transient lag


def test_position_only_setpoints_along_a_line_lag_more_than_with_feed_forward():
    v = hovering()
    errors = []
    for k in range(700):
        p, _, _ = line(k * 0.01)
        v.set_setpoint(Setpoint(position_m=p))
        errors.append(np.linalg.norm(v.step(0.01).position_m - line((k + 1) * 0.01)[0]))
    assert max(errors) > 0.3  # pure position control lags about v / Kp behind


def test_circle_at_one_metre_per_second_with_acceleration_feed_forward():
    v = hovering()
    r, w = 1.5, 1.0 / 1.5

    def ref(t):
        # speed ramps up over 2 s so the start is smooth
        th = w * (t - 1.0 + math.exp(-t) if t < 8 else t - 1.0)
        dth = w * (1.0 - math.exp(-t)) if t < 8 else w
        ddth = w * math.exp(-t) if t < 8 else 0.0
        c, s = math.cos(th), math.sin(th)
        pos = np.array([r * c - r * math.cos(-w), r * s - r * math.sin(-w), 1.0])
        vel = np.array([-r * s * dth, r * c * dth, 0.0])
        acc = np.array([-r * c * dth**2 - r * s * ddth, -r * s * dth**2 + r * c * ddth, 0.0])
        return pos, vel, acc

    v.set_setpoint(Setpoint(position_m=ref(0.0)[0]))
    v.step(3.0)
    errors = []
    for k in range(1200):
        p, vel, acc = ref(k * 0.01)
        v.set_setpoint(Setpoint(position_m=p, velocity_m_s=vel, acceleration_m_s2=acc, yaw_rad=0.0))
        st = v.step(0.01)
        errors.append(np.linalg.norm(st.position_m - ref((k + 1) * 0.01)[0]))
    assert max(errors) < 0.1
    assert np.linalg.norm(st.velocity_m_s) == pytest.approx(1.0, abs=0.05)


def test_yaw_setpoint_and_yaw_rate():
    v = hovering()
    v.set_setpoint(Setpoint(position_m=np.array([0.0, 0.0, 1.0]), yaw_rad=math.pi / 2))
    st = v.step(4.0)
    assert st.euler_rad[2] == pytest.approx(math.pi / 2, abs=math.radians(2.0))
    assert np.linalg.norm(st.position_m - [0.0, 0.0, 1.0]) < 0.05
    y0 = st.euler_rad[2]
    states = record(v, 2.0, setpoint=lambda t: Setpoint(position_m=np.array([0.0, 0.0, 1.0]),
                                                          yaw_rate_rad_s=0.5))
    assert states[-1].body_rates_rad_s[2] == pytest.approx(0.5, abs=0.05)
    turned = math.remainder(states[-1].euler_rad[2] - y0, math.tau)
    assert turned == pytest.approx(1.0, abs=0.15)
    # yaw None afterwards keeps the heading reached
    v.set_setpoint(Setpoint(position_m=np.array([0.0, 0.0, 1.0])))
    y1 = v.state.euler_rad[2]
    st = v.step(3.0)
    assert math.remainder(st.euler_rad[2] - y1, math.tau) == pytest.approx(0.0, abs=0.05)


def test_large_step_respects_tilt_and_speed_limits_without_windup_overshoot():
    v = hovering()
    v.set_setpoint(Setpoint(position_m=np.array([6.0, 0.0, 3.0])))
    states = record(v, 10.0)
    tilt = [math.acos(max(-1.0, min(1.0, math.cos(s.euler_rad[0]) * math.cos(s.euler_rad[1]))))
            for s in states]
    gains = ControllerParams()
    assert max(tilt) <= gains.tilt_max_rad + math.radians(3.0)
    speed_xy = max(math.hypot(*s.velocity_m_s[:2]) for s in states)
    assert speed_xy <= gains.vel_max_xy_m_s + 0.1
    assert max(s.velocity_m_s[2] for s in states) <= gains.vel_max_up_m_s + 0.1
    x = np.array([s.position_m[0] for s in states])
    assert x.max() < 6.0 + 0.3
    assert states[-1].position_m == pytest.approx([6.0, 0.0, 3.0], abs=0.05)


def test_configurable_tilt_limit():
    v = hovering(controller_params=ControllerParams(tilt_max_rad=math.radians(10.0)))
    v.set_setpoint(Setpoint(position_m=np.array([4.0, 0.0, 1.0])))
    states = record(v, 3.0)
    assert max(abs(s.euler_rad[1]) for s in states) < math.radians(12.0)


def test_takeoff_land_and_touchdown_detection():
    v = QuadrotorVehicle(start_position_m=(1.0, 1.0, 0.0))
    assert v.state.landed
    v.arm()
    assert v.step(1.0).landed  # armed, idle, nothing asked
    v.set_setpoint(Setpoint(position_m=np.array([1.0, 1.0, 1.0])))
    states = record(v, 4.0)
    assert not states[-1].landed and abs(states[-1].position_m[2] - 1.0) < 0.05
    first_airborne = next(i for i, s in enumerate(states) if not s.landed)
    assert first_airborne < 50
    # land: descend at 0.5 m/s holding the horizontal position until touchdown
    land = Setpoint(position_m=np.array([1.0, 1.0, NAN]), velocity_m_s=np.array([NAN, NAN, -0.5]))
    states = record(v, 4.0, setpoint=lambda t: land)
    touchdown = next(i for i, s in enumerate(states) if s.landed)
    assert 1.7 < states[touchdown].time_s - states[0].time_s < 3.0
    assert all(s.landed for s in states[touchdown:])  # stays landed: no bouncing
    assert states[-1].position_m == pytest.approx([1.0, 1.0, 0.0], abs=0.05)
    assert v.collision_events == []  # a gentle touchdown is not a crash
    v.disarm()
    st = v.step(3.0)
    assert st.landed and not st.armed and np.all(st.rotor_speeds_rad_s < 5.0)
    # disarmed the motors draw nothing; the pack still feeds the avionics (flight controller, companion)
    assert st.electrical_power_w == default_params().avionics_power_w


def test_hold_setpoint_does_not_drift_when_repeated():
    v = hovering()
    v.disturbances.wind_m_s = np.array([2.0, 0.0, 0.0])
    record(v, 8.0, setpoint=lambda t: Setpoint())  # "hold" streamed at 100 Hz
    assert np.linalg.norm(v.state.position_m - [0.0, 0.0, 1.0]) < 0.1


def test_nan_and_inf_components_are_not_controlled():
    v = hovering()
    v.set_setpoint(Setpoint(position_m=np.array([math.inf, NAN, 1.0]), velocity_m_s=np.array([0.5, 0.0, NAN])))
    st = v.step(3.0)
    assert st.velocity_m_s[0] == pytest.approx(0.5, abs=0.03)
    assert np.all(np.isfinite(st.position_m))


def test_mixer_and_motor_loop_at_hover_give_the_steady_state_voltage():
    params = default_params()
    c = CascadedController(params)
    c.set_battery_voltage(12.0)
    w = params.hover_rotor_speed_rad_s
    c.thrust_sp_n = params.mass_kg * params.gravity_m_s2
    c.rate_sp = (0.0, 0.0, 0.0)
    volts = [0.0] * 4
    c.update_inner([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, w, w, w, w], 0.001, volts)
    assert volts == pytest.approx([params.steady_voltage_v(w)] * 4, rel=1e-9)
    assert not c.mixer_saturated
    # a roll-rate demand speeds up the left rotor (4) and slows the right one (2)
    c.rate_sp = (1.0, 0.0, 0.0)
    c.update_inner([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, w, w, w, w], 0.001, volts)
    assert volts[3] > volts[0] > volts[1] and volts[0] == pytest.approx(volts[2])


def test_quaternion_from_rotation_round_trips():
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        w, x, y, z = q
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        out = np.array(quat_from_rotation(*r.ravel()))
        assert abs(abs(float(np.dot(out, q))) - 1.0) < 1e-9


def test_setpoint_streamed_before_arming_is_kept_and_disarm_forgets_it():
    v = QuadrotorVehicle(start_position_m=(0.0, 0.0, 0.0))
    v.set_setpoint(Setpoint(position_m=np.array([0.0, 0.0, 1.0])))  # offboard proof of life
    v.step(0.5)
    assert v.state.landed and not v.state.armed and np.all(v.state.rotor_speeds_rad_s == 0.0)
    v.arm()
    assert v.step(4.0).position_m[2] == pytest.approx(1.0, abs=0.05)
    v.set_setpoint(Setpoint(velocity_m_s=np.array([0.0, 0.0, -0.5])))
    v.step(3.0)
    assert v.state.landed
    v.disarm()
    v.step(1.0)
    v.arm()  # nothing asked since the disarm: idles on the ground
    st = v.step(2.0)
    assert st.landed and st.armed and st.position_m[2] == 0.0


def test_large_yaw_change_during_a_move_keeps_roll_pitch_priority():
    v = hovering()
    v.set_setpoint(Setpoint(position_m=np.array([2.0, 1.0, 1.5]), yaw_rad=math.radians(179.0)))
    states = record(v, 6.0)
    tilt = max(max(abs(s.euler_rad[0]), abs(s.euler_rad[1])) for s in states)
    assert tilt < ControllerParams().tilt_max_rad + math.radians(3.0)
    # the path heads for the target instead of being dragged around by the yaw manoeuvre
    assert min(s.position_m[1] for s in states) > -0.05
    assert states[-1].position_m == pytest.approx([2.0, 1.0, 1.5], abs=0.03)
    assert math.remainder(states[-1].euler_rad[2] - math.radians(179.0), math.tau) == pytest.approx(
        0.0, abs=math.radians(2.0))


def test_landing_on_a_table_top_is_detected_as_landed():
    from mission.roommap import parse_map

    m = parse_map({"name": "t", "room": {"size": [5.0, 5.0, 2.6]},
                   "obstacles": [{"shape": "box", "center": [2.5, 2.5], "size": [1.2, 1.2], "height": 0.75}]})
    v = QuadrotorVehicle(room_map=m, start_position_m=(2.5, 2.5, 1.5))
    v.arm()
    v.step(3.0)
    land = Setpoint(position_m=np.array([2.5, 2.5, NAN]), velocity_m_s=np.array([NAN, NAN, -0.4]))
    states = record(v, 4.0, setpoint=lambda t: land)
    assert states[-1].landed
    assert states[-1].position_m == pytest.approx([2.5, 2.5, 0.75 + 0.25], abs=0.01)
    assert [e.what for e in v.collision_events] == ["obstacles[0] (box)"]
    v.disarm()
    st = v.step(1.0)
    assert st.landed and st.position_m[2] == pytest.approx(1.0, abs=0.01)
