"""Flights through sitl.faultproxy (node <-> proxy <-> fake vehicle, loopback, free ports, real time).

Issue 9: a lossy, jittery link; a 2 s blackout (both failsafes, no silent resume); reordered and
duplicated telemetry never runs the controller backwards in time.  The full-figure run (50 ms +- 25 ms)
is scripts/lossy_flight.py: at that delay the Table 7 SMC limit-cycles (see docs/robustness.md) unless the
node predicts the state over the round trip (``NodeConfig.delay_compensation="auto"``, tested here).
"""

from __future__ import annotations

import asyncio
import math
import re
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rb_helpers import load_script, run_async

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from pymavlink.dialects.v20 import common as mav  # noqa: E402

from px4_smc.offboard import px4  # noqa: E402
from px4_smc.offboard.node import FAILSAFE, FLYING  # noqa: E402
from px4_smc.offboard.supervisor import SafetyLimits  # noqa: E402

lf = load_script("lossy_flight")


def test_step_flight_through_20pct_loss_and_jitter_settles_within_1_5x_clean():
    """20 % loss both ways + 20 ms +- 10 ms both ways (40 ms mean round trip, heavy reordering)."""
    async def both():
        sc = lf.short_step(8.0)
        clean = await lf.fly_through_proxy(sc, lockstep=True, seed=1)
        lossy = await lf.fly_through_proxy(sc, proxy_kw=dict(loss=0.2, delay=0.02, jitter=0.01, seed=1), seed=1)
        return clean, lossy

    clean, lossy = run_async(both(), timeout=60)
    assert clean.result.completed and lossy.result.completed, lossy.result.reason
    for ax in ("x", "y"):
        a, b = clean.ts(ax), lossy.ts(ax)
        assert a is not None and b is not None, (ax, a, b)
        assert b <= 1.5 * a, (ax, a, b)
    up, down = lossy.proxy["up"], lossy.proxy["down"]
    # the impairment was real: about a fifth dropped each way, and telemetry overtaken in flight
    assert 0.15 < up["dropped"] / up["received"] < 0.25 and 0.15 < down["dropped"] / down["received"] < 0.25
    assert down["reordered"] > 100
    t = lossy.result.record.arrays()["t"]
    assert np.all(np.diff(t) > 0)  # reordered telemetry never made the controller step backwards
    assert lossy.result.stats["telemetry_dropped"] > 0


def test_issue9_figure_50ms_jitter_20pct_loss_settles_within_1_5x_clean_with_delay_compensation():
    """Issue 9's figure: 20 % loss + 50 ms +- 25 ms each way (100 ms mean round trip, beyond the SMC's
    70-80 ms delay margin) settles within 1.5x the clean run once the node predicts over the round trip."""
    async def both():
        sc = lf.short_step(10.0)
        clean = await lf.fly_through_proxy(sc, lockstep=True, seed=1)
        lossy = await lf.fly_through_proxy(sc, proxy_kw=dict(loss=0.2, delay=0.05, jitter=0.025, seed=1), seed=1,
                                           node_kw={"delay_compensation": "auto"})
        return clean, lossy

    clean, lossy = run_async(both(), timeout=60)
    assert clean.result.completed and lossy.result.completed, lossy.result.reason
    for ax in ("x", "y"):
        a, b = clean.ts(ax), lossy.ts(ax)
        assert a is not None and b is not None, (ax, a, b)
        assert b <= 1.5 * a, (ax, a, b)
    up, down = lossy.proxy["up"], lossy.proxy["down"]
    assert 0.15 < up["dropped"] / up["received"] < 0.25 and 0.15 < down["dropped"] / down["received"] < 0.25
    assert 0.045 < up["delay_sum"] / up["forwarded"] < 0.055  # the delay was real: 50 ms mean each way
    st = lossy.result.stats
    horizon = st["delay_horizon_s_sum"] / st["steps"]
    assert 0.07 < horizon < 0.13, horizon  # the estimated round trip: about 100 ms
    t = lossy.result.record.arrays()["t"]
    assert np.all(np.diff(t) > 0)


def test_delay_compensator_clock_and_prediction():
    from px4_smc.offboard.delay import DelayCompensator

    g, m, full = 9.81, 1.5, 30.0
    dc = DelayCompensator(m, full, g, sample_period_s=0.01)
    off = 100.0  # node clock = vehicle clock + 100 s, same rate
    # TIMESYNC at 10 Hz for 2 s: 40 ms up, 60 ms down (rtt 100 ms), every fourth 20/20 ms
    for k in range(20):
        up, down = (0.02, 0.02) if k % 4 == 0 else (0.04, 0.06)
        w1 = off + 0.1 * k
        ts1 = dc.timesync_request(int(w1 * 1e9))
        v_r = (w1 + up) - off
        assert dc.on_timesync(int(v_r * 1e9), ts1, int((w1 + up + down) * 1e9))
    assert not dc.on_timesync(123, 456, 789)  # not ours
    cm = dc.clock_model
    # the minimum filter keeps the symmetric 20/20 ms replies: offset exact, rate 1
    assert abs(cm.vehicle_time(off + 5.0) - 5.0) < 1e-6 and abs(cm.rate - 1.0) < 1e-9
    mean_rtt, max_rtt = cm.round_trip()
    assert abs(mean_rtt - (5 * 0.04 + 15 * 0.1) / 20) < 1e-9 and abs(max_rtt - 0.1) < 1e-9
    # hover thrust, level: no acceleration -> constant velocity over the horizon
    hover = m * g / full
    stamp = 20.0
    dc.on_command(int((stamp + off - 1.0) * 1e9), (1.0, 0.0, 0.0, 0.0), hover)
    now = int((stamp + off + 0.05) * 1e9)  # the sample arrived 50 ms old
    pos, vel, h = dc.predict(stamp, now, now, (0.0, 0.0, -5.0), (1.0, 0.0, 0.0))
    assert abs(h - (0.05 + 0.5 * mean_rtt)) < 1e-6  # its age + the uplink's half round trip
    assert abs(pos[0] - h) < 1e-9 and abs(pos[2] + 5.0) < 1e-9 and vel == (1.0, 0.0, 0.0)
    # pitched forward at hover-ish thrust: accelerates north over the horizon
    dc.on_command(now, (math.cos(-0.1), 0.0, math.sin(-0.1), 0.0), hover / math.cos(0.2))
    pos2, vel2, _ = dc.predict(stamp + 0.01, now + 10**7, now + 10**7, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0))
    assert vel2[0] > 0.0 and pos2[0] > 0.0 and abs(vel2[2]) < 1e-9
    # the horizon is bounded by what the link can have: the largest round trip + two telemetry periods
    _, _, h3 = dc.predict(stamp, now + 10**9, now + 10**9, (0, 0, 0), (0, 0, 0))
    assert abs(h3 - (max_rtt + 0.02)) < 1e-9 and dc.stats["horizon_clipped"] == 1


def test_tuned_smc_needs_the_delay_compensation_that_fly_turns_on_for_real_time_links():
    """The tuned SMC through PX4's inner loop: 20 ms each way (no loss) and x overshoots and settles late
    without the prediction (it never settled before eq. (13)'s tilt was sent at the setpoint's yaw); with it (``fly``'s default on a real-time link) x and y settle, overshooting < 10 %."""
    async def three():
        sc = lf.short_step(10.0)
        clean = await lf.fly_through_proxy(sc, lockstep=True, seed=1, gains="tuned")
        kw = dict(delay=0.02, seed=1)
        raw = await lf.fly_through_proxy(sc, proxy_kw=kw, seed=1, gains="tuned")
        comp = await lf.fly_through_proxy(sc, proxy_kw=kw, seed=1, gains="tuned",
                                          node_kw={"delay_compensation": "auto"})
        return clean, raw, comp

    clean, raw, comp = run_async(three(), timeout=90)
    assert clean.result.completed and raw.result.completed and comp.result.completed
    # the margin is (nearly) gone without it: x overshoots and settles later (measured 9.9 %, 1.7x; since
    # the x/y laws take the model's thrust 9.6 %, 1.28-1.58x, the lower figures on a loaded machine)
    assert raw.ts("x") is None or raw.ts("x") > 1.2 * clean.ts("x")
    assert raw.scored["axes"]["x"]["overshoot_pct"] > 5.0
    for ax in ("x", "y"):
        assert comp.ts(ax) is not None and comp.ts(ax) <= 2.0 * clean.ts(ax), (ax, clean.ts(ax), comp.ts(ax))
        assert comp.scored["axes"][ax]["overshoot_pct"] < 10.0, ax


def test_fly_turns_delay_compensation_on_for_real_time_links_only():
    import argparse

    from px4_smc.commands.fly import delay_compensation_for

    def ns(connect=None, lockstep=True, dc=None):
        return argparse.Namespace(connect=connect, lockstep=lockstep, delay_compensation=dc)

    assert delay_compensation_for(ns()) == "off"  # lockstep fake vehicle: no delay to predict over
    assert delay_compensation_for(ns(lockstep=False)) == "auto"  # --realtime
    assert delay_compensation_for(ns(connect="udpin://127.0.0.1:14540")) == "auto"
    assert delay_compensation_for(ns(connect="udpin://127.0.0.1:14540", dc="off")) == "off"


def test_delay_compensation_option_is_checked():
    from px4_smc.offboard import NodeConfig

    assert NodeConfig().delay_compensation == "off"
    with pytest.raises(ValueError, match="delay_compensation"):
        NodeConfig(delay_compensation="on")


def test_two_second_blackout_fires_both_failsafes_and_the_node_never_resumes():
    com_of_loss_t = 1.0
    log: dict = {"vehicle_failsafe": None, "after_failsafe": [], "modes": []}

    async def during(node, vehicle, proxy):
        core = vehicle.core
        say = core.say

        def spy_say(severity, text):
            if "Offboard signal lost" in text and log["vehicle_failsafe"] is None:
                log["vehicle_failsafe"] = (core.t_us, core.last_sp_us)
            say(severity, text)

        core.say = spy_say
        handle = core.handle

        def spy_handle(msg, link=None):
            if node.phase == FAILSAFE or node._failsafe_at is not None:
                t = msg.get_type()
                log["after_failsafe"].append((t, getattr(msg, "command", None),
                                              (getattr(msg, "param2", None), getattr(msg, "param3", None))))
            handle(msg, link)

        core.handle = spy_handle
        while not (node.phase == FLYING and core.t > 2.5):
            await asyncio.sleep(0.01)
        assert core.params["COM_OF_LOSS_T"] == com_of_loss_t
        log["blackout_at"] = time.monotonic()
        proxy.blackout(0.0, 2.0)
        end = time.monotonic() + 4.5  # the blackout, then 2.5 s of a working link
        while time.monotonic() < end:
            log["modes"].append((time.monotonic(), core.mode, core.armed))
            await asyncio.sleep(0.02)
        log["setpoints_at_end"] = core.setpoints_received

    # command_timeout_s 1 s: the node's HOLD is resent at +0, +1, +2, +3 s after its failsafe, so the node
    # is still up (and receiving telemetry) when the link comes back at about +1.5 s
    out = run_async(lf.fly_through_proxy(lf.short_step(60.0), proxy_kw=dict(seed=2), during=during,
                                         node_kw={"command_timeout_s": 1.0}), timeout=60)
    r = out.result
    assert "telemetry silent" in r.reason, r.reason
    # the node: failsafe within 0.6 s of the last telemetry it accepted (the watchdog's own figure:
    # r.last_telemetry_at is later, telemetry accepted - and not acted on - after the link came back)
    silent = float(re.search(r"telemetry silent for ([0-9.]+) s", r.reason).group(1))
    assert SafetyLimits().telemetry_timeout_s <= silent <= 0.6
    log["silent_s"] = silent
    assert r.last_telemetry_at > r.failsafe_at + 1.2  # the link did come back while the node was still up
    # the vehicle: its own offboard-loss failsafe at COM_OF_LOSS_T after the last setpoint it got
    t_fs, t_sp = log["vehicle_failsafe"]
    assert abs((t_fs - t_sp) * 1e-6 - com_of_loss_t) <= 0.005, (t_fs, t_sp)
    # when the link came back nothing put the vehicle back into OFFBOARD: the node sent no setpoint
    # and no OFFBOARD or ARM command after its failsafe (only HOLD, its explicit failsafe decision)
    assert not any(m[0] in ("SET_ATTITUDE_TARGET", "SET_POSITION_TARGET_LOCAL_NED") for m in log["after_failsafe"])
    cmds = [m for m in log["after_failsafe"] if m[0] == "COMMAND_LONG"]
    assert all(c[1] == mav.MAV_CMD_DO_SET_MODE and c[2] == tuple(map(float, px4.MODE_HOLD)) for c in cmds), cmds
    after = [m for t, m, _ in log["modes"] if t > log["blackout_at"] + 2.0]
    assert after and "OFFBOARD" not in after
    assert out.vehicle.core.setpoints_received == log["setpoints_at_end"]


# --------------------------------------------------- reordered / duplicated telemetry at the handlers
class _Conn:
    def __init__(self):
        self.mav = mav.MAVLink(None, srcSystem=245, srcComponent=190)
        self.sent = []

    def send(self, msg):
        self.sent.append(msg)
        return True


class _RecordingLaw:
    """Wraps the SMC position law; records (t, dt, yaw) of every step it is asked to take."""

    def __init__(self, law):
        self.law, self.calls = law, []

    def initial_state(self):
        return self.law.initial_state()

    def step(self, state, est, sp, dt):
        self.calls.append((est.t, dt, float(est.euler[2])))
        return self.law.step(state, est, sp, dt)


def _flying_node():
    import dataclasses

    from px4_smc.config import load_config
    from px4_smc.gains import gain_path, load_gains
    from px4_smc.offboard import NodeConfig, OffboardNode, build_position_law, load_profile
    from px4_smc.scenarios import load_scenario

    cfg, prof = load_config(), load_profile("paper")
    law = _RecordingLaw(build_position_law("smc", load_gains(gain_path("smc", "paper")), cfg, prof))
    sc = dataclasses.replace(load_scenario("step"), duration=1e6)
    node = OffboardNode(NodeConfig(url="udpout://127.0.0.1:9"), sc, prof, SafetyLimits(), law)
    node._conn = _Conn()
    node._loop = asyncio.new_event_loop()
    node.phase = FLYING
    return node, law


def _telemetry(n):
    """n samples 10 ms apart: (ATTITUDE_QUATERNION, LOCAL_POSITION_NED), yaw = 0.01 * ms (encodes time)."""
    out = []
    for i in range(1, n + 1):
        ms = 10 * i
        yaw = 1e-4 * ms
        q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        out.append(mav.MAVLink_attitude_quaternion_message(ms, *q, 0.0, 0.0, 0.0, [0.0] * 4))
        out.append(mav.MAVLink_local_position_ned_message(ms, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0))
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_reordered_and_duplicated_telemetry_never_steps_backwards(data):
    msgs = _telemetry(40)
    # each message delivered 1-3 times, each copy displaced by up to 8 slots (a jittery, duplicating link)
    keyed = []
    for i, m in enumerate(msgs):
        for _ in range(data.draw(st.integers(1, 3))):
            keyed.append((i + data.draw(st.floats(-8, 8)), len(keyed), m))
    keyed.sort()
    node, law = _flying_node()
    try:
        for _, _, m in keyed:
            (node._on_attitude_quaternion if m.get_type() == "ATTITUDE_QUATERNION" else node._on_local_position)(m)
    finally:
        node._loop.close()
    ts = [c[0] for c in law.calls]
    assert ts and all(b > a for a, b in zip(ts, ts[1:]))  # vehicle time strictly increases step to step
    assert all(c[1] > 0 for c in law.calls[1:])  # dt > 0 (the first step has dt 0)
    yaws = [c[2] for c in law.calls]
    assert all(b >= a - 1e-12 for a, b in zip(yaws, yaws[1:]))  # the attitude used never goes back either
    assert len(node._conn.sent) == node.stats["steps"] >= len(law.calls)  # one setpoint per accepted sample
