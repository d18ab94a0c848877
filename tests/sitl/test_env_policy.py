"""The fake vehicle evaluates wind and disturbances at every physics step, as ``simulate`` does.

Issue 14: the stepping core owns when the environment is evaluated (px4_smc.sim.env.ENV_EVALUATED),
and no loop differs. Until then the fake vehicle took it at each control step (4 ms) and held it, so
a ramp read as a staircase and a step came up to 3 physics steps late. The profiles below start and
end off the control grid, so a held environment fails here.
"""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from px4_smc.config import load_config
from px4_smc.frames import euler_to_quat
from px4_smc.model.disturbances import Disturbances
from px4_smc.model.profiles import Profile, Ramp
from px4_smc.scenarios import Scenario
from px4_smc.sim.env import SteadySpans
from sitl.core import VehicleCore
from sitl.scripted import scripted_flight

#: A wind ramp, a force ramp and a torque step, their edges between control steps (s from the clock's start).
SCENARIO = Scenario(
    name="off_grid", duration=10.0,
    wind=Profile((Ramp(0.0105, (1.0, -0.5, 0.0), rise=0.0213),)),
    disturbances=Disturbances(force=Profile((Ramp(0.0072, (0.0, 0.8, 0.0), rise=0.0101),)),
                              torque=Profile((Ramp(0.0131, (0.0, 0.0, 0.3)),))))


def _armed_in_offboard(physics: str, sets=()) -> VehicleCore:
    cfg = load_config(sets=["simulation.estimator=truth", "simulation.noise=false", *sets])
    core = VehicleCore(cfg, physics=physics, seed=3, scenario=SCENARIO)
    mav, dec = M.MAVLink(None, srcSystem=255, srcComponent=190), M.MAVLink(None)

    def send(msg):
        core.handle(dec.decode(bytearray(msg.pack(mav))), "onboard")

    q = [float(c) for c in euler_to_quat(0.0, 0.0, 0.0)]
    send(mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))  # OFFBOARD
    send(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, q, 0, 0, 0, 0.3))
    core.advance(21)  # the clock starts off the control grid (t = 21 ms)
    send(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))  # arm: the scenario's clock starts
    assert core.armed and core.mode == "OFFBOARD" and core.t_us % 4000 != 0
    return core


@pytest.mark.parametrize("physics", ["reference", "compiled"])
def test_environment_is_the_profiles_at_every_physics_step(physics):
    core = _armed_in_offboard(physics)
    t0, steady = core.arm_time_us * 1e-6, core.wind_model.steady
    changed_off_grid = 0
    for _ in range(60):  # 60 ms: every edge of the profiles
        k = core.k
        core.advance(1)  # the step from k to k + 1, in the environment of step k
        ts = k * core.dt - t0
        np.testing.assert_array_equal(core.wind, steady + SCENARIO.wind.at(ts))
        np.testing.assert_array_equal(core.force_dist, SCENARIO.disturbances.force.at(ts))
        np.testing.assert_array_equal(core.torque_dist, SCENARIO.disturbances.torque.at(ts))
        prev = SCENARIO.disturbances.force.at(ts - core.dt)
        if k % core.ratio and not np.array_equal(prev, SCENARIO.disturbances.force.at(ts)):
            changed_off_grid += 1
    assert changed_off_grid >= 5  # the ramp moved between control steps, and the vehicle saw it move


def _trajectory(physics: str, gust: bool) -> np.ndarray:
    dev = ["wind.north_dev=0.4", "wind.down_dev=0.2"] if gust else []
    cfg = load_config(sets=["simulation.estimator=truth", "simulation.noise=false", *dev])
    core = VehicleCore(cfg, physics=physics, seed=3, scenario=SCENARIO)
    rows = []
    scripted_flight(core, lambda c: rows.append(np.concatenate([c.state, c.wind, c.force_dist, c.torque_dist])),
                    frames=90, loiter_frames=20)
    return np.array(rows)


@pytest.mark.parametrize("gust", [True, False])
def test_compiled_chunks_step_the_environment_as_the_reference_path(gust):
    """The compiled path tabulates the environment of each chunk of held motors (a row a step under a
    gust or a ramp, one row where the profiles are flat over the chunk); it flies what the reference
    path flies step by step, bit for bit."""
    ref, fast = _trajectory("reference", gust), _trajectory("compiled", gust)
    assert ref[:, 16].max() == 0.8  # the force ramp came up
    assert (np.ptp(ref[:, 14]) > 0.01) == gust  # the (down) gust moved, if there is one
    np.testing.assert_array_equal(fast, ref)


def test_profile_steady_over_an_interval():
    """Profile.steady_over: one value over [t_a, t_b] unless an edge lies inside or the ends differ."""
    step = Profile((Ramp(1.0, (0.0, 1.0, 0.0)),))
    ramp = Profile((Ramp(1.0, (2.0, 0.0, 0.0), rise=0.5),))
    pulse = Profile((Ramp(1.0, (0.0, 0.0, 1.0), until=1.2),))
    assert step.steady_over(0.0, 0.999) and step.steady_over(1.0, 5.0) and not step.steady_over(0.999, 1.0)
    assert ramp.steady_over(1.5, 9.0) and not ramp.steady_over(1.2, 1.3) and not ramp.steady_over(0.9, 1.6)
    assert not pulse.steady_over(0.5, 1.5)  # on and off inside: the same (zero) at both ends
    for p, (a, b) in ((step, (0.0, 0.999)), (ramp, (1.5, 9.0)), (pulse, (1.3, 4.0))):
        values = [p.at(t) for t in np.linspace(a, b, 101)]
        assert all(np.array_equal(v, values[0]) for v in values)


def test_steady_spans_of_a_scenario():
    """SteadySpans: the runs of time where a scenario's profiles all hold still, and nowhere else."""
    spans = SteadySpans((SCENARIO.wind, SCENARIO.disturbances.force, SCENARIO.disturbances.torque))
    assert spans.covers(-1.0, 0.0072 - 1e-9) and spans.covers(0.0318, 100.0)  # before the first edge, after the last
    assert not spans.covers(0.0, 0.0072)  # the force ramp starts at the end
    assert not spans.covers(0.0200, 0.0201)  # inside the wind ramp (0.0105 .. 0.0318)
    assert not spans.covers(0.0131, 0.0131)  # the torque step's instant, inside the wind's ramp
