"""The stepping core (px4_smc.sim): its clock, plant step, environment and divergence policy."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from px4_smc.config import load_config
from px4_smc.model.dynamics import DIVERGENCE_LIMIT, initial_state, rk4_step
from px4_smc.model.ground import apply_ground
from px4_smc.model.wind import WindModel, gust_table
from px4_smc.scenarios import load_scenario
from px4_smc.sim import kernels
from px4_smc.sim.env import environment_table
from px4_smc.sim.loop import run
from px4_smc.sim.step import Plant, advance_held, diverged, is_diverged, reference_step
from px4_smc.sim.timing import Timing


def test_timing_counts_control_steps_from_step_zero():
    t = Timing.from_config(SimpleNamespace(physics_rate=1000.0, control_rate=250.0), 0.0105)
    assert (t.ratio, t.n_phys, t.n_ctrl) == (4, 10, 3)  # control at physics steps 0, 4, 8
    assert t.dt == 1.0 / 1000.0 and t.dt_ctrl == 4 * t.dt
    assert [k for k in range(t.n_phys) if t.is_control_step(k)] == [0, 4, 8]
    assert t.next_control_step(5) == 8 and t.next_control_step(8) == 12
    odd = Timing.from_config(SimpleNamespace(physics_rate=1000.0, control_rate=300.0), 1.0)
    assert odd.ratio == 3 and odd.n_ctrl == 334  # ceil(1000 / 3)
    assert Timing.from_config(SimpleNamespace(physics_rate=100.0, control_rate=400.0)).ratio == 1


def test_the_fake_vehicles_clock_counts_whole_microseconds():
    t = Timing.microseconds(SimpleNamespace(physics_rate=1000.0, control_rate=250.0))
    assert t.dt_us == 1000 and t.dt == 1000 * 1e-6 and t.ratio == 4
    t3 = Timing.microseconds(SimpleNamespace(physics_rate=3000.0, control_rate=250.0))
    assert t3.dt_us == 333 and t3.dt == 333 * 1e-6 and t3.ratio == 12  # not 1/3000 s: the timestamps' step


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("where", [0, 5, 11])
def test_a_non_finite_state_has_diverged(bad, where):
    s = initial_state((1.0, 2.0, -3.0))
    assert not is_diverged(s)
    s[where] = bad
    assert is_diverged(s) and diverged(s, DIVERGENCE_LIMIT)


def test_divergence_is_the_distance_from_the_origin():
    s = initial_state((400.0, -300.0, -299.99))
    assert not is_diverged(s)
    s[2] = -300.0  # |x| + |y| + |z| = 1000 m: at the limit, out
    assert is_diverged(s)
    assert not diverged(s, 1000.5) and diverged(s, 999.0)


def test_the_environment_is_evaluated_at_every_physics_step():
    cfg = load_config(sets=["wind.north=1.5", "wind.east_dev=0.4"])
    sc = load_scenario("force_x")
    n, dt = 21000, 1e-3  # the force of 1 m/s^2 comes at 20 s
    tab = environment_table(sc, cfg.wind, n, dt, np.random.default_rng(9))
    assert tab.shape == (n, 9)
    model = WindModel(cfg.wind, sc.wind)
    gust = gust_table(model, n, dt, np.random.default_rng(9))
    assert np.ptp(gust[:, 1]) > 0.05  # a gust that moves
    for k in (0, 1, 999, 19999, 20000, 20999):
        t = k * dt
        np.testing.assert_array_equal(tab[k, 0:3], model.at(t, gust[k]))
        np.testing.assert_array_equal(tab[k, 3:6], sc.disturbances.force.at(t))
        np.testing.assert_array_equal(tab[k, 6:9], sc.disturbances.torque.at(t))
    assert tab[19999, 3] == 0.0 and tab[20000, 3] == 1.0  # the scenario's force, from its step on


def test_a_calm_scenario_is_one_row():
    cfg = load_config()
    tab = environment_table(load_scenario("step"), cfg.wind, 5000, 1e-3)
    assert tab.shape == (1, 9) and not tab.flags.writeable
    with pytest.raises(ValueError, match="gust"):
        environment_table(load_scenario("step"), load_config(sets=["wind.down_dev=0.1"]).wind, 10, 1e-3)


class _ScriptedPlant:
    """A plant whose state turns NaN after ``bad_after`` steps (and records the motors it was given)."""

    def __init__(self, bad_after: int):
        self.n, self.bad_after, self.motors = 0, bad_after, []

    def step(self, state, motors, dt, env):
        self.n += 1
        self.motors.append(np.array(motors))
        s = state.copy()
        s[0] += dt
        if self.n >= self.bad_after:
            s[3] = math.nan
        return s


def test_the_loop_holds_the_motors_and_stops_at_the_first_diverged_step():
    timing = Timing(dt=0.001, ratio=4, n_phys=40)
    plant = _ScriptedPlant(bad_after=10)
    calls = []

    def control(j, t, state, env):
        calls.append((j, t))
        return np.full(4, float(j)), None

    j, div = run(timing, initial_state(), plant, np.zeros((1, 9)), control)
    assert div and j == 3 and plant.n == 10  # control steps at physics steps 0, 4, 8; stopped after step 10
    assert [c[0] for c in calls] == [0, 1, 2] and calls[2][1] == pytest.approx(0.008)
    assert [m[0] for m in plant.motors] == [0, 0, 0, 0, 1, 1, 1, 1, 2, 2]  # zero-order hold


def test_held_disturbances_add_to_the_environment_over_the_control_period():
    timing = Timing(dt=0.001, ratio=2, n_phys=4)
    seen = []

    def control(j, t, state, env):
        return np.zeros(4), (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 2.0 + j]))

    def after(t, prev, state, motors, env):
        seen.append((env[1][0], env[2][2]))

    env_tab = np.tile(np.arange(9.0), (4, 1))
    run(timing, initial_state((0, 0, -5.0)), Plant(load_config().plant, 9.81, compiled=False), env_tab, control,
        after)
    assert seen == [(4.0, 10.0), (4.0, 10.0), (4.0, 11.0), (4.0, 11.0)]


def test_the_compiled_plant_is_the_readable_one_bit_for_bit():
    if not kernels.available():
        pytest.skip("numba not installed")
    cfg = load_config()
    fast, ref = Plant(cfg.plant, 9.81, compiled=True), Plant(cfg.plant, 9.81, compiled=False)
    env = np.array([1.0, -0.5, 0.2, 0.1, 0.0, -0.3, 0.02, -0.01, 0.0])
    a = b = initial_state((0.0, 0.0, -2.0))
    motors = np.array([0.52, 0.49, 0.51, 0.47])
    for _ in range(500):
        a, b = fast.step(a, motors, 1e-3, env), ref.step(b, motors, 1e-3, env)
    assert np.array_equal(a, b) and np.ptp([a[6], a[7], a[8]]) > 1e-3
    # and the readable one is RK4 then the ground
    s = initial_state((0.0, 0.0, -2.0))
    np.testing.assert_array_equal(reference_step(s, motors, 1e-3, cfg.plant, 9.81, env[0:3], env[3:6], env[6:9]),
                                  apply_ground(rk4_step(s, motors, 1e-3, cfg.plant, 9.81, env[0:3], env[3:6],
                                                        env[6:9])))


def test_held_steps_stop_at_the_divergence_limit():
    from px4_smc.model.dynamics import pack_vehicle

    cfg = load_config()
    s = initial_state((990.0, 0.0, -5.0))
    s[3] = 100.0  # 0.1 m a step: past 1000 m after about 50 steps
    prev = np.zeros(12)
    taken, div = advance_held(s, prev, np.full(4, 0.49), 1e-3, np.array(pack_vehicle(cfg.plant, 9.81)),
                              np.zeros(9), 500)
    assert div and 40 < taken < 60
    assert is_diverged(s) and not is_diverged(prev)
    taken, div = advance_held(prev.copy(), np.zeros(12), np.full(4, 0.49), 1e-3,
                              np.array(pack_vehicle(cfg.plant, 9.81)), np.zeros(9), 0)
    assert (taken, div) == (0, False)
