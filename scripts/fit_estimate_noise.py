"""Measure the estimate error of ``simulate --estimator ekf`` as Gauss-Markov noise groups.

Flies the step scenario with the tuned SMC and the Table 1 sensor chain + EKF for a few seeds and
prints, per group (position, velocity, attitude, rates), the RMS std of estimate - truth over the
group's three components and the correlation time of their mean lag-one autocorrelation at the
control rate, tau = -dt / ln(rho1): the numbers of ``NoiseSpec.ekf_like()`` (the campaigns'
``estimator: ekf-like``). The first 2 s (the filter's start) are left out.

    python scripts/fit_estimate_noise.py [--seeds 1 2 3 4] [--scenario step]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from px4_smc.config import load_config  # noqa: E402
from px4_smc.gains import gain_path, load_gains, make_controller  # noqa: E402
from px4_smc.scenarios import load_scenario  # noqa: E402
from px4_smc.simulate import simulate  # noqa: E402
from px4_smc.tuning.rollout import NoiseSpec  # noqa: E402

GROUPS = ("position", "velocity", "attitude", "rates")


def estimate_error(scenario: str, seed: int, skip_s: float = 2.0) -> tuple[np.ndarray, float]:
    """(estimate - truth) after ``skip_s`` of one ekf flight (angles wrapped), and the control step (s)."""
    cfg = load_config()
    ctl = make_controller(load_gains(gain_path("smc", "tuned"), "smc"), cfg)
    r = simulate(load_scenario(scenario), ctl, cfg, estimator="ekf", seed=seed)
    e = r.estimate - r.state
    e[:, 6:9] = (e[:, 6:9] + math.pi) % (2 * math.pi) - math.pi
    return e[r.t > skip_s], float(r.t[1] - r.t[0])


def fit(errors: list[np.ndarray], dt: float) -> NoiseSpec:
    """Per group: RMS std and tau from the mean lag-one autocorrelation (over seeds and components)."""
    vals = {}
    for g, name in enumerate(GROUPS):
        stds, rhos = [], []
        for e in errors:
            for i in range(3 * g, 3 * g + 3):
                x = e[:, i] - e[:, i].mean()
                stds.append(float(x @ x) / x.size)
                rhos.append(float(x[1:] @ x[:-1]) / float(x @ x))
        rho = float(np.mean(rhos))
        vals[name] = math.sqrt(float(np.mean(stds)))
        vals[f"{name}_tau"] = -dt / math.log(rho) if 0.0 < rho < 1.0 else 0.0
    return NoiseSpec(**vals)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--scenario", default="step")
    args = ap.parse_args()
    errors, dt = [], 0.0
    for s in args.seeds:
        e, dt = estimate_error(args.scenario, s)
        errors.append(e)
    got = fit(errors, dt)
    ref = NoiseSpec.ekf_like()
    print(f"{'group':10s} {'std (measured)':>15s} {'tau s (measured)':>17s} {'ekf_like std':>13s} {'ekf_like tau':>13s}")
    for name in GROUPS:
        print(f"{name:10s} {getattr(got, name):15.4f} {getattr(got, name + '_tau'):17.4f} "
              f"{getattr(ref, name):13.4f} {getattr(ref, name + '_tau'):13.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
