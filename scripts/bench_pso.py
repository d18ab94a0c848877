#!/usr/bin/env python3
"""Benchmark: the swarm as a compiled batch vs one job per flight, the PSO budget, and Dask scaling.

    python scripts/bench_pso.py [--iterations 100] [--particles 30] [--compare-iterations 4]
                                [--dask-workers 1 2 4] [--no-budget] [--no-dask]

1. Side by side in one run, on the shipped SMC objective (every particle flies every flight):
   the batch executor (``batch``: each flight of an iteration for the whole swarm in one compiled
   call, numba ``prange`` over the cores) and the per-flight executor (``processes``: one process
   per core, one Python-level job per flight), both on the same seeded swarm, timed alternately
   (``--repeats`` rounds of ``--compare-iterations`` maps each, compile and pool start-up before the
   clock); flights/s of each, the CPU seconds a flight takes (this process and the pool's workers,
   from /proc: the figure a shared machine disturbs least), their ratios, and whether the scores
   are identical.
2. The full budget (``--iterations`` x ``--particles``) with ``px4-smc tune``'s default executor,
   end to end (compile, flights, scoring, checkpoints).
3. Flights (of the tuning flight) per second on a Dask LocalCluster on loopback
   (tcp, one process per worker, one thread each) with 1, 2, 4 workers, after a
   warm-up that compiles the rollout in every worker; median of --repeats runs.

The load average is printed before and after each part: the machine may be shared.
"""

from __future__ import annotations

import argparse
import os
import platform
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
    ap.add_argument("--compare-iterations", type=number(int, ge=0), default=4,
                    help="maps of the swarm per executor and round in part 1 (0: skip part 1)")
    ap.add_argument("--noise", action="store_true", help="part 1 with sensor white noise (px4-smc tune --noise)")
    ap.add_argument("--no-budget", action="store_true")
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()

    import numpy as np

    from px4_smc.config import load_config
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import DaskExecutor, FlightJob, cpu_count, warm_up
    from px4_smc.tuning.rollout import batch_available, pack_gains, prepare_flight
    from px4_smc.tuning.run import tune
    from px4_smc.tuning.space import load_space, space_path

    cfg = load_config()
    space = load_space(space_path("smc"))
    print(f"machine: {_model() or platform.processor() or platform.machine()}, {os.cpu_count()} cores "
          f"({cpu_count()} usable), "
          f"load average {_load()}")
    if args.compare_iterations and not batch_available():
        print("batch vs per-flight: numba not installed, skipped")
    elif args.compare_iterations:
        _compare(args, cfg, space)
    if not args.no_budget:
        load0 = _load()
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            r = tune(space, cfg, particles=args.particles, iterations=args.iterations, seed=0,
                     executor="local", checkpoint_dir=d)
            wall = time.perf_counter() - t0
        what = " + ".join(f"{n} {d if d is not None else load_scenario(n).duration:.0f} s" for n, d in space.flights)
        print(f"PSO budget {args.iterations} x {args.particles} = {r.flights} flights ({what}), "
              f"{r.executor}: {wall:.1f} s wall ({r.flights / wall:.0f} flights/s), best score "
              f"{r.state.gbest_score:.4f}; load before {load0}, after {_load()}")

    if args.no_dask:
        return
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


def _model() -> str | None:
    try:
        with open("/proc/cpuinfo") as f:
            return next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), None)
    except OSError:
        return None


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def _compare(args: argparse.Namespace, cfg, space) -> None:
    """Part 1: the batch and the per-flight executor on one seeded swarm, alternately."""
    import numpy as np

    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning.executor import FlightJob, make_executor
    from px4_smc.tuning.rollout import NoiseSpec, pack_gains, prepare_flight

    flights = []
    for (name, dur), delay in zip(space.flights, space.delays):
        sc = load_scenario(name)
        dur = dur if dur is not None else sc.duration
        flights.append((prepare_flight(sc, cfg, dur, outer_delay=delay), dur))
    noise = NoiseSpec() if args.noise else None
    job = FlightJob("smc", flights[0][0], flights[0][1], noise, 0, space.weighting, tuple(flights[1:]))
    rng = np.random.default_rng(0)
    xs = space.low + rng.random((args.particles, space.dim)) * (space.high - space.low)
    gains = [pack_gains("smc", space.gains(x, cfg.vehicle)) for x in xs]
    per_map = len(gains) * len(job.flights)
    what = " + ".join(f"{p.scenario.name} {d:.0f} s" for p, d in flights)
    print(f"batch vs per-flight: {len(gains)} particles x ({what}{', sensor noise' if noise else ''}) = "
          f"{per_map} flights per map, "
          f"{args.compare_iterations} maps per executor and round, {args.repeats} rounds, load {_load()}")
    exs = {name: make_executor(name, job, warm=gains[0]) for name in ("batch", "processes")}
    try:
        first = {name: ex.map(gains) for name, ex in exs.items()}  # compiled and started before the clock
        walls: dict[str, list[float]] = {name: [] for name in exs}
        cpus: dict[str, list[float]] = {name: [] for name in exs}
        for _ in range(args.repeats):
            for name, ex in exs.items():
                c0, t0 = _cpu(ex), time.perf_counter()
                for _ in range(args.compare_iterations):
                    ex.map(gains)
                walls[name].append(time.perf_counter() - t0)
                cpus[name].append(_cpu(ex) - c0)
        rate, cpu = {}, {}
        n = per_map * args.compare_iterations
        for name, ex in exs.items():
            w = statistics.median(walls[name])
            rate[name] = n / w
            cpu[name] = statistics.median(cpus[name]) / n
            print(f"  {ex.name:<12} {rate[name]:7.1f} flights/s (median of {args.repeats}: {w:.2f} s for {n} flights; "
                  f"min {min(walls[name]):.2f} s, max {max(walls[name]):.2f} s), {cpu[name] * 1e3:.1f} ms CPU a flight")
    finally:
        for ex in exs.values():
            ex.close()
    same = first["batch"] == first["processes"]
    print(f"  batch / per-flight: {rate['batch'] / rate['processes']:.2f}x the flights/s, "
          f"{cpu['processes'] / cpu['batch']:.2f}x less CPU a flight; scores identical: {'yes' if same else 'NO'}; "
          f"load {_load()}")


def _cpu(ex) -> float:
    """CPU seconds used so far by this process (all its threads) and the executor's worker processes."""
    t = os.times()
    total = t.user + t.system
    pool = getattr(ex, "_pool", None)
    for pid in getattr(pool, "_processes", None) or {}:
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime
        except (OSError, IndexError, ValueError):
            pass
    return total


if __name__ == "__main__":
    main()
