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

Each section prints the 1-minute load average before and after it: on a shared machine the
latency tail is the scheduler's (the node waits for a core), which ``--sched-fifo PRIO`` (Linux
SCHED_FIFO for the node process, as ``chrt -f PRIO`` would; needs CAP_SYS_NICE) takes out of the
measurement. Lockstep sections also print the speed per CPU second (simulated seconds per CPU
second of the node and the vehicle together), which does not depend on the load.

Usage: ``python scripts/bench_node.py [--duration 10] [--rate 100] [--sched-fifo 10]``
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
    args = p.parse_args()
    if not args.no_gc_tuning:
        import gc

        gc.freeze()
        gc.set_threshold(20000, 20, 20)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
