"""fly --airframe: the node flies the fake vehicle's PX4 airframe (lockstep), with the matching profile."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.commands.common import resolve_gains  # noqa: E402
from px4_smc.config import load_config  # noqa: E402
from px4_smc.model.px4_airframe import load_airframe  # noqa: E402
from px4_smc.offboard import NodeConfig, SafetyLimits  # noqa: E402
from px4_smc.commands.fly import fly_fake_vehicle  # noqa: E402
from px4_smc.offboard.flight import FlightRequest  # noqa: E402
from px4_smc.offboard.node import UNUSED_STREAMS  # noqa: E402
from px4_smc.offboard.profile import profile_for_airframe  # noqa: E402
from px4_smc.scenarios import RefTerm, load_scenario  # noqa: E402


def short_step(duration: float = 10.0):
    """scripts/lossy_flight.py's short_step: z -5 m at 0.5 s, x and y +4 m at 3 s, no yaw step."""
    sc = load_scenario("step")
    return dataclasses.replace(sc, duration=duration, z=(RefTerm("step", 0.5, -5.0),),
                               x=(RefTerm("step", 3.0, 4.0),), y=(RefTerm("step", 3.0, 4.0),), yaw=())


@pytest.mark.parametrize("name, profile", [("sih_quadx", "px4_sih_quadx"), ("jmavsim_iris", "jmavsim_iris")])
def test_short_step_on_each_airframe_completes(name, profile):
    cfg = load_config()
    af = load_airframe(name)
    prof = profile_for_airframe(af)
    assert prof.name == profile and prof.hover_param == "MPC_THR_HOVER"
    sc = short_step()
    req = FlightRequest(scenario=sc, controller="smc", gains=resolve_gains("smc", "tuned"), profile=prof,
                        node=NodeConfig(url="", land=False, stop_streams=UNUSED_STREAMS, connect_timeout_s=10.0),
                        limits=SafetyLimits(), seed=0)
    result, scored = asyncio.run(asyncio.wait_for(fly_fake_vehicle(req, cfg, airframe=name), 120))
    assert result.completed, result.reason
    # the node read the airframe's PX4 parameter, not the plant's m g / (4 T_max)
    assert result.params["MPC_THR_HOVER"] == pytest.approx(af.px4["MPC_THR_HOVER"])
    a = result.record.arrays()
    assert a["t"][-1] > sc.duration - 0.5
    end = a["position"][-1]
    assert np.allclose(end - a["position"][0], [4.0, 4.0, -5.0], atol=0.5)  # flew the steps
    for axis in ("x", "y", "z"):
        assert scored["axes"][axis]["settling_time_s"] is not None


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", *args], capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("args, what", [
    (("--airframe", "no_such_airframe"), "no_such_airframe"),
    (("--airframe", "sih_quadx", "--connect", "udpin://127.0.0.1:14599"), "--airframe"),
    (("--airframe", "sih_quadx", "--inner", "smc"), "--airframe"),
    (("--vehicle-log", "never-written", "--connect", "udpin://127.0.0.1:14599"), "--vehicle-log"),
])
def test_fly_airframe_bad_input_is_one_line_exit_2(args, what):
    out = _cli(*args, "--duration", "1")
    assert out.returncode == 2, out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and what in out.stderr


def test_fly_cli_airframe_picks_the_profile():
    out = _cli("--airframe", "sih_quadx", "--duration", "4", "--no-land", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["extras"]["vehicle_profile"] == "px4_sih_quadx" and d["extras"]["airframe"] == "sih_quadx"
    assert d["extras"]["param_MPC_THR_HOVER"] == pytest.approx(0.5)


@pytest.mark.parametrize("controller", ["smc", "asmc"])
def test_tuned_gains_for_the_px4_profiles_are_the_px4_tuned_sets(controller):
    """--gains tuned (the default) with the SMC or the adaptive SMC: configs/gains/<controller>_px4_<airframe>.yaml
    for a PX4 airframe or PX4 profile when it ships, <controller>_tuned.yaml otherwise; --gains paper / FILE as
    given. simulate --airframe takes the same file (one rule, px4_smc.gains.px4_tuned_gains)."""
    import argparse

    from px4_smc.commands.fly import _px4_gains
    from px4_smc.gains import load_gains, px4_gain_path, px4_tuned_gains
    from px4_smc.offboard import load_profile

    def pick(gains="tuned", vehicle="paper", airframe=None, controller=controller):
        args = argparse.Namespace(gains=gains, controller=controller)
        return _px4_gains(args, load_profile(vehicle), load_airframe(airframe) if airframe else None)

    for af, prof in (("sih_quadx", "px4_sih_quadx"), ("jmavsim_iris", "jmavsim_iris")):
        path = px4_gain_path(controller, af)
        assert path.exists(), path
        assert load_gains(path).controller == controller
        assert pick(vehicle=prof) == path
        assert pick(airframe=af, vehicle=prof) == path
        assert pick(airframe=af) == path  # the airframe flown decides
        assert px4_tuned_gains(controller, "tuned", af) == str(path)  # simulate --airframe's pick
        assert pick(gains="paper", vehicle=prof) is None
        assert pick(vehicle=prof, controller="pid-rate") is None  # none ship for the PIDs
    assert pick(vehicle="paper") is None


@pytest.mark.parametrize("controller", ["smc", "asmc"])
def test_fly_airframe_default_gains_are_the_airframes(controller):
    out = _cli("--airframe", "sih_quadx", "--controller", controller, "--duration", "2", "--no-land", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["controller"] == controller and "PX4 airframe sih_quadx" in d["extras"]["gains"]
    # the chattering measures on what the node sent (docs/metrics.md): the climb moves tau_T, not the tilt
    ex = d["extras"]
    assert ex["tilt_cmd_total_variation_deg_s"] >= 0 and ex["tau_total_variation_per_s"] > 0
    assert 0.0 <= ex["time_at_limit_share"] <= 1.0


def _law_vs_estimate(tmp_path, correction):
    """A short step on jmavsim_iris with the node's log: (t, raw estimate position, velocity, law's position)."""
    from px4_smc.logs.reader import ULog

    cfg = load_config()
    af = load_airframe("jmavsim_iris")
    log = tmp_path / f"node_{correction}.ulg"
    req = FlightRequest(scenario=short_step(8.0), controller="smc", gains=resolve_gains("smc", "tuned"),
                        profile=profile_for_airframe(af),
                        node=NodeConfig(url="", land=False, stop_streams=UNUSED_STREAMS, connect_timeout_s=10.0,
                                        log_path=str(log), position_correction=correction),
                        limits=SafetyLimits(), seed=0)
    result, _ = asyncio.run(asyncio.wait_for(fly_fake_vehicle(req, cfg, airframe=af), 120))
    assert result.completed, result.reason
    u = ULog(str(log), ["offboard_law_io", "offboard_estimate"])
    io, est = u.get_dataset("offboard_law_io").data, u.get_dataset("offboard_estimate").data
    assert np.array_equal(io["timestamp"], est["timestamp"])  # one row each per law step
    raw_p = np.column_stack([est["x"], est["y"], est["z"]]).astype(float)
    raw_v = np.column_stack([est["vx"], est["vy"], est["vz"]]).astype(float)
    law_p = np.column_stack([io["x"], io["y"], io["z"]])
    return io["t"], raw_p, raw_v, law_p


def test_position_correction_off_the_law_sees_the_estimate_as_reported(tmp_path):
    _, raw_p, _, law_p = _law_vs_estimate(tmp_path, False)
    assert np.allclose(law_p, raw_p, atol=1e-5)  # float32 log of the raw estimate


def test_fake_jmavsim_reports_ekf2s_error_and_the_node_adds_the_profiles_model_back(tmp_path):
    """The fake jMAVSim reports its state with EKF2's modelled error in it, as PX4 SITL does
    (sitl.estimation.Ekf2PositionError); by default the node then adds the model back, as against PX4:
    the law's position is the estimate's plus the profile's model (correct_position over the same
    samples): north and east, and down through the climb (the vertical term)."""
    from px4_smc.estimation.consistency import PositionErrorState, correct_position

    t, raw_p, raw_v, law_p = _law_vs_estimate(tmp_path, None)
    model = profile_for_airframe(load_airframe("jmavsim_iris")).ekf_position_error
    st = PositionErrorState()
    want = np.empty_like(raw_p)
    for k in range(t.size):
        want[k], st = correct_position(model, st, float(t[k]), raw_p[k], raw_v[k])
    assert np.allclose(law_p, want, atol=2e-4)  # the log's float32 estimate against the node's doubles
    assert np.max(np.abs(law_p[:, 0] - raw_p[:, 0])) > 0.2  # 0.12 s x the dash's low-passed 2-4 m/s
    assert np.max(np.abs(law_p[:, 2] - raw_p[:, 2])) > 0.1  # 0.105 s x the climb's low-passed speed


@pytest.mark.parametrize("airframe, band", [("jmavsim_iris", 0.02), ("sih_quadx", 0.05)])
def test_asmc_px4_set_meets_the_px4_targets_on_the_fake(tmp_path, airframe, band):
    """fly --airframe A --controller asmc with every default (its asmc_px4_<airframe>.yaml, the SMC yaw
    reference): issue 13's step targets on the fake vehicle (Ts in the airframe's band, scored from the
    node's log as scripts/px4_sitl_campaign.py scores PX4 SITL), no clipped setpoint. Measured: jMAVSim
    x 0.56 % / 2.47 s, y 0.50 % / 2.63 s, z 0.01 % / 3.45 s, yaw 0.00 % / 2.12 s; SIH (5 %) x 0.00 / 2.15,
    y 0.72 / 2.08, z 0.13 / 3.23, yaw 1.89 / 1.85 (docs/adaptive-smc.md, "Through PX4")."""
    from campaign_script import load_campaign_script

    out = _cli("--airframe", airframe, "--controller", "asmc", "--json", "--out", str(tmp_path))
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert f"PX4 airframe {airframe}" in d["extras"]["gains"] and "outer ASMC" in d["extras"]["gains"]
    camp = load_campaign_script()
    m = camp.rescore(sorted(tmp_path.glob("*node*.ulg"))[-1], band)
    assert m.get("clipped_share", 0.0) == 0.0, m
    for ax, (mp_max, ts_max) in camp.TARGETS.items():
        assert m[ax]["overshoot_pct"] is not None and m[ax]["overshoot_pct"] <= mp_max, (ax, m[ax])
        assert m[ax]["settling_time_s"] is not None and m[ax]["settling_time_s"] <= ts_max, (ax, m[ax])
