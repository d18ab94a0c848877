"""The PID baselines (section 2.1, Figures 2-3, Tables 8-9): element, signs, limits, closed loop."""

import dataclasses
import math

import numpy as np
import pytest

from px4_smc.control.base import AttitudeTarget, Setpoint, attitude_from_u
from px4_smc.control.pid import (
    PID_POSITION_GAIN_NAMES,
    PID_RATE_GAIN_NAMES,
    Pid,
    PidAttitudeLaw,
    PidPositionGains,
    PidRateGains,
    PidState,
    lowpass_alpha,
    pid_position_controller,
    pid_rate_controller,
    pid_step,
    pid_update,
)
from px4_smc.estimate import estimate_from_state
from px4_smc.gains import gain_path, load_gains
from px4_smc.metrics import axis_metrics
from px4_smc.model.dynamics import initial_state, state_derivative
from px4_smc.model.mixer import hover_tau_thrust, motors_from_virtual
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate

DT = 0.004


@pytest.fixture(scope="module")
def t8():
    return load_gains(gain_path("pid-position", "paper"), "pid-position").gains


@pytest.fixture(scope="module")
def t9():
    return load_gains(gain_path("pid-rate", "paper"), "pid-rate").gains


def run(pid, errors, dt=0.1, measurements=None, **kw):
    """Step a PID through a sequence of errors -> outputs, last state."""
    s, out = PidState(), []
    for i, e in enumerate(errors):
        m = 0.0 if measurements is None else measurements[i]
        u, s = pid_step(pid, s, e, dt, measurement=m, **kw)
        out.append(u)
    return out, s


# --------------------------------------------------------------------------- the element


def test_proportional_only():
    out, _ = run(Pid(2.0, 0.0, 0.0), [0.5, -0.25, 0.0])
    assert out == pytest.approx([1.0, -0.5, 0.0], abs=1e-15)


def test_integral_accumulates_ki_e_dt():
    out, s = run(Pid(0.0, 1.5, 0.0), [1.0, 1.0, -0.5], dt=0.1)
    # 1.5*1*0.1 = 0.15; + 0.15 = 0.30; + 1.5*(-0.5)*0.1 = 0.225
    assert out == pytest.approx([0.15, 0.30, 0.225], abs=1e-15)
    assert s.integral == pytest.approx(0.225, abs=1e-15)
    out, _ = run(Pid(2.0, 1.5, 0.0), [1.0, 1.0], dt=0.1)
    assert out == pytest.approx([2.15, 2.30], abs=1e-15)


def test_derivative_on_measurement_gives_no_kick_on_a_setpoint_step():
    # setpoint steps 0 -> 1 at the second sample; the measurement does not move
    out, _ = run(Pid(1.0, 0.0, 5.0), [0.0, 1.0, 1.0], measurements=[0.0, 0.0, 0.0])
    assert out == pytest.approx([0.0, 1.0, 1.0], abs=1e-15)  # kp e only, no kd de/dt spike


def test_derivative_differences_the_measurement():
    # measurement 0, 0.1, 0.3 at dt 0.1: rates 0 (first sample), 1, 2; u = -kd rate
    out, _ = run(Pid(0.0, 0.0, 0.5), [0.0, 0.0, 0.0], measurements=[0.0, 0.1, 0.3])
    assert out == pytest.approx([0.0, -0.5, -1.0], abs=1e-12)


def test_measured_rate_and_rate_feed_forward():
    u, _ = pid_step(Pid(0.0, 0.0, 2.0), PidState(), 0.0, 0.1, rate=0.3, rate_ff=1.0)
    assert u == pytest.approx(2.0 * (1.0 - 0.3), abs=1e-15)


def test_derivative_lowpass():
    assert lowpass_alpha(0.004, 0.0) == 1.0
    a = lowpass_alpha(0.004, 5.0)
    assert a == pytest.approx(0.004 / (0.004 + 1.0 / (2 * math.pi * 5.0)), rel=1e-15)
    p = Pid(0.0, 0.0, 1.0, d_cutoff_hz=5.0)
    s = PidState()
    u0, s = pid_step(p, s, 0.0, 0.004, rate=0.0)  # first sample starts the filter at 0
    u1, s = pid_step(p, s, 0.0, 0.004, rate=-1.0)  # then a unit step of -rate
    assert (u0, u1) == pytest.approx((0.0, a), abs=1e-15)


def test_anti_windup_holds_the_integral_in_saturation():
    p = Pid(10.0, 1.0, 0.0, u_min=-1.0, u_max=1.0)
    out, s = run(p, [1.0] * 100, dt=0.1)  # kp e = 10 saturates from the first step
    assert out == [1.0] * 100
    assert s.integral == 0.0  # 10 s of error at ki = 1 would otherwise have wound up to 10
    u, _ = pid_step(p, s, -0.05, 0.1)  # the error reverses: the output leaves saturation at once
    assert u == pytest.approx(10.0 * -0.05 + 1.0 * -0.05 * 0.1, abs=1e-15)


def test_anti_windup_integral_alone_is_clamped_and_unwinds():
    p = Pid(0.0, 1.0, 0.0, u_min=-1.0, u_max=1.0)
    out, s = run(p, [1.0] * 30, dt=0.1)
    assert out[9] == pytest.approx(1.0) and out[-1] == 1.0 and s.integral == 1.0
    u, s = pid_step(p, s, -1.0, 0.1)
    assert u == pytest.approx(0.9, abs=1e-15)


def test_pid_update_is_the_plain_float_core():
    u, i = pid_update(2.0, 1.0, 0.5, -5.0, 5.0, 0.25, 1.0, -0.2, 0.1)
    assert (u, i) == pytest.approx((2.0 + 0.35 - 0.1, 0.35), abs=1e-15)


# --------------------------------------------------------------------------- gains


def test_gain_files_hold_tables_8_and_9(t8, t9):
    assert isinstance(t8, PidPositionGains) and isinstance(t9, PidRateGains)
    assert (t8.kp_x, t8.ki_x, t8.kd_x) == (25.6353, 0.1436, 21.3759)
    assert (t8.kp_yaw, t8.ki_yaw, t8.kd_yaw) == (0.3017, 0.0004, 0.1879)
    assert (t8.kp_roll, t8.kd_pitch) == (0.0885, 0.0398)
    assert (t9.kp_vx, t9.kd_vx, t9.ki_vz) == (28.5256, 0.1133, 0.2710)
    assert (t9.kp_z, t9.ki_z, t9.kd_z) == (5.5146, 0.0617, 1.8326)
    assert (t8.tilt_max_deg, t9.tilt_max_deg, t9.vel_max_xy, t9.vel_max_z) == (50.0, 50.0, 20.0, 10.0)


def test_gain_vectors_round_trip(t8, t9):
    assert len(PID_POSITION_GAIN_NAMES) == 18 and len(PID_RATE_GAIN_NAMES) == 27
    for g, names in ((t8, PID_POSITION_GAIN_NAMES), (t9, PID_RATE_GAIN_NAMES)):
        vec = g.to_vector()
        assert vec == tuple(getattr(g, n) for n in names)
        assert g.from_vector(vec) == g
        g2 = g.from_vector([1.0] * len(names))
        assert all(getattr(g2, n) == 1.0 for n in names) and g2.tilt_max_deg == g.tilt_max_deg
        with pytest.raises(ValueError, match="expected"):
            g.from_vector([1.0])


# --------------------------------------------------------------------------- signs, hover, limits


def hover(position=(0.0, 0.0, -20.0), yaw=0.0):
    return initial_state(position, yaw)


def command(ctrl, state, sp):
    cmd, _ = ctrl.step(ctrl.initial_state(), estimate_from_state(0.0, state), sp, DT)
    return cmd


@pytest.fixture(scope="module", params=["pid-position", "pid-rate"])
def ctrl(request, t8, t9, vehicle, g):
    if request.param == "pid-position":
        return pid_position_controller(t8, vehicle, g)
    return pid_rate_controller(t9, vehicle, g)


def test_hover_equilibrium(ctrl, vehicle, g):
    s = hover((1.0, -2.0, -20.0))
    cmd = command(ctrl, s, Setpoint(position=(1.0, -2.0, -20.0)))
    assert cmd.tau[0] == pytest.approx(hover_tau_thrust(vehicle, g), abs=1e-12)
    assert np.all(cmd.tau[1:] == 0.0)
    d = state_derivative(s, motors_from_virtual(cmd.tau, vehicle), vehicle, g)
    assert np.max(np.abs(d)) < 1e-12


@pytest.mark.parametrize("yaw_deg", [0.0, 90.0, -135.0])
def test_horizontal_errors_tilt_the_vehicle_back_to_the_setpoint(ctrl, vehicle, g, yaw_deg):
    psi = math.radians(yaw_deg)
    for axis in (0, 1):
        s = hover(yaw=psi)
        des = [0.0, 0.0, -20.0]
        des[axis] = 1.0  # the vehicle is 1 m short of the setpoint: positive error along `axis`
        sp = Setpoint(position=tuple(des), yaw=psi)
        cmd = command(ctrl, s, sp)
        des_phi, des_theta, _ = cmd.target.euler
        # 1. the torques rotate the vehicle towards the commanded attitude (eq. 5 signs)
        d = state_derivative(s, motors_from_virtual(cmd.tau, vehicle), vehicle, g)
        p_dot, q_dot = d[9], d[10]
        assert p_dot * des_phi >= 0.0 and q_dot * des_theta >= 0.0
        assert abs(p_dot) + abs(q_dot) > 1.0
        # 2. once there, the thrust accelerates the vehicle towards the setpoint (eq. 1)
        s_att = s.copy()
        s_att[6], s_att[7] = des_phi, des_theta
        d = state_derivative(s_att, motors_from_virtual(cmd.tau, vehicle), vehicle, g)
        assert d[3 + axis] > 1.0
        assert abs(d[3 + (1 - axis)]) < 1e-9 * abs(d[3 + axis]) + 1e-9


def test_positive_x_error_pitches_nose_down(ctrl, vehicle, g):
    cmd = command(ctrl, hover(), Setpoint(position=(1.0, 0.0, -20.0)))
    assert cmd.target.euler[1] < 0.0 and cmd.target.euler[0] == pytest.approx(0.0, abs=1e-15)
    assert cmd.tau[1] > 0.0  # eq. (5): positive tau_P gives q-dot < 0, towards the negative des_theta


def test_altitude_and_yaw_errors(ctrl, vehicle, g):
    cmd = command(ctrl, hover(), Setpoint(position=(0.0, 0.0, -21.0)))  # 1 m below the setpoint
    assert cmd.tau[0] > hover_tau_thrust(vehicle, g)
    assert state_derivative(hover(), motors_from_virtual(cmd.tau, vehicle), vehicle, g)[5] < 0.0  # climbs
    cmd = command(ctrl, hover(), Setpoint(position=(0.0, 0.0, -20.0), yaw=math.radians(30.0)))
    assert cmd.tau[3] > 0.0
    assert state_derivative(hover(), motors_from_virtual(cmd.tau, vehicle), vehicle, g)[11] > 0.0
    # across +-180 deg the yaw error is wrapped: from 170 deg to -170 deg is +20 deg
    cmd = command(ctrl, hover(yaw=math.radians(170.0)),
                  Setpoint(position=(0.0, 0.0, -20.0), yaw=math.radians(-170.0)))
    assert cmd.tau[3] > 0.0


def test_tilt_limit(ctrl):
    cmd = command(ctrl, hover(), Setpoint(position=(500.0, -300.0, -20.0)))
    des_phi, des_theta, _ = cmd.target.euler
    tilt = math.degrees(math.acos(math.cos(des_phi) * math.cos(des_theta)))
    assert tilt == pytest.approx(50.0, abs=1e-9)


def test_pid_rate_velocity_limits(t9, vehicle, g):
    law = pid_rate_controller(t9, vehicle, g).outer
    for pos, vel in (((900.0, 900.0, -900.0), (0.0, 0.0, 0.0)), ((-900.0, 10.0, 900.0), (0.0, 0.0, 0.0)),
                     ((0.0, 0.0, -20.0), (30.0, -30.0, -30.0))):  # a trajectory's feed-forward too
        sp = Setpoint(position=pos, velocity=vel)
        state = law.initial_state()
        for k in range(3):
            _, state, out = law.step(state, estimate_from_state(k * DT, hover()), sp, DT)
            assert math.hypot(out["vsp_x"], out["vsp_y"]) <= 20.0 + 1e-12
            assert abs(out["vsp_z"]) <= 10.0 + 1e-12
        assert math.hypot(out["vsp_x"], out["vsp_y"]) == pytest.approx(20.0)
        assert abs(out["vsp_z"]) == pytest.approx(10.0)


def test_attitude_law_signs_and_limits(t8, vehicle, g):
    law = PidAttitudeLaw.from_gains(t8)
    est = estimate_from_state(0.0, hover())
    (tp, tr, ty), _, _ = law.step(law.initial_state(), est, AttitudeTarget((0.1, 0.1, 0.1), 1.49), DT)
    assert tr < 0.0 and tp < 0.0 and ty > 0.0  # eq. (5): -tau_R, -tau_P raise roll, pitch
    i_pr, i_y = 0.0113 * 0.1 * DT, 0.0004 * 0.1 * DT  # ki e dt of the first step
    assert (tr, tp, ty) == pytest.approx((-(0.0885 * 0.1 + i_pr), -(0.0885 * 0.1 + i_pr), 0.3017 * 0.1 + i_y),
                                         abs=1e-15)
    (tp, tr, ty), _, _ = law.step(law.initial_state(), est, AttitudeTarget((-1.0, 1.0, -3.0), 1.49), DT)
    assert (tp, tr, ty) == (-0.05, 0.05, -0.1)


def test_eq13_helper_matches_the_smc(cfg):
    """The PID baselines map (u1, u2) through the same eq. (13) as the SMC."""
    from px4_smc.control.smc import SmcPositionLaw

    smc = load_gains(gain_path("smc", "paper"), "smc").gains
    law = SmcPositionLaw(smc, cfg.vehicle, cfg.home.gravity)
    for yaw, sp in ((0.3, (2.0, -1.0, -20.0)), (-2.0, (40.0, 30.0, -20.0))):
        target, _, out = law.step(law.initial_state(), estimate_from_state(0.0, hover(yaw=yaw)),
                                  Setpoint(position=sp, yaw=yaw), DT)
        assert attitude_from_u(out["u1"], out["u2"], yaw, 50.0) == pytest.approx(target.euler[:2], abs=1e-12)


# --------------------------------------------------------------------------- closed loop (truth)


def step_flight(ctrl, cfg, duration=60.0):
    res = simulate(load_scenario("step"), ctrl, cfg, estimator="truth", duration=duration)
    t, s, sp = res.t, res.state, res.setpoint
    z = (t < 15.0)
    xy = (t > 5.1) & (t < 40.0)
    m = {"z": axis_metrics(t[z], s[z, 2], sp[z, 2], 5.0),
         "x": axis_metrics(t[xy], s[xy, 0], sp[xy, 0], 15.0),
         "y": axis_metrics(t[xy], s[xy, 1], sp[xy, 1], 15.0)}
    tilt = np.degrees(np.max(np.arccos(np.cos(s[:, 6]) * np.cos(s[:, 7]))))
    return res, m, tilt


@pytest.mark.parametrize("which", ["pid-position", "pid-rate"])
def test_printed_gains_fly_z_but_x_and_y_limit_cycle(which, t8, t9, cfg):
    """Tables 8-9 read in SI units (see docs/paper-deviations.md): finite, within the
    tilt limit, the climb settles, but x and y never settle: their loops are faster than
    the printed attitude loops allow (linearly unstable), and the torque limits turn the
    divergence into a bounded oscillation of 0.6-2.3 m peak to peak (docs/paper-deviations.md)."""
    factory, gains = (pid_position_controller, t8) if which == "pid-position" else (pid_rate_controller, t9)
    res, m, tilt = step_flight(factory(gains, cfg.vehicle, cfg.home.gravity), cfg, duration=40.0)
    assert not res.diverged and np.all(np.isfinite(res.state))
    assert tilt <= 50.0
    assert m["z"]["settling_time_s"] is not None and m["z"]["settling_time_s"] < 6.0
    assert m["x"]["settling_time_s"] is None and m["y"]["settling_time_s"] is None
    late = res.t > 30.0
    for i in (0, 1):
        assert np.ptp(res.state[late, i]) > 0.5  # a sustained oscillation, not a slow approach
        assert np.max(np.abs(res.state[late, i] - 4.0)) < 3.0  # but a bounded one


@pytest.mark.parametrize("which", ["pid-position", "pid-rate"])
def test_structure_flies_with_horizontal_gains_inside_the_linear_stability_bound(which, t8, t9, cfg):
    """Not a tuned set: the printed gains with the x/y acceleration gains scaled by 0.1,
    inside the small-angle stability bound of the horizontal loop with the printed attitude
    loop (about 0.25 for Table 8, 0.15 for Table 9), to show the laws themselves are sound."""
    if which == "pid-position":
        names, gains, factory = ("kp_x", "ki_x", "kd_x", "kp_y", "ki_y", "kd_y"), t8, pid_position_controller
    else:
        names, gains, factory = ("kp_vx", "ki_vx", "kd_vx", "kp_vy", "ki_vy", "kd_vy"), t9, pid_rate_controller
    scaled = dataclasses.replace(gains, **{n: 0.1 * getattr(gains, n) for n in names})
    res, m, tilt = step_flight(factory(scaled, cfg.vehicle, cfg.home.gravity), cfg)
    assert not res.diverged and tilt <= 50.0
    assert m["z"]["settling_time_s"] is not None
    # x and y converge (slowly: the printed attitude loops leave lightly damped and slow modes)
    err = np.abs(res.state[:, 0:2] - 4.0)
    early = err[(res.t > 20.0) & (res.t < 30.0)].max()
    late = err[res.t > 50.0].max()
    assert late < 0.1 and late < 0.2 * early
