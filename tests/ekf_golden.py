"""Test helper: seeded flights through the estimator, recorded for the golden comparison.

Used by ``tests/test_ekf_golden.py`` (the estimator of this checkout) and by
``scripts/make_ekf_golden.py`` (which wrote ``tests/data/ekf_golden_6c005b5.npz`` with the
plain-Python estimator of commit 6c005b5). Only API that exists at that commit is used.

Three runs:

* ``open_loop``: the sensors of Tables 1-2 (with GPS noise and IMU biases added) on an
  analytic trajectory (circles, rolling and yawing; the body rates are the kinematic ones of
  the Euler angles), 64 s so the output predictor re-bases its origin; the estimator starts
  from the true state. Independent of the plant and the laws.
* ``gated``: the same trajectory, 12 s, no delay compensation, a 2-sigma innovation gate
  (so measurements are rejected), no bias estimation, start from the first samples.
* ``closed_loop``: ``simulate(step, smc tuned, estimator="ekf", seed=3)`` for 6 s (depends on the
  plant and the SMC as well).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: a row every this many IMU samples (open loop), control steps (closed loop): a small file
DT = 1e-3
EVERY_CONTROL = 25


def analytic_state(t: float) -> tuple[np.ndarray, np.ndarray]:
    """The true state (12) and its derivative (12) at ``t`` (s) of the open-loop trajectory."""
    w1, w2, w3 = 0.5, 0.37, 0.8
    s = np.zeros(12)
    d = np.zeros(12)
    s[0], d[0], a0 = 3.0 * math.sin(w1 * t), 3.0 * w1 * math.cos(w1 * t), -3.0 * w1 * w1 * math.sin(w1 * t)
    s[1], d[1], a1 = 2.0 * math.cos(w2 * t), -2.0 * w2 * math.sin(w2 * t), -2.0 * w2 * w2 * math.cos(w2 * t)
    s[2], d[2], a2 = -5.0 - math.sin(w3 * t), -w3 * math.cos(w3 * t), w3 * w3 * math.sin(w3 * t)
    s[3:6], d[3:6] = d[0:3], (a0, a1, a2)
    phi, dphi = 0.2 * math.sin(1.3 * t), 0.26 * math.cos(1.3 * t)
    th, dth = 0.15 * math.sin(0.9 * t + 0.4), 0.135 * math.cos(0.9 * t + 0.4)
    psi, dpsi = 0.3 + 0.4 * math.sin(0.2 * t), 0.08 * math.cos(0.2 * t)
    s[6:9], d[6:9] = (phi, th, psi), (dphi, dth, dpsi)
    # ZYX kinematics: body rates of the Euler angle rates
    s[9] = dphi - dpsi * math.sin(th)
    s[10] = dth * math.cos(phi) + dpsi * math.sin(phi) * math.cos(th)
    s[11] = -dth * math.sin(phi) + dpsi * math.cos(phi) * math.cos(th)
    return s, d


def _row(est) -> np.ndarray:
    e = est.estimate()
    th, q, v, p = est.horizon_state
    bg, ba = est.biases
    sd = est.std()
    return np.concatenate([[e.t], e.position, e.velocity, e.euler, e.rates, [th], q, v, p, bg, ba,
                           sd["position"], sd["velocity"], sd["attitude"], sd["gyro_bias"], sd["accel_bias"],
                           [est.fused["gps"], est.fused["baro"], est.fused["mag"], est.dropped,
                            est._ekf.rejected]])


def _open(cfg, seconds: float, seed: int, start_known: bool, every: int, **overrides) -> np.ndarray:
    from px4_smc.estimation import Estimator
    from px4_smc.model.sensors import SensorSuite

    sensors = dataclasses.replace(cfg.sensors, gps_pos_noise=0.05, gps_vel_noise=0.03, gyro_bias=0.004,
                                  accel_bias=0.05)
    c = dataclasses.replace(cfg, sensors=sensors)
    suite = SensorSuite.from_config(c, seed=seed)
    s0, _ = analytic_state(0.0)
    est = Estimator.from_config(c, initial_state=s0 if start_known else None, **overrides)
    rows, n_imu = [], 0
    for i in range(int(round(seconds / DT))):
        s, d = analytic_state(i * DT)
        for smp in suite.update(i * DT, s, d):
            est.update(smp)
            if type(smp).__name__ == "ImuSample" and est.initialised:
                n_imu += 1
                if n_imu % every == 0:
                    rows.append(_row(est))
    return np.array(rows)


def open_loop(cfg) -> np.ndarray:
    """Rows of the ``open_loop`` run (see the module docstring)."""
    return _open(cfg, 64.0, seed=5, start_known=True, every=125)


def gated(cfg) -> np.ndarray:
    """Rows of the ``gated`` run."""
    return _open(cfg, 12.0, seed=6, start_known=False, every=50, delay_compensation=False, innovation_gate=2.0,
                 estimate_biases=False)


def closed_loop(cfg) -> np.ndarray:
    """``[t, state (12), estimate (12)]`` at the control rate of the ``closed_loop`` run."""
    from px4_smc.gains import gain_path, load_gains, make_controller
    from px4_smc.scenarios import load_scenario
    from px4_smc.simulate import simulate

    ctl = make_controller(load_gains(gain_path("smc", "tuned")), cfg)
    r = simulate(load_scenario("step"), ctl, cfg, estimator="ekf", seed=3, duration=6.0)
    return np.column_stack([r.t, r.state, r.estimate])[::EVERY_CONTROL]


RUNS = {"open_loop": open_loop, "gated": gated, "closed_loop": closed_loop}
