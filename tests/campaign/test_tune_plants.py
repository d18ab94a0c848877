"""px4-smc tune --plants: every particle also flies sampled plants of a campaign spec."""

import json

import numpy as np
import pytest

from px4_smc.campaign.flight import draw_sample, tuning_flights
from px4_smc.campaign.spec import spec_from_mapping
from px4_smc.config import ConfigError
from px4_smc.tuning import rollout as R
from px4_smc.tuning.run import load_checkpoint, tune
from px4_smc.tuning.score import pso_flight_score
from px4_smc.tuning.space import load_space

SPACE = """controller: smc
scenario: tuning
duration: 3.0
fixed: {epsilon: 0.5, k1: 0.001, k3: 0.1, k_ob: 5.0, b1x: 0.74, b2x: 1.43, b1y: 0.59, b2y: 1.09,
        b4: 0.02, k5: 0.04, k7: 0.31}
bounds: {a1: [0.5, 10.0], a2: [0.5, 20.0], c_x: [0.01, 5.0], c_y: [0.01, 5.0], b3: [0.0, 10.0],
         a3: [1.0, 30.0], a4: [0.5, 15.0]}
"""
PLANTS = {"name": "p", "samples": 100, "seed": 1, "scenarios": ["tuning"], "duration": 3.0,
          "controllers": ["smc"], "estimator": "ekf-like",
          "parameters": {"mass": {"uniform": [0.8, 1.2]}, "gust": {"uniform": [0.0, 1.0]}}}


def test_tuning_flights_are_the_campaign_flights_of_other_samples(cfg):
    spec = spec_from_mapping(PLANTS)
    fl = tuning_flights(spec, 2, seed=77)
    assert len(fl) == 2 and all(d == 3.0 for _, d in fl)
    other = spec_from_mapping({**PLANTS, "seed": 77})
    for i, (prep, _) in enumerate(fl):
        s = draw_sample(other, i)
        assert prep.vp[R._dyn.VP_M] == pytest.approx(cfg.vehicle.mass * s.get("mass", 1.0))  # the sampled plant
        assert prep.law_vp[R._dyn.VP_M] == cfg.vehicle.mass  # the law keeps Table 5
        assert prep.env_tab.shape[0] == prep.n_phys  # the gust, tabulated
    assert dict(draw_sample(spec, 0).values) != dict(draw_sample(other, 0).values)


def test_a_particle_scores_the_sum_over_the_sampled_plants_and_resume_checks_them(cfg, tmp_path):
    """One iteration (the seeded initial swarm): each particle's score is its score without the plants
    plus its eq. (45) score on each sampled plant, flown by hand; a resume with other plants is refused."""
    p = tmp_path / "s.yaml"
    p.write_text(SPACE)
    space = load_space(p)
    more = tuning_flights(spec_from_mapping(PLANTS), 2, seed=5)
    kw = dict(particles=3, iterations=1, seed=4, executor="serial")
    base = tune(space, cfg, **kw)
    res = tune(space, cfg, **kw, more_flights=more, more_meta={"samples": 2, "seed": 5},
               checkpoint_dir=tmp_path / "ck")
    assert np.array_equal(res.state.pbest, base.state.pbest)
    for i, x in enumerate(res.state.pbest):
        gk = R.pack_gains("smc", space.gains(x, cfg.vehicle))
        extra = 0.0
        for prep, dur in more:
            r = R.fly(prep, "smc", gk)
            extra += pso_flight_score(r.t, r.state, r.setpoint, prep.scenario, r.diverged, dur,
                                      space.weighting).total
        assert res.state.pbest_score[i] == pytest.approx(base.state.pbest_score[i] + extra, rel=1e-12)
    assert load_checkpoint(tmp_path / "ck")[0]["more_flights"] == {"samples": 2, "seed": 5}
    with pytest.raises(ConfigError, match="more_flights"):
        tune(space, cfg, **kw, more_flights=more, more_meta={"samples": 2, "seed": 6},
             checkpoint_dir=tmp_path / "ck", resume=True)
