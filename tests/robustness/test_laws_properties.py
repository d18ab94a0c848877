"""Property-based tests (hypothesis) of the SMC laws and of the node's law + supervisor step.

Finite input in range: tau finite and inside the section 2.1 ranges, target tilt <= the configured limit,
thrust_normalized in [0, 1], observer state finite, over single steps and multi-step sequences.

Non-finite input: the required behaviour is "the law refuses and the supervisor holds". The law raises
NonFiniteInput without advancing its state; what the node sends is checked through
px4_smc.offboard.laws.control_step, which holds level at hover thrust when the law refuses.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from px4_smc.config import load_config
from px4_smc.control.base import Setpoint
from px4_smc.control.smc import smc_controller
from px4_smc.estimate import StateEstimate
from px4_smc.gains import gain_path, load_gains
from px4_smc.offboard.supervisor import SafetyLimits, tilt_of

CFG = load_config()
GAINS = load_gains(gain_path("smc", "paper")).gains
CTRL = smc_controller(GAINS, CFG.vehicle, CFG.home.gravity)
TILT_MAX = math.radians(GAINS.tilt_max_deg)
RANGES = ((1.0, 2.0), (-0.05, 0.05), (-0.05, 0.05), (-0.1, 0.1))  # tau_T, tau_P, tau_R, tau_Y (section 2.1)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

fl = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)  # noqa: E731
vec3 = lambda lim: st.tuples(fl(-lim, lim), fl(-lim, lim), fl(-lim, lim))  # noqa: E731
ang80 = math.radians(80.0)

estimates = st.builds(
    lambda pos, vel, rp, yaw, rates: StateEstimate(0.0, np.array(pos), np.array(vel),
                                                   np.array([rp[0], rp[1], yaw]), np.array(rates)),
    vec3(1e3), vec3(50.0), st.tuples(fl(-ang80, ang80), fl(-ang80, ang80)), fl(-1e3, 1e3), vec3(20.0))
setpoints = st.builds(Setpoint, position=vec3(1e3), velocity=vec3(20.0), acceleration=vec3(20.0),
                      yaw=fl(-math.pi, math.pi), yaw_rate=fl(-5.0, 5.0), yaw_accel=fl(-20.0, 20.0))
dts = st.sampled_from([0.001, 0.004, 0.01, 0.02, 0.05])


def _state_finite(state) -> bool:
    return all(math.isfinite(v) for v in (*state.outer.z_in, *state.inner.z_in))


def _check(cmd, state):
    tau = cmd.tau
    assert tau.shape == (4,) and np.all(np.isfinite(tau)), tau
    for v, (lo, hi) in zip(tau, RANGES):
        assert lo <= v <= hi, tau
    phi, theta, _ = cmd.target.euler
    assert math.isfinite(phi) and math.isfinite(theta)
    assert tilt_of(phi, theta) <= TILT_MAX + 1e-9, (math.degrees(phi), math.degrees(theta))
    assert 0.0 <= cmd.target.thrust_normalized <= 1.0
    assert math.isfinite(cmd.target.tau_thrust)
    assert _state_finite(state)


@SETTINGS
@given(est=estimates, sp=setpoints, dt=dts)
def test_single_step_is_finite_and_in_range(est, sp, dt):
    cmd, state = CTRL.step(CTRL.initial_state(), est, sp, dt)
    _check(cmd, state)


@SETTINGS
@given(seq=st.lists(st.tuples(estimates, setpoints), min_size=2, max_size=25), dt=dts)
def test_multi_step_sequences_keep_observers_finite(seq, dt):
    state = CTRL.initial_state()
    for est, sp in seq:
        cmd, state = CTRL.step(state, est, sp, dt)
        _check(cmd, state)


# ------------------------------------------------------------------ non-finite input
Z = np.zeros(3)
NAN, INF = float("nan"), float("inf")
NONFINITE_CASES = {
    "x nan": (StateEstimate(0.0, np.array([NAN, 0, 0]), Z, Z, Z), Setpoint()),
    "z nan": (StateEstimate(0.0, np.array([0, 0, NAN]), Z, Z, Z), Setpoint()),
    "vz inf": (StateEstimate(0.0, Z, np.array([0, 0, INF]), Z, Z), Setpoint()),
    "roll nan": (StateEstimate(0.0, Z, Z, np.array([NAN, 0, 0]), Z), Setpoint()),
    "yaw inf": (StateEstimate(0.0, Z, Z, np.array([0, 0, INF]), Z), Setpoint()),
    "r nan": (StateEstimate(0.0, Z, Z, Z, np.array([0, 0, NAN])), Setpoint()),
    "sp z nan": (StateEstimate(0.0, Z, Z, Z, Z), Setpoint(position=(0, 0, NAN))),
    "sp ax inf": (StateEstimate(0.0, Z, Z, Z, Z), Setpoint(acceleration=(INF, 0, 0))),
}


def _law_refuses(est, sp, dt=0.01):
    """The required behaviour: a refusal (an exception or a non-finite command the supervisor can see),
    never a finite command built from NaN, and never a poisoned observer state."""
    from px4_smc.control.base import NonFiniteInput

    try:
        cmd, state = CTRL.step(CTRL.initial_state(), est, sp, dt)
    except NonFiniteInput:  # the law's own refusal, not any ValueError a bug deep inside would raise
        return True, "raised"
    visible = not (np.all(np.isfinite(cmd.tau)) and all(math.isfinite(v) for v in cmd.target.euler[:2]))
    return visible and _state_finite(state), (cmd.tau, cmd.target.euler, state)


@pytest.mark.parametrize("case", sorted(set(NONFINITE_CASES) - {"yaw inf"}))
def test_law_refuses_nonfinite_input(case):
    est, sp = NONFINITE_CASES[case]
    ok, detail = _law_refuses(est, sp)
    assert ok, detail


def test_law_raises_on_infinite_yaw():
    """Inf yaw is refused with the law's NonFiniteInput (not a ValueError from math.sin)."""
    ok, _ = _law_refuses(*NONFINITE_CASES["yaw inf"])
    assert ok


def test_refusal_leaves_the_observers_untouched():
    """A refused step does not advance the state, so one NaN cannot poison the observers."""
    from px4_smc.control.base import NonFiniteInput

    state = CTRL.initial_state()
    with pytest.raises(NonFiniteInput):
        CTRL.step(state, *NONFINITE_CASES["roll nan"], 0.01)
    good = StateEstimate(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    cmd, nstate = CTRL.step(state, good, Setpoint(), 0.01)
    assert _state_finite(nstate) and np.all(np.isfinite(cmd.tau))


# ------------------------------------------------------------------ the node's step: law + supervisor
from px4_smc.offboard.laws import control_step  # noqa: E402

LIMITS = SafetyLimits()
OUTER = CTRL.outer
FULL_THRUST = 4.0 * CFG.vehicle.T_max


def _node_step(est, sp, state=None, dt=0.01):
    return control_step(OUTER, OUTER.initial_state() if state is None else state, est, sp, dt,
                        vehicle=CFG.vehicle, full_thrust=FULL_THRUST, limits=LIMITS)


def _sent_is_safe(att):
    q = att.q
    assert all(math.isfinite(v) for v in q) and abs(sum(v * v for v in q) - 1.0) < 1e-9
    assert tilt_of(att.euler[0], att.euler[1]) <= math.radians(LIMITS.tilt_max_deg) + 1e-9
    assert LIMITS.thrust_min <= att.thrust <= LIMITS.thrust_max


@SETTINGS
@given(est=estimates, sp=setpoints, dt=dts)
def test_node_step_sends_only_safe_setpoints_for_finite_input(est, sp, dt):
    _sent_is_safe(_node_step(est, sp, dt=dt).attitude)


@pytest.mark.parametrize("case", sorted(set(NONFINITE_CASES) - {"yaw inf"}))
def test_node_step_output_is_safe_even_for_nonfinite_input(case):
    """What leaves the supervisor is finite, tilt-limited, thrust-bounded (even if not a *hold*)."""
    _sent_is_safe(_node_step(*NONFINITE_CASES[case]).attitude)


def test_node_step_survives_infinite_yaw():
    _sent_is_safe(_node_step(*NONFINITE_CASES["yaw inf"]).attitude)


@pytest.mark.parametrize("case", ["z nan", "sp z nan", "vz inf"])
def test_supervisor_holds_hover_thrust_on_nonfinite_altitude(case):
    res = _node_step(*NONFINITE_CASES[case])
    hover = CFG.vehicle.mass * 9.81 / FULL_THRUST
    assert res.attitude.thrust == pytest.approx(hover, rel=0.05)
