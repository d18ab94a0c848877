"""The complementary filter that makes the law's velocity agree with its position."""

import math

import numpy as np
import pytest

from px4_smc.estimation.consistency import VelocityBlend, VelocityBlendState, blend_velocity


def _run(params, t, p, v):
    st = VelocityBlendState()
    out = []
    for k in range(len(t)):
        vb, st = blend_velocity(params, st, t[k], p[k], v[k])
        out.append(vb)
    return np.array(out), st


def test_consistent_pair_under_constant_acceleration_has_no_bias():
    # p = p0 + v0 t + a t^2 / 2, v = v0 + a t: the trapezoid of v is exactly dp/dt over a sample
    dt, a, v0 = 0.01, np.array([5.0, -3.0, 1.5]), np.array([0.2, 0.0, -1.0])
    t = np.arange(400) * dt
    p = v0 * t[:, None] + 0.5 * a * t[:, None] ** 2
    v = v0 + a * t[:, None]
    vb, st = _run(VelocityBlend(tau_s=0.5), t, p, v)
    assert np.max(np.abs(vb - v)) < 1e-9
    assert max(abs(b) for b in st.bias) < 1e-9


def test_a_velocity_offset_is_removed_with_the_filters_time_constant():
    # the vehicle hovers (p constant) while the reported velocity says 0.1 m/s: the bias after n samples
    # is -0.1 (1 - r^n) with r = tau / (tau + dt)
    dt, tau, n = 0.02, 0.5, 100
    t = np.arange(n + 1) * dt
    p = np.tile([4.0, 1.0, -20.0], (n + 1, 1))
    v = np.tile([0.1, -0.05, 0.0], (n + 1, 1))
    vb, st = _run(VelocityBlend(tau_s=tau), t, p, v)
    r = tau / (tau + dt)
    expect = v[-1] * r ** n  # v + b = v (1 - (1 - r^n))
    assert np.allclose(vb[-1], expect, rtol=0, atol=1e-12)
    assert abs(vb[-1][0]) < 0.1 * math.exp(-1.5)  # two seconds = four time constants, less the discretisation


def test_a_position_reset_moves_the_velocity_by_at_most_one_clipped_step():
    dt, tau, cap = 0.01, 0.5, 1.0
    params = VelocityBlend(tau_s=tau, max_bias=cap)
    st = VelocityBlendState()
    _, st = blend_velocity(params, st, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    vb, st = blend_velocity(params, st, dt, (2.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # a 2 m jump = 200 m/s
    assert vb[0] == pytest.approx(dt / (tau + dt) * cap, abs=1e-15)
    assert vb[1] == 0.0 and vb[2] == 0.0


def test_a_sample_not_newer_passes_with_the_bias_and_keeps_the_state():
    params = VelocityBlend(tau_s=0.5)
    st = VelocityBlendState()
    _, st = blend_velocity(params, st, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    _, st = blend_velocity(params, st, 0.1, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    vb, st2 = blend_velocity(params, st, 0.1, (5.0, 5.0, 5.0), (1.0, 0.0, 0.0))
    assert st2 is st
    assert vb[0] == pytest.approx(1.0 + st.bias[0], abs=1e-15)


@pytest.mark.parametrize("kw", [{"tau_s": 0.0}, {"tau_s": float("nan")}, {"max_bias": -1.0}])
def test_bad_parameters_are_refused_with_the_field_named(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        VelocityBlend(**kw)
