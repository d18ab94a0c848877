"""How the node feeds PX4 the SMC yaw reference: the profile's ``yaw_authority`` and ``yaw_rate_lead_s``.

``yaw_authority`` c scales the reference model's rotor yaw torque, so the law's +-0.1 tau_Y clip is a
yaw acceleration of 4 Q_max c 0.1 / Jz: from rest, on a step far outside the boundary layer, the law
sits at the clip (k7 = 0.1 is the clip) and the model's first step gains exactly that acceleration
times dt. ``yaw_rate_lead_s`` adds the model's acceleration over the step, times the lead, to the rate
sent as PX4's yaw-rate feed-forward, and nothing else.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from px4_smc.config import load_config
from px4_smc.control.base import Setpoint
from px4_smc.control.yaw_reference import shaped_setpoint
from px4_smc.gains import load_gains
from px4_smc.offboard.laws import build_yaw_reference
from px4_smc.offboard.profile import load_profile

ROOT = Path(__file__).resolve().parents[2]
GAINS = ROOT / "configs" / "gains" / "smc_px4_jmavsim_iris.yaml"


def _reference(authority: float, lead: float):
    profile = dataclasses.replace(load_profile("jmavsim_iris"), yaw_authority=authority, yaw_rate_lead_s=lead)
    return build_yaw_reference("smc", load_gains(GAINS, "smc"), load_config(), profile), profile


def _step(yr, state, yaw: float, dt: float):
    sp = Setpoint(position=(0.0, 0.0, -5.0), velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0),
                  yaw=yaw, yaw_rate=0.0, yaw_accel=0.0)
    return shaped_setpoint(yr, state, sp, 0.0, dt)


@pytest.mark.parametrize("authority", [1.0, 2.5, 5.0])
def test_authority_sets_the_models_yaw_acceleration_at_the_clip(authority):
    yr, profile = _reference(authority, 0.0)
    assert yr.law.gains.k7 == pytest.approx(0.1)  # the switching gain is the clip: tau_Y = 0.1 from rest
    v = profile.vehicle
    dt = 0.01
    out, st = _step(yr, None, math.pi / 2, dt)
    expected = 4.0 * v.Q_max * authority * 0.1 / v.Jz  # rad/s^2
    assert st.r / dt == pytest.approx(expected, rel=1e-9)
    assert out.yaw_rate == st.r  # no lead: the model's rate is what is sent
    # the reaching rate k7 / k8 scales with the authority too (k8 re-derived for the model)
    assert yr.law.gains.k8 == pytest.approx(yr.law.gains.a4 * v.Jz / (4.0 * v.Q_max * authority), rel=1e-12)


def test_rate_lead_adds_the_models_acceleration_times_the_lead():
    lead = 0.3
    yr, _ = _reference(5.0, lead)
    yr0, _ = _reference(5.0, 0.0)
    st = st0 = None
    for k in range(300):
        dt = 0.01 if k % 7 else 0.004  # uneven steps: the acceleration is the step's own
        r_before = 0.0 if st is None else st.r
        out, st = _step(yr, st, math.pi / 2, dt)
        out0, st0 = _step(yr0, st0, math.pi / 2, dt)
        assert (st.psi, st.r) == (st0.psi, st0.r)  # the lead does not touch the model
        assert out.yaw == out0.yaw == st.psi
        assert out.yaw_rate == pytest.approx(st.r + lead * (st.r - r_before) / dt, rel=1e-12, abs=1e-12)
        assert math.isfinite(out.yaw_rate)
    out, st2 = _step(yr, st, math.pi / 2, 0.0)  # a refused step: nothing moves, nothing is led
    assert out.yaw_rate == st.r and st2 is st


def test_shipped_profiles_say_how_px4_follows_the_reference():
    jm, sih, paper = (load_profile(n) for n in ("jmavsim_iris", "px4_sih_quadx", "paper"))
    # jMAVSim: PX4's whole yaw authority at hover ((1 - MPC_THR_HOVER) / 0.1) and a lead near
    # 1 / (MC_YAWRATE_P x 19.6 rad/s^2) + the 2 Hz torque filter's 0.08 s
    assert jm.yaw_authority == pytest.approx((1.0 - jm.hover_thrust) / 0.1)
    assert 1.0 / (0.2 * 19.6) <= jm.yaw_rate_lead_s <= 1.0 / (0.2 * 19.6) + 1.0 / (2 * math.pi * 2.0)
    for p in (sih, paper):  # not re-tuned: the paper's model and the rate alone
        assert (p.yaw_authority, p.yaw_rate_lead_s) == (1.0, 0.0)


@pytest.mark.parametrize("key,value", [("yaw_authority", "0.5"), ("yaw_rate_lead_s", "-0.1"), ("yaw_rate_lead_s", "x")])
def test_a_bad_profile_value_names_the_file_and_key(tmp_path, key, value):
    from px4_smc.config import ConfigError

    src = (ROOT / "configs" / "vehicles" / "jmavsim_iris.yaml").read_text().splitlines()
    bad = tmp_path / "bad.yaml"
    bad.write_text("\n".join(f"{key}: {value}" if ln.startswith(f"{key}:") else ln for ln in src) + "\n")
    with pytest.raises(ConfigError) as err:
        load_profile(bad)
    assert str(bad) in str(err.value) and key in str(err.value)
