"""Campaign throughput, executors side by side in one run: local 1 / 2 processes, Dask 1 / 2 workers.

Flies the same campaign (default: the robustness spec, 40 samples x its controllers) on each executor
into a fresh folder, checks that every executor gives the same rows, and prints flights/s and the
ratios (issue 15: 1500 flights in <= 3 min locally; a Dask LocalCluster with 2 workers >= 1.7x one
worker). The machine and its load are printed; on a shared machine the ratios are the figures to trust.

    python scripts/bench_campaign.py [--spec robustness] [--samples 40] [--no-dask]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from px4_smc.campaign.runner import run_campaign  # noqa: E402
from px4_smc.campaign.spec import load_spec  # noqa: E402


def _machine() -> str:
    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} x {model}, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}"


def _timed(spec, executor: str) -> tuple[float, list]:
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run = run_campaign(spec, Path(d) / "c", executor)
        return time.perf_counter() - t0, run.rows


def _warm(spec) -> None:
    from px4_smc.campaign.flight import fly_sample

    for sc in spec.scenarios:
        fly_sample(spec, 0, sc)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spec", default="robustness")
    ap.add_argument("--samples", type=int, default=40)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    spec = load_spec(args.spec, args.samples)
    n = spec.samples * len(spec.scenarios) * len(spec.controllers)
    print(f"machine: {_machine()}")
    print(f"campaign {spec.name}: {n} flights ({spec.samples} samples x {len(spec.scenarios)} scenario(s) x "
          f"{len(spec.controllers)} controllers, {spec.estimator})")
    _timed(load_spec(args.spec, 1), "serial")  # compile the rollout here once, outside the timings
    results = {}
    for ex in ("local:1", "local:2"):
        results[ex] = _timed(spec, ex)
    if not args.no_dask:
        from distributed import Client, LocalCluster

        for workers in (1, 2):
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, protocol="tcp",
                              host="127.0.0.1", dashboard_address=None) as cluster:
                addr = cluster.scheduler_address.replace("tcp://", "dask://")
                with Client(cluster) as client:  # every worker compiles the rollout before the timing
                    client.run(_warm, load_spec(args.spec, 1))
                results[f"dask {workers} worker(s)"] = _timed(spec, addr)
    ref = json.dumps(results["local:1"][1])
    print(f"{'executor':22s} {'wall s':>8s} {'flights/s':>10s} {'same rows':>10s}")
    for name, (wall, rows) in results.items():
        print(f"{name:22s} {wall:8.1f} {n / wall:10.1f} {str(json.dumps(rows) == ref):>10s}")
    w = {k: v[0] for k, v in results.items()}
    print(f"local 2 / 1 processes: {w['local:1'] / w['local:2']:.2f}x")
    if not args.no_dask:
        print(f"dask 2 / 1 workers: {w['dask 1 worker(s)'] / w['dask 2 worker(s)']:.2f}x")
    print(f"1500 flights at the local:2 rate: {1500 / (n / w['local:2']):.0f} s (issue 15's target: 180 s)")
    print(f"machine after: {_machine()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
