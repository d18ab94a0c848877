"""One controller interface: a law in a file px4_smc never names is registered, loaded and flown."""

from __future__ import annotations

import pytest

from px4_smc import gains as G
from px4_smc.metrics import axis_metrics
from px4_smc.offboard.laws import build_position_law
from px4_smc.offboard.profile import load_profile
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate


@pytest.fixture
def pd_registered(monkeypatch):
    monkeypatch.setitem(G._REGISTRY, "pd", ("example_law", "PdGains", "pd_controller"))
    yield


def test_registering_twice_or_an_empty_name_is_refused():
    with pytest.raises(ValueError, match="new name"):
        G.register_controller("smc", "x", "y", "z")
    with pytest.raises(ValueError, match="new name"):
        G.register_controller("", "x", "y", "z")


def test_a_new_law_flies_the_step_in_process_and_in_the_node(pd_registered, tmp_path, cfg):
    f = tmp_path / "pd.yaml"
    f.write_text("controller: pd\nsource: example\ngains: {kp: 2.0, kd: 2.8}\n")
    loaded = G.load_gains(f)
    assert "pd" in G.controllers() and loaded.gains.kd == 2.8
    sc = load_scenario("step")
    r = simulate(sc, G.make_controller(loaded, cfg), cfg, estimator="truth", duration=30.0)
    assert not r.diverged
    x = axis_metrics(r.t, r.state[:, 0], r.setpoint[:, 0], 15.0)
    # PD with kp = 2, kd = 2.8: wn = 1.414 rad/s, zeta = 0.99; critically damped, the 2 % band is reached at
    # (1 + wn t) exp(-wn t) = 0.02, wn t = 5.83: 4.12 s, no overshoot (the attitude loop and tilt limit add little)
    assert x["settling_time_s"] == pytest.approx(5.834 / 2 ** 0.5, rel=0.1)
    assert x["overshoot_pct"] < 1.0
    # the offboard node builds its outer loop from the same registry
    law = build_position_law("pd", loaded, cfg, load_profile("paper"))
    assert law.name == "pd"
    with pytest.raises(Exception, match="gains for smc"):
        G.load_gains(f, "smc")
