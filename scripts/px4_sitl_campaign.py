#!/usr/bin/env python3
"""Fly the step scenario N times against a PX4 SITL you run, fresh boot each flight, and print the table.

This script never builds, downloads or starts PX4 by itself: ``--restart`` and ``--stop`` are *your*
commands (whatever starts and stops your PX4 SITL with its parameters wiped, e.g. a shell script of
yours). Each flight: run ``--restart``, wait ``--boot-wait`` seconds, ``px4-smc fly --connect URL
--out DIR/flight_K`` with the options after ``--``, run ``--stop``. Then every node log is scored
again with the settling band asked for (``--band``: 2 % for jMAVSim, 5 % for SIH in issue 13's
targets) and the medians printed beside the targets.

Example::

    python scripts/px4_sitl_campaign.py --flights 5 --band 0.05 --out out/sih \\
        --restart "my-px4 start sih" --stop "my-px4 stop" -- --vehicle px4_sih_quadx

    python scripts/px4_sitl_campaign.py --flights 5 --out out/jmavsim --restart ... --stop ... \\
        -- --vehicle jmavsim_iris --controller px4-position     # stock PX4 on the same build

The table: per axis the median Mp [%] and Ts [s] over the flights, the share of setpoints the
supervisor clipped, and how many flights ended early or flipped (PX4's "Attitude failure" or a
disarm before the scenario's end). ``--json`` prints the per-flight figures too.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

AXES = ("x", "y", "z", "yaw")
#: Issue 13's targets: Mp [%] and Ts [s] per axis (Ts in the campaign's band).
TARGETS = {"x": (4.5, 3.0), "y": (4.5, 3.0), "z": (3.0, 4.0), "yaw": (5.0, 2.5)}


def _usage(msg: str) -> None:
    print(f"px4_sitl_campaign: {msg}", file=sys.stderr)
    raise SystemExit(2)


def rescore(log: Path, band: float) -> dict:
    """Mp, Ts (in ``band``) and rise time per axis from a node ULog (the project's own scoring)."""
    import numpy as np

    from px4_smc.logs.reader import load_flight
    from px4_smc.metrics import axis_metrics
    from px4_smc.scenarios import load_scenario

    fl = load_flight(str(log), extra_topics=("offboard_estimate", "offboard_reference", "offboard_attitude_target"))
    est, ref = fl.extra.get(("offboard_estimate", 0)), fl.extra.get(("offboard_reference", 0))
    if est is None or ref is None:
        raise ValueError(f"{log}: not a node log (no offboard_estimate / offboard_reference)")
    t = np.asarray(ref.fields["t_scenario"], dtype=float)
    sc = load_scenario(fl.info.get("scenario", "step"))
    out = {}
    for ax in AXES:
        y = np.asarray(est.fields[ax], dtype=float)
        r = np.asarray(ref.fields[ax], dtype=float)
        if ax == "yaw":
            y, r = np.degrees(np.unwrap(y)), np.degrees(np.unwrap(r))
        steps = [term.t0 for term in getattr(sc, ax) if term.type == "step"]
        if not steps:
            continue
        t0 = steps[0]
        t1 = min([s for s in (term.t0 for axis in AXES for term in getattr(sc, axis)) if s > t0] + [t[-1]])
        sel = t <= t1 + 1e-9
        m = axis_metrics(t[sel], y[sel], r[sel], t0, settling_band=band)
        out[ax] = {"overshoot_pct": m.get("overshoot_pct"), "settling_time_s": m.get("settling_time_s"),
                   "rise_time_s": m.get("rise_time_s")}
    att = fl.extra.get(("offboard_attitude_target", 0))
    if att is not None and "supervisor_flags" in att.fields:
        from px4_smc.offboard.supervisor import FLAG_ON_GROUND

        flags = np.asarray(att.fields["supervisor_flags"]).astype(int) & ~FLAG_ON_GROUND  # a mark, not a clip
        out["clipped_share"] = float(np.mean(flags != 0)) if len(flags) else 0.0
    return out


def _median(vals):
    v = [x for x in vals if x is not None and math.isfinite(x)]
    return statistics.median(v) if len(v) == len(vals) and v else None


def _fmt(v, unit=""):
    return "never" if v is None else f"{v:.2f}{unit}"


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    fly_args: list[str] = []
    if "--" in argv:
        i = argv.index("--")
        argv, fly_args = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--connect", default="udpin://127.0.0.1:14540")
    ap.add_argument("--flights", type=int, default=5)
    ap.add_argument("--band", type=float, default=0.02, help="settling band (fraction, default 0.02)")
    ap.add_argument("--restart", help="your command that (re)starts PX4 SITL with a fresh boot")
    ap.add_argument("--stop", help="your command that stops it")
    ap.add_argument("--boot-wait", type=float, default=15.0, help="s after --restart before flying (default 15)")
    ap.add_argument("--out", required=True, help="directory for the flights' logs and JSON")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rescore", action="store_true", help="only score the node logs already in --out")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0) and 2
    if args.flights < 1:
        _usage("--flights: expected an integer >= 1")
    if not 0.0 < args.band < 1.0:
        _usage("--band: expected a fraction in (0, 1)")
    out = Path(args.out)
    flights = []
    for k in range(args.flights):
        d = out / f"flight_{k}"
        if not args.rescore:
            if args.restart:
                subprocess.run(args.restart, shell=True, check=False)
                time.sleep(args.boot_wait)
            d.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, "-m", "px4_smc.cli", "fly", "--connect", args.connect, "--json", "--out", str(d),
                   *fly_args]
            print("flight", k, ":", " ".join(shlex.quote(c) for c in cmd), file=sys.stderr, flush=True)
            p = subprocess.run(cmd, capture_output=True, text=True)
            (d / "fly.stdout.json").write_text(p.stdout)
            (d / "fly.stderr.txt").write_text(p.stderr)
            if args.stop:
                subprocess.run(args.stop, shell=True, check=False)
        logs = sorted(d.glob("*node*.ulg"))
        rec = {"flight": k, "dir": str(d)}
        try:
            res = json.loads((d / "fly.stdout.json").read_text() or "{}")
        except (OSError, ValueError):
            res = {}
        rec["reason"] = res.get("extras", {}).get("reason", "no result")
        rec["completed"] = rec["reason"] == "completed"
        rec["flipped"] = "attitude failure" in rec["reason"].lower() or "disarmed" in rec["reason"].lower()
        if logs:
            try:
                rec.update(rescore(logs[-1], args.band))
            except ValueError as exc:
                rec["error"] = str(exc)
        flights.append(rec)
    table = {}
    for ax in AXES:
        mp = _median([f.get(ax, {}).get("overshoot_pct") for f in flights])
        ts = _median([f.get(ax, {}).get("settling_time_s") for f in flights])
        table[ax] = {"overshoot_pct": mp, "settling_time_s": ts, "target": TARGETS[ax]}
    clipped = _median([f.get("clipped_share") for f in flights])
    summary = {"flights": len(flights), "completed": sum(f["completed"] for f in flights),
               "flipped": sum(f["flipped"] for f in flights), "band": args.band, "median": table,
               "clipped_share_median": clipped}
    if args.json:
        print(json.dumps({"summary": summary, "flights": flights}, indent=1, default=str))
        return 0
    print(f"{len(flights)} flights, {summary['completed']} completed, {summary['flipped']} flipped or disarmed; "
          f"Ts in a {args.band * 100:g} % band; medians")
    print("| axis | Mp % | Ts s | target Mp / Ts | met |")
    print("|---|---|---|---|---|")
    for ax in AXES:
        r = table[ax]
        mp_t, ts_t = TARGETS[ax]
        met = (r["overshoot_pct"] is not None and r["settling_time_s"] is not None
               and r["overshoot_pct"] <= mp_t and r["settling_time_s"] <= ts_t)
        print(f"| {ax} | {_fmt(r['overshoot_pct'])} | {_fmt(r['settling_time_s'])} | {mp_t} / {ts_t} | "
              f"{'yes' if met else 'no'} |")
    print(f"setpoints clipped (median share): {_fmt(None if clipped is None else 100 * clipped, ' %')}")
    for f in flights:
        print(f"  flight {f['flight']}: {f['reason']}" + "".join(
            f"; {ax} {_fmt(f.get(ax, {}).get('overshoot_pct'))} % / {_fmt(f.get(ax, {}).get('settling_time_s'))} s"
            for ax in AXES))
    return 0


if __name__ == "__main__":
    sys.exit(main())
