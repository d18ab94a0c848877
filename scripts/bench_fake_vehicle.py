"""Benchmark the fake vehicle (sitl/) as a separate process, the way a client sees it.

1. Real time (``--speed 1``): CPU share of one core of the vehicle process (goal <= 25 %),
   simulation time / wall time (1 kHz physics kept: ratio 1.00), and each stream's
   received rate against the requested default (goal: within 5 %).
2. Lockstep with a pymavlink client answering every frame (SYSTEM_TIME mark) with a
   SET_ATTITUDE_TARGET: simulated seconds per wall second (goal >= 20), and per CPU second
   of the vehicle process (independent of the machine's load), for the compiled physics
   path and the readable reference path side by side (``--physics``), with the truth and
   the EKF estimator.

Each section prints the 1-minute load average before and after it.

Usage: python scripts/bench_fake_vehicle.py [--realtime-seconds 60] [--lockstep-seconds 20]
"""

from __future__ import annotations

import argparse
import collections
import os
import socket
import subprocess
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from sitl.core import STREAM_RATES_ONBOARD  # noqa: E402

from px4_smc.commands.common import OneLineParser, number  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def cpu_seconds(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def start(port: int, speed: str, physics: str = "compiled", estimator: str | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "px4_smc.cli", "fake-vehicle", "--mavlink", f"udpout://127.0.0.1:{port}",
           "--speed", speed, "--physics", physics]
    if estimator:
        cmd += ["--set", f"simulation.estimator={estimator}"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, cwd=os.path.join(os.path.dirname(__file__), ".."))


def realtime(seconds: float) -> dict:
    port = free_port()
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="common")
    proc = start(port, "1")
    try:
        m.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        time.sleep(1.0)
        while m.recv_match(blocking=False) is not None:  # drop what queued up while we slept
            pass
        counts: collections.Counter = collections.Counter()
        c0, w0 = cpu_seconds(proc.pid), time.monotonic()
        t_first = t_last = None
        while time.monotonic() - w0 < seconds:
            msg = m.recv_match(blocking=True, timeout=0.5)
            if msg is None:
                continue
            counts[msg.get_type()] += 1
            if msg.get_type() == "ATTITUDE":
                t_last = msg.time_boot_ms
                t_first = t_first if t_first is not None else msg.time_boot_ms
        wall = time.monotonic() - w0
        cpu = cpu_seconds(proc.pid) - c0
    finally:
        proc.terminate()
        proc.wait(5)
        m.close()
    counts["DEBUG_VECT"] //= 3  # three vectors (DIST_F, DIST_T, WIND) per period
    rates = {k: counts[k] / wall for k in STREAM_RATES_ONBOARD if k in counts}
    worst = max(abs(rates.get(k, 0.0) / hz - 1.0) for k, hz in STREAM_RATES_ONBOARD.items())
    return {"wall_s": wall, "cpu_share": cpu / wall, "sim_per_wall": (t_last - t_first) / 1000.0 / wall,
            "rates": rates, "worst_rate_error": worst}


def lockstep(seconds: float, physics: str = "compiled", estimator: str | None = None) -> dict:
    port = free_port()
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, dialect="common")
    proc = start(port, "lockstep", physics, estimator)
    try:
        m.recv_match(type="HEARTBEAT", blocking=True, timeout=10)
        m.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
        m.mav.set_attitude_target_send(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.45)
        w0 = time.monotonic()
        c0 = cpu_seconds(proc.pid)
        last = 0
        armed = False
        while last < seconds * 1000 and time.monotonic() - w0 < 10 * seconds + 10:
            msg = m.recv_match(type="SYSTEM_TIME", blocking=True, timeout=2.0)
            if msg is None or msg.time_boot_ms <= last:
                continue
            last = msg.time_boot_ms
            if not armed:
                m.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                armed = True
            m.mav.set_attitude_target_send(last, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.45)
        wall = time.monotonic() - w0
        cpu = cpu_seconds(proc.pid) - c0
    finally:
        proc.terminate()
        proc.wait(5)
        m.close()
    return {"sim_s": last / 1000.0, "wall_s": wall, "speed": last / 1000.0 / wall, "cpu_s": cpu,
            "speed_cpu": last / 1000.0 / cpu}


def main() -> int:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realtime-seconds", type=number(gt=0), default=60.0)
    ap.add_argument("--lockstep-seconds", type=number(gt=0), default=20.0)
    ap.add_argument("--no-reference", action="store_true", help="skip the reference-path lockstep runs")
    a = ap.parse_args()
    l0 = load()
    rt = realtime(a.realtime_seconds)
    print(f"[{l0} -> {load()}] real time: {rt['wall_s']:.1f} s wall, CPU {100 * rt['cpu_share']:.1f} % of one core (goal <= 25 %), "
          f"sim/wall {rt['sim_per_wall']:.3f}, worst stream-rate error {100 * rt['worst_rate_error']:.1f} % "
          "(goal <= 5 %)")
    for k, hz in STREAM_RATES_ONBOARD.items():
        print(f"  {k:22s} {rt['rates'].get(k, 0.0):7.2f} Hz (default {hz:g})")
    runs = [(p, e) for e in (None, "ekf") for p in ("compiled", "reference")
            if not (a.no_reference and p == "reference")]
    speeds = {}
    for physics, est in runs:
        l0 = load()
        ls = lockstep(a.lockstep_seconds, physics, est)
        speeds[physics, est] = ls["speed_cpu"]
        print(f"[{l0} -> {load()}] lockstep, {physics} physics, estimator {est or 'truth'}: {ls['sim_s']:.1f} sim s "
              f"in {ls['wall_s']:.2f} wall s = {ls['speed']:.1f}x real time (goal >= 20x); vehicle CPU "
              f"{ls['cpu_s']:.2f} s = {ls['speed_cpu']:.1f}x per CPU second; client answering every 20 ms frame")
    for est in (None, "ekf"):
        if ("reference", est) in speeds:
            print(f"  compiled / reference, estimator {est or 'truth'}: "
                  f"{speeds['compiled', est] / speeds['reference', est]:.2f}x (per CPU second)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
