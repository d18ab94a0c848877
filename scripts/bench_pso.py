#!/usr/bin/env python3
"""Benchmark: the paper's PSO budget (100 iterations x 30 particles) wall time, and Dask scaling.

    python scripts/bench_pso.py [--iterations 100] [--particles 30] [--dask-workers 1 2 4] [--no-budget]

1. The full budget with the local executor (one process per core), end to end
   (compile, every particle flying every flight of the shipped SMC objective, scoring, checkpoints).
2. Flights (of the tuning flight) per second on a Dask LocalCluster on loopback
   (tcp, one process per worker, one thread each) with 1, 2, 4 workers, after a
   warm-up that compiles the rollout in every worker; median of --repeats runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from px4_smc.commands.common import OneLineParser, number


def main() -> None:
    ap = OneLineParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=number(int, ge=1), default=100)
    ap.add_argument("--particles", type=number(int, ge=1), default=30)
    ap.add_argument("--dask-workers", type=number(int, ge=1), nargs="*", default=[1, 2, 4])
    ap.add_argument("--dask-flights", type=number(int, ge=1), default=480)
    ap.add_argument("--repeats", type=number(int, ge=1), default=3)
    ap.add_argument("--no-budget", action="store_true")
    args = ap.parse_args()

    import numpy as np

    from px4_smc.config import load_config
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import DaskExecutor, FlightJob, cpu_count, warm_up
    from px4_smc.tuning.rollout import pack_gains, prepare_flight
    from px4_smc.tuning.run import tune
    from px4_smc.tuning.space import load_space, space_path

    cfg = load_config()
    space = load_space(space_path("smc"))
    print(f"machine: {os.cpu_count()} cores ({cpu_count()} usable)")
    if not args.no_budget:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            r = tune(space, cfg, particles=args.particles, iterations=args.iterations, seed=0,
                     executor="local", checkpoint_dir=d)
            wall = time.perf_counter() - t0
        what = " + ".join(f"{n} {d if d is not None else load_scenario(n).duration:.0f} s" for n, d in space.flights)
        print(f"PSO budget {args.iterations} x {args.particles} = {r.flights} flights ({what}), "
              f"{r.executor}: {wall:.1f} s wall ({r.flights / wall:.0f} flights/s), best score "
              f"{r.state.gbest_score:.4f}")

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("dask: not installed (pip install 'px4-smc[dask]'), scaling skipped")
        return
    prep = prepare_flight(load_scenario(space.scenario), cfg, space.duration)
    job = FlightJob("smc", prep, space.duration)
    rng = np.random.default_rng(0)
    xs = space.low + rng.random((args.dask_flights, space.dim)) * (space.high - space.low)
    gains = [pack_gains("smc", space.gains(x, cfg.vehicle)) for x in xs]
    for n in args.dask_workers:
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=None) as cluster, Client(cluster) as client:
            ex = DaskExecutor(job, cluster.scheduler_address, client=client)
            # compile in every worker (a map may leave a worker idle, which would then compile in the timing)
            client.run(warm_up, job, gains[0])
            walls = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                ex.map(gains)
                walls.append(time.perf_counter() - t0)
            wall = statistics.median(walls)
            print(f"dask LocalCluster, {n} worker(s) on loopback: {len(gains) / wall:.1f} flights/s "
                  f"({len(gains)} flights, median of {args.repeats}: {wall:.2f} s; "
                  f"min {min(walls):.2f} s, max {max(walls):.2f} s)")


if __name__ == "__main__":
    main()
