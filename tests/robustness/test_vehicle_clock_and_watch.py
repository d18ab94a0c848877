"""The node against vehicles that PX4 SITL is like: a clock at another rate, a local frame that does not
start at the vehicle, a vehicle that disarms or fails safe in flight (issue 13, items 2-4)."""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
from rb_helpers import load_script, run_async

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.offboard.supervisor import FLAG_ON_GROUND, tilt_of  # noqa: E402

lf = load_script("lossy_flight")


def _metrics(out, ax):
    a = out.scored["axes"][ax]
    return a["overshoot_pct"] or 0.0, a["settling_time_s"]


@pytest.mark.parametrize("speed", [0.7, 2.0])
def test_vehicle_clock_slower_or_faster_than_the_node_flies_as_at_real_time(speed):
    """fly --connect to a fake vehicle at 0.7x / 2x: the step as at 1x, Mp and Ts within 10 % per axis.

    With the old offset-only clock 0.7x read as a delay growing 0.3 s per second: the horizon sat at its
    clip and the prediction threw the law off (y Mp 304 %). Table 7's gains: the tuned set's x and y sit
    at the edge of the 2 % band in real time (Ts 1.53 s or 2.4-2.5 s from run to run, at any clock rate),
    which would test the band, not the clock; Table 7's z does not settle within 10 s (README), so z is
    held to its overshoot.
    """
    import re

    sc = lf.short_step(10.0)
    kw = {"delay_compensation": "auto"}

    async def both():
        ref = await lf.fly_through_proxy(sc, speed=1.0, seed=1, gains="paper", node_kw=kw)
        other = await lf.fly_through_proxy(sc, speed=speed, seed=1, gains="paper", node_kw=kw)
        return ref, other

    ref, other = run_async(both(), timeout=90)
    assert ref.result.completed and other.result.completed, other.result.reason
    for ax in ("x", "y", "z"):
        (mp1, ts1), (mp2, ts2) = _metrics(ref, ax), _metrics(other, ax)
        assert abs(mp2 - mp1) <= max(0.1 * mp1, 0.5), (ax, mp1, mp2)  # 0.5 percentage points at Mp near 0
        if ax != "z":
            assert ts1 is not None and ts2 is not None, (ax, ts1, ts2)
            assert abs(ts2 - ts1) <= 0.1 * ts1, (ax, ts1, ts2)
    texts = [t for _, t in other.result.events if t.startswith("delay compensation on")]
    rate = float(re.search(r"rate ([0-9.]+)", texts[0]).group(1))
    assert abs(rate - speed) < 0.02 * speed, texts
    st = other.result.stats
    assert st["delay_horizon_s_sum"] / st["steps"] < 0.02  # a loopback link: a few ms, never the clip


def test_take_off_point_is_the_origin_and_the_ground_phase_is_level():
    """A local frame that puts the vehicle at rest 0.35 m up (PX4 SIH): the scenario is flown from where
    the vehicle rests, level until it is 0.3 m up, and the step's metrics are those of a zero offset."""
    sc = lf.short_step(8.0)
    offset = (0.1, -0.2, -0.35)

    async def both():
        a = await lf.fly_through_proxy(sc, lockstep=True, seed=2, gains="tuned")
        b = await lf.fly_through_proxy(sc, lockstep=True, seed=2, gains="tuned",
                                       vehicle_kw={"local_offset": offset})
        return a, b

    a, b = run_async(both(), timeout=60)
    assert a.result.completed and b.result.completed, b.result.reason
    origin = [t for _, t in b.result.events if t.startswith("take-off point")]
    assert origin and "+0.100, -0.200, -0.350" in origin[0], origin
    for ax in ("x", "y", "z"):
        (mp1, ts1), (mp2, ts2) = _metrics(a, ax), _metrics(b, ax)
        assert abs(ts2 - ts1) < 0.02 and abs(mp2 - mp1) < 0.05, (ax, ts1, ts2, mp1, mp2)
    rec = b.result.record.arrays()
    sent = rec["sent"]
    ground = rec["position"][:, 2] > offset[2] - 0.3 + 1e-9  # below the lift-off height
    first_air = int(np.argmax(~ground))
    assert first_air > 0
    assert np.all(np.abs(sent[:first_air, 0]) < 1e-12) and np.all(np.abs(sent[:first_air, 1]) < 1e-12)
    assert any(t.startswith("liftoff at") for _, t in b.result.events)


def test_ground_phase_keeps_the_law_at_rest():
    """On the ground the law runs from its initial state each step: the z observer cannot wind up against
    the ground's reaction (SIH: d_z reached -9.8 m/s^2 and the thrust fell to 0 while the tilt rose)."""
    from px4_smc.commands.common import resolve_gains
    from px4_smc.config import load_config
    from px4_smc.control.base import Setpoint
    from px4_smc.estimate import StateEstimate
    from px4_smc.offboard import build_position_law, load_profile
    from px4_smc.offboard.laws import control_step
    from px4_smc.offboard.supervisor import SafetyLimits

    cfg = load_config()
    prof = load_profile("px4_sih_quadx")
    law = build_position_law("smc", resolve_gains("smc", "tuned"), cfg, prof)
    full = prof.full_thrust(9.81)
    # the flip: the estimate 0.35 m above a zero reference, 0.15 m off in x, at rest on the ground
    est = StateEstimate(t=0.0, position=np.array([-0.15, 0.05, -0.35]), velocity=np.zeros(3),
                        euler=np.zeros(3), rates=np.zeros(3))
    sp = Setpoint(position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), acceleration=(0.0, 0.0, 0.0), yaw=0.0)

    def run(on_ground):
        state = law.initial_state()
        tilts = []
        res = None
        for k in range(100):  # 1 s at 100 Hz, the vehicle held by the ground
            res = control_step(law, state, est, sp, 0.01 if k else 0.0, vehicle=prof.vehicle, full_thrust=full,
                               limits=SafetyLimits(), on_ground=on_ground)
            state = res.state
            tilts.append(tilt_of(*res.attitude.euler[:2]))
        return res, max(tilts)

    air, air_tilt = run(False)
    gnd, gnd_tilt = run(True)
    # what tipped SIH over: the observer reads the ground as a 5+ m/s^2 lift and the thrust falls to under
    # a third of hover; before the x/y laws took the model's thrust (without the z observer's share), the
    # same horizontal demand at that thrust was a tilt of more than 10 deg, growing; now it stays the tilt
    # of the model's thrust (4 deg for this 0.15 m offset)
    assert air.outputs["d_z"] < -5.0 and air.attitude.thrust < 0.3 * 0.5 and air_tilt < np.radians(5)
    assert gnd_tilt == 0.0 and gnd.attitude.flags & FLAG_ON_GROUND
    assert abs(gnd.outputs["d_z"]) < 1e-9 and gnd.attitude.thrust > 0.8 * 0.5


def _stop_during(what: str):
    async def during(node, vehicle, proxy):
        from px4_smc.offboard.node import FLYING

        while node.phase != FLYING or node._t0 is None:
            await asyncio.sleep(0.01)
        await asyncio.sleep(2.0)
        core = vehicle.core
        if what == "disarm":
            core.say(4, "\x1b[33mPreflight Fail: Attitude failure (pitch)\x1b[0m")
            core.say(4, "Failsafe activated")
            core._disarm("")
        else:  # PX4 takes over: HOLD
            core._set_mode("HOLD")
    return during


@pytest.mark.parametrize("what", ["disarm", "mode"])
def test_vehicle_that_ends_the_flight_stops_the_node_at_once_with_px4s_words(what):
    """PX4 disarms by failsafe (or leaves OFFBOARD) mid-flight: the node stops streaming within a
    telemetry period or two, reports why with PX4's own text (no ANSI codes) and does not complete."""
    sc = lf.short_step(10.0)
    out = run_async(lf.fly_through_proxy(sc, lockstep=False, seed=3, gains="tuned", during=_stop_during(what)),
                    timeout=60)
    r = out.result
    assert not r.completed
    t = r.record.arrays()["t"]
    assert t[-1] < 4.0, t[-1]  # stopped right after the 2 s mark, not at the scenario's 10 s
    if what == "disarm":
        assert r.reason.startswith("vehicle failsafe") or r.reason.startswith("vehicle disarmed"), r.reason
        assert "Attitude failure (pitch)" in r.reason and "\x1b" not in r.reason, r.reason
    else:
        assert r.reason.startswith("vehicle left OFFBOARD"), r.reason


def test_velocity_blend_leaves_a_consistent_vehicle_as_it_flies():
    """``velocity_blend_s``: where position and velocity agree (the fake vehicle's truth telemetry) the
    blended velocity is the reported one to within dp/dt's discretisation, and the step flies the same."""
    sc = lf.short_step(8.0)

    async def both():
        a = await lf.fly_through_proxy(sc, lockstep=True, seed=4, gains="tuned")
        b = await lf.fly_through_proxy(sc, lockstep=True, seed=4, gains="tuned",
                                       node_kw={"velocity_blend_s": 0.5})
        return a, b

    a, b = run_async(both(), timeout=60)
    assert a.result.completed and b.result.completed, b.result.reason
    for ax in ("x", "y", "z"):
        (mp1, ts1), (mp2, ts2) = _metrics(a, ax), _metrics(b, ax)
        assert abs(ts2 - ts1) < 0.05 and abs(mp2 - mp1) < 0.2, (ax, ts1, ts2, mp1, mp2)


def _starve_during(t_start: float, t_len: float, *, delay: float = 0.5, gap: float = 0.15, period: float = 0.25):
    """What a starved PX4 did to its stream (jMAVSim, 2026-12-22): the samples 0.5-0.9 s of vehicle time late at
    the node and arriving with gaps of 136-184 ms four times a second. Reproduced on the link: the telemetry's
    delay ramped to ``delay`` (a step would be a silence, which the telemetry watchdog takes for a lost link)
    and ``gap`` s blackouts every ``period`` s, from ``t_start`` s of the scenario for ``t_len`` s."""
    from sitl.faultproxy import DOWN, Impairment

    async def during(node, vehicle, proxy):
        while node._t0 is None:
            await asyncio.sleep(0.01)
        await asyncio.sleep(t_start)
        for k in range(int(t_len / period)):
            proxy.blackout(k * period, gap, directions=(DOWN,))
        for i in range(1, 11):
            proxy.set_impairment(DOWN, Impairment(delay=delay * i / 10))
            await asyncio.sleep(0.1)
        await asyncio.sleep(t_len - 1.0)
        proxy.set_impairment(DOWN, Impairment())

    return during


def test_late_bursty_telemetry_hands_the_vehicle_to_px4_and_back(tmp_path, capsys):
    """A starved PX4's stream (late, in bursts) while the jMAVSim airframe hovers after the step: without the
    fall-back the SMC, holding each command through the gaps on a state half a second old, throws the vehicle
    about (z overshoots by tens of per cent); with it, PX4's position controller holds the reference, the law
    resumes from its initial state once the stream is clean for a second, and the flight is as if nothing
    happened. The node's log re-runs bit for bit across the hand-back (its ``dt`` of 0)."""
    import json

    from px4_smc.cli import main
    from px4_smc.offboard.telemetry_gaps import GapWatch

    sc = lf.short_step(16.0, t_xy=6.0)
    kw = dict(proxy_kw={}, seed=1, gains="configs/gains/smc_px4_jmavsim_iris.yaml", profile="jmavsim_iris",
              vehicle_kw={"airframe": "jmavsim_iris"}, during=_starve_during(9.0, 4.0))
    log = tmp_path / "node.ulg"

    async def both():
        on = await lf.fly_through_proxy(sc, node_kw={"delay_compensation": "auto", "log_path": str(log)}, **kw)
        off = await lf.fly_through_proxy(sc, node_kw={"delay_compensation": "auto", "gap_watch": None}, **kw)
        return on, off

    on, off = run_async(both(), timeout=150)
    assert on.result.completed and off.result.completed, (on.result.reason, off.result.reason)
    st = on.result.stats
    assert st["fallbacks"] == 1 and 3.5 <= st["fallback_s"] <= 6.5, st
    texts = [t for _, t in on.result.events]
    thin = [i for i, t in enumerate(texts) if t.startswith("telemetry thin at")]
    back = [i for i, t in enumerate(texts) if t.startswith("telemetry recovered at")]
    assert len(thin) == 1 and len(back) == 1 and thin[0] < back[0], texts
    t_thin = float(texts[thin[0]].split(" at ")[1].split(" s")[0])
    assert 9.0 <= t_thin <= 11.0, texts[thin[0]]
    rec = on.result.record.arrays()
    by_px4 = np.isnan(rec["sent"][:, 0])  # position setpoints: no attitude from the node
    # one per sample: the stream is thinned to about half its 100 Hz for part of that time
    assert 0.3 * st["fallback_s"] * 100 <= by_px4.sum() <= st["fallback_s"] * 100 + 5, by_px4.sum()
    assert not by_px4[rec["t"] < 9.0].any() and not by_px4[rec["t"] > 15.5].any()
    assert on.scored["extras"]["fallback_s"] == st["fallback_s"]
    for ax in ("x", "y", "z"):
        assert (on.scored["axes"][ax]["overshoot_pct"] or 0.0) < 3.0, (ax, on.scored["axes"][ax])
    assert (off.scored["axes"]["z"]["overshoot_pct"] or 0.0) > 20.0, off.scored["axes"]["z"]  # the harm it averts
    assert off.result.stats["fallbacks"] == 0

    assert main(["replay", str(log), "--rerun", "--json"]) == 0
    rr = json.loads(capsys.readouterr().out)["extras"]["rerun"]
    assert rr["bit_exact"] is True, rr
    assert rr["refused_steps"] == 2  # the first step and the hand-back (dt = 0), refused by node and re-run alike
