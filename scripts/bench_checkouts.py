#!/usr/bin/env python3
"""The compiled rollout of two checkouts, timed side by side under the same load.

    python scripts/bench_checkouts.py BEFORE_DIR AFTER_DIR [--rounds 15] [--flights 10] [--duration 60]

One worker process per checkout (``PYTHONPATH`` at it) compiles the rollout of
``scripts/bench_rollout.py`` (60 s of the step scenario, the paper's SMC, 1 kHz) and then, in
alternating rounds (so both see the same load), times ``--flights`` flights with sensor white noise
and as many noise-free; a round's figure is its best flight. Prints the best and median round per
checkout, x real time, and the ratio after / before of the medians, with the load average.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

WORKER = r"""
import json, sys, time
from px4_smc.config import load_config
from px4_smc.gains import gain_path, load_gains
from px4_smc.scenarios import load_scenario
from px4_smc.tuning import rollout as R
duration = float(sys.argv[1])
cfg = load_config()
prep = R.prepare_flight(load_scenario("step"), cfg, duration)
gains = load_gains(gain_path("smc", "paper")).gains
R.fly(prep, "smc", gains, R.NoiseSpec(), seed=0)
print("ready", flush=True)
for line in sys.stdin:
    n = int(line)
    out = {}
    for name, noise in (("noise", R.NoiseSpec()), ("clean", None)):
        ts = []
        for i in range(n):
            t = time.perf_counter()
            R.fly(prep, "smc", gains, noise, seed=i)
            ts.append(time.perf_counter() - t)
        out[name] = min(ts)
    print(json.dumps(out), flush=True)
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--flights", type=int, default=10)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    procs = {}
    for tag, tree in (("before", args.before), ("after", args.after)):
        env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
        procs[tag] = subprocess.Popen([sys.executable, "-c", WORKER, str(args.duration)], cwd=tree, env=env,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert procs[tag].stdout.readline().strip() == "ready"
    rounds: dict[str, list[dict]] = {"before": [], "after": []}
    load0 = os.getloadavg()
    for i in range(args.rounds):
        for tag in (("before", "after") if i % 2 == 0 else ("after", "before")):
            p = procs[tag]
            p.stdin.write(f"{args.flights}\n")
            p.stdin.flush()
            rounds[tag].append(json.loads(p.stdout.readline()))
    for p in procs.values():
        p.stdin.close()
        p.wait()
    load1 = os.getloadavg()
    print(f"load average at start {' '.join(f'{v:.2f}' for v in load0)}, at end {' '.join(f'{v:.2f}' for v in load1)}; "
          f"{args.rounds} alternating rounds of {args.flights} flights of {args.duration:.0f} s")
    print(f"{'checkout':<10}{'path':<16}{'best (s)':>10}{'median (s)':>12}{'x real (median)':>17}")
    med = {}
    for tag, tree in (("before", args.before), ("after", args.after)):
        for name in ("noise", "clean"):
            vals = [r[name] for r in rounds[tag]]
            med[tag, name] = statistics.median(vals)
            print(f"{tag:<10}{name:<16}{min(vals):>10.4f}{med[tag, name]:>12.4f}{args.duration / med[tag, name]:>17.0f}")
    for name in ("noise", "clean"):
        print(f"speed after / before, {name}: {med['before', name] / med['after', name]:.3f} (median rounds)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
