"""The vehicle that flies (``plant``) apart from what the laws believe (``vehicle``, Table 5)."""

import numpy as np
import pytest

from px4_smc.config import ConfigError, load_config
from px4_smc.gains import gain_path, load_gains, make_controller
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate


def test_plant_overrides_leave_the_laws_model_alone():
    cfg = load_config(sets=["plant.mass=1.0"])
    assert cfg.plant.mass == 1.0 and cfg.vehicle.mass == load_config().vehicle.mass
    assert cfg.plant.Jx == cfg.vehicle.Jx  # only what was set differs
    assert load_config().plant == load_config().vehicle  # no override: the plant is the model


@pytest.mark.parametrize("item, key", [("plant.mass=-1", "plant.mass"), ("plant.wingspan=2", "plant.wingspan")])
def test_bad_plant_keys_are_named(item, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(sets=[item])


def test_a_heavier_vehicle_is_held_by_the_z_observer_with_the_weight_the_model_lacks():
    """Shipped gains, Table 5 model, plant 25 % heavier (0.8 -> 1.0 kg): the z observer (eq. 37-43) reads
    the missing weight. In hover the plant needs T = m_p g; the law's model predicts from that thrust an
    acceleration g - m_p g / m_model, so the disturbance it estimates is g (m_p / m_model - 1) = 0.25 g
    in magnitude, and the altitude still reaches its setpoint."""
    base = load_config()
    cfg = load_config(sets=[f"plant.mass={base.vehicle.mass * 1.25}"])
    ctl = make_controller(load_gains(gain_path("smc", "tuned")), cfg)
    sc = load_scenario("step")
    res = simulate(sc, ctl, cfg, estimator="truth", duration=14.0)  # z steps at 5 s, x/y only at 15 s
    t = res.t
    hold = (t > 12.0) & (t < 14.0)
    d_z = np.asarray(res.outputs["d_z"])[hold]
    expect = base.home.gravity * (1.25 - 1.0)
    assert abs(np.mean(np.abs(d_z)) - expect) < 0.02 * expect, (np.mean(d_z), expect)
    z_err = res.state[hold, 2] - res.setpoint[hold, 2]
    assert np.max(np.abs(z_err)) < 0.02 * 20.0  # within the 2 % band of the 20 m climb
    nominal = simulate(sc, make_controller(load_gains(gain_path("smc", "tuned")), base), base, estimator="truth",
                       duration=14.0)
    assert np.mean(np.abs(np.asarray(nominal.outputs["d_z"])[hold])) < 0.05 * expect  # nothing to read there


def test_the_compiled_rollout_flies_the_plant_with_the_laws_model_as_simulate_does():
    """The PSO's compiled loop gives the law its model and the RK4 the plant, as ``simulate``: the same
    flight within 1e-9 for a 25 % heavier plant, and not the flight of a law that knew the mass."""
    from px4_smc.tuning.rollout import fly, prepare_flight

    loaded = load_gains(gain_path("smc", "tuned"))
    sc = load_scenario("step")
    heavy = load_config(sets=["plant.mass=1.0"])
    prep = prepare_flight(sc, heavy, 8.0)
    fast = fly(prep, "smc", loaded.gains)
    ref = simulate(sc, make_controller(loaded, heavy), heavy, estimator="truth", duration=8.0)
    n = min(len(fast.t), len(ref.t))
    assert np.max(np.abs(fast.state[:n] - ref.state[:n])) < 1e-9
    nominal = fly(prepare_flight(sc, load_config(), 8.0), "smc", loaded.gains)
    assert np.max(np.abs(nominal.state[:n, 2] - fast.state[:n, 2])) > 1e-3  # the plant did change
