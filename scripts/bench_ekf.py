#!/usr/bin/env python3
"""Benchmark: the sensor chain + EKF (``estimator: ekf``), this checkout and a reference one, in one run.

    git worktree add /tmp/ekf_ref 6c005b5     # the plain-Python EKF, before the kernels
    python scripts/bench_ekf.py [--ref /tmp/ekf_ref] [--duration 60] [--repeat 3]

For each checkout (each in its own process, ``PYTHONPATH`` set to it), after a 2 s warm-up
flight (numba compile or cache load):

* ``chain``: CPU per simulated second of :class:`px4_smc.estimation.EstimationChain` (sensors +
  estimator: ``step`` after each physics step and ``estimate`` at each control step), timed
  inside ``simulate`` by wrapping the chain (perf_counter around each call);
* ``of which estimator``: the :class:`~px4_smc.estimation.Estimator` share of that (its
  ``update`` and ``estimate``), the rest being the sensors (Tables 1-2) and the accelerometer's
  state derivative;
* ``simulate``: ``simulate(step, SMC tuned, estimator="ekf")`` of ``--duration`` s: wall time,
  CPU time and speed vs real time (best of ``--repeat``), and the same flight with
  ``estimator="truth"`` (what the chain adds);
* ``compiled rollout + EKF``: the same flight on :func:`px4_smc.tuning.ekf_rollout.fly_ekf`
  (where the checkout has it; nan where not).

Prints the machine and load; ratios are the figures to trust on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def measure(duration: float, repeat: int) -> dict:
    """The figures of the module docstring for the ``px4_smc`` on the path."""
    import px4_smc
    from px4_smc.config import load_config
    from px4_smc.estimation import make_estimation_chain
    from px4_smc.gains import gain_path, load_gains, make_controller
    from px4_smc.scenarios import load_scenario
    from px4_smc.simulate import simulate

    cfg = load_config()
    sc = load_scenario("step")
    ctl = make_controller(load_gains(gain_path("smc", "tuned")), cfg)
    clock = {"chain": 0.0, "estimator": 0.0}
    pc = time.perf_counter

    class TimedEstimator:
        def __init__(self, est):
            self._e = est

        def update(self, s):
            t0 = pc()
            self._e.update(s)
            clock["estimator"] += pc() - t0

        def __getattr__(self, name):
            return getattr(self._e, name)

    class TimedChain:
        def __init__(self, chain):
            self._c = chain
            chain.estimator = TimedEstimator(chain.estimator)

        def step(self, *a):
            t0 = pc()
            self._c.step(*a)
            clock["chain"] += pc() - t0

        def estimate(self, t):
            t0 = pc()
            e = self._c.estimate(t)
            dt = pc() - t0
            clock["chain"] += dt
            clock["estimator"] += dt
            return e

    def timed_factory(cfg_, seed=None, initial_state=None):
        return TimedChain(make_estimation_chain(cfg_, seed=seed, initial_state=initial_state))

    simulate(sc, ctl, cfg, estimator="ekf", duration=2.0)  # compile / load the cache
    simulate(sc, ctl, cfg, estimator="ekf", duration=2.0, estimation_factory=timed_factory)
    clock.update(chain=0.0, estimator=0.0)
    simulate(sc, ctl, cfg, estimator="ekf", duration=duration, estimation_factory=timed_factory)
    out = {"src": str(Path(px4_smc.__file__).resolve().parents[1]),
           "chain_ms_per_s": 1e3 * clock["chain"] / duration,
           "estimator_ms_per_s": 1e3 * clock["estimator"] / duration}
    try:  # the compiled rollout with the sensors and the EKF (absent before it was written)
        from px4_smc.tuning import rollout
        from px4_smc.tuning.ekf_rollout import fly_ekf
    except ImportError:
        out["rollout_ekf_wall_s"] = None
    else:
        prep = rollout.prepare_flight(sc, cfg, duration, seed=0)
        gains = load_gains(gain_path("smc", "tuned")).gains
        fly_ekf(prep, "smc", gains, cfg, 0)  # compile / load the cache
        out["rollout_ekf_wall_s"] = min(_timed(lambda: fly_ekf(prep, "smc", gains, cfg, 0)) for _ in range(repeat))
    for est in ("ekf", "truth"):
        best = None
        for _ in range(repeat):
            w0, c0 = time.perf_counter(), time.process_time()
            simulate(sc, ctl, cfg, estimator=est, duration=duration)
            w, c = time.perf_counter() - w0, time.process_time() - c0
            best = (w, c) if best is None or w < best[0] else best
        out[f"{est}_wall_s"], out[f"{est}_cpu_s"] = best
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", help="a reference checkout (e.g. a worktree of 6c005b5) to measure beside this one")
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds per flight (default 60)")
    ap.add_argument("--repeat", type=int, default=3, help="flights per figure, best taken (default 3)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        print(json.dumps(measure(a.duration, a.repeat)))
        return 0
    # (not in the children: bench_campaign puts this checkout first on sys.path)
    sys.path.insert(0, str(ROOT / "scripts"))
    from bench_campaign import _machine  # the machine model and load, as the campaign bench prints them

    print(f"machine: {_machine()}")
    rows = []
    for label, src in (("reference", a.ref), ("this checkout", str(ROOT))):
        if src is None:
            continue
        env = dict(os.environ, PYTHONPATH=src)
        r = subprocess.run([sys.executable, __file__, "--child", "--duration", str(a.duration),
                            "--repeat", str(a.repeat)], env=env, capture_output=True, text=True)
        if r.returncode != 0:
            print(f"{label}: failed\n{r.stderr}", file=sys.stderr)
            return 1
        rows.append((label, json.loads(r.stdout.strip().splitlines()[-1])))
    d = a.duration
    print(f"\n{'':34s}" + "".join(f"{lab:>16s}" for lab, _ in rows) + ("  ratio" if len(rows) == 2 else ""))

    def line(name, key, fmt, inv=False):
        vals = [m[key] for _, m in rows]
        s = f"{name:34s}" + "".join(f"{v:>16{fmt}}" for v in vals)
        if len(vals) == 2 and all(v and v == v for v in vals):  # both measured (nan: absent)
            s += f"  {(vals[1] / vals[0] if inv else vals[0] / vals[1]):.2f}x"
        print(s)

    for _, m in rows:
        m["rt_ekf"], m["rt_truth"] = d / m["ekf_wall_s"], d / m["truth_wall_s"]
        m["ekf_cpu_ms_per_s"] = 1e3 * m["ekf_cpu_s"] / d
        m["added_ms_per_s"] = 1e3 * (m["ekf_cpu_s"] - m["truth_cpu_s"]) / d
        m["sensors_ms_per_s"] = m["chain_ms_per_s"] - m["estimator_ms_per_s"]
    line("chain, ms per simulated s", "chain_ms_per_s", ".2f")
    line("  of which estimator", "estimator_ms_per_s", ".2f")
    line("  of which sensors", "sensors_ms_per_s", ".2f")
    line(f"simulate ekf {d:g} s, x real time", "rt_ekf", ".1f", inv=True)
    line("simulate ekf, CPU ms per sim. s", "ekf_cpu_ms_per_s", ".2f")
    line(f"simulate truth {d:g} s, x real time", "rt_truth", ".1f", inv=True)
    if any(m.get("rollout_ekf_wall_s") for _, m in rows):
        for _, m in rows:
            w = m.get("rollout_ekf_wall_s")
            m["rt_rollout"] = d / w if w else float("nan")
        line(f"compiled rollout + EKF {d:g} s, x real time", "rt_rollout", ".0f")
    line("ekf - truth, CPU ms per sim. s", "added_ms_per_s", ".2f")
    for lab, m in rows:
        print(f"{lab}: {m['src']}")
    print(f"load after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
