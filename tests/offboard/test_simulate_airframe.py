"""simulate --airframe: the same airframe plant and PX4 inner loop as fly --airframe, in-process, the same metrics."""

from __future__ import annotations

import asyncio
import json
import subprocess
import sys

import pytest

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.commands.common import resolve_gains  # noqa: E402
from px4_smc.commands.simulate import airframe_controller  # noqa: E402
from px4_smc.config import load_config  # noqa: E402
from px4_smc.model.px4_airframe import load_airframe  # noqa: E402
from px4_smc.offboard import NodeConfig, SafetyLimits  # noqa: E402
from px4_smc.commands.fly import fly_fake_vehicle  # noqa: E402
from px4_smc.offboard.flight import FlightRequest  # noqa: E402
from px4_smc.offboard.node import UNUSED_STREAMS  # noqa: E402
from px4_smc.offboard.profile import profile_for_airframe  # noqa: E402
from px4_smc.scenarios import load_scenario  # noqa: E402
from px4_smc.scoring import score_flight  # noqa: E402
from px4_smc.simulate import simulate  # noqa: E402


@pytest.mark.parametrize("name", ["sih_quadx", "jmavsim_iris"])
def test_simulate_airframe_matches_fly_airframe_lockstep(name):
    """The 60 s step scenario, tuned SMC, truth estimator, seed 0: fly (node + fake vehicle, lockstep) and
    simulate, both with the airframe. Ts and Mp per axis within 10 % (Mp: or 0.5 points, x and y of SIH
    do not overshoot at all). Not 5 %: the node flies a ground phase (level until 0.3 m above the take-off
    point) that the in-process loop, starting on flat ground at the reference, has no need of; SIH's y
    then settles at 3.04 s over MAVLink and 3.23 s in-process, every other figure within 1.5 %."""
    cfg = load_config()
    af = load_airframe(name)
    sc = load_scenario("step")
    gains = resolve_gains("smc", "tuned")
    req = FlightRequest(scenario=sc, controller="smc", gains=gains, profile=profile_for_airframe(af),
                        node=NodeConfig(url="", land=False, stop_streams=UNUSED_STREAMS), limits=SafetyLimits(),
                        seed=0)
    # without EKF2's modelled error in the fake's report (simulate flies the truth; the error is
    # test_jmavsim_prediction's)
    result, fly = asyncio.run(asyncio.wait_for(fly_fake_vehicle(req, cfg, airframe=af, emulate_ekf_error=False), 180))
    assert result.completed, result.reason
    ctl, scale = airframe_controller("smc", gains, cfg, af, outer_rate=100.0)
    res = simulate(sc, ctl, cfg, seed=0, airframe=af, thrust_scale=scale)
    assert not res.diverged
    sim = score_flight(sc, res.t, res.state[:, 0:3], res.state[:, 8], res.setpoint, controller="smc", seed=0)
    rows = []
    for ax in ("x", "y", "z", "yaw"):
        a, b = fly["axes"][ax], sim["axes"][ax]
        rows.append(f"{name} {ax:4s} Mp fly {a['overshoot_pct']:6.2f} % sim {b['overshoot_pct']:6.2f} % | "
                    f"Ts fly {a['settling_time_s']:.3f} s sim {b['settling_time_s']:.3f} s")
    print("\n".join(rows))
    for ax in ("x", "y", "z", "yaw"):
        a, b = fly["axes"][ax], sim["axes"][ax]
        assert a["settling_time_s"] == pytest.approx(b["settling_time_s"], rel=0.10), ax
        assert abs(a["overshoot_pct"] - b["overshoot_pct"]) <= max(0.5, 0.10 * b["overshoot_pct"]), ax


def test_simulate_cli_airframe():
    out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", "--airframe", "sih_quadx",
                          "--duration", "8", "--json"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["extras"]["airframe"] == "sih_quadx" and d["extras"]["inner"] == "px4"
    assert d["extras"]["outer_rate_hz"] == 100.0
    for args, what in ((("--airframe", "no_such_airframe"), "no_such_airframe"),
                       (("--airframe", "sih_quadx", "--inner", "smc"), "--airframe")):
        bad = subprocess.run([sys.executable, "-m", "px4_smc.cli", "simulate", "step", *args, "--duration", "1"],
                             capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and what in bad.stderr
