"""The SMC of eq. (6)-(36) and the observers of eq. (37)-(43), against their own derivations."""

import dataclasses
import math

import numpy as np
import pytest

from px4_smc.config import ConfigError
from px4_smc.control.base import AttitudeTarget, Setpoint
from px4_smc.control.observer import dob_step
from px4_smc.control.smc import (
    SmcAttitudeLaw,
    SmcPositionLaw,
    check_stability,
    dependent_gains,
    smc_controller,
    stability_violations,
)
from px4_smc.estimate import StateEstimate, estimate_from_state
from px4_smc.gains import gain_path, load_gains, make_controller
from px4_smc.model.dynamics import initial_state, state_derivative
from px4_smc.model.mixer import motors_from_virtual
from px4_smc.scenarios import load_scenario
from px4_smc.scoring import score_flight
from px4_smc.simulate import simulate

SQ2 = math.sqrt(2)


@pytest.fixture(scope="module")
def paper():
    return load_gains(gain_path("smc", "paper"), "smc").gains


def test_table7_satisfies_the_stability_conditions(paper, vehicle):
    assert stability_violations(paper, vehicle) == []
    dep = dependent_gains(paper.a1, paper.a2, paper.a3, paper.a4, vehicle)
    assert dep["k2"] == paper.a1
    assert dep["k4"] == pytest.approx(0.5, rel=1e-12)  # 10 * 0.8 / 16
    assert dep["k6"] == pytest.approx(paper.k6, rel=5e-3)  # printed 0.0219 vs 0.021939
    assert dep["k8"] == pytest.approx(paper.k8, rel=5e-4)


def test_violating_gains_are_refused_naming_the_condition(paper, cfg, tmp_path):
    bad = dataclasses.replace(paper, k2=2.0)
    v = stability_violations(bad, cfg.vehicle)
    assert [x.condition for x in v] == ["a1 = k2 (eq. 12)"]
    with pytest.raises(ValueError, match="a1 = k2"):
        check_stability(bad, cfg.vehicle)
    assert check_stability(bad, cfg.vehicle, allow_unstable=True) is bad
    text = gain_path("smc", "paper").read_text().replace("k4: 0.5000", "k4: 0.9")
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    loaded = load_gains(p)
    with pytest.raises(ConfigError, match=r"a2 = 4 Tmax k4 / m \(eq. 18\)") as e:
        make_controller(loaded, cfg)
    assert str(p) in str(e.value)
    make_controller(loaded, cfg, allow_unstable=True)


def _euler_accel_numeric(state, motors, vehicle, g, h=1e-6):
    """d/dt of the Euler rates of eq. (1), by central differences along the flow."""
    def euler_rates(s):
        return state_derivative(s, motors, vehicle, g)[6:9]

    d = state_derivative(state, motors, vehicle, g)
    return (euler_rates(state + h * d) - euler_rates(state - h * d)) / (2 * h)


def _rand_state(rng):
    s = initial_state((1.0, 2.0, -5.0))
    s[3:6] = rng.uniform(-2, 2, 3)
    s[6] = rng.uniform(-0.5, 0.5)
    s[7] = rng.uniform(-0.5, 0.5)
    s[8] = rng.uniform(-3, 3)
    s[9:12] = rng.uniform(-1.5, 1.5, 3)
    return s


def test_attitude_law_gives_the_designed_sliding_dynamics(paper, vehicle, g):
    """With A^-1 B applied (eq. 34), s-dot = -(gain) k sat(s/eps) exactly (eq. 23, 28, 33)."""
    gains = dataclasses.replace(paper, observers=False, k5=0.004, k7=0.01)  # small: no clipping
    law = SmcAttitudeLaw(gains, vehicle)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(100):
        s = _rand_state(rng)
        est = estimate_from_state(0.0, s)
        target = AttitudeTarget(euler=tuple(s[6:9] + rng.uniform(-0.02, 0.02, 3)), tau_thrust=1.5)
        (tp, tr, ty), _, out = law.step(law.initial_state(), est, target, 0.004)
        if max(abs(tp), abs(tr)) >= 0.05 or abs(ty) >= 0.1:
            continue  # clipped: the identity holds only inside the ranges
        checked += 1
        motors = motors_from_virtual(np.array([1.5, tp, tr, ty]), vehicle, clip=False)
        acc = _euler_accel_numeric(s, motors, vehicle, g)
        rates = state_derivative(s, motors, vehicle, g)[6:9]
        e = s[6:9] - np.array(target.euler)
        sdot = gains.a3 * rates[0] + acc[0], gains.a3 * rates[1] + acc[1], gains.a4 * rates[2] + acc[2]
        lT = vehicle.arm_length * vehicle.T_max
        sat = lambda x: max(-1.0, min(1.0, x / gains.epsilon))  # noqa: E731
        s_phi = gains.a3 * e[0] + rates[0]
        s_theta = gains.a3 * e[1] + rates[1]
        s_psi = gains.a4 * e[2] + rates[2]
        assert out["s_phi"] == pytest.approx(s_phi, abs=1e-9)
        # eq. (23) with a3 = 2 sqrt2 Tmax l k6 / Jx (to the printed rounding of k6)
        k6_err = (gains.a3 - 2 * SQ2 * lT * gains.k6 / vehicle.Jx)
        k8_err = (gains.a4 - 4 * vehicle.Q_max * gains.k8 / vehicle.Jz)
        expect_phi = k6_err * rates[0] - 2 * SQ2 * lT / vehicle.Jx * gains.k5 * sat(s_phi)
        expect_theta = k6_err * rates[1] - 2 * SQ2 * lT / vehicle.Jy * gains.k5 * sat(s_theta)
        expect_psi = k8_err * rates[2] - 4 * vehicle.Q_max / vehicle.Jz * gains.k7 * sat(s_psi)
        assert sdot[0] == pytest.approx(expect_phi, abs=1e-5)
        assert sdot[1] == pytest.approx(expect_theta, abs=1e-5)
        assert sdot[2] == pytest.approx(expect_psi, abs=1e-5)
    assert checked >= 20


def test_position_law_gives_the_designed_sliding_dynamics(paper, vehicle, g):
    """x: s-dot = -k1' sat - c s (eq. 12); z: s-dot = -(4 Tmax/m)... eq. (18) with the level vehicle."""
    gains = dataclasses.replace(paper, observers=False)
    law = SmcPositionLaw(gains, vehicle, g)
    s = initial_state((0.3, -0.2, -10.0))
    s[3:6] = (0.1, -0.05, 0.2)
    est = estimate_from_state(0.0, s)
    sp = Setpoint(position=(0.0, 0.0, -10.5), acceleration=(0.2, 0.0, 0.0))
    target, _, out = law.step(law.initial_state(), est, sp, 0.004)
    thrust = vehicle.T_max * (4 * target.tau_thrust - 4)
    # x-ddot with the desired attitude's u1 (eq. 6) and the law's thrust
    u1 = out["u1"]
    xdd = -(u1 * thrust + vehicle.K1 * 0.1 * 0.1) / vehicle.mass
    e, ed = 0.3, 0.1
    s_x = gains.a1 * e + ed
    k1p = max(gains.k1, gains.b1x * e + gains.b2x * ed)
    assert gains.a1 * ed + xdd - 0.2 == pytest.approx(
        (gains.a1 - gains.k2) * ed - k1p * min(1, s_x / gains.epsilon) - gains.c_x * s_x, abs=1e-12)
    # eq. (13) inverts u1, u2 at psi = 0: des_theta = asin(u1 / cos des_phi)
    phi_d, theta_d, _ = target.euler
    assert math.cos(phi_d) * math.sin(theta_d) == pytest.approx(u1, abs=1e-12)
    assert -math.sin(phi_d) == pytest.approx(out["u2"], abs=1e-12)
    # z with a level vehicle: z-ddot = -k3' sat - (4 Tmax k4 / m) e-dot + des_z-ddot
    zdd = -(thrust + vehicle.K1 * 0.2 * 0.2) / vehicle.mass + g
    e_z, ed_z = 0.5, 0.2
    s_z = gains.a2 * e_z + ed_z
    k3p = max(gains.k3, gains.b3 * e_z + gains.b4 * ed_z)
    assert zdd == pytest.approx(-k3p * min(1, s_z / gains.epsilon) - 4 * vehicle.T_max * gains.k4 / vehicle.mass * ed_z,
                                abs=1e-9)


def test_observer_is_a_first_order_lag_of_time_constant_1_over_k_ob():
    """Eq. (39): for x-ddot = f + d with d a step, d_ob = d (1 - exp(-k_ob t))."""
    k_ob, dt, d = 5.0, 1e-4, 1.0
    z, v = 0.0, 0.0
    for k in range(int(1.0 / dt)):
        f = -0.3  # any known model acceleration
        d_ob, z = dob_step(z, v, f, k_ob, dt)
        v += dt * (f + d)
    d_ob = z + k_ob * v
    assert d_ob == pytest.approx(1 - math.exp(-k_ob * 1.0), abs=1e-3)


@pytest.fixture(scope="module")
def force_x_flights(paper, cfg):
    sc = load_scenario("force_x")
    on = simulate(sc, smc_controller(paper, cfg.vehicle, cfg.home.gravity), cfg, estimator="truth")
    off = simulate(sc, smc_controller(dataclasses.replace(paper, observers=False), cfg.vehicle, cfg.home.gravity),
                   cfg, estimator="truth")
    return sc, on, off


def test_force_disturbance_observer_converges_and_removes_the_offset(force_x_flights):
    sc, on, off = force_x_flights
    scored = score_flight(sc, on.t, on.state[:, :3], on.state[:, 8], on.setpoint, observers=on.outputs,
                          force_dist=on.force_dist, torque_dist=on.torque_dist)
    assert scored["extras"]["dob_d_x_convergence_s"] <= 1.0
    assert scored["extras"]["dob_d_x_final"] == pytest.approx(1.0, abs=0.01)
    assert scored["extras"]["steady_state_error_m"] < 0.02
    # without the feedback of eq. (40) the hold point moves by 1 / (c_x a1 + b1x) = 0.567 m
    x_off = off.state[-1, 0]
    assert x_off == pytest.approx(1.0 / (0.2871 * 3.5524 + 0.7426), rel=0.02)


def test_table7_step_flight_matches_the_recorded_facts(paper, cfg):
    """DESIGN.md: Table 7 flies stably but slowly (x Ts about 4.1 s, yaw about 1.5-1.8 s)."""
    sc = load_scenario("step")
    r = simulate(sc, smc_controller(paper, cfg.vehicle, cfg.home.gravity), cfg, estimator="truth")
    m = score_flight(sc, r.t, r.state[:, :3], r.state[:, 8], r.setpoint)["axes"]
    assert not r.diverged
    assert 3.6 < m["x"]["settling_time_s"] < 4.6
    assert 1.2 < m["yaw"]["settling_time_s"] < 1.9
    assert m["z"]["settling_time_s"] is None  # the printed altitude law does not settle in 55 s
    assert np.max(np.abs(r.tau[:, 3])) <= 0.1 + 1e-15
    assert np.degrees(np.max(np.hypot(r.state[:, 6], r.state[:, 7]))) < 50.0
