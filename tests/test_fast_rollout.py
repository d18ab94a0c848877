"""The fast rollout (px4_smc.tuning.rollout) against the readable reference loop (px4_smc.simulate)."""

import math

import numpy as np
import pytest

from px4_smc.control import smc as smc_mod
from px4_smc.control.smc import pack_smc_gains, smc_controller
from px4_smc.gains import gain_path, load_gains
from px4_smc.scenarios import load_scenario
from px4_smc.simulate import simulate
from px4_smc.tuning import rollout as R
from px4_smc.tuning.score import pso_flight_score


@pytest.fixture(scope="module")
def paper_gains():
    return load_gains(gain_path("smc", "paper")).gains


@pytest.mark.parametrize("scenario,duration", [("tuning", 3.0), ("force_x", 21.0)])
def test_fast_rollout_matches_reference_loop(cfg, paper_gains, scenario, duration):
    """Same trajectory and controls within 1e-9 for a noise-free flight (force_x: the disturbance at 20 s)."""
    sc = load_scenario(scenario)
    ref = simulate(sc, smc_controller(paper_gains, cfg.vehicle, cfg.home.gravity), cfg, duration=duration,
                   compiled_plant=False)  # the readable reference, plant in plain Python
    fast = R.fly(R.prepare_flight(sc, cfg, duration), "smc", paper_gains)
    assert fast.state.shape == ref.state.shape and not fast.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9
    assert np.array_equal(fast.t, ref.t)
    assert np.allclose(fast.setpoint, ref.setpoint, atol=1e-12)


@pytest.mark.parametrize("controller,scenario,duration", [("pid-position", "tuning", 4.0),
                                                         ("pid-rate", "tuning", 4.0),
                                                         ("pid-rate", "force_x", 21.0)])
def test_fast_pid_rollout_matches_reference_loop(cfg, controller, scenario, duration):
    """The PID baselines' kernels (the same functions the laws call) give the reference trajectory
    within 1e-9 for a noise-free flight (tuning: every axis steps at once; force_x: the disturbance)."""
    from px4_smc.gains import make_controller

    loaded = load_gains(gain_path(controller, "paper"), controller)
    sc = load_scenario(scenario)
    ref = simulate(sc, make_controller(loaded, cfg), cfg, estimator="truth", duration=duration,
                   compiled_plant=False)
    fast = R.fly(R.prepare_flight(sc, cfg, duration), controller, loaded.gains)
    assert fast.state.shape == ref.state.shape and not fast.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9


@pytest.mark.parametrize("controller", ["smc", "pid-rate"])
def test_outer_delay_in_the_rollout_is_delayed_outer_in_the_reference(cfg, controller):
    """The rollout's outer_delay_steps and px4_smc.control.wrappers.DelayedOuter are one model: within 1e-9
    (tuning flight, 40 ms round trip = 10 control steps), and it is not a no-op."""
    from px4_smc.control.base import CascadeController
    from px4_smc.gains import make_controller
    from px4_smc.control.wrappers import DelayedOuter

    loaded = load_gains(gain_path(controller, "tuned"), controller)
    sc = load_scenario("tuning")
    ctl = make_controller(loaded, cfg)
    delayed = CascadeController(DelayedOuter(ctl.outer, 10), ctl.inner, name=ctl.name)
    ref = simulate(sc, delayed, cfg, estimator="truth", duration=4.0, compiled_plant=False)
    fast = R.fly(R.prepare_flight(sc, cfg, 4.0, outer_delay=0.04), controller, loaded.gains)
    assert R.prepare_flight(sc, cfg, 4.0, outer_delay=0.04).outer_delay_steps == 10
    assert fast.state.shape == ref.state.shape and not fast.diverged
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    assert np.max(np.abs(fast.tau - ref.tau)) < 1e-9
    undelayed = R.fly(R.prepare_flight(sc, cfg, 4.0), controller, loaded.gains)
    assert np.max(np.abs(undelayed.state[:, 0] - fast.state[:, 0])) > 1e-3


def test_plain_python_loop_is_the_same_loop(cfg, paper_gains):
    """Without numba the same loop runs uncompiled and gives the same numbers."""
    prep = R.prepare_flight(load_scenario("tuning"), cfg, 0.5)
    loop = R._make_loop(smc_mod._smc_kernel)
    gk = pack_smc_gains(paper_gains)
    S, TAU = np.empty((prep.n_ctrl, 12)), np.empty((prep.n_ctrl, 4))
    j, div = loop(prep.x0, prep.n_phys, prep.ratio, prep.dt, gk, prep.vp, prep.law_vp, prep.sp_tab, prep.env_tab,
                  np.zeros((0, 12)), 8, S, TAU, 0)
    fast = R.fly(prep, "smc", paper_gains)
    assert j == prep.n_ctrl and not div
    assert np.max(np.abs(S - fast.state)) < 1e-12


def test_noise_is_seeded(cfg, paper_gains):
    prep = R.prepare_flight(load_scenario("tuning"), cfg, 2.0)
    a = R.fly(prep, "smc", paper_gains, R.NoiseSpec(), seed=3)
    b = R.fly(prep, "smc", paper_gains, R.NoiseSpec(), seed=3)
    c = R.fly(prep, "smc", paper_gains, R.NoiseSpec(), seed=4)
    clean = R.fly(prep, "smc", paper_gains)
    assert np.array_equal(a.state, b.state)
    assert not np.array_equal(a.state, c.state)
    assert not np.array_equal(a.state, clean.state)


def test_failing_particles_get_the_worst_finite_score(cfg, paper_gains):
    """Unstable (PID-like: no stability conditions) or broken particles: finite scores, never an exception."""
    from px4_smc.tuning.executor import FlightJob, evaluate_chunk

    sc = load_scenario("tuning")
    prep = R.prepare_flight(sc, cfg, 30.0)
    job = FlightJob("smc", prep, 30.0)
    paper = evaluate_chunk(job, [pack_smc_gains(paper_gains)])[0]["total"]
    g = list(pack_smc_gains(paper_gains))
    tumbling = list(g)
    tumbling[smc_mod.G_A3], tumbling[smc_mod.G_K5], tumbling[smc_mod.G_K6] = -8.0, -0.04, -0.02
    on_ground = list(g)
    on_ground[smc_mod.G_A2], on_ground[smc_mod.G_K4] = -10.0, -0.5  # wrong-signed z law: never lifts off
    broken = list(g)
    broken[smc_mod.G_EPS] = 0.0  # sat(s / 0) raises inside the kernel
    res = evaluate_chunk(job, [tuple(tumbling), tuple(on_ground), tuple(broken)])
    totals = [r["total"] for r in res]
    assert all(math.isfinite(v) for v in totals)
    assert totals[2] == 0.0
    assert res[1]["part_totals"]["z"] == 0.0  # no OsUs credit for a step that never happened
    assert max(totals) < 0.5 * paper
    # a flight stopped as diverged scores 0 whatever its samples
    r = R.fly(R.prepare_flight(sc, cfg, 2.0), "smc", paper_gains)
    assert pso_flight_score(r.t, r.state, r.setpoint, sc, True).total == 0.0


def test_unknown_controller_is_a_clear_error(cfg):
    prep = R.prepare_flight(load_scenario("tuning"), cfg, 0.1)
    with pytest.raises(ValueError, match="no scalar kernel"):
        R.fly(prep, "nope", ())


@pytest.mark.skipif(not R.numba_available(), reason="numba not installed")
def test_compiled_plant_in_the_reference_loop_is_bit_identical(cfg, paper_gains):
    """simulate() may step the plant with the compiled rk4 kernel (reproduce's speed): the same numbers, exactly,
    through the estimator too."""
    sc = load_scenario("step")  # the climb from 5 s
    ctl = smc_controller(paper_gains, cfg.vehicle, cfg.home.gravity)
    a = simulate(sc, ctl, cfg, estimator="ekf", duration=8.0, compiled_plant=False)
    b = simulate(sc, ctl, cfg, estimator="ekf", duration=8.0, compiled_plant=True)
    for k in ("state", "estimate", "tau", "target"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


@pytest.mark.parametrize("controller", ["smc", "asmc"])
@pytest.mark.parametrize("airframe", ["sih_quadx", "jmavsim_iris"])
def test_px4_rollout_is_simulate_with_the_airframe(cfg, airframe, controller):
    """The PX4 rollout (outer SMC or adaptive SMC at 100 Hz, PX4's inner loop, allocation, rotor lag, drag on
    the airframe) flies the trajectory of ``simulate --airframe`` (the one closed loop) within 1e-9, on the
    tuning flight (every axis at once, the allocator saturating) and the step. Both without the node's setpoint
    shaping (``node_setpoints=False``: eq. (13)'s tilt at the setpoint's yaw, the SMC yaw reference), which
    the compiled rollout does not have (docs/paper-deviations.md, "PSO tuning")."""
    from px4_smc.commands.simulate import airframe_controller
    from px4_smc.model.px4_airframe import load_airframe
    from px4_smc.offboard.profile import smc_gains_for

    af = load_airframe(airframe)
    tuned = load_gains(gain_path(controller, "tuned"))
    for name, duration in (("tuning", 6.0), ("step", 20.0)):
        sc = load_scenario(name)
        prep = R.prepare_flight(sc, cfg, duration, airframe=af)
        fast = R.fly(prep, controller, smc_gains_for(tuned.gains, prep.px4.profile.vehicle))
        ctl, scale = airframe_controller(controller, tuned, cfg, af, outer_rate=100.0, node_setpoints=False)
        assert scale == prep.px4.thrust_scale
        ref = simulate(sc, ctl, cfg, duration=duration, airframe=af, thrust_scale=scale)
        assert fast.state.shape == ref.state.shape and not fast.diverged
        assert np.max(np.abs(fast.state - ref.state)) < 1e-9, name
        assert np.array_equal(fast.t, ref.t)


def test_px4_rollout_flies_the_sliding_mode_outer_laws_only(cfg):
    prep = R.prepare_flight(load_scenario("tuning"), cfg, 1.0, airframe="sih_quadx")
    with pytest.raises(ValueError, match="outer law of smc, asmc"):
        R.fly(prep, "pid-position", load_gains(gain_path("pid-position", "tuned")).gains)


def test_px4_rollout_with_a_link_delay_is_simulate_with_outer_delay(cfg):
    """The outer SMC seeing the vehicle 40 ms late through PX4's loop: the rollout is simulate --airframe
    --outer-delay 0.04 (DelayedOuter around OuterAtRate) within 1e-9."""
    from px4_smc.commands.simulate import airframe_controller
    from px4_smc.model.px4_airframe import load_airframe
    from px4_smc.offboard.profile import smc_gains_for

    af = load_airframe("sih_quadx")
    tuned = load_gains(gain_path("smc", "tuned"))
    sc = load_scenario("step")
    prep = R.prepare_flight(sc, cfg, 20.0, outer_delay=0.04, airframe=af)
    assert prep.outer_delay_steps == 10
    fast = R.fly(prep, "smc", smc_gains_for(tuned.gains, prep.px4.profile.vehicle))
    ctl, scale = airframe_controller("smc", tuned, cfg, af, outer_rate=100.0, outer_delay=0.04, node_setpoints=False)
    ref = simulate(sc, ctl, cfg, duration=20.0, airframe=af, thrust_scale=scale)
    assert np.max(np.abs(fast.state - ref.state)) < 1e-9
    undelayed = R.fly(R.prepare_flight(sc, cfg, 20.0, airframe=af), "smc",
                      smc_gains_for(tuned.gains, prep.px4.profile.vehicle))
    assert np.max(np.abs(fast.state[:, 0] - undelayed.state[:, 0])) > 0.01  # the delay is flown


def _swarm(controller, gains, n, seed, spread=0.3):
    """n packed gain tuples scattered around ``gains`` (seeded), ``gains`` itself first."""
    g = np.array(R.pack_gains(controller, gains))
    rng = np.random.default_rng(seed)
    return [tuple(g)] + [tuple(g * (1.0 + spread * rng.standard_normal(g.size))) for _ in range(n - 1)]


@pytest.mark.parametrize("controller,delay", [("smc", 0.0), ("pid-rate", 0.02)])
def test_a_batch_flies_every_lane_as_fly_does(cfg, controller, delay):
    """fly_batch (one compiled call, the lanes in parallel) gives fly's flight for every lane, to the last
    bit: with and without noise, one seed for all or one per lane, a tumbling lane and one that raises
    inside the kernel (None, where fly raises)."""
    loaded = load_gains(gain_path(controller, "paper"), controller)
    prep = R.prepare_flight(load_scenario("tuning"), cfg, 3.0, outer_delay=delay)
    swarm = _swarm(controller, loaded.gains, 5, seed=11, spread=0.6)
    if controller == "smc":
        broken = list(swarm[1])
        broken[smc_mod.G_EPS] = 0.0  # sat(s / 0): ZeroDivisionError in the kernel
        swarm[1] = tuple(broken)
        tumbling = list(swarm[2])
        tumbling[smc_mod.G_A3], tumbling[smc_mod.G_K5], tumbling[smc_mod.G_K6] = -8.0, -0.04, -0.02
        swarm[2] = tuple(tumbling)
    for noise, seed in ((None, 0), (R.NoiseSpec(), 7), (R.NoiseSpec(), [3, 4, 5, 6, 7]), (R.NoiseSpec.ekf_like(), 2)):
        batch = R.fly_batch(prep, controller, swarm, noise, seed)
        assert len(batch) == len(swarm)
        for i, (gk, b) in enumerate(zip(swarm, batch)):
            s = seed if np.ndim(seed) == 0 else seed[i]
            try:
                f = R.fly(prep, controller, gk, noise, s)
            except ArithmeticError:
                assert b is None and controller == "smc" and i == 1
                continue
            assert b is not None and b.diverged == f.diverged
            assert np.array_equal(b.state, f.state) and np.array_equal(b.tau, f.tau)
            assert np.array_equal(b.t, f.t) and np.array_equal(b.setpoint, f.setpoint)
        flown = [b for b in batch if b is not None]
        assert all(not np.array_equal(a.state, flown[0].state) for a in flown[1:])  # every lane its own flight
    with pytest.raises(ValueError, match="seed"):
        R.fly_batch(prep, controller, swarm, R.NoiseSpec(), [1, 2])


@pytest.mark.parametrize("controller, airframe", [("smc", "sih_quadx"), ("asmc", "sih_quadx"), ("smc", "jmavsim_iris")])
def test_a_batch_on_a_px4_airframe_is_fly(cfg, controller, airframe):
    """jmavsim_iris: with its command delay (2 control steps) in both."""
    from px4_smc.offboard.profile import smc_gains_for

    prep = R.prepare_flight(load_scenario("tuning"), cfg, 2.0, outer_delay=0.02, airframe=airframe)
    assert prep.px4.command_delay_steps == (2 if airframe == "jmavsim_iris" else 0)
    base = smc_gains_for(load_gains(gain_path(controller, "tuned")).gains, prep.px4.profile.vehicle)
    swarm = _swarm(controller, base, 3, seed=2, spread=0.2)
    for b, gk in zip(R.fly_batch(prep, controller, swarm, R.NoiseSpec(), 1), swarm):
        f = R.fly(prep, controller, gk, R.NoiseSpec(), 1)
        assert np.array_equal(b.state, f.state) and np.array_equal(b.tau, f.tau)
    with pytest.raises(ValueError, match="outer law of smc, asmc"):
        R.fly_batch(prep, "pid-position", [()])
