"""The offboard node against a tiny PX4-like responder over UDP loopback (free ports, time-bounded)."""

import asyncio
import dataclasses
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest

from px4_smc.config import load_config
from px4_smc.gains import gain_path, load_gains
from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile
from px4_smc.offboard.node import FLYING
from px4_smc.offboard import px4
from px4_smc.scenarios import load_scenario
from responder import MiniVehicle

CFG = load_config()
PROFILE = load_profile("paper")


def _node(port, duration=20.0, log_path=None, **kw):
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), CFG, PROFILE)
    sc = dataclasses.replace(load_scenario("step"), duration=duration)
    nc = NodeConfig(url=f"udpout://127.0.0.1:{port}", log_path=log_path, land_timeout_s=20.0,
                    connect_timeout_s=5.0, **kw)
    return OffboardNode(nc, sc, PROFILE, SafetyLimits(), law)


def test_lockstep_flight_completes_lands_disarms_and_logs(tmp_path):
    async def main():
        v = await MiniVehicle(lockstep=True).start()
        try:
            node = _node(v.port, 20.0, log_path=str(tmp_path / "n.ulg"))
            r = await asyncio.wait_for(node.run(), 30)
        finally:
            await v.stop()
        return r, v
    r, v = asyncio.run(main())
    assert r.completed, r.reason
    assert not v.armed and v.mode == px4.MODE_LAND
    a = r.record.arrays()
    assert np.all(np.diff(a["t"]) > 0)  # never backwards
    assert np.all((a["sent"][:, 3] >= 0) & (a["sent"][:, 3] <= 1))
    assert a["position"][-1, 2] < -10.0  # climbing to 20 m
    assert r.params["MPC_THR_HOVER"] == pytest.approx(0.49)
    from pyulog import ULog
    ulog = ULog(str(tmp_path / "n.ulg"))
    names = {d.name for d in ulog.data_list}
    assert {"offboard_estimate", "offboard_attitude_target", "offboard_controller", "offboard_reference"} <= names
    att = next(d for d in ulog.data_list if d.name == "offboard_attitude_target")
    assert len(att.data["thrust"]) == len(a["t"])
    assert any("flying" in m.message for m in ulog.logged_messages)


def test_realtime_short_flight():
    async def main():
        v = await MiniVehicle(lockstep=False).start()
        try:
            node = _node(v.port, 3.0)
            t0 = time.perf_counter()
            r = await asyncio.wait_for(node.run(), 20)
            return r, time.perf_counter() - t0
        finally:
            await v.stop()
    r, wall = asyncio.run(main())
    assert r.completed, r.reason
    assert len(r.record.t) > 200  # ~100 Hz for 3 s


def test_telemetry_stop_fires_node_failsafe_within_0_6_s():
    async def main():
        v = await MiniVehicle(lockstep=False).start()
        try:
            node = _node(v.port, 60.0)
            task = asyncio.create_task(node.run())
            while not (node.phase == FLYING and len(node.record.t) > 100):
                await asyncio.sleep(0.01)
            v.telemetry_on = False
            r = await asyncio.wait_for(task, 10)
            return r, v
        finally:
            await v.stop()
    r, v = asyncio.run(main())
    assert "telemetry silent" in r.reason
    assert r.failsafe_at - r.last_telemetry_at <= 0.6
    assert v.mode == px4.MODE_HOLD  # the node commanded HOLD
    n_sent_after = v.n_setpoints
    assert n_sent_after > 0


def test_stale_and_duplicate_telemetry_dropped():
    class Conn:
        def __init__(self):
            self.sent = []
            import pymavlink.dialects.v20.common as m
            self.mav = m.MAVLink(None, srcSystem=245, srcComponent=190)

        def send(self, msg):
            self.sent.append(msg)

    async def main():
        node = _node(1, 60.0)
        node._conn = Conn()
        node._loop = asyncio.get_running_loop()
        node.phase = FLYING
        node._att = (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        for t in (0.01, 0.02, 0.02, 0.015, 0.03, math.nan):
            node._on_position(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), time.perf_counter_ns())
        node._on_position(0.04, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0), time.perf_counter_ns())
        return node
    node = asyncio.run(main())
    assert node.stats["steps"] == 3
    assert node.stats["telemetry_dropped"] == 4
    assert len(node._conn.sent) == 3


def _fly_subprocess(port, *extra):
    """The node as a process; its output goes to files (``proc.out``: read with :func:`_said`), not pipes that
    nobody reads while it flies (a full pipe would stop it in a write)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    out = tempfile.TemporaryFile()
    proc = subprocess.Popen([sys.executable, "-m", "px4_smc.cli", "fly", "--connect", f"udpout://127.0.0.1:{port}",
                             "--vehicle", "paper", "--gains", "paper", "--duration", "60", *extra],
                            stdout=out, stderr=subprocess.STDOUT, env=env)
    proc.out = out
    return proc


def _said(proc, tail: int = 2000) -> str:
    """The last ``tail`` characters the node wrote (stdout and stderr)."""
    proc.out.seek(0)
    return proc.out.read().decode(errors="replace")[-tail:]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_node_process_killed_or_interrupted(sig):
    """SIGKILL: the vehicle's offboard-loss failsafe fires. SIGINT (Ctrl-C): the node lands and disarms."""
    async def main():
        v = await MiniVehicle(lockstep=False, of_loss_t=0.5).start()
        proc = _fly_subprocess(v.port)
        try:
            deadline = time.monotonic() + 20
            while not (v.armed and v.mode == px4.MODE_OFFBOARD and v.n_setpoints > 300):
                assert time.monotonic() < deadline and proc.poll() is None, _said(proc)
                await asyncio.sleep(0.02)
            await asyncio.sleep(0.5)
            proc.send_signal(sig)
            deadline = time.monotonic() + 15
            while time.monotonic() < deadline:
                if sig == signal.SIGKILL and v.failsafe_at is not None:
                    break
                if sig == signal.SIGINT and not v.armed:
                    break
                await asyncio.sleep(0.02)
            return v
        finally:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            proc_output.append(_said(proc))
            await v.stop()
    proc_output: list[str] = []
    v = asyncio.run(main())
    # what the node said, for a failure's message
    said = proc_output[0] if proc_output else ""
    if sig == signal.SIGKILL:
        assert v.failsafe_at is not None and v.mode == px4.MODE_HOLD, (v.events, said)
    else:
        assert v.failsafe_at is None, (v.events, said)
        assert any("AUTO.LAND" in e for _, e in v.events) and not v.armed, (v.events, said)


@pytest.mark.skipif(not os.environ.get("PX4_SITL_URL"), reason="set PX4_SITL_URL (e.g. udpin://127.0.0.1:14540)")
def test_px4_sitl_short_hover():
    """Against a running PX4 SITL (SIH or jMAVSim): a 15 s step flight with Table 7 completes and lands
    (tests/offboard/test_px4_sitl.py flies the whole step with the targets)."""
    prof = load_profile(os.environ.get("PX4_SITL_PROFILE", "px4_sih_quadx"))
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), CFG, prof)
    sc = dataclasses.replace(load_scenario("step"), duration=15.0)
    nc = NodeConfig(url=os.environ["PX4_SITL_URL"], target=(0, 0), land_timeout_s=60.0)
    r = asyncio.run(OffboardNode(nc, sc, prof, SafetyLimits(), law).run())
    assert r.completed, r.reason
