"""The section 3 scenarios as data: references and their analytic feed-forward."""

import math

import numpy as np
import pytest

from px4_smc.config import ConfigError
from px4_smc.scenarios import list_scenarios, load_scenario, reference


def test_every_shipped_scenario_loads():
    names = list_scenarios()
    for n in ("step", "tuning", "ramp_x", "ramp_y", "ramp_z", "ramp_yaw", "flower", "force_x", "force_y",
              "force_z", "crosswind", "torque_roll", "torque_pitch", "torque_yaw"):
        assert n in names
        assert load_scenario(n).name == n


def test_step_timeline_of_3_1_1():
    sc = load_scenario("step")
    assert reference(sc, 4.999).position == (0.0, 0.0, 0.0)
    assert reference(sc, 5.0).position[2] == -20.0  # 20 m up, NED
    assert reference(sc, 14.99).position[:2] == (0.0, 0.0)
    assert reference(sc, 15.0).position == (4.0, 4.0, -20.0)
    assert reference(sc, 39.99).yaw == 0.0
    assert reference(sc, 40.0).yaw == pytest.approx(math.pi / 2)
    assert reference(sc, 40.0).velocity == (0.0, 0.0, 0.0)  # a step feeds nothing forward


def test_flower_feed_forward_is_the_derivative_of_the_reference():
    sc = load_scenario("flower")
    assert reference(sc, 30.0).position[:2] == pytest.approx((0.0, 0.0), abs=1e-12)
    h = 1e-5
    for t in np.linspace(31.0, 80.0, 23):
        p0, p1, pm = (np.array(reference(sc, tt).position[:2]) for tt in (t, t + h, t - h))
        v0 = np.array(reference(sc, t).velocity[:2])
        a0 = np.array(reference(sc, t).acceleration[:2])
        assert v0 == pytest.approx((p1 - pm) / (2 * h), abs=1e-6)
        v1, vm = (np.array(reference(sc, tt).velocity[:2]) for tt in (t + h, t - h))
        assert a0 == pytest.approx((v1 - vm) / (2 * h), abs=1e-6)
        # the printed formula
        x = 10 * math.cos(-0.125 * t + 3.75) * math.sin(0.25 * t - 7.5)
        y = 10 * math.sin(0.125 * t - 3.75) * math.sin(0.25 * t - 7.5)
        assert p0 == pytest.approx((x, y), abs=1e-12)


def test_ramp_rates_are_fed_forward_and_held_after_the_end():
    sc = load_scenario("ramp_x")
    r = reference(sc, 25.0)
    assert r.position[0] == pytest.approx(5.0) and r.velocity[0] == 0.5
    r = reference(sc, 40.0)
    assert r.position[0] == pytest.approx(10.0) and r.velocity[0] == 0.0
    yaw = load_scenario("ramp_yaw")
    assert reference(yaw, 24.0).yaw_rate == pytest.approx(math.radians(5.0))
    assert reference(yaw, 40.0).yaw == pytest.approx(math.radians(90.0))


def test_crosswind_profile_of_3_2_2():
    sc = load_scenario("crosswind")
    w = sc.wind
    assert w.at(17.9) == pytest.approx([0, 0, 0])
    assert w.at(18.5) == pytest.approx([1.5, 1.5, 0])  # ramped: 3 m/s per axis in 1 s
    # resultant rate 4.2426 m/s^2 as the paper says
    assert math.hypot(*(w.at(18.6) - w.at(18.4))[:2]) / 0.2 == pytest.approx(4.2426, rel=1e-4)
    assert w.at(54.0) == pytest.approx([21, 21, 0])
    assert w.at(62.5) == pytest.approx([0, 0, 0], abs=1e-9)


def test_disturbance_scenarios_carry_the_paper_magnitudes():
    assert load_scenario("force_x").disturbances.force.at(25.0) == pytest.approx([1, 0, 0])
    assert load_scenario("force_z").disturbances.force.at(25.0) == pytest.approx([0, 0, 10])
    assert load_scenario("torque_roll").disturbances.torque.at(25.0) == pytest.approx([5, 0, 0])
    assert load_scenario("torque_yaw").disturbances.torque.at(25.0) == pytest.approx([0, 0, 1])
    assert load_scenario("torque_yaw").disturbances.torque.at(19.0) == pytest.approx([0, 0, 0])


def test_unknown_scenario_and_bad_file_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="scenario name"):
        load_scenario("nosuch")
    p = tmp_path / "bad.yaml"
    p.write_text("name: bad\nduration: 10\nx: [{type: jump, t0: 1, value: 2}]\n")
    with pytest.raises(ConfigError, match=r"x\[0\]\.type: expected one of step, ramp"):
        load_scenario(p)
    p.write_text("name: bad\nduration: 10\nx: [{type: ramp, t0: 5, slope: 1, t1: 2}]\n")
    with pytest.raises(ConfigError, match="t1"):
        load_scenario(p)
