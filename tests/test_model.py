"""The plant of eq. (1)-(5) against closed forms."""

import math

import numpy as np
import pytest

from px4_smc.model.dynamics import initial_state, rk4_step, state_derivative
from px4_smc.model.mixer import (
    forces_from_motors,
    hover_tau_thrust,
    motors_from_virtual,
    virtual_from_motors,
)

DT = 1e-3


def fly(state, motors, seconds, vehicle, g, **kw):
    for _ in range(int(round(seconds / DT))):
        state = rk4_step(state, motors, DT, vehicle, g, **kw)
    return state


def test_hover_tau_thrust_value(vehicle, g):
    assert hover_tau_thrust(vehicle, g) == pytest.approx(1.4905, abs=1e-12)


def test_hover_holds_position_for_10s(vehicle, g):
    tau = np.array([1.4905, 0.0, 0.0, 0.0])
    v = motors_from_virtual(tau, vehicle)
    s = fly(initial_state((1.0, -2.0, -10.0)), v, 10.0, vehicle, g)
    assert np.max(np.abs(s[0:3] - [1.0, -2.0, -10.0])) < 1e-9
    assert np.max(np.abs(s[6:12])) < 1e-12


def test_free_fall_starts_at_g_and_reaches_drag_terminal_velocity(vehicle, g):
    v0 = motors_from_virtual(np.array([1.0, 0, 0, 0]), vehicle)
    assert np.all(v0 == 0.0)
    d = state_derivative(initial_state(), v0, vehicle, g)
    assert d[5] == pytest.approx(g, rel=1e-12)
    s = fly(initial_state(), v0, 40.0, vehicle, g)
    vt = math.sqrt(vehicle.mass * g / vehicle.K1)
    assert s[5] == pytest.approx(vt, rel=1e-3)
    # closed form of m dv/dt = m g - K1 v^2: v = vt tanh(g t / vt)
    s = fly(initial_state(), v0, 2.0, vehicle, g)
    assert s[5] == pytest.approx(vt * math.tanh(g * 2.0 / vt), rel=1e-9)


def test_mixer_round_trip_inside_ranges(vehicle):
    rng = np.random.default_rng(1)
    for _ in range(200):  # tau_T in [1.21, 1.79] keeps every v inside [0, 1]: no motor saturates
        tau = np.array([rng.uniform(1.21, 1.79), rng.uniform(-0.05, 0.05),
                        rng.uniform(-0.05, 0.05), rng.uniform(-0.1, 0.1)])
        v = motors_from_virtual(tau, vehicle)
        assert np.all((v >= 0) & (v <= 1))
        assert np.max(np.abs(virtual_from_motors(v, vehicle) - tau)) < 1e-12


def test_mixer_eq5_sums(vehicle):
    tau = np.array([1.5, 0.02, -0.03, 0.07])
    v1, v2, v3, v4 = motors_from_virtual(tau, vehicle)
    assert v1 + v2 + v3 + v4 == pytest.approx(4 * tau[0] - 4, abs=1e-12)
    assert v2 + v3 - v1 - v4 == pytest.approx(-4 * tau[2], abs=1e-12)
    assert v1 + v3 - v2 - v4 == pytest.approx(-4 * tau[1], abs=1e-12)
    assert v1 + v2 - v3 - v4 == pytest.approx(4 * tau[3], abs=1e-12)


def test_mixer_saturates_outside_ranges(vehicle):
    v = motors_from_virtual(np.array([5.0, 1.0, -1.0, 1.0]), vehicle)
    # tau clipped to [2, 0.05, -0.05, 0.1] first, then v to [0, 1]
    ref = motors_from_virtual(np.array([2.0, 0.05, -0.05, 0.1]), vehicle)
    assert np.array_equal(v, ref)
    assert np.all((v >= 0) & (v <= 1))
    assert np.all(motors_from_virtual(np.array([0.0, 0, 0, 0]), vehicle) == 0.0)


@pytest.mark.parametrize("tau", [[2.0, 0.05, -0.03, 0.02], [1.96, -0.04, 0.05, -0.1], [1.02, 0.03, 0.01, -0.05]])
def test_mixer_keeps_the_torques_when_a_motor_saturates(vehicle, tau):
    """At full (or zero) collective the four commands shift together by the excess: the differences
    (the torques of eq. 1) are those of the unclipped eq. (4), the collective gives way."""
    free = motors_from_virtual(np.array(tau), vehicle, clip=False)
    v = motors_from_virtual(np.array(tau), vehicle)
    assert np.all((v >= 0) & (v <= 1)) and (free.max() > 1 or free.min() < 0)
    excess = free.max() - 1.0 if free.max() > 1 else free.min()
    assert np.allclose(v, free - excess, atol=1e-12)
    _, L, M, N = forces_from_motors(v, vehicle)
    _, L0, M0, N0 = forces_from_motors(free, vehicle)
    assert (L, M, N) == pytest.approx((L0, M0, N0), abs=1e-12)


def test_forces_of_full_and_zero_thrust(vehicle):
    thrust, L, M, N = forces_from_motors(np.ones(4), vehicle)
    assert thrust == pytest.approx(4 * vehicle.T_max)
    assert (L, M, N) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(
    "axis, motors_up, rate_index, sign",
    [
        ("roll", (1, 2), 9, +1),  # T2 + T3 > T1 + T4 (left motors harder) -> right wing down, p > 0
        ("pitch", (0, 2), 10, +1),  # front motors (1, 3) harder -> nose up, q > 0
        ("yaw", (0, 1), 11, +1),  # CCW motors 1, 2 harder -> reaction turns the body CW from above, r > 0
    ],
)
def test_body_torque_signs_follow_frd(vehicle, g, axis, motors_up, rate_index, sign):
    v = np.full(4, 0.45)
    for i in motors_up:
        v[i] += 0.05
    d = state_derivative(initial_state(), v, vehicle, g)
    assert np.sign(d[rate_index]) == sign
    others = [i for i in (9, 10, 11) if i != rate_index]
    assert np.max(np.abs(d[others])) < 1e-12


def test_positive_roll_rotates_thrust_towards_east(vehicle, g):
    """Right wing down (phi > 0) in FRD tilts the thrust to +y (east) in NED."""
    s = initial_state()
    s[6] = math.radians(10)
    d = state_derivative(s, np.full(4, 0.5), vehicle, g)
    assert d[4] > 0.0 and d[3] == pytest.approx(0.0, abs=1e-15)
    s = initial_state()
    s[7] = math.radians(10)  # nose up -> thrust tilts backwards (-x, south)
    d = state_derivative(s, np.full(4, 0.5), vehicle, g)
    assert d[3] < 0.0


def test_virtual_roll_control_sign(vehicle, g):
    """Eq. (5): a positive tau_R gives v2+v3-v1-v4 = -4 tau_R, i.e. p-dot < 0."""
    tau = np.array([1.5, 0.0, 0.02, 0.0])
    d = state_derivative(initial_state(), motors_from_virtual(tau, vehicle), vehicle, g)
    expect = -2 * math.sqrt(2) * vehicle.arm_length * vehicle.T_max * 0.02 / vehicle.Jx
    assert d[9] == pytest.approx(expect, rel=1e-12)


def test_steady_wind_blows_the_vehicle_along(vehicle, g):
    """Air-relative velocity follows u0 / (1 + K1 |u0| t / m) for a level hovering vehicle."""
    v = motors_from_virtual(np.array([hover_tau_thrust(vehicle, g), 0, 0, 0]), vehicle)
    s = initial_state((0, 0, -10))
    wind = (3.0, 0.0, 0.0)
    worst = 0.0
    for k in range(1, 60001):
        s = rk4_step(s, v, DT, vehicle, g, wind=wind)
        if k % 1000 == 0:
            t = k * DT
            u = s[3] - 3.0
            u_ref = -3.0 / (1 + vehicle.K1 * 3.0 * t / vehicle.mass)
            worst = max(worst, abs(u - u_ref) / abs(u_ref))
    assert worst < 0.01
    assert abs(s[2] + 10) < 1e-9  # vertical balance untouched


def test_force_disturbance_accelerates_hovering_vehicle(vehicle, g):
    v = motors_from_virtual(np.array([hover_tau_thrust(vehicle, g), 0, 0, 0]), vehicle)
    s = fly(initial_state(), v, 1.0, vehicle, g, force_dist=(1.0, 0.0, 0.0))
    # with drag K1 v|v| on a 1 m/s^2 push the speed is still ~1 m/s after 1 s
    d = state_derivative(initial_state(), v, vehicle, g, force_dist=(1.0, 0, 0))
    assert d[3] == pytest.approx(1.0, abs=1e-6)
    assert s[3] == pytest.approx(1.0, rel=5e-3)
    assert np.max(np.abs(s[[1, 2, 4, 5]])) < 1e-9


def test_torque_disturbance_is_angular_acceleration(vehicle, g):
    v = motors_from_virtual(np.array([hover_tau_thrust(vehicle, g), 0, 0, 0]), vehicle)
    d = state_derivative(initial_state(), v, vehicle, g, torque_dist=(5.0, -5.0, 1.0))
    assert d[9:12] == pytest.approx([5.0, -5.0, 1.0], abs=1e-12)


def test_rk4_is_deterministic(vehicle, g):
    v = np.array([0.5, 0.52, 0.47, 0.49])
    a = fly(initial_state(), v, 0.5, vehicle, g)
    b = fly(initial_state(), v, 0.5, vehicle, g)
    assert np.array_equal(a, b)
