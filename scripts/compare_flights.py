#!/usr/bin/env python3
"""Fly a fixed set of flights and save every array, or compare two such saves bit for bit.

    python scripts/compare_flights.py save OUT.npz [--duration 4]
    python scripts/compare_flights.py compare A.npz B.npz

For a refactor of the loops that must not change a number: ``save`` on the commit before and
on the commit after (``PYTHONPATH`` at each checkout), then ``compare``, which reports every
array that is missing on one side or not ``numpy.array_equal`` (NaN equal to NaN).

The flights: ``simulate`` (the CLI's ``run_one``) with every controller on several scenarios,
noise on and off, estimator truth and ekf, ``--inner px4``, ``--outer-rate`` / ``--outer-delay``,
a gust wind, a ``plant.*`` override and a PX4 airframe; the compiled rollout (``fly``,
``fly_batch``: every controller, noise-free, white and Gauss-Markov noise, an outer delay, the
PX4 airframe loop) and its EKF variant (``fly_ekf``); the fake vehicle (``sitl.core.VehicleCore``)
on both physics paths, with a scenario's disturbance, a gust and an airframe.
"""

from __future__ import annotations

import argparse
import sys
from types import SimpleNamespace

import numpy as np


def _sim_args(**kw) -> SimpleNamespace:
    base = dict(gains="tuned", estimator=None, seed=None, duration=None, inner=None, outer_rate=None,
                outer_delay=None, airframe=None, allow_unstable_gains=False)
    base.update(kw)
    return SimpleNamespace(**base)


def _simulate_flights(out: dict, duration: float) -> None:
    from px4_smc.commands.simulate import run_one
    from px4_smc.config import load_config
    from px4_smc.gains import CONTROLLERS
    from px4_smc.scenarios import load_scenario

    def put(tag: str, res) -> None:
        for name in ("t", "state", "estimate", "setpoint", "tau", "target", "force_dist", "torque_dist", "wind"):
            out[f"sim/{tag}/{name}"] = getattr(res, name)
        for name, arr in sorted(res.outputs.items()):
            out[f"sim/{tag}/out/{name}"] = arr
        out[f"sim/{tag}/diverged"] = np.array(res.diverged)

    cases = []
    for c in CONTROLLERS:
        cases += [(f"{c}-step-truth", c, "step", [], {}),
                  (f"{c}-force_x-ekf", c, "force_x", ["simulation.estimator=ekf"], {}),
                  (f"{c}-flower-ekf-noisefree", c, "flower", ["simulation.estimator=ekf", "simulation.noise=false"],
                   {}),
                  (f"{c}-torque_roll-px4", c, "torque_roll", [], dict(inner="px4"))]
    cases += [
        ("smc-crosswind-gust", "smc", "crosswind", ["wind.north_dev=0.5", "wind.east_dev=0.3"], dict(seed=5)),
        ("smc-step-rate-delay", "smc", "step", [], dict(outer_rate=100.0, outer_delay=0.02)),
        ("smc-step-plant-mass", "smc", "step", ["plant.mass=1.0"], dict(allow_unstable_gains=True)),
        ("smc-ramp_x-sih", "smc", "ramp_x", [], dict(airframe="sih_quadx")),
        ("smc-step-iris-ekf", "smc", "step", ["simulation.estimator=ekf"], dict(airframe="jmavsim_iris")),
        ("asmc-torque_yaw-smcinner", "asmc", "torque_yaw", [], dict(inner="smc")),
    ]
    for tag, controller, scenario, sets, kw in cases:
        cfg = load_config(sets=sets)
        args = _sim_args(duration=duration, **kw)
        try:
            _, res = run_one(args, cfg, load_scenario(scenario), controller)
        except Exception as exc:  # noqa: BLE001 - a refusal is a result too
            out[f"sim/{tag}/error"] = np.array(f"{type(exc).__name__}: {exc}")
            continue
        put(tag, res)
        print(f"  simulate {tag}: {res.t.size} steps", file=sys.stderr)


def _rollout_flights(out: dict, duration: float) -> None:
    from px4_smc.commands.common import resolve_gains
    from px4_smc.config import load_config
    from px4_smc.gains import CONTROLLERS
    from px4_smc.scenarios import load_scenario
    from px4_smc.tuning import ekf_rollout, rollout

    def put(tag, r):
        if r is None:
            out[f"ro/{tag}/none"] = np.array(True)
            return
        for name in ("t", "state", "tau", "setpoint"):
            out[f"ro/{tag}/{name}"] = getattr(r, name)
        out[f"ro/{tag}/diverged"] = np.array(r.diverged)

    cfg = load_config()
    noises = {"clean": None, "white": rollout.NoiseSpec(), "gm": rollout.NoiseSpec.ekf_like().scaled(3.0)}
    for scen in ("step", "force_y", "flower"):
        sc = load_scenario(scen)
        prep = rollout.prepare_flight(sc, cfg, duration)
        for c in CONTROLLERS:
            g = resolve_gains(c, "tuned").gains
            for nname, nz in noises.items():
                put(f"{scen}/{c}/{nname}", rollout.fly(prep, c, g, nz, seed=7))
            batch = rollout.fly_batch(prep, c, [g, g], rollout.NoiseSpec(), seed=[1, 2])
            for i, r in enumerate(batch):
                put(f"{scen}/{c}/batch{i}", r)
            put(f"{scen}/{c}/ekf", ekf_rollout.fly_ekf(prep, c, g, cfg, seed=3))
    sc = load_scenario("step")
    prep = rollout.prepare_flight(sc, cfg, duration, outer_delay=0.02)
    put("step/smc/delay", rollout.fly(prep, "smc", resolve_gains("smc", "tuned").gains, rollout.NoiseSpec(), seed=1))
    cfg_g = load_config(sets=["wind.north_dev=0.5"])
    prep = rollout.prepare_flight(load_scenario("crosswind"), cfg_g, duration, seed=4)
    put("crosswind/smc/gust", rollout.fly(prep, "smc", resolve_gains("smc", "tuned").gains))
    cfg_m = load_config(sets=["plant.mass=0.9"])
    prep = rollout.prepare_flight(sc, cfg_m, duration)
    put("step/smc/plant", rollout.fly(prep, "smc", resolve_gains("smc", "tuned").gains))
    from px4_smc.gains import load_gains, px4_gain_path

    for af in ("sih_quadx", "jmavsim_iris"):
        prep = rollout.prepare_flight(load_scenario("ramp_y"), cfg, duration, airframe=af)
        g = load_gains(px4_gain_path("smc", af), "smc").gains
        put(f"ramp_y/px4-{af}/clean", rollout.fly(prep, "smc", g))
        put(f"ramp_y/px4-{af}/white", rollout.fly(prep, "smc", g, rollout.NoiseSpec(), seed=2))
        for i, r in enumerate(rollout.fly_batch(prep, "smc", [g, g], rollout.NoiseSpec(), seed=[3, 4])):
            put(f"ramp_y/px4-{af}/batch{i}", r)
    print("  rollouts done", file=sys.stderr)


def _vehicle_flights(out: dict) -> None:
    from px4_smc.config import load_config
    from px4_smc.scenarios import load_scenario
    from sitl.core import VehicleCore
    from sitl.scripted import scripted_flight

    def fly(tag, physics, inner, sets, scenario=None, airframe=None):
        cfg = load_config(sets=sets)
        core = VehicleCore(cfg, inner=inner, physics=physics, seed=3,
                           scenario=load_scenario(scenario) if scenario else None, airframe=airframe)
        rows, est, motors = [], [], []

        def frame(c):
            rows.append(c.state.copy())
            est.append(np.concatenate([c.est.position, c.est.velocity, c.est.euler, c.est.rates]))
            motors.append(np.asarray(c.motors, dtype=float).copy())

        scripted_flight(core, frame)
        out[f"veh/{tag}/{physics}/state"] = np.array(rows)
        out[f"veh/{tag}/{physics}/est"] = np.array(est)
        out[f"veh/{tag}/{physics}/motors"] = np.array(motors)
        out[f"veh/{tag}/{physics}/statustext"] = np.array([t for _, _, t in core.statustexts] or [""])

    for physics in ("compiled", "reference"):
        fly("px4-truth", physics, "px4", ["simulation.estimator=truth", "simulation.noise=false"])
        fly("smc-ekf", physics, "smc", ["simulation.estimator=ekf"])
        fly("px4-ekf-forcey", physics, "px4", ["simulation.estimator=ekf"], scenario="force_y")
        fly("px4-gust", physics, "px4", ["simulation.estimator=truth", "wind.north_dev=0.4"], scenario="crosswind")
        fly("sih", physics, "px4", ["simulation.estimator=truth"], airframe="sih_quadx")
    print("  fake vehicle done", file=sys.stderr)


def save(path: str, duration: float, only: str = "sim,ro,veh") -> None:
    out: dict[str, np.ndarray] = {}
    parts = set(only.split(","))
    if "sim" in parts:
        _simulate_flights(out, duration)
    if "ro" in parts:
        _rollout_flights(out, duration)
    if "veh" in parts:
        _vehicle_flights(out)
    np.savez_compressed(path, **out)
    print(f"{len(out)} arrays -> {path}")


def compare(a: str, b: str, prefix: str = "") -> int:
    A, B = np.load(a), np.load(b)
    ka = {k for k in A.files if k.startswith(prefix)}
    kb = {k for k in B.files if k.startswith(prefix)}
    bad = 0
    for k in sorted(ka - kb):
        print(f"only in {a}: {k}")
        bad += 1
    for k in sorted(kb - ka):
        print(f"only in {b}: {k}")
        bad += 1
    same = 0
    for k in sorted(ka & kb):
        x, y = A[k], B[k]
        eq = x.shape == y.shape and (np.array_equal(x, y, equal_nan=True) if x.dtype.kind == "f"
                                     else np.array_equal(x, y))
        if eq:
            same += 1
        else:
            bad += 1
            diff = ""
            if x.shape == y.shape and x.dtype.kind == "f":
                diff = f" max |diff| {np.nanmax(np.abs(x - y)):.3g}"
            print(f"DIFFERENT {k}: shapes {x.shape} {y.shape}{diff}")
    print(f"{same} arrays identical, {bad} different or missing (of {len(ka | kb)})")
    return 1 if bad else 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("save")
    s.add_argument("out")
    s.add_argument("--duration", type=float, default=4.0)
    s.add_argument("--only", default="sim,ro,veh", help="which flights: sim (simulate), ro (rollouts), veh "
                   "(fake vehicle), comma-separated")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--prefix", default="", help="compare only the arrays whose names start so (e.g. sim/)")
    args = p.parse_args(argv)
    if args.cmd == "save":
        save(args.out, args.duration, args.only)
        return 0
    return compare(args.a, args.b, args.prefix)


if __name__ == "__main__":
    sys.exit(main())
