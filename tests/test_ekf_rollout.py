"""The compiled rollout with the sensor chain and the EKF flies what simulate(estimator="ekf") flies.

Both run the same kernels (plant, law, sensors' readings, the EKF) and the same noise streams, so
the true states and the commands agree to rounding (measured: exactly, on these flights); the
tolerance is the fast rollout's usual 1e-9.
"""

import dataclasses

import numpy as np
import pytest

from px4_smc.gains import gain_path, load_gains, make_controller
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate
from px4_smc.tuning import rollout as R

pytestmark = pytest.mark.skipif(not R.numba_available(), reason="numba not installed")


def _both(cfg, seed, duration):
    from px4_smc.tuning import ekf_rollout as E

    sc = load_scenario("step")
    lg = load_gains(gain_path("smc", "tuned"))
    fast = E.fly_ekf(R.prepare_flight(sc, cfg, duration, seed=seed), "smc", lg.gains, cfg, seed)
    ref = simulate(sc, make_controller(lg, cfg), cfg, estimator="ekf", seed=seed, duration=duration)
    return fast, ref


def test_step_with_table1_sensors_equals_simulate(cfg):
    fast, ref = _both(cfg, seed=3, duration=8.0)
    assert fast.state.shape == ref.state.shape and not fast.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9
    # the estimate is not the truth: the loop did fly on the EKF (a few cm of error)
    err = np.abs(ref.estimate[:, 0:3] - ref.state[:, 0:3]).max()
    assert 1e-3 < err < 0.2


def test_sampled_plant_wind_gusts_biases_and_gps_noise_equal_simulate(cfg):
    sn = dataclasses.replace(cfg.sensors, accel_noise=0.1, gps_pos_noise=0.2, gps_vel_noise=0.05, gyro_bias=0.004,
                             accel_bias=0.05, gyro_bias_walk=1e-4, accel_bias_walk=1e-3, gps_delay=0.2)
    wind = dataclasses.replace(cfg.wind, north=3.0, east=-2.0, north_dev=1.0, east_dev=0.5)
    c = dataclasses.replace(cfg, sensors=sn, wind=wind,
                            plant_overrides=(("mass", cfg.vehicle.mass * 1.2), ("Jz", cfg.vehicle.Jz * 0.8)))
    fast, ref = _both(c, seed=11, duration=6.0)
    assert fast.state.shape == ref.state.shape and not fast.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9


def test_refuses_the_px4_structure(cfg):
    from px4_smc.tuning import ekf_rollout as E

    prep = R.prepare_flight(load_scenario("step"), cfg, 1.0, outer_delay=0.02)
    with pytest.raises(ValueError, match="paper's structure"):
        E.fly_ekf(prep, "smc", load_gains(gain_path("smc", "tuned")).gains, cfg, 0)


def test_refuses_a_magnetometer_apart_from_the_imu(cfg):
    """The compiled sensor chain samples the magnetometer with every IMU sample; a mag_rate is refused, not
    flown at the wrong rate."""
    from px4_smc.tuning import ekf_rollout as E

    c = dataclasses.replace(cfg, sensors=dataclasses.replace(cfg.sensors, mag_rate=50.0))
    prep = R.prepare_flight(load_scenario("step"), c, 1.0)
    with pytest.raises(ValueError, match="mag_rate"):
        E.ekf_inputs(prep, c, 0)
