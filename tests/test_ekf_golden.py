"""The compiled estimator gives the numbers of the plain-Python one it replaced (issues 15, 17).

``tests/data/ekf_golden_6c005b5.npz`` was written by ``scripts/make_ekf_golden.py`` with the
estimator of commit 6c005b5 (numpy matrix products, before the kernels), with 5f70300 and dd4b54d's smc.py (the SMC x/y
laws on the model's thrust, which the closed-loop flight flies) applied onto it; the flights are those
of ``tests/ekf_golden.py``. Only the order of the sums in the covariance products differs, so the
estimates agree to rounding, far inside 1e-9 (m, m/s, rad) on these flights.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import ekf_golden  # noqa: E402

GOLDEN = HERE / "data" / "ekf_golden_6c005b5.npz"


@pytest.fixture(scope="module")
def golden():
    with np.load(GOLDEN) as d:
        assert str(d["commit"]).startswith("6c005b5")
        return {k: d[k] for k in ekf_golden.RUNS}


@pytest.mark.parametrize("run", ["open_loop", "gated"])
def test_estimator_equals_the_plain_python_one(cfg, golden, run):
    got, ref = ekf_golden.RUNS[run](cfg), golden[run]
    assert got.shape == ref.shape
    # the counts (fused gps / baro / mag, dropped, rejected by the gate) are equal
    assert np.array_equal(got[:, -5:], ref[:, -5:])
    if run == "gated":
        assert ref[-1, -1] > 100  # the gate did reject measurements
    else:
        assert ref[-1, 0] > 60.0  # the output predictor re-based its origin
    # estimate, horizon state, biases: absolute (their units: m, m/s, rad, rad/s, m/s^2)
    assert np.abs(got[:, :-20] - ref[:, :-20]).max() < 1e-9
    # the filter's sigmas, relative
    s, s0 = got[:, -20:-5], ref[:, -20:-5]
    assert np.abs(s - s0).max() < 1e-9 * np.abs(s0).max()


def test_closed_loop_simulate_with_the_ekf_equals_the_plain_python_one(cfg, golden):
    got, ref = ekf_golden.closed_loop(cfg), golden["closed_loop"]
    assert got.shape == ref.shape
    assert np.abs(got - ref).max() < 1e-9
