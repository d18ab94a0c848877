"""Issue 9, nothing lost: kill -9 of the fake vehicle, of the node and of `px4-smc tune`; a full disk.

Processes are real subprocesses on loopback free ports, killed with SIGKILL; what they wrote is read back
with pyulog (ULog) or compared with an uninterrupted run (tune).
"""

from __future__ import annotations

import asyncio
import dataclasses
import importlib.util
import json
import os
import re
import resource
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rb_helpers import run_async

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)
pyulog = pytest.importorskip("pyulog")

from px4_smc.config import load_config  # noqa: E402
from px4_smc.gains import gain_path, load_gains  # noqa: E402
from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile  # noqa: E402
from px4_smc.offboard.node import FLYING  # noqa: E402
from px4_smc.scenarios import load_scenario  # noqa: E402
from sitl import FakeVehicle  # noqa: E402

ENV = dict(os.environ, PYTHONUNBUFFERED="1")
CLI = [sys.executable, "-m", "px4_smc.cli"]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _last_timestamp_s(path: Path, topic: str) -> float:
    ulog = pyulog.ULog(str(path))
    d = next(d for d in ulog.data_list if d.name == topic)
    ts = d.data["timestamp"]
    assert np.all(np.diff(ts.astype(np.int64)) >= 0)
    return float(ts[-1]) * 1e-6


def test_kill9_of_the_fake_vehicle_leaves_a_ulog_read_up_to_1_s_before_the_kill(tmp_path):
    port = _free_udp_port()
    fv = subprocess.Popen(CLI + ["fake-vehicle", "--mavlink", f"udpin://127.0.0.1:{port}", "--log", str(tmp_path)],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        assert "fake vehicle up" in fv.stdout.readline()

        async def fly_and_kill():
            cfg, prof = load_config(), load_profile("paper")
            law = build_position_law("smc", load_gains(gain_path("smc", "paper")), cfg, prof)
            sc = dataclasses.replace(load_scenario("step"), duration=60.0)
            node = OffboardNode(NodeConfig(url=f"udpout://127.0.0.1:{port}", land=False, connect_timeout_s=10.0),
                                sc, prof, SafetyLimits(), law)
            task = asyncio.create_task(node.run())
            while not (node.phase == FLYING and len(node.record.t) > 200):  # ~2 s of flight at 100 Hz
                assert not task.done(), task.result().reason
                await asyncio.sleep(0.02)
            t_kill = node._t_last  # the vehicle's clock (s since boot) at the kill
            fv.send_signal(signal.SIGKILL)
            r = await asyncio.wait_for(task, 20)
            return t_kill, r

        t_kill, r = run_async(fly_and_kill(), timeout=60)
        assert "telemetry silent" in r.reason  # the node noticed and failed safe
    finally:
        fv.kill()
        fv.wait(10)
    assert fv.returncode == -signal.SIGKILL
    logs = sorted(tmp_path.glob("*.ulg"))
    assert len(logs) == 1, logs
    for topic in ("vehicle_local_position", "vehicle_attitude", "actuator_outputs"):
        last = _last_timestamp_s(logs[0], topic)
        print(f"vehicle ULog {topic}: last sample {t_kill - last:.3f} s before the kill")
        assert t_kill - last <= 1.0, (topic, t_kill, last)


def test_kill9_of_the_node_leaves_a_ulog_read_up_to_1_s_before_the_kill(tmp_path):
    async def main():
        v = await FakeVehicle(urls=["udpin://127.0.0.1:0"], speed=1.0).start()
        port = v.local_addresses[0][1]
        proc = subprocess.Popen(CLI + ["fly", "--connect", f"udpout://127.0.0.1:{port}", "--vehicle", "paper",
                                       "--duration", "60", "--out", str(tmp_path)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV)
        try:
            deadline = time.monotonic() + 30
            while not (v.core.armed and v.core.mode == "OFFBOARD" and v.core.setpoints_received > 300):
                assert time.monotonic() < deadline and proc.poll() is None
                await asyncio.sleep(0.02)
            await asyncio.sleep(0.5)
            t_kill = v.core.t
            proc.send_signal(signal.SIGKILL)
            proc.wait(10)
            await asyncio.sleep(1.5)  # COM_OF_LOSS_T = 1 s of silence
            return t_kill, v.core.mode, v.core.failsafe
        finally:
            if proc.poll() is None:
                proc.kill()
            await v.stop()

    t_kill, mode, failsafe = run_async(main(), timeout=60)
    assert failsafe and mode != "OFFBOARD"  # the vehicle's own offboard-loss failsafe took over
    log = tmp_path / "step_smc_node.ulg"
    for topic in ("offboard_estimate", "offboard_attitude_target"):
        last = _last_timestamp_s(log, topic)
        print(f"node ULog {topic}: last sample {t_kill - last:.3f} s before the kill")
        assert t_kill - last <= 1.0, (topic, t_kill, last)


# ----------------------------------------------------------------------------------------------- tune
def _short_space(tmp_path: Path) -> Path:
    """The tiny search space of tests/test_tuning.py (2 s flights)."""
    text = (Path(__file__).resolve().parents[1] / "test_tuning.py").read_text()
    p = tmp_path / "short.yaml"
    p.write_text(re.search(r'SHORT = """(.*?)"""', text, re.S).group(1))
    return p


def _tune(space: Path, out: Path, *extra: str) -> list[str]:
    return ["tune", "--controller", "smc", "--space", str(space), "--iterations", "3", "--particles", "2",
            "--executor", "serial", "--seed", "5", "--quiet", "--out", str(out), *extra]


def test_killed_tune_resumes_from_its_checkpoint_to_the_same_result(tmp_path):
    space = _short_space(tmp_path)
    # numba's JIT compile would dominate three tiny runs: the plain-Python path, the same in all three
    env = dict(ENV, NUMBA_DISABLE_JIT="1")
    ref = subprocess.run(CLI + _tune(space, tmp_path / "ref.yaml"), capture_output=True, text=True, timeout=120,
                         env=env)
    assert ref.returncode == 0, ref.stderr
    ck = tmp_path / "cut.tune" / "checkpoint.json"
    proc = subprocess.Popen(CLI + _tune(space, tmp_path / "cut.yaml"), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    try:
        deadline = time.monotonic() + 60
        while not ck.exists():  # the first checkpoint (iteration 0, the initial swarm) is out: kill
            assert proc.poll() is None and time.monotonic() < deadline, "tune ended before it could be killed"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    cut_at = json.loads(ck.read_text())["state"]["iteration"]  # a whole checkpoint, never a torn one
    assert cut_at < 2 and not (tmp_path / "cut.yaml").exists()
    res = subprocess.run(CLI + _tune(space, tmp_path / "cut.yaml", "--resume", str(tmp_path / "cut.tune")),
                         capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr
    import yaml

    a, b = (yaml.safe_load((tmp_path / n).read_text()) for n in ("ref.yaml", "cut.yaml"))
    assert a["gains"] == b["gains"]
    assert (tmp_path / "ref.yaml").read_text().splitlines()[1] == (tmp_path / "cut.yaml").read_text().splitlines()[1]


# ------------------------------------------------------------------------------------------ full disk
def _limited(nbytes: int):
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write() then fails with EFBIG, as on a full disk
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return pre


def test_full_disk_during_simulate_out_is_a_one_line_error_and_no_torn_file(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "step_smc.csv").write_text("the previous run\n")
    r = subprocess.run(CLI + ["simulate", "step", "--duration", "3", "--out", str(out)], capture_output=True,
                       text=True, timeout=120, env=ENV, preexec_fn=_limited(5_000))
    assert r.returncode != 0
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in r.stderr and "step_smc.csv" in err[0], r.stderr
    assert "File too large" in err[0]
    assert (out / "step_smc.csv").read_text() == "the previous run\n"  # the old file, whole
    assert sorted(p.name for p in out.iterdir()) == ["step_smc.csv"]  # no temporary left behind


def test_full_disk_while_the_fake_vehicle_logs_stops_the_log_not_the_vehicle(tmp_path):
    """ENOSPC/EFBIG on its ULog: the writer keeps the file readable up to its last whole flush, the
    vehicle says "Logging stopped" and flies on (before, the error escaped from advance() and stopped
    the vehicle's clock task)."""
    code = f"""
import math, sys
from sitl import VehicleCore
from px4_smc.offboard import px4
from pymavlink.dialects.v20 import common as mav
core = VehicleCore(log_dir={str(tmp_path)!r})
m = mav.MAVLink(None, srcSystem=245, srcComponent=190)
sp = lambda: m.set_attitude_target_encode(core.time_boot_ms, 1, 1, px4.ATTITUDE_TYPE_MASK, [1.0, 0, 0, 0], 0, 0, 0, 0.6)
for _ in range(20):
    core.handle(sp()); core.advance(10)
core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_DO_SET_MODE, 0, 1.0, 6.0, 0, 0, 0, 0, 0))
core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0, 0, 0, 0, 0, 0, 0))
for _ in range(3000):
    core.handle(sp()); core.advance(10)
core.close()
print(core.log_errors, core.t, core.armed, all(math.isfinite(v) for v in core.state),
      [t for _, _, t in core.statustexts if "Logging" in t])
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=ENV,
                       preexec_fn=_limited(450_000), cwd=str(Path(__file__).resolve().parents[2]))
    assert r.returncode == 0, r.stderr[-2000:]
    errors, t, armed, finite, texts = r.stdout.split(" ", 4)
    assert int(errors) == 1 and float(t) >= 29.9 and armed == "True" and finite == "True", r.stdout
    assert "Logging stopped" in texts
    logs = list(tmp_path.glob("*.ulg"))
    assert len(logs) == 1 and logs[0].stat().st_size <= 450_000
    ulog = pyulog.ULog(str(logs[0]))  # parses: only whole messages were kept
    d = next(d for d in ulog.data_list if d.name == "vehicle_local_position")
    assert len(d.data["timestamp"]) > 10
