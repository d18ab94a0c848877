"""``px4-smc replay`` and ``px4-smc compare``: score flight logs (.ulg), re-run the law on them.

Thin adapters over :mod:`px4_smc.logs` (score, segments, rerun, figures). Output:
what was found in the log, then the table (or with ``--json`` the schema) of
``px4-smc simulate``. A damaged log gives a partial result marked as partial,
or one line on stderr and exit 2; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..gains import CONTROLLERS, controllers
from .common import UserError, add_config_args, config_from_args, number, resolve_gains
from ..scoring import format_table

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay", help="score a flight log (.ulg) with simulate's metrics; --rerun: replay it through the law",
        description="Read a PX4 (or px4-smc) ULog, segment it (armed, modes, setpoint steps, continuous "
        "references) and print what was found and the metrics of px4-smc simulate: Mp, Ts, Tr, IAE, ITAE, "
        "ISE, ITSE per step found, tracking-error statistics, attitude-setpoint tracking.",
    )
    p.add_argument("log", help="the .ulg file")
    _common(p)
    p.add_argument("--out", metavar="DIR", help="write the JSON and the figures (PNG) here")
    p.add_argument("--rerun", action="store_true",
                   help="feed the logged estimates and setpoints through the control law and compare its "
                        "commands with the logged ones")
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="law to re-run (default: the one the log names, else smc)")
    p.add_argument("--gains", metavar="FILE",
                   help="paper | tuned | FILE (default: the law logged by the node, else paper)")
    p.add_argument("--vehicle", metavar="PROFILE",
                   help="vehicle profile for --gains (default: the log's, else px4_sih_quadx for PX4 logs)")
    p.add_argument("--allow-unstable-gains", action="store_true")
    add_config_args(p)
    p.set_defaults(func=_cmd_replay)

    c = sub.add_parser(
        "compare", help="the metrics of several logs side by side, with ratios to the first",
        description="Score each log as px4-smc replay does and print the metrics side by side, with the "
        "ratio of every metric to the first log's (e.g. SMC offboard vs stock PX4 on one scenario).",
    )
    c.add_argument("logs", nargs="+", metavar="LOG", help=".ulg files (the first is the reference)")
    _common(c)
    c.add_argument("--out", metavar="DIR", help="write compare.json and compare.png (the flights overlaid) here")
    c.set_defaults(func=_cmd_compare)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--from", dest="t_from", type=number(), metavar="T", help="score from T (s, the log's time base)")
    p.add_argument("--to", dest="t_to", type=number(), metavar="T", help="score up to T (s)")
    p.add_argument("--position-threshold", type=number(gt=0), default=0.2, metavar="M",
                   help="a position setpoint jump larger than M is a step (default 0.2 m)")
    p.add_argument("--angle-threshold", type=number(gt=0), default=5.0, metavar="DEG",
                   help="a yaw/attitude setpoint jump larger than DEG is a step (default 5 deg)")


def _options(args):
    from ..logs.score import ScoreOptions

    for name, v in (("--from", args.t_from), ("--to", args.t_to)):
        if v is not None and not math.isfinite(v):
            raise UserError(f"{name}: expected a finite time in s, got {v!r}")
    if args.t_from is not None and args.t_to is not None and not args.t_from < args.t_to:
        raise UserError(f"--from/--to: expected FROM < TO, got {args.t_from:g} >= {args.t_to:g}")
    for name, v in (("--position-threshold", args.position_threshold), ("--angle-threshold", args.angle_threshold)):
        if not (math.isfinite(v) and v > 0):
            raise UserError(f"{name}: expected a value > 0, got {v!r}")
    return ScoreOptions(t_from=args.t_from, t_to=args.t_to, position_threshold=args.position_threshold,
                        angle_threshold_deg=args.angle_threshold)


def _load(path: str):
    from ..logs import ULogReadError, load_flight
    from ..logs.node_log import NODE_TOPICS

    try:
        return load_flight(path, NODE_TOPICS)
    except ULogReadError as exc:
        raise UserError(str(exc)) from None


def _score(path: str, opts):
    """(flight, series, scored); a damaged log that breaks the analysis is a one-line error."""
    from ..logs.score import flight_series, score_log

    flight = _load(path)
    try:
        series = flight_series(flight)
        return flight, series, score_log(series, opts)
    except Exception as exc:  # noqa: BLE001 - a damaged log must not end in a traceback
        if not flight.partial:
            raise
        raise UserError(f"{path}: damaged log (partial), could not be scored: {type(exc).__name__}: {exc}") from None


def _dump(obj) -> str:
    from ..logs.score import json_safe

    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def _cmd_replay(args: argparse.Namespace) -> int:
    from ..io_util import atomic_write_text
    from ..logs.score import found_lines, table_view

    opts = _options(args)
    flight, series, scored = _score(args.log, opts)
    result = None
    if args.rerun:
        result = _rerun(args, flight, opts)
        from ..offboard.rerun import rerun_report

        scored["extras"]["rerun"] = rerun_report(result)
    if args.json:
        print(_dump(scored))
    else:
        print("\n".join(found_lines(scored)))
        print(format_table([table_view(scored)]))
        if result is not None:
            from ..offboard.rerun import format_rerun

            print(format_rerun(scored["extras"]["rerun"]))
    if flight.partial:
        print(f"px4-smc: note: {args.log} is damaged: the result is partial (extras.partial)", file=sys.stderr)
    if args.out:
        from ..logs.figures import plot_log
        from ..offboard.rerun import plot_rerun

        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            atomic_write_text(out / f"{series.name}_replay.json", _dump(scored) + "\n")
            plot_log(series, scored, out / f"{series.name}_replay.png")
            if result is not None:
                plot_rerun(result, out / f"{series.name}_rerun.png")
        except OSError as exc:
            raise UserError(f"{out}: {exc.strerror or exc}") from None
    return 0


def _rerun(args, flight, opts):
    from ..offboard.rerun import RerunError, rerun, rerun_inputs, setup_from_log

    try:
        inputs = rerun_inputs(flight, opts.t_from, opts.t_to)
        logged = setup_from_log(flight)
        if args.gains is None and args.controller is None and args.vehicle is None and logged is not None:
            setup = logged
        else:
            setup = _setup_from_args(args, flight, logged)
        return rerun(inputs, setup)
    except RerunError as exc:
        raise UserError(f"{args.log}: --rerun: {exc}") from None


def _setup_from_args(args, flight, logged):
    from ..offboard.rerun import setup_for_gains
    from ..offboard.profile import load_profile

    controller = args.controller or (logged.controller if logged is not None else None) or str(
        flight.info.get("controller") or "smc")
    if controller not in controllers():
        raise UserError(f"{args.log}: --rerun: the log's controller {controller!r} has no node-side law; "
                        f"pass --controller {'|'.join(controllers())}")
    loaded = resolve_gains(controller, args.gains or "paper")
    cfg = config_from_args(args)
    if args.vehicle is not None:
        profile = load_profile(args.vehicle)
        full_thrust = None
    elif logged is not None:
        profile, full_thrust = logged.profile, logged.full_thrust
    else:
        profile = load_profile("px4_sih_quadx")
        hp = profile.hover_param
        if hp and isinstance(flight.parameters.get(hp), (int, float)):
            profile = profile.with_hover(float(flight.parameters[hp]))
        full_thrust = None
    gravity = logged.gravity if logged is not None else None
    limits = logged.limits if logged is not None else None
    return setup_for_gains(controller, loaded, cfg, profile, limits=limits, full_thrust=full_thrust,
                           gravity=gravity, allow_unstable=args.allow_unstable_gains)


def _cmd_compare(args: argparse.Namespace) -> int:
    from ..io_util import atomic_write_text
    from ..logs.score import compare_scored, found_lines, table_view

    opts = _options(args)
    results, partial, series = [], [], []
    for path in args.logs:
        flight, s, scored = _score(path, opts)
        results.append(scored)
        series.append(s)
        if flight.partial:
            partial.append(path)
    cmp = compare_scored(results)
    if args.json:
        print(_dump(cmp))
    else:
        for r in results:
            print(found_lines(r)[0])
        print(format_table([table_view(r) for r in results]))
        first = results[0]["scenario"]
        for rat in cmp["ratios"]:
            print(format_table([{"scenario": f"{rat['log']} / {first}.ulg", "controller": "ratio", "seed": None,
                                 "axes": rat["axes"], "extras": {}}]))
    for path in partial:
        print(f"px4-smc: note: {path} is damaged: its result is partial (extras.partial)", file=sys.stderr)
    if args.out:
        out = Path(args.out)
        try:
            out.mkdir(parents=True, exist_ok=True)
            atomic_write_text(out / "compare.json", _dump(cmp) + "\n")
            from ..logs.figures import plot_compare

            plot_compare(series, out / "compare.png")
        except OSError as exc:
            raise UserError(f"{out}: {exc.strerror or exc}") from None
    return 0
