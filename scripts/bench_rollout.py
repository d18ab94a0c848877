#!/usr/bin/env python3
"""Benchmark: one 60 s flight at 1 kHz (SMC + 6 DOB), fast rollout vs the reference loop, in one run.

    python scripts/bench_rollout.py [--repeat 5]

Prints wall time and speed vs real time of: the fast rollout with sensor white
noise on the state the controller sees (the issue's benchmark), the fast
rollout noise-free, and the readable reference loop px4_smc.simulate.simulate
(noise-free, estimator truth); and the ratio fast / reference. One core.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from px4_smc.commands.common import OneLineParser, number


def main() -> None:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=number(int, ge=1), default=5)
    ap.add_argument("--duration", type=number(gt=0, le=3600), default=60.0)
    args = ap.parse_args()

    from px4_smc.config import load_config
    from px4_smc.control.smc import smc_controller
    from px4_smc.gains import gain_path, load_gains
    from px4_smc.scenarios import load_scenario
    from px4_smc.simulate import simulate
    from px4_smc.tuning import rollout as R

    cfg = load_config()
    sc = load_scenario("step")
    gains = load_gains(gain_path("smc", "paper")).gains
    prep = R.prepare_flight(sc, cfg, args.duration)
    t0 = time.perf_counter()
    R.fly(prep, "smc", gains, R.NoiseSpec(), seed=0)
    compile_s = time.perf_counter() - t0

    def best(fn, n):
        ts = []
        for _ in range(n):
            t = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t)
        return min(ts)

    fast_noise = best(lambda: R.fly(prep, "smc", gains, R.NoiseSpec(), seed=1), args.repeat)
    fast_clean = best(lambda: R.fly(prep, "smc", gains), args.repeat)
    ctrl = smc_controller(gains, cfg.vehicle, cfg.home.gravity)
    ref = best(lambda: simulate(sc, ctrl, cfg, duration=args.duration), 1)

    d = args.duration
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numba {'on' if R.numba_available() else 'OFF'}")
    print(f"flight: {d:.0f} s of the step scenario, plant 1 kHz RK4, SMC + 6 DOB at "
          f"{cfg.simulation.control_rate:.0f} Hz, one core; first call (compile) {compile_s:.2f} s")
    print(f"{'path':<34}{'wall (s)':>10}{'x real time':>14}{'x reference':>14}")
    for name, w in (("fast, sensor white noise", fast_noise), ("fast, noise-free", fast_clean),
                    ("reference simulate(), noise-free", ref)):
        print(f"{name:<34}{w:>10.4f}{d / w:>14.0f}{ref / w:>14.1f}")


if __name__ == "__main__":
    main()
