#!/usr/bin/env python3
"""Benchmark: one 60 s flight at 1 kHz (SMC + 6 DOB), fast rollout vs the reference loop, in one run.

    python scripts/bench_rollout.py [--repeat 5] [--duration 60]

Prints wall time and speed vs real time of: the fast rollout with sensor white
noise on the state the controller sees (the issue's benchmark), the fast
rollout noise-free, and the readable reference loop px4_smc.simulate.simulate
(noise-free, estimator truth); and the ratio fast / reference. One core.

Then the arithmetic a flight costs and how far the compiled kernel is from it. The
floating-point operations are counted from the kernels' source (the Python AST of
:func:`px4_smc.model.dynamics._rk4_kernel` and what it calls for a physics step;
:func:`px4_smc.control.smc._smc_kernel` and the mixer for a control step): every ``+ - * /``
and ``**`` counts 1, every ``abs``/``min``/``max`` and comparison 1, a libm call (sin, cos, tan,
asin, hypot, sqrt, radians, ...) is counted apart; every branch is counted (an upper bound on
the path flown; so are constant calls such as ``math.sqrt(2.0)`` and the sin and cos of one angle,
which LLVM fuses into one ``sincos`` call). The estimate assumes a
scalar core retiring one floating-point operation per clock cycle at the clock /proc/cpuinfo
states (else 2.5 GHz) and a libm call at the cost measured here for ``math.sin`` (compiled,
independent calls). The plant alone (RK4 + ground, 60 000 steps) and the controller alone
(15 000 steps) are timed compiled and set against their shares.
"""

from __future__ import annotations

import argparse
import ast
import inspect
import math
import os
import platform
import textwrap
import time
from typing import Any, Callable

from px4_smc.commands.common import OneLineParser, number

#: libm functions the kernels call (counted apart from the arithmetic)
LIBM = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "hypot", "sqrt", "exp", "log", "radians",
        "degrees", "floor", "isfinite"}
CHEAP = {"abs", "min", "max", "copysign"}


def count_ops(fn: Callable[..., Any], _seen: tuple = ()) -> tuple[int, int]:
    """(floating-point operations, libm calls) in ``fn``'s body, callees expanded (module docstring)."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    flops = libm = 0
    glb = fn.__globals__
    for node in ast.walk(tree):
        if isinstance(node, (ast.BinOp, ast.AugAssign)) and isinstance(
                node.op, (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod, ast.FloorDiv)):
            flops += 1
        elif isinstance(node, ast.Compare):
            flops += len(node.ops)
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else (f.id if isinstance(f, ast.Name) else None)
            if name in CHEAP:
                flops += max(1, len(node.args) - 1)
            elif name in LIBM and (isinstance(f, ast.Attribute) and getattr(f.value, "id", "") == "math"):
                libm += 1
            else:
                callee = _resolve(f, glb)
                if callee is not None and callee not in _seen:
                    a, b = count_ops(callee, _seen + (fn,))
                    flops += a
                    libm += b
    return flops, libm


def _resolve(f: ast.expr, glb: dict) -> Callable[..., Any] | None:
    obj = None
    if isinstance(f, ast.Name):
        obj = glb.get(f.id)
    elif isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
        obj = getattr(glb.get(f.value.id), f.attr, None)
    obj = getattr(obj, "py_func", obj)  # a numba dispatcher: its Python function
    if inspect.isfunction(obj) and obj.__module__.startswith("px4_smc"):
        return obj
    return None


def cpuinfo(key: str) -> str | None:
    """The first ``key`` line of /proc/cpuinfo (None off Linux)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith(key):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def clock_hz() -> tuple[float, str]:
    mhz = cpuinfo("cpu mhz")
    return (float(mhz) * 1e6, "/proc/cpuinfo") if mhz else (2.5e9, "assumed")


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
    print(f"machine: {cpuinfo('model name') or platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, numba {'on' if R.numba_available() else 'OFF'}, "
          f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"flight: {d:.0f} s of the step scenario, plant 1 kHz RK4, SMC + 6 DOB at "
          f"{cfg.simulation.control_rate:.0f} Hz, one core; first call (compile) {compile_s:.2f} s")
    print(f"{'path':<34}{'wall (s)':>10}{'x real time':>14}{'x reference':>14}")
    for name, w in (("fast, sensor white noise", fast_noise), ("fast, noise-free", fast_clean),
                    ("reference simulate(), noise-free", ref)):
        print(f"{name:<34}{w:>10.4f}{d / w:>14.0f}{ref / w:>14.1f}")
    if R.numba_available():
        _arithmetic(prep, R, gains, fast_clean, args.repeat)


def _arithmetic(prep, R, gains, kernel_s: float, repeat: int) -> None:
    """The flop estimate of a flight against the measured kernel (module docstring)."""
    import numba
    import numpy as np

    from px4_smc.control import smc as _smc
    from px4_smc.model import dynamics as _dyn
    from px4_smc.model import ground as _ground
    from px4_smc.model import mixer as _mixer

    phys = [count_ops(f) for f in (_dyn._rk4_kernel, _ground.apply_ground)]
    ctl = [count_ops(f) for f in (_smc._smc_kernel, _mixer._mixer_kernel)]
    fp, lp = sum(a for a, _ in phys), sum(b for _, b in phys)
    fc, lc = sum(a for a, _ in ctl), sum(b for _, b in ctl)
    fp += 12 + 6  # the loop's finiteness test of the 12 states and the divergence test, per physics step

    from px4_smc.sim.step import plant_step

    ctrl = _smc._smc_kernel

    @numba.njit
    def sines(n, x):  # independent sin calls: the libm cost
        a = 0.0
        for k in range(n):
            a += math.sin(x + k * 1e-7)
        return a

    @numba.njit
    def plant(x0, n, dt, vp, env, motors):
        s = x0.copy()
        for _ in range(n):
            plant_step(s, motors, dt, vp, env)  # the rollout's physics step (RK4 + the ground)
        return s

    @numba.njit
    def control(gk, vp, n, sp_tab, x, dt):
        cs = np.zeros(8)
        a = 0.0
        for j in range(n):
            a += ctrl(gk, vp, cs, x, sp_tab[j], x, dt).thrust
        return a

    gk = R.pack_gains("smc", gains)
    hover = np.full(4, 0.5)
    x0 = prep.x0.copy()
    x0[2] = -10.0  # airborne, so the ground never clamps
    dt_ctrl = prep.ratio * prep.dt
    sines(10, 0.1), plant(x0, 10, prep.dt, prep.vp, prep.env_tab[0], hover)
    control(gk, prep.vp, 10, prep.sp_tab, x0, dt_ctrl)
    n_sin = 1_000_000
    t_sin = min(_timed(lambda: sines(n_sin, 0.1)) for _ in range(repeat)) / n_sin
    t_plant = min(_timed(lambda: plant(x0, prep.n_phys, prep.dt, prep.vp, prep.env_tab[0], hover))
                  for _ in range(repeat))
    t_ctl = min(_timed(lambda: control(gk, prep.vp, prep.n_ctrl, prep.sp_tab, x0, dt_ctrl)) for _ in range(repeat))
    hz, src = clock_hz()
    est_p = prep.n_phys * (fp / hz + lp * t_sin)
    est_c = prep.n_ctrl * (fc / hz + lc * t_sin)
    total_flops = prep.n_phys * fp + prep.n_ctrl * fc
    total_libm = prep.n_phys * lp + prep.n_ctrl * lc
    print(f"arithmetic of the flight, counted from the kernels' source (an upper bound: every branch counted):")
    print(f"  physics step (RK4 of eq. 1 + ground + loop tests): {fp} flops + {lp} libm calls; "
          f"x {prep.n_phys} steps")
    print(f"  control step (SMC + 6 DOB + mixer): {fc} flops + {lc} libm calls; x {prep.n_ctrl} steps")
    print(f"  flight: {total_flops / 1e6:.1f} Mflop + {total_libm / 1e6:.2f} M libm calls "
          f"(at 20 flops per call: {(total_flops + 20 * total_libm) / 1e6:.0f} Mflop)")
    print(f"  assumption: 1 flop per cycle at {hz / 1e9:.2f} GHz ({src}), a libm call {t_sin * 1e9:.1f} ns "
          f"(measured: compiled math.sin)")
    print(f"{'part':<34}{'estimate (ms)':>14}{'measured (ms)':>15}{'measured / est':>16}")
    for name, est, meas in (("plant alone", est_p, t_plant), ("controller alone", est_c, t_ctl),
                            ("whole flight (fast, noise-free)", est_p + est_c, kernel_s)):
        print(f"{name:<34}{est * 1e3:>14.1f}{meas * 1e3:>15.1f}{meas / est:>16.2f}")


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


if __name__ == "__main__":
    main()
