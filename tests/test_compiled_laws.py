"""The node's compiled law adapters (px4_smc.sim.laws) against the laws' readable path.

The yaw reference is the SMC yaw law (eq. 29-33, 36, with its observer) flying an RK4 model of the
yaw axis; the node steps it at every control step. Flown on both paths over the same setpoints
(a +90 deg step, a wrap through +-180 deg, jittered and zero time steps, a NaN setpoint), every
output and every state must be equal to the last bit; and the model must still do what the law is
for: settle on the step it is given.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from px4_smc.config import load_config
from px4_smc.control.base import Setpoint
from px4_smc.control.yaw_reference import YawReference, shaped_setpoint
from px4_smc.gains import load_gains
from px4_smc.offboard.laws import build_yaw_reference
from px4_smc.offboard.profile import load_profile
from px4_smc.sim import kernels
from px4_smc.sim.laws import CompiledYawReference, compiled_yaw_reference

_GAINS = {"jmavsim_iris": "configs/gains/smc_px4_jmavsim_iris.yaml",
          "px4_sih_quadx": "configs/gains/smc_px4_sih_quadx.yaml"}


def _readable(profile: str) -> YawReference:
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    yr = build_yaw_reference("smc", load_gains(root / _GAINS[profile], "smc"), load_config(), load_profile(profile))
    return yr.reference if isinstance(yr, CompiledYawReference) else yr


def _fly(yr, n: int = 2500) -> np.ndarray:
    rng = np.random.default_rng(7)
    st, rows = None, []
    for k in range(n):
        t = 0.01 * k
        yaw = 0.0 if t < 2.0 else (math.pi / 2 if t < 10.0 else -3.0)  # then through +-pi
        if k == 1700:
            yaw = math.nan
        sp = Setpoint(position=(0.0, 0.0, -5.0), velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0),
                      yaw=yaw, yaw_rate=0.0, yaw_accel=0.0)
        dt = 0.0 if k % 97 == 0 else 0.01 + 0.002 * rng.standard_normal()
        out, st = shaped_setpoint(yr, st, sp, 0.3, dt)
        rows.append((t, out.yaw, out.yaw_rate, st.psi, st.r, *st.law.z_in, float(st.law.started)))
    return np.array(rows)


@pytest.mark.skipif(not kernels.available(), reason="numba not installed: there is no compiled path")
@pytest.mark.parametrize("profile", sorted(_GAINS))
def test_compiled_yaw_reference_is_the_readable_law_to_the_bit(profile):
    yr = _readable(profile)
    ref = _fly(yr)
    fast = _fly(CompiledYawReference(yr))
    assert np.all(np.isfinite(ref[:, 1:]))
    assert np.array_equal(ref, fast)


@pytest.mark.parametrize("profile", sorted(_GAINS))
def test_yaw_reference_settles_the_step_it_is_given(profile):
    rows = _fly(compiled_yaw_reference(_readable(profile)))
    t, yaw = rows[:, 0], rows[:, 1]
    hold = (t > 6.0) & (t < 10.0)  # from 4 s after the +90 deg step at 2 s: in its 2 % band
    assert np.max(np.abs(yaw[hold] - math.pi / 2)) < 0.02 * math.pi / 2
    before = (t > 2.0) & (t < 10.0)
    assert np.max(yaw[before]) < math.pi / 2 * 1.05  # shaped: no more than 5 % overshoot
    end = t > 22.0  # the -3 rad setpoint, reached the short way through -pi (wrapped to [-pi, pi))
    assert np.max(np.abs(yaw[end] + 3.0)) < 0.02 * math.pi / 2


def test_without_numba_the_law_is_returned_as_it_is(monkeypatch):
    yr = _readable("jmavsim_iris")
    monkeypatch.setattr(kernels, "available", lambda: False)
    assert compiled_yaw_reference(yr) is yr
    assert compiled_yaw_reference(None) is None
