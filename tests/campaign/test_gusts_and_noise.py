"""Gusts tabulated once (simulate and the rollout fly the same gust) and the rollout's noise tables."""

import math
from dataclasses import replace

import numpy as np

from px4_smc.gains import gain_path, load_gains, make_controller
from px4_smc.model.wind import WindModel, gust_step, gust_table
from px4_smc.params import WindParams
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate
from px4_smc.tuning import rollout as R


def _gust_model(dev=(0.7, 0.3, 0.1), tc=1.0):
    return WindModel(WindParams(north=1.0, east=0.0, down=0.0, north_dev=dev[0], east_dev=dev[1], down_dev=dev[2],
                                gust_time_constant=tc))


def test_gust_table_is_the_step_by_step_gauss_markov_recursion():
    """gust_step repeated from the same generator (row k+1 = a row k + sqrt(1 - a^2) dev n_k), bit for bit."""
    m, dt, n = _gust_model(), 1e-3, 5000
    rng = np.random.default_rng(3)
    g, ref = np.zeros(3), []
    for _ in range(n):  # what the fake vehicle does, one step at a time
        ref.append(g)
        g = gust_step(g, dt, m, rng)
    got = gust_table(m, n, dt, np.random.default_rng(3))
    assert np.array_equal(got, np.array(ref))
    assert np.array_equal(gust_table(m, n, dt, np.random.default_rng(3), R._GUST_RECURSION), got)  # compiled


def test_gust_table_stationary_std_is_the_table3_deviation():
    """Over 2000 correlation times the std per axis is the deviation (within 6 % here, ~4 sigma)."""
    m = _gust_model(tc=0.05)
    g = gust_table(m, 100_000, 1e-3, np.random.default_rng(1))
    assert np.allclose(g.std(axis=0), m.deviation, rtol=0.06)


def test_rollout_flies_the_gust_simulate_flies(cfg):
    """Truth, a gusty steady wind: the compiled rollout equals simulate within 1e-9 (the same gust table)."""
    wcfg = replace(cfg, wind=replace(cfg.wind, north=3.0, east=-1.0, north_dev=1.0, east_dev=0.5, down_dev=0.2))
    sc = load_scenario("step")
    loaded = load_gains(gain_path("smc", "tuned"), "smc")
    ref = simulate(sc, make_controller(loaded, wcfg), wcfg, estimator="truth", seed=7, duration=18.0,
                   compiled_plant=False)
    fast = R.fly(R.prepare_flight(sc, wcfg, 18.0, seed=7), "smc", loaded.gains)
    assert fast.state.shape == ref.state.shape and not ref.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    moved = R.fly(R.prepare_flight(sc, wcfg, 18.0, seed=8), "smc", loaded.gains)
    assert np.max(np.abs(moved.state[:, 0:2] - ref.state[:, 0:2])) > 1e-3  # another seed, another gust


def test_white_noise_table_unchanged_and_gauss_markov_has_its_std_and_correlation():
    white = R.NoiseSpec()
    assert np.array_equal(R.noise_table(white, 400, 0.004, 5),
                          np.random.default_rng(5).standard_normal((400, 12)) * white.vector())
    spec = R.NoiseSpec(position=0.2, velocity=0.0, attitude=0.01, rates=0.05, position_tau=0.4, rates_tau=0.02)
    dt, n = 0.004, 200_000
    nz = R.noise_table(spec, n, dt, 2)
    assert np.all(nz[:, 3:6] == 0.0)
    for col, std, tau in ((0, 0.2, 0.4), (10, 0.05, 0.02), (7, 0.01, 0.0)):
        x = nz[:, col]
        rho = float(x[1:] @ x[:-1]) / float(x @ x)
        a = math.exp(-dt / tau) if tau else 0.0
        assert abs(x.std() / std - 1.0) < 0.05
        assert abs(rho - a) < 0.01  # lag-one autocorrelation of an AR(1) is a; white: 0
