"""The adaptive SMC (px4_smc.control.asmc): its adaptation law, its reuse of the SMC, its kernels."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from px4_smc.control import asmc as A
from px4_smc.control import smc as S
from px4_smc.gains import gain_path, load_gains, make_controller
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate
from px4_smc.tuning import rollout as R

EPS, LEAK, DT = 0.5, 0.8, 0.004


def test_gain_grows_outside_the_layer_by_rate_dt():
    """|s| > epsilon: k + dt * gamma |s| exactly, while inside the bounds."""
    k = A.adapt_gain(0.3, 2.0, 1.5 * 2.0, EPS, LEAK, 0.1, 5.0, DT)
    assert k == pytest.approx(0.3 + DT * 1.5 * 2.0, rel=1e-15)
    k = A.adapt_gain(0.3, -2.0, 1.5 * 2.0, EPS, LEAK, 0.1, 5.0, DT)  # the sign of s does not matter
    assert k == pytest.approx(0.3 + DT * 3.0, rel=1e-15)


def test_gain_decays_inside_the_layer_geometrically_to_its_floor():
    """|s| <= epsilon: k - k_lo shrinks by (1 - leak dt) per step, whatever the rate outside would be."""
    k, lo = 4.0, 0.1
    for n in range(1, 2001):
        k = A.adapt_gain(k, 0.4 * (-1) ** n, 100.0, EPS, LEAK, lo, 5.0, DT)
        assert k >= lo
    assert k - lo == pytest.approx((4.0 - lo) * (1 - LEAK * DT) ** 2000, rel=1e-9)
    # 8 s inside: within 0.2 % of the floor (exp(-0.8 * 8) = 0.0017)
    assert k - lo < 0.002 * (4.0 - lo)
    # no leakage: it holds
    assert A.adapt_gain(2.0, 0.1, 100.0, EPS, 0.0, lo, 5.0, DT) == 2.0


def test_gain_stays_within_its_bounds_for_any_surface():
    rng = np.random.default_rng(1)
    lo, hi = 0.05, 0.4
    k = lo
    seen = []
    for s in rng.normal(0.0, 1.0, 20000) * rng.choice([0.1, 10.0], 20000):
        k = A.adapt_gain(k, s, 3.0 * abs(s), EPS, LEAK, lo, hi, DT)
        seen.append(k)
    seen = np.array(seen)
    assert seen.min() >= lo and seen.max() <= hi
    assert seen.max() == hi and seen.min() == lo  # both bounds are reached: the projection is active
    # a long excursion outside pins it to the ceiling, never beyond
    for _ in range(1000):
        k = A.adapt_gain(k, 3.0, 3.0 * 3.0, EPS, LEAK, lo, hi, DT)
    assert k == hi


@pytest.fixture(scope="module")
def tuned():
    return load_gains(gain_path("asmc", "tuned"), "asmc")


def test_pinned_at_its_ceilings_the_asmc_is_the_smc(cfg):
    """Floors 1 (reaching and attitude gains at Table 7's values) and no extra switching gain: the ASMC
    flies the SMC's flight to the last bit; it calls the SMC's laws, it does not re-state them."""
    smc = load_gains(gain_path("smc", "tuned"), "smc").gains
    pinned = A.AsmcGains(**{f.name: getattr(smc, f.name) for f in dataclasses.fields(smc)},
                         c_floor=1.0, k_floor=1.0, k_xy_max=0.0, k_z_max=0.0)
    sc = load_scenario("tuning")
    a = simulate(sc, A.asmc_controller(pinned, cfg.vehicle, cfg.home.gravity), cfg, estimator="truth", duration=4.0)
    b = simulate(sc, S.smc_controller(smc, cfg.vehicle, cfg.home.gravity), cfg, estimator="truth", duration=4.0)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.tau, b.tau)
    assert A._smc_position_core is S._smc_position_core and A._smc_attitude_core is S._smc_attitude_core


def test_gains_adapt_in_a_step_and_stay_bounded(cfg, tuned):
    """x/y step at 15 s (noise-free): the gains rise from their floors while |s| is outside the layer, fall
    back by leakage once inside, and never leave [floor, ceiling]."""
    g = tuned.gains
    r = simulate(load_scenario("step"), make_controller(tuned, cfg), cfg, estimator="truth", duration=30.0)
    o, t = r.outputs, r.t
    assert np.all((o["ch_x"] >= g.c_floor * g.c_x - 1e-12) & (o["ch_x"] <= g.c_x + 1e-12))
    assert np.all((o["kh_x"] >= 0.0) & (o["kh_x"] <= g.k_xy_max + 1e-12))
    assert np.all((o["k5_phi"] >= g.k_floor * g.k5 - 1e-12) & (o["k5_phi"] <= g.k5 + 1e-12))
    assert np.all((o["k7_psi"] >= g.k_floor * g.k7 - 1e-12) & (o["k7_psi"] <= g.k7 + 1e-12))
    before = (t > 12.0) & (t < 15.0)  # hovering at 20 m: inside the layer, on the floors
    assert np.allclose(o["ch_x"][before], g.c_floor * g.c_x, rtol=1e-3)
    assert np.all(np.abs(o["s_x"][before]) < g.epsilon)
    peak = np.argmax(o["ch_x"])
    assert 15.0 <= t[peak] < 17.0 and o["ch_x"][peak] > 0.9 * g.c_x  # the step drives it to its ceiling
    # after the step, inside the layer, it decays as exp(-leak t) toward its floor
    late = np.flatnonzero(t >= 25.0)[0]
    inside_since = t[np.flatnonzero(np.abs(o["s_x"]) > g.epsilon)[-1]]
    excess = (o["ch_x"][late] - g.c_floor * g.c_x) / (g.c_x - g.c_floor * g.c_x)
    assert excess <= np.exp(-g.leak * (t[late] - inside_since)) * 1.01 + 1e-9


def test_compiled_rollout_is_the_asmc_law(cfg, tuned):
    """The PSO's compiled loop runs the same kernels: the readable loop's trajectory within 1e-9
    (force_x: the disturbance switches on at 20 s)."""
    for name, duration in (("tuning", 3.0), ("force_x", 21.0)):
        sc = load_scenario(name)
        ref = simulate(sc, make_controller(tuned, cfg), cfg, estimator="truth", duration=duration,
                       compiled_plant=False)
        fast = R.fly(R.prepare_flight(sc, cfg, duration), "asmc", tuned.gains)
        assert fast.state.shape == ref.state.shape and not fast.diverged
        assert np.max(np.abs(fast.state - ref.state)) < 1e-9
        assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9
    assert R.CONTROLLER_KERNELS["asmc"][0] is A._asmc_kernel


def test_the_section_2_2_conditions_are_checked_as_for_the_smc(cfg, tuned, tmp_path):
    from px4_smc.config import ConfigError

    bad = dataclasses.replace(tuned, gains=dataclasses.replace(tuned.gains, k2=2 * tuned.gains.a1))
    with pytest.raises(ConfigError, match="a1 = k2"):
        make_controller(bad, cfg)
    f = tmp_path / "asmc.yaml"
    f.write_text("controller: asmc\ngains: {a1: 1, a2: 1, k2: 1, b1x: 0, b2x: 0, b1y: 0, b2y: 0, c_x: 1, c_y: 1, "
                 "b3: 0, b4: 0, a3: 8, k5: 0.05, k6: 0.02, a4: 2, k7: 0.5, k8: 0.09, k4: 0.3, c_floor: 1.5}\n")
    with pytest.raises(ConfigError, match="c_floor"):
        load_gains(f)


def test_the_node_builds_the_asmc_outer_law(cfg, tuned):
    """px4_smc.offboard.laws builds it from the registry, as for the SMC, and it steps on a hover."""
    from px4_smc.control.base import Setpoint
    from px4_smc.estimate import estimate_from_state
    from px4_smc.model.dynamics import initial_state
    from px4_smc.offboard.laws import build_position_law
    from px4_smc.offboard.profile import load_profile

    law = build_position_law("asmc", tuned, cfg, load_profile("paper"))
    assert isinstance(law, A.AsmcPositionLaw)
    est = estimate_from_state(0.0, initial_state((0.0, 0.0, -5.0)))
    target, state, out = law.step(law.initial_state(), est, Setpoint(position=(1.0, 0.0, -5.0)), 0.01)
    # 1 m short in x (e = -1 m, s = -a1): the law tilts to accelerate north, at the floor reaching gain
    assert state.started and out["ch_x"] == pytest.approx(tuned.gains.c_floor * tuned.gains.c_x)
    assert target.euler[1] < 0.0 and abs(target.euler[0]) < 1e-9
    assert state.gains[3] > out["ch_x"]  # |s| = a1 > epsilon: the next step's reaching gain is higher


def test_simulate_json_carries_the_chattering_measures(capsys):
    """`px4-smc simulate --controller asmc --json`: the law flies from the command line, and the flight's
    extras hold the three chattering measures."""
    import json

    from px4_smc.cli import main

    assert main(["simulate", "step", "--controller", "asmc", "--estimator", "truth", "--duration", "6",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ex = out["extras"]
    assert out["controller"] == "asmc" and not ex["diverged"]
    # the z step at 5 s moves tau_T: some variation, and the vehicle sat on the ground (tau_T = 1) before it
    assert ex["tau_total_variation_per_s"] > 0 and ex["tilt_cmd_total_variation_deg_s"] >= 0
    assert 0.0 < ex["time_at_limit_share"] < 1.0
