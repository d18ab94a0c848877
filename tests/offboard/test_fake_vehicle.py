"""End to end against the bundled fake vehicle (sitl.FakeVehicle) over UDP loopback."""

import asyncio
import dataclasses
import json
import subprocess
import sys

import pytest

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.config import load_config  # noqa: E402
from px4_smc.gains import gain_path, load_gains, make_controller  # noqa: E402
from px4_smc.offboard import NodeConfig, SafetyLimits, load_profile  # noqa: E402
from px4_smc.commands.fly import fly_fake_vehicle  # noqa: E402
from px4_smc.offboard.flight import FlightRequest  # noqa: E402
from px4_smc.scenarios import load_scenario  # noqa: E402
from px4_smc.scoring import score_flight  # noqa: E402
from px4_smc.simulate import simulate  # noqa: E402

DURATION = 25.0  # the x/y steps at 15 s settle in about 4-5 s


def _req(cfg, duration=DURATION, controller="smc"):
    sc = dataclasses.replace(load_scenario("step"), duration=duration)
    gains = load_gains(gain_path("smc", "paper")) if controller != "px4-position" else None
    return FlightRequest(scenario=sc, controller=controller, gains=gains, profile=load_profile("paper"),
                         node=NodeConfig(land_timeout_s=30.0, connect_timeout_s=5.0), limits=SafetyLimits(),
                         seed=0)


#: Long enough for the yaw step at 40 s to settle (about 4.6 s with PX4's inner loop).
COMPARE_DURATION = 50.0


def test_lockstep_fly_matches_in_process_ekf_within_10pct():
    """px4-smc fly (fake vehicle --inner px4) against px4-smc simulate --inner px4 --outer-rate 100, ekf, seed 0.

    Both sides are scored on what their controller saw (the node: telemetry; simulate:
    the EKF estimate). Mp of x, y and z is a fraction of a percent on both sides, so it
    is compared absolutely (1 point); z does not settle within the run on either side
    (Table 7's z takes about 60 s), so its Ts is None on both.
    """
    from px4_smc.commands.simulate import with_inner

    cfg = load_config(sets=["simulation.estimator=ekf"])
    result, scored = asyncio.run(asyncio.wait_for(
        fly_fake_vehicle(_req(cfg, duration=COMPARE_DURATION), cfg, inner="px4"), 90))
    assert result.completed, result.reason
    assert result.final_mode == "AUTO.LAND" and not result.armed
    sc = dataclasses.replace(load_scenario("step"), duration=COMPARE_DURATION)
    ctl = with_inner(make_controller(load_gains(gain_path("smc", "paper")), cfg), "px4", 100.0, cfg)
    res = simulate(sc, ctl, cfg, estimator="ekf", seed=0)
    ref = score_flight(sc, res.t, res.estimate[:, 0:3], res.estimate[:, 8], res.setpoint, controller="smc", seed=0)
    rows = []
    for ax in ("x", "y", "z", "yaw"):
        a, b = scored["axes"][ax], ref["axes"][ax]
        rows.append(f"{ax:4s} Mp fly {a['overshoot_pct']:6.2f} % sim {b['overshoot_pct']:6.2f} % | "
                    f"Ts fly {a['settling_time_s']} s sim {b['settling_time_s']} s")
    print("\n".join(rows))
    for ax in ("x", "y", "z", "yaw"):
        a, b = scored["axes"][ax], ref["axes"][ax]
        if b["settling_time_s"] is None:
            assert a["settling_time_s"] is None, ax
        else:
            assert a["settling_time_s"] == pytest.approx(b["settling_time_s"], rel=0.10), ax
        if ax == "yaw":  # the SMC yaw reference through the paper-vehicle PX4 loop (tau_Y +-0.1) overshoots ~20 %
            assert b["overshoot_pct"] > 5.0
            assert a["overshoot_pct"] == pytest.approx(b["overshoot_pct"], rel=0.10), ax
        else:
            assert abs(a["overshoot_pct"] - b["overshoot_pct"]) <= 1.0, ax


def test_realtime_fake_vehicle_short_flight():
    cfg = load_config()
    result, scored = asyncio.run(asyncio.wait_for(
        fly_fake_vehicle(_req(cfg, duration=3.0), cfg, lockstep=False, inner="smc"), 30))
    assert result.completed, result.reason
    assert 2.0 < scored["extras"]["wall_time_s"] < 20.0
    assert len(result.record.t) > 150  # ~100 Hz telemetry in real time


def test_fly_cli_json_schema(tmp_path):
    out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--duration", "2", "--gains", "paper",
                          "--json", "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert {"scenario", "controller", "seed", "axes", "extras"} <= set(d)
    assert d["extras"]["reason"] == "completed"
    assert (tmp_path / "step_smc_node.ulg").stat().st_size > 1000


def test_inner_smc_flies_the_gain_files_own_attitude_law(monkeypatch):
    """fly --controller smc --inner smc: the vehicle's attitude SMC takes the same file's gains (as
    simulate --inner smc does); with another controller it stays Table 7's."""
    import px4_smc.commands.fly as fly

    seen = []
    original = fly.start_fake_vehicle

    async def spy(*args, **kw):
        seen.append(kw.get("smc_gains"))
        return await original(*args, **kw)

    monkeypatch.setattr(fly, "start_fake_vehicle", spy)
    cfg = load_config()
    tuned = load_gains(gain_path("smc", "tuned"))
    req = dataclasses.replace(_req(cfg, duration=1.0), gains=tuned)
    result, _ = asyncio.run(fly_fake_vehicle(req, cfg, inner="smc"))
    assert result.completed and seen[-1] is not None
    assert (seen[-1].a3, seen[-1].k5, seen[-1].a4, seen[-1].k7) == (tuned.gains.a3, tuned.gains.k5,
                                                                     tuned.gains.a4, tuned.gains.k7)
    pid = dataclasses.replace(_req(cfg, duration=1.0, controller="pid-rate"),
                              gains=load_gains(gain_path("pid-rate", "tuned")))
    asyncio.run(fly_fake_vehicle(pid, cfg, inner="smc"))
    assert seen[-1] is None  # the vehicle falls back to Table 7's attitude SMC


def test_lockstep_landing_is_watched_at_10_hz_in_frames_ten_times_as_long(monkeypatch):
    """While PX4 lands the vehicle (AUTO.LAND, which the node only watches) ``fly`` asks the position and
    attitude streams down to 10 Hz, and the lockstep fake vehicle's frames grow to 100 ms to match:
    10 ms frames while the node flies, 100 ms ones after, none longer, and the landing still ends
    on the ground, disarmed."""
    import sitl.vehicle as veh

    lengths = []
    orig = veh.FakeVehicle.frame_length

    def frame_length(self):
        n = orig(self)
        lengths.append((self.core.t, n))
        return n

    monkeypatch.setattr(veh.FakeVehicle, "frame_length", frame_length)
    cfg = load_config()
    result, _ = asyncio.run(asyncio.wait_for(fly_fake_vehicle(_req(cfg, duration=8.0), cfg, inner="px4"), 60))
    assert result.completed, result.reason
    assert result.final_mode == "AUTO.LAND" and not result.armed
    asked = [text for _, text in result.events if text.startswith("SET_MESSAGE_INTERVAL") and " 10 Hz" in text]
    assert sorted(asked) == ["SET_MESSAGE_INTERVAL ATTITUDE_QUATERNION 10 Hz: MAV_RESULT_ACCEPTED",
                             "SET_MESSAGE_INTERVAL LOCAL_POSITION_NED 10 Hz: MAV_RESULT_ACCEPTED"]
    t = [t for t, _ in lengths]
    n = [n for _, n in lengths]
    assert set(n) == {10, 100}
    first_long = n.index(100)
    assert all(k == 10 for k in n[:first_long]) and all(k == 100 for k in n[first_long:])
    assert t[first_long] > 8.0  # after the scenario (it starts at the first setpoint, a second or so in)
    assert n.count(100) > 20  # a landing from the climb, seconds of it
