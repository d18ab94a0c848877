#!/usr/bin/env python3
"""Fly the step scenario N times against a PX4 SITL you run, fresh boot each flight, and print the table.

This script never builds, downloads or starts PX4 by itself: ``--restart`` and ``--stop`` are *your*
commands (whatever starts and stops your PX4 SITL with its parameters wiped, e.g. a shell script of
yours). Each flight: run ``--restart``, wait ``--boot-wait`` seconds, ``px4-smc fly --connect URL
--out DIR/flight_K`` with the options after ``--``, run ``--stop``. Then every node log is scored
again with the settling band asked for (``--band``: 2 % for jMAVSim, 5 % for SIH in issue 13's
targets) and the medians printed beside the targets.

Example::

    python scripts/px4_sitl_campaign.py --flights 5 --band 0.05 --stagger 7 --out out/sih \\
        --restart "my-px4 start sih" --stop "my-px4 stop" -- --vehicle px4_sih_quadx

    python scripts/px4_sitl_campaign.py --flights 5 --out out/jmavsim --restart ... --stop ... \\
        -- --vehicle jmavsim_iris --controller px4-position     # stock PX4 on the same build

The table: per axis the median Mp [%] and Ts [s] over the flights, the share of setpoints the
supervisor clipped, and how many flights ended early or flipped (PX4's "Attitude failure" or a
disarm before the scenario's end). ``--json`` prints the per-flight figures too. With ``--px4-log-dir``
(where your SITL writes its logs) each flight's PX4 log is kept, and PX4's ground truth is scored the
same way beside the estimate: the node sees EKF2's estimate, and EKF2 can hide what the vehicle did.

PX4 SIH draws its sensor noise from ``rand()`` seeded with 1234 at every boot (``sih.cpp``,
``SensorBaroSim.cpp``), so fresh-boot flights that arm at the same time after boot fly on the same noise,
and five of them are not five samples of it. ``--stagger S`` makes flight K wait K x S s longer after the
boot: each flies on another stretch of the sequence. With the PX4 logs, each flight prints how much
accelerometer noise it shares with flight 0 (:func:`imu_noise_correlation`: about 1 the same noise, about
0 another).
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import shutil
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


def _step_window(sc, ax: str, t_end: float):
    """(t0, t1) of ``ax``'s first step in scenario ``sc``, up to the scenario's next step (or ``t_end``);
    None when the axis does not step."""
    steps = [term.t0 for term in getattr(sc, ax) if term.type == "step"]
    if not steps:
        return None
    t0 = steps[0]
    return t0, min([s for s in (term.t0 for axis in AXES for term in getattr(sc, axis)) if s > t0] + [t_end])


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
        window = _step_window(sc, ax, t[-1])
        if window is None:
            continue
        t0, t1 = window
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


def _crossings(t, y, levels):
    """Times where ``y`` first crosses each level (linear interpolation), or None."""
    import numpy as np

    out = []
    for lv in levels:
        d = y - lv
        k = np.nonzero((d[:-1] < 0) != (d[1:] < 0))[0]
        if len(k) == 0:
            out.append(None)
            continue
        i = int(k[0])
        out.append(float(t[i] + (t[i + 1] - t[i]) * (lv - y[i]) / (y[i + 1] - y[i])))
    return out


#: Levels (m) the estimate crosses in the step scenario: z in the 20 m climb, x and y in their 4 m steps.
CLOCK_LEVELS = (("z", (-4.0, -8.0, -12.0, -16.0)), ("x", (1.0, 2.0, 3.0)), ("y", (1.0, 2.0, 3.0)))


def map_clocks(t_a, series_a, t_b, series_b, levels=CLOCK_LEVELS, max_residual: float = 0.05):
    """``t_b = a + b t_a`` from the times the same signal crosses the same levels on both clocks.

    ``series_*``: {axis: values at ``t_*``}. Returns (a, b, max residual in s, anchors); raises
    ValueError with fewer than 3 anchors or a residual above ``max_residual`` (not the same flight).
    """
    import numpy as np

    anchors = []
    for ax, lv in levels:
        ca = _crossings(np.asarray(t_a, float), np.asarray(series_a[ax], float), lv)
        cb = _crossings(np.asarray(t_b, float), np.asarray(series_b[ax], float), lv)
        anchors += [(u, v) for u, v in zip(ca, cb) if u is not None and v is not None]
    if len(anchors) < 3:
        raise ValueError("fewer than 3 level crossings to map the clocks")
    u, v = np.array(anchors).T
    b, a = np.polyfit(u, v, 1)
    resid = float(np.max(np.abs(a + b * u - v)))
    if resid > max_residual:
        raise ValueError(f"the clocks do not map (residual {resid * 1e3:.0f} ms): not this flight's log?")
    return float(a), float(b), resid, len(anchors)


def truth_rescore(log: Path, px4_log: Path, band: float) -> dict:
    """Mp and Ts per axis of PX4's own ground truth (``vehicle_local_position_groundtruth`` of the PX4 log).

    The node's log holds PX4's ``vehicle_local_position`` as received, on the scenario's clock; PX4's log
    holds the same topic and the ground truth on PX4's clock. The two clocks are mapped by the times the
    estimate crosses the same levels in both logs (z during the climb, x and y during their steps; least
    squares ``t_px4 = a + b t_scenario``, since lockstep SITL runs off real time), and the ground truth,
    shifted per axis by EKF2's median offset over the 2 s before that axis' step, is scored against the
    node's reference as :func:`rescore` scores the estimate.
    """
    import numpy as np
    from pyulog import ULog

    from px4_smc.logs.estimate_error import truth_z_up_positive
    from px4_smc.metrics import axis_metrics
    from px4_smc.scenarios import load_scenario

    node_log = ULog(str(log), ["vehicle_local_position", "offboard_reference"])
    node = {d.name: d.data for d in node_log.data_list}
    px4 = {d.name: d.data for d in ULog(str(px4_log), ["vehicle_local_position",
                                                       "vehicle_local_position_groundtruth"]).data_list}
    if "vehicle_local_position_groundtruth" not in px4 or "vehicle_local_position" not in px4:
        raise ValueError(f"{px4_log}: no vehicle_local_position(_groundtruth) in PX4's log")
    ref = node["offboard_reference"]
    t_sc = np.asarray(ref["t_scenario"], dtype=float)
    nv = node["vehicle_local_position"]
    t_nv = np.interp(nv["timestamp"], ref["timestamp"], t_sc)  # the same control steps: one clock
    pv = px4["vehicle_local_position"]
    t_pv = pv["timestamp"] / 1e6
    try:
        a_, b_, resid, n_anchors = map_clocks(t_nv, {ax: nv[ax] for ax in "xyz"}, t_pv, {ax: pv[ax] for ax in "xyz"})
    except ValueError as exc:
        raise ValueError(f"{px4_log}: {exc}") from None
    gt = px4["vehicle_local_position_groundtruth"]
    t_gt = (gt["timestamp"] / 1e6 - a_) / b_
    sc = load_scenario(node_log.msg_info_dict.get("scenario", "step"))
    out = {"clock_map": {"rate": float(b_), "residual_ms": resid * 1e3, "anchors": n_anchors}}
    for ax in AXES:
        key = "heading" if ax == "yaw" else ax
        y = np.interp(t_sc, t_gt, np.unwrap(gt[key]) if ax == "yaw" else gt[key])
        e = np.interp(t_sc, t_nv, np.unwrap(nv[key]) if ax == "yaw" else nv[key])
        if ax == "z" and truth_z_up_positive(y, e):  # jMAVSim's: taken as it is, it never reached the step
            y = -y
            out["truth_z_flipped"] = True
        r = np.asarray(ref[ax], dtype=float)
        if ax == "yaw":
            y, e, r = np.degrees(y), np.degrees(e), np.degrees(np.unwrap(r))
        window = _step_window(sc, ax, t_sc[-1])
        if window is None:
            continue
        t0, t1 = window
        # the truth in EKF2's frame as it stood before the step: EKF2's slowly varying position error
        # (and a ground-truth origin apart from EKF2's) would otherwise read as overshoot or as never
        # settling; what is left is what the vehicle did while EKF2 reported its own version of it
        pre = (t_sc >= t0 - 2.0) & (t_sc < t0)
        if pre.any():
            y = y + float(np.median(e[pre] - y[pre]))
        sel = (t_sc <= t1 + 1e-9) & (t_sc >= t_gt[0]) & (t_sc <= t_gt[-1])
        m = axis_metrics(t_sc[sel], y[sel], r[sel], t0, settling_band=band)
        out[ax] = {"overshoot_pct": m.get("overshoot_pct"), "settling_time_s": m.get("settling_time_s")}
    return out


def imu_noise_correlation(log_a: Path, log_b: Path, seconds: float = 20.0, max_lag: int = 50) -> float:
    """How much of their accelerometer noise two PX4 SITL flights share, in [0, 1].

    The accelerometer's y axis of ``sensor_combined`` from arming on, ``seconds`` long, differenced
    (the noise is white, the vehicle's own specific force is not: the difference keeps the first and
    removes the second), correlated at every lag up to ``max_lag`` samples; the largest |correlation|.
    Two flights on the same stretch of SIH's noise read about 1, two on different stretches about 0
    (by chance up to a few hundredths).
    """
    import numpy as np
    from pyulog import ULog

    def noise(path):
        d = {x.name: x.data for x in ULog(str(path), ["sensor_combined", "actuator_armed"]).data_list}
        sc, arm = d["sensor_combined"], d["actuator_armed"]
        t_arm = arm["timestamp"][np.flatnonzero(arm["armed"])[0]]
        i = int(np.searchsorted(sc["timestamp"], t_arm))
        n = int(seconds * 250)
        a = np.asarray(sc["accelerometer_m_s2[1]"][i:i + n + 1], dtype=float)
        if len(a) < n + 1:
            raise ValueError(f"{path}: fewer than {seconds:g} s of sensor_combined after arming")
        return np.diff(a)

    a, b = noise(log_a), noise(log_b)
    m = max_lag
    core = a[m:-m]
    core = (core - core.mean()) / core.std()
    best = 0.0
    for lag in range(-m, m + 1):
        seg = b[m + lag:len(b) - m + lag]
        best = max(best, abs(float(np.mean(core * (seg - seg.mean()) / seg.std()))))
    return best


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
    ap.add_argument("--stagger", type=float, default=0.0,
                    help="flight K waits K x this many s more after --boot-wait (default 0). PX4 SIH seeds its "
                    "noise with srand(1234) at every boot, so fresh-boot flights flown at the same time after boot "
                    "see the same noise; staggering them flies each on another stretch of it")
    ap.add_argument("--out", required=True, help="directory for the flights' logs and JSON")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rescore", action="store_true", help="only score the node logs already in --out")
    ap.add_argument("--px4-log-dir", help="where your PX4 SITL writes its .ulg logs: each flight's newest one is "
                    "copied to the flight's folder as px4.ulg and its ground truth scored beside the estimate")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0) and 2
    if args.flights < 1:
        _usage("--flights: expected an integer >= 1")
    if not 0.0 < args.band < 1.0:
        _usage("--band: expected a fraction in (0, 1)")
    if not (math.isfinite(args.stagger) and args.stagger >= 0.0):
        _usage("--stagger: expected a number of seconds >= 0")
    out = Path(args.out)
    flights = []
    for k in range(args.flights):
        d = out / f"flight_{k}"
        if not args.rescore:
            if args.restart:
                subprocess.run(args.restart, shell=True, check=False)
                time.sleep(args.boot_wait + k * args.stagger)
            d.mkdir(parents=True, exist_ok=True)
            cmd = [sys.executable, "-m", "px4_smc.cli", "fly", "--connect", args.connect, "--json", "--out", str(d),
                   *fly_args]
            print("flight", k, ":", " ".join(shlex.quote(c) for c in cmd), file=sys.stderr, flush=True)
            started = time.time()
            p = subprocess.run(cmd, capture_output=True, text=True)
            (d / "fly.stdout.json").write_text(p.stdout)
            (d / "fly.stderr.txt").write_text(p.stderr)
            if args.stop:
                subprocess.run(args.stop, shell=True, check=False)
            if args.px4_log_dir:
                new = [f for f in Path(args.px4_log_dir).rglob("*.ulg") if f.stat().st_mtime >= started]
                if new:
                    shutil.copyfile(max(new, key=lambda f: f.stat().st_mtime), d / "px4.ulg")
        logs = sorted(d.glob("*node*.ulg"))
        rec = {"flight": k, "dir": str(d), "stagger_s": k * args.stagger}
        try:
            res = json.loads((d / "fly.stdout.json").read_text() or "{}")
        except (OSError, ValueError):
            res = {}
        rec["reason"] = res.get("extras", {}).get("reason", "no result")
        rec["completed"] = rec["reason"] == "completed"
        rec["fallback_s"] = res.get("extras", {}).get("fallback_s", 0.0)  # flown by PX4's position controller
        rec["flipped"] = "attitude failure" in rec["reason"].lower() or "disarmed" in rec["reason"].lower()
        if logs:
            try:
                rec.update(rescore(logs[-1], args.band))
            except ValueError as exc:
                rec["error"] = str(exc)
            if (d / "px4.ulg").exists():
                try:
                    rec["truth"] = truth_rescore(logs[-1], d / "px4.ulg", args.band)
                except (ValueError, KeyError) as exc:
                    rec["truth_error"] = str(exc)
        if (d / "px4.ulg").exists() and flights and (out / "flight_0" / "px4.ulg").exists():
            try:
                rec["imu_noise_corr_flight_0"] = imu_noise_correlation(out / "flight_0" / "px4.ulg", d / "px4.ulg")
            except (ValueError, KeyError) as exc:
                rec["imu_noise_error"] = str(exc)
        flights.append(rec)
    table = {}
    for ax in AXES:
        mp = _median([f.get(ax, {}).get("overshoot_pct") for f in flights])
        ts = _median([f.get(ax, {}).get("settling_time_s") for f in flights])
        table[ax] = {"overshoot_pct": mp, "settling_time_s": ts, "target": TARGETS[ax]}
    truth = {}
    if any("truth" in f for f in flights):
        for ax in AXES:
            truth[ax] = {m: _median([f.get("truth", {}).get(ax, {}).get(m) for f in flights])
                         for m in ("overshoot_pct", "settling_time_s")}
    clipped = _median([f.get("clipped_share") for f in flights])
    summary = {"flights": len(flights), "completed": sum(f["completed"] for f in flights),
               "fell_back": sum(bool(f["fallback_s"]) for f in flights),
               "flipped": sum(f["flipped"] for f in flights), "band": args.band, "median": table,
               "clipped_share_median": clipped, **({"truth_median": truth} if truth else {})}
    if args.json:
        print(json.dumps({"summary": summary, "flights": flights}, indent=1, default=str))
        return 0
    print(f"{len(flights)} flights, {summary['completed']} completed, {summary['flipped']} flipped or disarmed; "
          f"{summary['fell_back']} handed to PX4's position controller for a while (thin telemetry); "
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
    if truth:
        print("PX4's ground truth (vehicle_local_position_groundtruth, shifted by EKF2's offset before each "
              "step): medians " + "; ".join(
                  f"{ax} {_fmt(truth[ax]['overshoot_pct'])} % / {_fmt(truth[ax]['settling_time_s'])} s" for ax in AXES))
    for f in flights:
        fell = f" (PX4 flew {f['fallback_s']:.1f} s)" if f["fallback_s"] else ""
        if "imu_noise_corr_flight_0" in f and f["flight"]:
            fell += f" (IMU noise shared with flight 0: {f['imu_noise_corr_flight_0']:.2f})"
        print(f"  flight {f['flight']}: {f['reason']}{fell}" + "".join(
            f"; {ax} {_fmt(f.get(ax, {}).get('overshoot_pct'))} % / {_fmt(f.get(ax, {}).get('settling_time_s'))} s"
            for ax in AXES) + ("" if "truth" not in f else "; truth " + ", ".join(
                f"{ax} {_fmt(f['truth'].get(ax, {}).get('overshoot_pct'))} % / "
                f"{_fmt(f['truth'].get(ax, {}).get('settling_time_s'))} s" for ax in AXES)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
