#!/usr/bin/env python
"""Benchmark the offboard node: latency, setpoint rate/jitter, CPU share, lockstep speed.

Runs (all loopback, free ports):

1. real time: the fake vehicle as a separate process (``px4-smc fake-vehicle --speed 1``),
   telemetry requested at 100 Hz, the node in this process. Reports
   telemetry-arrival-to-setpoint-sent latency p50/p99 (measured inside the node: from the
   position message's receive callback to ``send`` returning), setpoint rate and jitter
   (std of the intervals between sends, wall clock), and the node's CPU share of one core
   (this process's CPU time / wall time over the flight).
2. lockstep: the same flight with the fake vehicle in lockstep, (a) as a separate process and
   (b) as a task in this process (what ``px4-smc fly`` does): simulated seconds per wall second.

3. ``--profile``: the main job (``px4-smc fly --scenario step --controller smc``, in this process)
   with every hot function wrapped in a ``time.perf_counter`` timer: exclusive seconds per region
   (MAVLink encode/decode, link framing, UDP sendto and receive, the event loop's epoll wait, the
   fake vehicle's physics / PX4 emulation / telemetry / sensor models / EKF, the node's law / yaw
   reference / bookkeeping, the ULog writer (``--log``: the node writes its ULog as ``fly --out``
   does; the main job as shipped writes none), scoring) and the rest (the event loop's own turns,
   the clock). Per region: seconds, share, calls, microseconds per lockstep frame and "alone", the
   real-time factor the flight would have if that region were all it cost; then the per-frame
   budget of issue 17's 50x. The wrappers cost a little; the shares are what to read.
4. ``--before REV``: (with ``--profile``, section 3 first on REV's code, then on this checkout's;)
   the main job itself (``python -m px4_smc.cli fly --json``, a subprocess each)
   from this checkout and from git revision REV (``git archive`` into a temporary directory),
   alternately ``--repeat`` times, truth and ``--estimator ekf``: real-time factor
   (``speed_vs_real_time``: flown seconds / the node's wall time, start-up and landing included)
   side by side, and whether the printed metrics (every axis) are identical; then each checkout flies
   it once more with ``--record`` (the fake vehicle's state and motors after every lockstep frame, every
   array of the node's ULog) and the two records are compared exactly.

Each section prints the 1-minute load average before and after it: on a shared machine the
latency tail is the scheduler's (the node waits for a core), which ``--sched-fifo PRIO`` (Linux
SCHED_FIFO for the node process, as ``chrt -f PRIO`` would; needs CAP_SYS_NICE) takes out of the
measurement. Lockstep sections also print the speed per CPU second (simulated seconds per CPU
second of the node and the vehicle together), which does not depend on the load.

Usage: ``python scripts/bench_node.py [--duration 10] [--rate 100] [--sched-fifo 10]``
``python scripts/bench_node.py --only-main-job --profile [--log] --before HEAD~5 [--repeat 3]``
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import os
import socket
import subprocess
import sys
import time

import numpy as np

from px4_smc.config import load_config
from px4_smc.gains import gain_path, load_gains
from px4_smc.offboard import NodeConfig, OffboardNode, SafetyLimits, build_position_law, load_profile
from px4_smc.commands.fly import fly_fake_vehicle
from px4_smc.offboard.flight import FlightRequest
from px4_smc.scenarios import load_scenario

from px4_smc.commands.common import OneLineParser, number  # noqa: E402


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


_TICK = os.sysconf("SC_CLK_TCK")


def _proc_cpu(pid: int) -> float:
    """CPU seconds (user + system) of another process."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / _TICK
    except OSError:
        return float("nan")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _fly_subprocess_vehicle(speed: str, duration: float, rate: float, period: float,
                                  stop_streams: tuple = ()) -> dict:
    cfg = load_config()
    prof = load_profile("paper")
    law = build_position_law("smc", load_gains(gain_path("smc", "paper")), cfg, prof)
    sc = dataclasses.replace(load_scenario("step"), duration=duration)
    port = _free_port()
    cmd = [sys.executable, "-m", "px4_smc.cli", "fake-vehicle", "--mavlink", f"udpout://127.0.0.1:{port}",
           "--speed", speed, "--lockstep-period", str(period)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        nc = NodeConfig(url=f"udpin://127.0.0.1:{port}", telemetry_rate_hz=rate, land=False,
                        lockstep_answer=speed == "lockstep", connect_timeout_s=15.0, stop_streams=stop_streams)
        node = OffboardNode(nc, sc, prof, SafetyLimits(), law)
        task = asyncio.create_task(node.run())
        # CPU share over the flying phase only
        while not node.record.t and not task.done():
            await asyncio.sleep(0.001)
        cpu0, w0, v0 = time.process_time(), time.perf_counter(), _proc_cpu(proc.pid)
        n0 = len(node.record.t)
        while not node._finished.is_set() and not task.done():
            await asyncio.sleep(0.01)
        cpu1, w1, v1 = time.process_time(), time.perf_counter(), _proc_cpu(proc.pid)
        n1 = len(node.record.t)
        result = await task
    finally:
        proc.terminate()
        proc.wait(10)
    a = result.record.arrays()
    lat_us = a["latency_ns"] / 1e3
    sent_ns = a["arrival_ns"] + a["latency_ns"].astype(np.int64)
    iv = np.diff(sent_ns) / 1e6  # ms
    return {"reason": result.reason, "steps": n1 - n0, "wall_s": w1 - w0, "cpu_s": cpu1 - cpu0,
            "vehicle_cpu_s": v1 - v0,
            "lat_p50_us": float(np.percentile(lat_us, 50)), "lat_p99_us": float(np.percentile(lat_us, 99)),
            "lat_max_us": float(lat_us.max()), "rate_hz": (n1 - n0) / (w1 - w0),
            "interval_ms_mean": float(iv.mean()), "interval_ms_std": float(iv.std()),
            "interval_ms_p99": float(np.percentile(iv, 99)), "sim_s": float(a["t"][-1] - a["t"][0]),
            "node_step_us_mean": float(lat_us.mean())}


async def _fly_inprocess_lockstep(duration: float, rate: float, estimator: str | None = None,
                                  stop_streams: tuple = ()) -> dict:
    cfg = load_config(sets=[f"simulation.estimator={estimator}"] if estimator else [])
    sc = dataclasses.replace(load_scenario("step"), duration=duration)
    req = FlightRequest(scenario=sc, controller="smc", gains=load_gains(gain_path("smc", "paper")),
                        profile=load_profile("paper"),
                        node=NodeConfig(telemetry_rate_hz=rate, land=False, stop_streams=stop_streams),
                        limits=SafetyLimits())
    import px4_smc.offboard.node as node_mod

    marks = []  # (wall ns, CPU s) at each flying step
    orig = node_mod.OffboardNode._on_position

    def on_position(self, *args):
        if self.phase == "flying":
            marks.append(time.process_time())
        return orig(self, *args)

    node_mod.OffboardNode._on_position = on_position
    try:
        result, scored = await fly_fake_vehicle(req, cfg)
    finally:
        node_mod.OffboardNode._on_position = orig
    a = result.record.arrays()
    wall = (a["arrival_ns"][-1] - a["arrival_ns"][0]) / 1e9
    return {"reason": result.reason, "sim_s": float(a["t"][-1] - a["t"][0]), "wall_s": wall,
            "cpu_s": marks[-1] - marks[0], "lat_p99_us": float(np.percentile(a["latency_ns"] / 1e3, 99))}


class _Timers:
    """Exclusive wall time per label of wrapped functions (time.perf_counter; nesting subtracted)."""

    def __init__(self) -> None:
        self.stack: list = []
        self.excl: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._undo: list = []

    def wrap(self, owner, attr: str, label: str) -> None:
        orig = getattr(owner, attr)
        stack, excl, calls = self.stack, self.excl, self.calls
        excl.setdefault(label, 0.0)
        calls.setdefault(label, 0)
        clock = time.perf_counter

        def timed(*a, **k):
            frame = [0.0]
            stack.append(frame)
            t0 = clock()
            try:
                return orig(*a, **k)
            finally:
                el = clock() - t0
                stack.pop()
                excl[label] += el - frame[0]
                calls[label] += 1
                if stack:
                    stack[-1][0] += el

        setattr(owner, attr, timed)
        self._undo.append((owner, attr, orig))

    def restore(self) -> None:
        for owner, attr, orig in reversed(self._undo):
            setattr(owner, attr, orig)
        self._undo.clear()


#: --profile regions that compute the flight's numbers (laws, plant, sensors, EKF), by label prefix
_FIXED = ("vehicle: PX4 emulation", "vehicle: plant RK4", "vehicle: sensor models", "vehicle: EKF",
          "node: yaw reference", "node: SMC position law")


def _profile_main_job(estimator: str | None, duration: float | None, log: bool = False) -> None:
    """The main job in this process, its time split by region (see the module docstring, 3).

    ``log``: the node also writes its ULog (into a temporary directory), as ``fly --out DIR`` does;
    the main job as shipped writes none.
    """
    import selectors
    import tempfile
    from asyncio import selector_events

    from pymavlink.dialects.v20 import common as M

    import sitl.core as core_mod
    import sitl.estimation as est_mod
    import sitl.physics as phys_mod
    import sitl.vehicle as veh_mod
    from px4_smc.commands.common import resolve_gains
    from px4_smc.link import connection as conn_mod
    from px4_smc.offboard import flight as flight_mod

    try:
        from px4_smc.link import codec as codec_mod
    except ImportError:  # before px4_smc.link.codec
        codec_mod = None
    from px4_smc.offboard import node as node_mod

    try:
        from px4_smc.estimation import chain as chain_mod
        from px4_smc.estimation import estimator as ekf_mod
        from px4_smc.model import sensors as sensors_mod
    except ImportError:  # an older tree
        chain_mod = ekf_mod = sensors_mod = None
    try:
        from px4_smc.logs import ulog_writer as ulog_mod
    except ImportError:
        ulog_mod = None

    tm = _Timers()
    regions = {
        "MAVLink decode (pymavlink / px4_smc.link.codec)": [(M.MAVLink, "decode"),
                                                            (getattr(codec_mod, "Decoder", None), "decode")],
        "MAVLink encode (pymavlink / px4_smc.link.codec)": [(M.MAVLink_message, "_pack"), (conn_mod, "_pack_frame"),
                                                            (veh_mod, "pack_frame")],
        "link: framing, dispatch, send bookkeeping": [
            (conn_mod.MavlinkConnection, "_feed"), (conn_mod.MavlinkConnection, "_handle_frame"),
            (conn_mod._UdpProtocol, "datagram_received"), (conn_mod.MavlinkConnection, "send")],
        "UDP sendto": [(conn_mod._UdpProtocol, "write")],
        "UDP receive (recvfrom in asyncio's datagram transport)": [
            (getattr(selector_events, "_SelectorDatagramTransport", None), "_read_ready")],
        "epoll wait (the event loop's selector)": [(getattr(selectors, "EpollSelector", None), "select")],
        "ULog writing (node's topics; only with --log)": [(getattr(ulog_mod, "ULogTopic", None), "write")],
        "vehicle: telemetry out (outbox, datagrams)": [(veh_mod, "_send_packed"), (veh_mod.FakeVehicle, "_flush")],
        "vehicle: setpoints and commands in": [(veh_mod.FakeVehicle, "_on_message"), (core_mod.VehicleCore, "handle")],
        "vehicle: frame (advance loop, chunking)": [(veh_mod.FakeVehicle, "_lockstep_frame"),
                                                    (core_mod.VehicleCore, "_advance_compiled")],
        # advance_physics: the name in checkouts before the stepping core (px4_smc.sim)
        "vehicle: plant RK4 1 kHz (numba)": [(phys_mod, "advance_physics"), (core_mod, "advance_held")],
        "vehicle: PX4 emulation 250 Hz (modes, env, inner loop, mixer)": [
            (core_mod.VehicleCore, "_control"), (core_mod.VehicleCore, "_update_env"),
            (core_mod.VehicleCore, "_supervise"), (core_mod.VehicleCore, "service")],
        "vehicle: telemetry build (pymavlink messages)": [(core_mod.VehicleCore, "_streams"),
                                                          (core_mod.VehicleCore, "_after_step")],
        "vehicle: estimator glue (truth estimate / EstimationChain.step, estimate)": [
            (est_mod.TruthEstimator, "step"), (est_mod.TruthEstimator, "estimate"),
            (est_mod.EstimationChain, "step"), (est_mod.EstimationChain, "estimate")],
        "vehicle: sensor models (model/sensors.py, Python; + eq. (1) for the IMU)": [
            (getattr(sensors_mod, "SensorSuite", None), "update")],
        "vehicle: EKF (estimation/estimator.py: Python wrapper + numba kernels)": [
            (getattr(ekf_mod, "Estimator", None), "update"), (getattr(ekf_mod, "Estimator", None), "estimate")],
        "node: yaw reference (SMC yaw law on an RK4 yaw model, px4_smc.sim.laws)": [(node_mod, "shaped_setpoint")],
        "node: SMC position law + supervisor": [(node_mod, "control_step")],
        "node: step bookkeeping (checks, estimate, record, log)": [
            (node_mod.OffboardNode, "_on_position"), (node_mod.OffboardNode, "_on_local_position"),
            (node_mod, "reference"), (node_mod.OffboardNode, "_record"), (node_mod.OffboardNode, "_gc_after_send")],
        "node: other listeners (attitude, SYSTEM_TIME, heartbeat)": [
            (node_mod.OffboardNode, "_on_attitude_quaternion"), (node_mod.OffboardNode, "_on_system_time"),
            (node_mod.OffboardNode, "_on_heartbeat"), (node_mod.OffboardNode, "_on_ext_state")],
        "node: send setpoint (encode call)": [(node_mod.OffboardNode, "_send_att")],
        "scoring": [(flight_mod, "score_result")],
    }
    for label, targets in regions.items():
        for owner, attr in targets:
            if owner is not None and hasattr(owner, attr):
                tm.wrap(owner, attr, label)
    frames = [0]
    orig_start = veh_mod.FakeVehicle.start

    async def start(self):
        frames.append(self)
        return await orig_start(self)

    veh_mod.FakeVehicle.start = start
    cfg = load_config(sets=[f"simulation.estimator={estimator}"] if estimator else [])
    sc = load_scenario("step")
    if duration is not None:
        sc = dataclasses.replace(sc, duration=duration)
    tmp = tempfile.TemporaryDirectory(prefix="bench_node_log_") if log else None
    node_cfg = NodeConfig(log_path=os.path.join(tmp.name, "node.ulg")) if tmp is not None else NodeConfig()
    req = FlightRequest(scenario=sc, controller="smc", gains=resolve_gains("smc", "tuned"),
                        profile=load_profile("paper"), node=node_cfg, limits=SafetyLimits())
    l0 = _load()
    t0 = time.perf_counter()
    try:
        result, scored = asyncio.run(fly_fake_vehicle(req, cfg))
    finally:
        tm.restore()
        veh_mod.FakeVehicle.start = orig_start
        if tmp is not None:
            tmp.cleanup()
    total = time.perf_counter() - t0
    ex = scored["extras"]
    n_frames = frames[-1].frames if len(frames) > 1 else 0
    sim_s = frames[-1].core.t if len(frames) > 1 else 0.0  # frames lengthen while the vehicle lands
    print(f"\n## where the main job's time goes ({estimator or 'config'} estimator, {sc.duration:g} s scenario, "
          f"{'node ULog written, ' if log else 'no ULog (as shipped), '}perf_counter wrappers; {l0} -> {_load()})")
    print(f"  vehicle start + flight + landing + scoring: {total:.2f} s wall; node.run {ex['wall_time_s']:.2f} s "
          f"-> {ex['speed_vs_real_time']:.1f}x real time (instrumented); {len(result.record.t)} control steps, "
          f"{n_frames} lockstep frames ({sim_s:.1f} s simulated: start-up, flight, landing; 10 ms frames, 100 ms "
          f"while it lands)")
    covered = sum(tm.excl.values())
    rows = sorted(tm.excl.items(), key=lambda kv: -kv[1]) + [
        ("asyncio loop (its turns, handles, call_soon), vehicle start, clock, rest", total - covered)]
    # "alone": the real-time factor the flight would have if this region were all it cost (flown s / region s)
    print("        s   share   calls  us/frame   alone  region")
    for label, sec in rows:
        if sec <= 0.0 and not tm.calls.get(label):
            continue
        calls = tm.calls.get(label)
        per = f"{1e6 * sec / n_frames:8.1f}" if n_frames else " " * 8
        alone = f"{sc.duration / sec:6.0f}x" if sec > 0 else "      -"
        print(f"  {sec:7.3f} {100 * sec / total:5.1f} %  {calls if calls else '':>7}  {per}  {alone}  {label}")
    if n_frames:
        budget = sc.duration / 50.0 / n_frames
        print(f"  50x real time: node.run <= {sc.duration / 50.0:.2f} s, {1e6 * budget:.0f} us per lockstep frame; "
              f"this run {1e6 * ex['wall_time_s'] / n_frames:.0f} us per frame (node.run / frames, instrumented)")
        # the laws, the plant, the sensor models and the EKF: their numbers are the flight's, so (for a bit-identical
        # flight) they stay the Python / numba code they are; everything else (link, telemetry, bookkeeping, loop)
        # could in principle go to zero
        fixed = sum(sec for label, sec in tm.excl.items() if label.startswith(_FIXED))
        print(f"  of which the laws, plant, sensor models and EKF (the flight's own numbers): {1e6 * fixed / n_frames:.0f} us "
              f"per frame -> at most {sc.duration / fixed:.0f}x with everything else free")


def _main_job_once(root: str, estimator: str | None) -> dict:
    """One ``python -m px4_smc.cli fly --scenario step --controller smc --json`` from checkout ``root``."""
    cmd = [sys.executable, "-m", "px4_smc.cli", "fly", "--scenario", "step", "--controller", "smc", "--json"]
    if estimator:
        cmd += ["--estimator", estimator]
    env = dict(os.environ, PYTHONPATH=root)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, check=True).stdout
    import json

    scored = json.loads(out)
    scored["process_s"] = time.perf_counter() - t0
    return scored


def _profile_in(root: str, label: str, log: bool = False) -> None:
    """``--profile`` of the main job on the code of checkout ``root`` (a subprocess; this script's wrappers)."""
    env = dict(os.environ, PYTHONPATH=root)
    cmd = [sys.executable, os.path.abspath(__file__), "--only-main-job", "--profile"] + (["--log"] if log else [])
    run = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"--profile on {label} failed:\n{run.stderr}")
    out = run.stdout
    print(f"\n# --profile on {label}:")
    print("\n".join(out.splitlines()[1:]))


def _before_after(rev: str, repeat: int, profile: bool = False, log: bool = False) -> None:
    """The main job from revision ``rev`` and from this checkout, alternately (module docstring, 4)."""
    import json
    import tempfile

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sha = subprocess.run(["git", "rev-parse", "--short", rev], cwd=here, capture_output=True, text=True,
                         check=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench_node_before_") as old:
        archive = subprocess.run(["git", "archive", rev], cwd=here, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", old], input=archive, check=True)
        # numba caches compiled code per source path: compile the temporary tree's kernels before timing
        # (the EKF's too: its first compile, several seconds, is a cache fill, not a cost of the flight)
        for warm in ([], ["--estimator", "ekf"]):
            subprocess.run([sys.executable, "-m", "px4_smc.cli", "fly", "--scenario", "step", "--duration", "1", *warm],
                           cwd=old, env=dict(os.environ, PYTHONPATH=old), capture_output=True, check=True)
        if profile:
            _profile_in(old, f"{sha} (before)", log)
            _profile_in(here, "this checkout (after)", log)
        for estimator in (None, "ekf"):
            name = estimator or "truth"
            l0 = _load()
            runs: dict[str, list] = {"before": [], "after": []}
            for _ in range(repeat):
                for key, root in (("before", old), ("after", here)):
                    runs[key].append(_main_job_once(root, estimator))
            same = all(json.dumps(b["axes"], sort_keys=True) == json.dumps(runs["before"][0]["axes"], sort_keys=True)
                       for b in runs["before"] + runs["after"])
            print(f"\n## the main job, {name} estimator: {sha} (before) and this checkout (after), alternately "
                  f"x{repeat} ({l0} -> {_load()}; uptime: {_uptime()})")
            for key in ("before", "after"):
                sp = [r["extras"]["speed_vs_real_time"] for r in runs[key]]
                wall = [r["extras"]["wall_time_s"] for r in runs[key]]
                proc = [r["process_s"] for r in runs[key]]
                cpu = [r["extras"]["duration_s"] / r["extras"]["cpu_time_s"] for r in runs[key]]
                print(f"  {key:6s}: {' '.join(f'{v:5.1f}x' for v in sp)} real time (median {np.median(sp):.1f}x, "
                      f"best {max(sp):.1f}x), "
                      f"{np.median(cpu):.1f}x per CPU second of node.run; node.run {np.median(wall):.2f} s, whole "
                      f"process {np.median(proc):.2f} s (medians)")

            def med(key: str, f) -> float:
                return float(np.median([f(r["extras"]) for r in runs[key]]))

            wall_ratio = med("after", lambda e: e["speed_vs_real_time"]) / med("before", lambda e: e["speed_vs_real_time"])
            cpu_ratio = (med("after", lambda e: e["duration_s"] / e["cpu_time_s"])
                         / med("before", lambda e: e["duration_s"] / e["cpu_time_s"]))
            print(f"  speed-up {wall_ratio:.2f}x wall, {cpu_ratio:.2f}x per CPU second (the load-independent one); "
                  f"metrics of every axis identical in all runs: {same}")
            print(f"  the flights, recorded: {_identical(old, here, estimator)}")
            ax = runs["after"][0]["axes"]
            print("  " + "; ".join(f"{a} Mp {ax[a]['overshoot_pct']:.3f} % Ts "
                                   + (f"{ax[a]['settling_time_s']:.3f} s" if ax[a]['settling_time_s'] is not None else "-")
                                   for a in ax))


def _record_flight(estimator: str | None, out: str) -> None:
    """``--record OUT``: the main job in this process with the node's ULog; saves to ``OUT`` (.npz) the fake
    vehicle's time, state and motors after every lockstep frame and every array of the node's ULog
    (``offboard_latency``'s wall-clock values left out)."""
    import tempfile

    from pyulog import ULog

    import sitl.vehicle as veh_mod
    from px4_smc.commands.common import resolve_gains

    frames: list = []
    orig = veh_mod.FakeVehicle._lockstep_frame

    def frame(self):
        orig(self)
        c = self.core
        frames.append(np.concatenate([[c.t], c.state, c.motors]))

    veh_mod.FakeVehicle._lockstep_frame = frame
    cfg = load_config(sets=[f"simulation.estimator={estimator}"] if estimator else [])
    with tempfile.TemporaryDirectory(prefix="bench_node_rec_") as tmp:
        log = os.path.join(tmp, "node.ulg")
        req = FlightRequest(scenario=load_scenario("step"), controller="smc", gains=resolve_gains("smc", "tuned"),
                            profile=load_profile("paper"), node=NodeConfig(log_path=log), limits=SafetyLimits(),
                            seed=cfg.simulation.seed)
        try:
            asyncio.run(fly_fake_vehicle(req, cfg))
        finally:
            veh_mod.FakeVehicle._lockstep_frame = orig
        arrays = {"vehicle_frames": np.array(frames)}
        for d in ULog(log).data_list:
            for field, v in d.data.items():
                if d.name == "offboard_latency" and field != "timestamp":
                    continue
                arrays[f"ulog/{d.name}/{d.multi_id}/{field}"] = v
    np.savez(out, **arrays)


def _identical(old: str, here: str, estimator: str | None) -> str:
    """Fly the main job (``--record``) from both checkouts and compare what they recorded, exactly.

    Two runs of one checkout differ only where the wall clock enters: vehicle_status' first and last
    timestamps (the node's first HEARTBEAT-driven sample, its exit) and the vehicle's last frames, from
    about 20 ms before the node's exit on (the node's closing commands come from its coroutines, on their
    wall-clock timing). So the frames count as identical when they agree up to 50 ms before that exit.
    """
    import tempfile

    got = []
    with tempfile.TemporaryDirectory(prefix="bench_node_cmp_") as tmp:
        for i, root in enumerate((old, here)):
            out = os.path.join(tmp, f"{i}.npz")
            cmd = [sys.executable, os.path.abspath(__file__), "--record", out]
            if estimator:
                cmd += ["--estimator", estimator]
            run = subprocess.run(cmd, cwd=root, env=dict(os.environ, PYTHONPATH=root), capture_output=True, text=True)
            if run.returncode != 0:
                raise RuntimeError(f"--record in {root} failed:\n{run.stderr}")
            with np.load(out) as z:
                got.append({k: z[k] for k in z.files})
    a, b = got
    differ = []
    for k in sorted(set(a) | set(b)):
        if k == "vehicle_frames" or k == "ulog/vehicle_status/0/timestamp":
            continue
        if k not in a or k not in b or not np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"):
            differ.append(k)
    st_a, st_b = a["ulog/vehicle_status/0/timestamp"], b["ulog/vehicle_status/0/timestamp"]
    status_same = len(st_a) == len(st_b) and np.array_equal(st_a[1:-1], st_b[1:-1])
    t_exit = float(st_a[-1]) / 1e6  # the node's exit (its last vehicle_status sample)
    fa, fb = a["vehicle_frames"], b["vehicle_frames"]
    n = min(len(fa), len(fb))
    first = next((i for i in range(n) if not np.array_equal(fa[i], fb[i])), n)
    t_same = float(fa[first - 1, 0]) if first else 0.0
    frames_same = t_same >= t_exit - 0.05
    n_ulog = sum(1 for k in a if k.startswith("ulog/"))
    ok = not differ and status_same and frames_same
    return (f"{'identical' if ok else 'DIFFERENT'}: {n_ulog} node ULog arrays "
            f"({'all equal' if not differ else 'differ: ' + ', '.join(differ[:5])}; vehicle_status timestamps "
            f"{'equal' if status_same else 'differ'} but the first and last); the vehicle's state and motors "
            f"equal after each of the first {first} lockstep frames, through t = {t_same:.2f} s (the node's exit "
            f"{t_exit:.2f} s)")


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "n/a"


def main() -> int:
    p = OneLineParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=number(gt=0, le=3600), default=10.0, help="flight length (s, simulated)")
    p.add_argument("--rate", type=number(gt=0, le=1000), default=100.0, help="telemetry rate (Hz)")
    p.add_argument("--no-gc-tuning", action="store_true",
                   help="keep CPython's default GC (px4-smc fly freezes start-up objects and raises gen0)")
    p.add_argument("--sched-fifo", type=number(int, ge=0, le=99), metavar="PRIO", default=0,
                   help="run the node (this process) under SCHED_FIFO at PRIO for the real-time section")
    p.add_argument("--all-streams", action="store_true",
                   help="lockstep: keep PX4's default streams the node does not read (px4-smc fly stops them)")
    p.add_argument("--estimator", choices=("truth", "ekf"), default=None,
                   help="the fake vehicle's estimator for the in-process lockstep section (default: config)")
    p.add_argument("--profile", action="store_true",
                   help="also split the main job's time by region (perf_counter wrappers), truth and EKF")
    p.add_argument("--log", action="store_true",
                   help="with --profile: the node also writes its ULog (as fly --out DIR), to time the ULog writer")
    p.add_argument("--before", metavar="REV",
                   help="also run the main job from git revision REV and from this checkout, alternately")
    p.add_argument("--repeat", type=number(int, ge=1, le=20), default=3, help="runs of each with --before")
    p.add_argument("--record", metavar="OUT.npz",
                   help="only fly the main job (--estimator) and save the vehicle's frames and the node's ULog "
                   "arrays to OUT.npz (what --before compares between the checkouts)")
    p.add_argument("--only-main-job", action="store_true",
                   help="only the --profile and --before sections (not the node sections 1-2 above)")
    args = p.parse_args()
    if not args.no_gc_tuning:
        import gc

        gc.freeze()
        gc.set_threshold(20000, 20, 20)
    if args.record:
        _record_flight(args.estimator, args.record)
        return 0
    if args.only_main_job:
        print(f"# bench_node: the main job, python {sys.version.split()[0]}, {os.cpu_count()} CPUs; {_uptime()}")
        _main_job_sections(args)
        return 0
    print(f"# bench_node: step scenario, SMC, paper profile, telemetry {args.rate:g} Hz, "
          f"{args.duration:g} s flights, python {sys.version.split()[0]}, {os.cpu_count()} CPUs")
    policy = "normal (CFS)"
    if args.sched_fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.sched_fifo))
            policy = f"SCHED_FIFO {args.sched_fifo}"
        except (OSError, AttributeError) as exc:
            policy = f"normal (SCHED_FIFO refused: {exc})"
    l0 = _load()
    rt = asyncio.run(_fly_subprocess_vehicle("1", args.duration, args.rate, 0.02))
    if args.sched_fifo:
        with contextlib.suppress(OSError, AttributeError):
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    print(f"\n## real time, fake vehicle in its own process (node scheduling: {policy}; {l0} -> {_load()})")
    print(f"  flight: {rt['reason']}, {rt['steps']} setpoints in {rt['wall_s']:.2f} s wall")
    print(f"  telemetry->setpoint latency: p50 {rt['lat_p50_us']:.1f} us, p99 {rt['lat_p99_us']:.1f} us, "
          f"max {rt['lat_max_us']:.1f} us   (goal p99 <= 1000 us)")
    print(f"  setpoint rate {rt['rate_hz']:.1f} Hz; interval mean {rt['interval_ms_mean']:.2f} ms, "
          f"std (jitter) {rt['interval_ms_std']:.2f} ms, p99 {rt['interval_ms_p99']:.2f} ms")
    print(f"  node CPU share of one core: {100 * rt['cpu_s'] / rt['wall_s']:.1f} %   (goal <= 10 %)")
    l0 = _load()
    from px4_smc.offboard.node import UNUSED_STREAMS

    stop = () if args.all_streams else UNUSED_STREAMS
    ls = asyncio.run(_fly_subprocess_vehicle("lockstep", args.duration, args.rate, 1.0 / args.rate, stop))
    print(f"\n## lockstep, fake vehicle in its own process (frame = one telemetry period; "
          f"{'all streams' if args.all_streams else 'unused streams stopped, as px4-smc fly'}; {l0} -> {_load()})")
    print(f"  {ls['sim_s']:.2f} s simulated in {ls['wall_s']:.2f} s wall: {ls['sim_s'] / ls['wall_s']:.1f}x real time"
          f"   (goal >= 20x)")
    both = ls["cpu_s"] + ls["vehicle_cpu_s"]
    print(f"  CPU: node {ls['cpu_s']:.2f} s + vehicle {ls['vehicle_cpu_s']:.2f} s -> "
          f"{ls['sim_s'] / both:.1f}x per CPU second")
    print(f"  node step (callback -> send) mean {ls['node_step_us_mean']:.1f} us -> node-limited ceiling "
          f"{1e6 / args.rate / ls['node_step_us_mean']:.0f}x at {args.rate:g} Hz")
    l0 = _load()
    # fly_fake_vehicle stops the unused streams unless stop_streams is given; ("NONE",) keeps them all
    ip = asyncio.run(_fly_inprocess_lockstep(args.duration, args.rate, args.estimator,
                                             ("HEARTBEAT",) if args.all_streams else ()))
    print(f"\n## lockstep, fake vehicle as a task in the node's process (px4-smc fly; {l0} -> {_load()})")
    print(f"  {ip['sim_s']:.2f} s simulated in {ip['wall_s']:.2f} s wall: {ip['sim_s'] / ip['wall_s']:.1f}x real time"
          f"; {ip['sim_s'] / ip['cpu_s']:.1f}x per CPU second   (goal >= 20x)")
    _main_job_sections(args)
    return 0


def _main_job_sections(args: argparse.Namespace) -> None:
    """Sections 3 and 4 of the module docstring (``--profile``, ``--before``)."""
    if args.before:
        _before_after(args.before, args.repeat, profile=args.profile, log=args.log)
    elif args.profile:
        for estimator in ("truth", "ekf"):
            _profile_main_job(estimator, None, log=args.log)


if __name__ == "__main__":
    sys.exit(main())
