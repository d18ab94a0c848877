"""The shipped tuned gains on the step scenario (issue 4's targets), with Table 1 noise through the EKF.

A regression guard on the artefact in configs/gains: a change to a law, the
plant, the estimator or the metrics that costs the tuned SMC its step
performance fails here, not first in docs/results.md. The physical bounds of
:mod:`px4_smc.report` are checked against the same flights: nothing may
settle faster than the vehicle can.
"""

from __future__ import annotations

import pytest

from px4_smc.report import Job, min_time_climb, min_time_yaw, run_job


def _run(controller: str) -> dict:
    r = run_job(Job(scenario="step", controller=controller, gains="tuned", estimator="ekf", seed=0, out=""))
    assert not r["extras"]["diverged"]
    return r


@pytest.fixture(scope="module")
def flights():
    return {c: _run(c) for c in ("smc", "pid-position", "pid-rate", "asmc")}


@pytest.fixture(scope="module")
def step(flights):
    return {c: r["axes"] for c, r in flights.items()}


@pytest.mark.parametrize("controller", ["smc", "asmc"])
def test_tuned_smc_reaches_the_xy_and_z_targets(step, cfg, controller):
    """Issue 4's step targets, for the SMC and the adaptive SMC (the same surfaces)."""
    smc = step[controller]
    for ax in ("x", "y"):
        assert smc[ax]["overshoot_pct"] <= 4.5 and smc[ax]["settling_time_s"] <= 2.4, (ax, smc[ax])
    assert smc["z"]["overshoot_pct"] <= 3.1
    assert smc["z"]["settling_time_s"] <= 1.3 * min_time_climb(cfg)
    assert smc["yaw"]["overshoot_pct"] <= 0.5


def test_nothing_settles_faster_than_the_vehicle_can(step, cfg):
    climb, turn = min_time_climb(cfg), min_time_yaw(cfg)
    for c, axes in step.items():
        assert axes["z"]["settling_time_s"] >= climb, c
        assert axes["yaw"]["settling_time_s"] >= turn, c


def test_tuned_smc_beats_both_tuned_pids_on_every_axis(step):
    for ax in ("x", "y", "z", "yaw"):
        for key in ("overshoot_pct", "settling_time_s"):
            s = step["smc"][ax][key]
            assert all(s < step[p][ax][key] for p in ("pid-position", "pid-rate")), (ax, key)


def test_adaptive_smc_chatters_less_than_the_smc(flights):
    """Issue 18 on the step (EKF): the tau_* total variation at least 30 % below the tuned SMC's, the
    commanded tilt's below it (the 30 % is not reached there: docs/adaptive-smc.md, Results)."""
    smc, asmc = flights["smc"]["extras"], flights["asmc"]["extras"]
    assert asmc["tau_total_variation_per_s"] <= 0.7 * smc["tau_total_variation_per_s"]
    assert asmc["tilt_cmd_total_variation_deg_s"] < smc["tilt_cmd_total_variation_deg_s"]
    for r in flights.values():  # every controller's flight carries the chattering measures
        ex = r["extras"]
        assert ex["tilt_cmd_total_variation_deg_s"] > 0 and ex["tau_total_variation_per_s"] > 0
        assert 0.0 <= ex["time_at_limit_share"] <= 1.0
