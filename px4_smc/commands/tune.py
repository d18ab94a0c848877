"""``px4-smc tune``: PSO gain tuning of section 2.4 on the fast in-process model."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..gains import CONTROLLERS

__all__ = ["register", "write_gain_file", "write_history", "history_path", "plot_convergence", "convergence_figure",
           "CONVERGENCE_COLORS"]


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "tune", help="tune a controller's gains with PSO (section 2.4)",
        description="Particle swarm optimisation (eq. 44) of a controller's gains on the tuning flight of "
        "section 2.4.2, scored with eq. (45) (Table 6 sigmas). For the SMC the particle lives in the free "
        "gains and the dependent ones are derived from the stability conditions of section 2.2. Writes a "
        "gain file loadable with --gains PATH, a convergence plot like Figure 12 and a checkpoint after "
        "every iteration.")
    from .common import add_config_args, number

    p.add_argument("--controller", required=True, choices=CONTROLLERS)
    p.add_argument("--iterations", type=number(int, ge=1), default=100, help="PSO iterations K, the initial swarm included "
                   "(default 100)")
    p.add_argument("--particles", type=number(int, ge=1), default=30, help="swarm size N (default 30)")
    p.add_argument("--seed", type=number(int, ge=0), default=0, help="PSO seed (default 0)")
    p.add_argument("--executor", default="local",
                   help="local (batch with numba, else processes), batch[:N] (each flight of an iteration for "
                   "the whole swarm in one compiled call on one thread per core or N), processes (one process per "
                   "core, one job per flight), local:N (N processes), serial, or dask://HOST:PORT (default local)")
    p.add_argument("--space", metavar="FILE", help="search-space YAML (default configs/tuning/<controller>.yaml)")
    p.add_argument("--resume", metavar="DIR", help="continue the run checkpointed in DIR")
    p.add_argument("--checkpoint", metavar="DIR", help="checkpoint folder (default <out>.tune/)")
    p.add_argument("--out", required=True, metavar="GAINS.yaml", help="gain file to write")
    p.add_argument("--plot", metavar="PNG", help="convergence plot (default <out> with .png)")
    p.add_argument("--omega", type=number(), default=0.4, help="inertia weight of eq. (44) (default 0.4)")
    p.add_argument("--c1", type=number(ge=0), default=0.5, help="personal acceleration constant (default 0.5)")
    p.add_argument("--c2", type=number(ge=0), default=0.5, help="global acceleration constant (default 0.5)")
    p.add_argument("--lr", type=number(ge=0, le=1), default=0.5, help="learn rate, 0..1 (default 0.5)")
    p.add_argument("--noise", nargs="?", const="white", choices=["white", "ekf-like"],
                   help="noise on the state the controller sees: white (NoiseSpec(), the flag alone) or ekf-like "
                   "(the EKF's measured estimate error, NoiseSpec.ekf_like()); default: the noise-free model")
    p.add_argument("--plants", metavar="SPEC:N",
                   help="every particle also flies N sampled plants of the campaign SPEC (configs/campaigns "
                   "or a YAML: its parameters, scenarios and duration), drawn with --plants-seed, not the "
                   "campaign's seed; their eq. (45) scores add to the particle's")
    p.add_argument("--plants-seed", type=number(int, ge=0), default=1000,
                   help="seed of the --plants samples (default 1000)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_config_args(p)
    p.set_defaults(func=_cmd_tune)


def _cmd_tune(args: argparse.Namespace) -> int:
    from .common import UserError, config_from_args
    from ..config import ConfigError
    from ..tuning.pso import PsoParams
    from ..tuning.rollout import NoiseSpec
    from ..tuning.run import progress_bar, tune
    from ..tuning.space import load_space, space_path

    if args.iterations < 1 or args.particles < 1:
        raise UserError("--iterations and --particles: expected integers >= 1")
    try:
        params = PsoParams(args.omega, args.c1, args.c2, args.lr)
    except ValueError as exc:
        raise UserError(f"--lr: {exc}") from None
    cfg = config_from_args(args)
    space = load_space(args.space or space_path(args.controller))
    more, more_meta = (), None
    if args.plants:
        from ..campaign.flight import tuning_flights
        from ..campaign.spec import load_spec

        name, _, n = args.plants.rpartition(":")
        if not name or not n.isdigit() or int(n) < 1:
            raise UserError(f"--plants: expected SPEC:N with N >= 1 samples, got {args.plants!r}")
        pspec = load_spec(name)
        more = tuning_flights(pspec, int(n), args.plants_seed)
        more_meta = {"spec": pspec.to_json(), "samples": int(n), "seed": args.plants_seed}
    if space.controller != args.controller:
        raise ConfigError(space.path, "controller", f"a search space for {args.controller}", space.controller)
    out = Path(args.out)
    ckpt = Path(args.resume or args.checkpoint or out.with_suffix(".tune"))
    try:
        res = tune(space, cfg, particles=args.particles, iterations=args.iterations, seed=args.seed,
                   params=params, executor=args.executor, checkpoint_dir=ckpt, resume=bool(args.resume),
                   noise={None: None, "white": NoiseSpec(), "ekf-like": NoiseSpec.ekf_like()}[args.noise],
                   progress=None if args.quiet else progress_bar(sys.stderr), more_flights=more,
                   more_meta=more_meta)
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise UserError(str(exc)) from None
    from ..scenarios import load_scenario

    on = " + ".join(f"{name} ({dur if dur is not None else load_scenario(name).duration} s"
                    + (f", outer loop {delay:g} s late" if delay else "") + ")"
                    for (name, dur), delay in zip(space.flights, space.delays))
    if args.plants:
        on += f", and {args.plants.rpartition(':')[0]} x {len(more)} sampled-plant flights (seed {args.plants_seed})"
    if args.noise:
        on += f", {args.noise} noise"
    if space.airframe:
        on += (f", PX4 airframe {space.airframe} with PX4's inner loop (outer {space.controller.upper()} at {space.outer_rate:g} Hz, "
               f"as simulate --airframe)")
    source = (f"PSO (px4-smc tune): {args.iterations} iterations x {args.particles} particles, seed "
              f"{args.seed}, on {on}, "
              + (f"targets score ({_targets_text(space)}) " if space.weighting == "targets"
                 else f"{space.weighting} eq. (45) score ")
              + f"{'(sum of the flights) ' if len(space.flights) + len(more) > 1 else ''}{res.state.gbest_score:.4f}")
    write_gain_file(out, args.controller, res.values, source, res.breakdown,
                    "targets score" if space.weighting == "targets" else "eq. (45) score")
    write_history(history_path(out), res.state.history, source)
    plot = Path(args.plot) if args.plot else out.with_suffix(".png")
    plot_convergence(res.state.history, plot, title=f"PSO convergence, {args.controller}")
    print(f"wrote {out} (score {res.state.gbest_score:.4f}, {res.flights} flights in {res.wall_s:.1f} s on "
          f"{res.executor}), {plot}, checkpoint {ckpt}")
    return 0


def _targets_text(space) -> str:
    names = {"overshoot_pct": "Mp", "settling_time_s": "Ts"}
    unit = {"overshoot_pct": " %", "settling_time_s": " s"}
    band = f", {100 * space.settling_band:g} % band"
    return "; ".join(f"{ax} " + ", ".join(f"{names[k]} <= {v:g}{unit[k]}" for k, v in m) for ax, m in space.targets) + band


_ORDER = {
    "smc": ("a1", "a2", "k2", "b1x", "b2x", "b1y", "b2y", "c_x", "c_y", "b3", "b4", "a3", "k5", "k6", "a4",
            "k7", "k8", "k4", "epsilon", "k1", "k3", "k_ob"),
}
_ORDER["asmc"] = (*_ORDER["smc"], "gamma_xy", "k_xy_max", "gamma_z", "k_z_max", "gamma_c", "c_floor", "gamma_att",
                  "gamma_yaw", "k_floor", "leak")


def write_gain_file(path: Path, controller: str, values: dict, source: str, breakdown: dict | None = None,
                    score_name: str = "eq. (45) score") -> None:
    """A gain file as :func:`px4_smc.gains.load_gains` reads it (written atomically)."""
    import os

    import yaml

    order = _ORDER.get(controller)
    if order is None and controller in ("pid-position", "pid-rate"):
        from ..control.pid import PID_POSITION_GAIN_NAMES, PID_RATE_GAIN_NAMES

        order = PID_POSITION_GAIN_NAMES if controller == "pid-position" else PID_RATE_GAIN_NAMES
    order = order or tuple(values)
    gains = {k: float(values[k]) for k in order if k in values}
    gains.update({k: (float(v) if not isinstance(v, bool) else v) for k, v in values.items() if k not in gains})
    derived = "; dependent gains derived from section 2.2" if controller in ("smc", "asmc") else ""
    lines = [f"# {controller} gains tuned by PSO (section 2.4){derived}.\n"]
    if breakdown:
        parts = ", ".join(f"{p} {v:.4f}" for p, v in breakdown.get("part_totals", {}).items())
        lines.append(f"# {score_name} {breakdown.get('total', float('nan')):.4f} ({parts})\n")
        for name, b in (breakdown.get("flights") or {}).items():
            parts = ", ".join(f"{p} {v:.4f}" for p, v in b.get("part_totals", {}).items())
            lines.append(f"#   {name}: {b.get('total', float('nan')):.4f} ({parts})\n")
    body = yaml.safe_dump({"controller": controller, "source": source, "gains": gains}, sort_keys=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(lines) + body)
    os.replace(tmp, path)


def history_path(gain_file: Path) -> Path:
    """Where the tuning history of a gain file is kept: ``<name>.history.json`` beside it."""
    return gain_file.with_name(gain_file.stem + ".history.json")


def write_history(path: Path, history: list, source: str) -> None:
    """The per-iteration Gbest and swarm-mean scores of a tuning run (Fig. 12's data), as JSON.

    ``best`` / ``mean``: eq. (45) totals per iteration; ``part_totals``: Gbest's xy, z, yaw parts;
    ``scores``: Gbest's Ts, OsUs and ITAE scores per part. ``px4-smc reproduce`` checks the PSO
    claims of section 2.4.2 on it.
    """
    import json

    from ..io_util import atomic_write_text

    parts = ("xy", "z", "yaw")
    data = {
        "source": source,
        "iteration": [int(h["iteration"]) for h in history],
        "best": [float(h["best"]) for h in history],
        "mean": [float(h["mean"]) for h in history],
        "part_totals": {p: [float(h["best_breakdown"]["part_totals"][p]) for h in history] for p in parts},
        "scores": {p: {c: [float(h["best_breakdown"]["scores"][p][c]) for h in history]
                       for c in ("ts", "osus", "itae")} for p in parts},
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")


#: One colour per curve of the convergence figure, the same in every panel (an axis is one colour).
CONVERGENCE_COLORS = {"total": "black", "xy": "tab:blue", "z": "tab:orange", "yaw": "tab:green"}


def plot_convergence(history: list, path: Path, title: str = "PSO convergence") -> None:
    """Figure 12 (:func:`convergence_figure`) written to ``path`` as PNG."""
    import io

    import matplotlib.pyplot as plt

    from ..io_util import atomic_write_bytes

    fig = convergence_figure(history, title)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())  # a killed or disk-full run never leaves a torn PNG


def convergence_figure(history: list, title: str = "PSO convergence"):
    """Figure 12: total score, and the Ts, OsUs and ITAE scores of each part, per iteration (Gbest).

    Each part (xy, z, yaw) has the colour of :data:`CONVERGENCE_COLORS` in every panel.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    it = [h["iteration"] for h in history]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    ax = axes[0][0]
    ax.plot(it, [h["best"] for h in history], color=CONVERGENCE_COLORS["total"], label="total (Gbest)")
    for part in ("xy", "z", "yaw"):
        ax.plot(it, [h["best_breakdown"]["part_totals"][part] for h in history], color=CONVERGENCE_COLORS[part],
                label=part)
    ax.set_title("score")
    ax.legend(fontsize=8)
    for ax, crit, name in ((axes[0][1], "ts", "Ts"), (axes[1][0], "osus", "OsUs"), (axes[1][1], "itae", "ITAE")):
        for part in ("xy", "z", "yaw"):
            ax.plot(it, [h["best_breakdown"]["scores"][part][crit] for h in history], color=CONVERGENCE_COLORS[part],
                    label=part)
        ax.set_title(f"{name} score")
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("iteration")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
