#!/usr/bin/env python3
"""Compare the step flight on the fake vehicle with PX4 SITL flights: estimate and ground truth per axis.

    python scripts/compare_fake_sitl_step.py --sitl FLIGHT_DIR [FLIGHT_DIR ...] --fake FAKE_DIR [FAKE_DIR ...]
        [--band 0.02] [--t 15 22 0.5]

A PX4 SITL flight directory holds ``step_smc_node.ulg`` (the node's log) and ``px4.ulg`` (PX4's, with
``vehicle_local_position`` and ``vehicle_local_position_groundtruth``), as ``scripts/px4_sitl_campaign.py
--px4-log-dir`` leaves them; a fake directory holds the node's log of ``px4-smc fly --airframe
jmavsim_iris --out DIR --vehicle-log DIR/veh`` and, under ``veh/``, the fake vehicle's own PX4-style
log (its estimate and its ground truth). For every flight it prints x and y Mp % / Ts s (in ``--band``)
of the estimate the node received (what ``rescore`` scores) and of the ground truth (the truth in EKF2's
frame before the step, as ``truth_rescore``); then, on a time grid of the scenario, the SITL flights'
mean and each fake flight's estimate, truth, EKF2's error (truth - estimate), what the node's
correction leaves of it (truth - estimate - the profile's ``ekf_position_error`` on the reported
velocity: what the law's position is off by) and EKF2's velocity error (estimate - truth, m/s).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _load(node_log: Path, px4_log: Path) -> dict:
    """The node's received estimate and reference and the vehicle's ground truth, on the scenario clock."""
    from pyulog import ULog

    from px4_sitl_campaign import map_clocks

    d = {x.name: x.data for x in ULog(str(node_log), ["vehicle_local_position", "offboard_reference",
                                                      "offboard_estimate"]).data_list}
    ref, est = d["offboard_reference"], d["offboard_estimate"]
    t = np.asarray(ref["t_scenario"], dtype=float)
    nv = d["vehicle_local_position"]
    t_nv = np.interp(nv["timestamp"], ref["timestamp"], t)
    px = {x.name: x.data for x in ULog(str(px4_log), ["vehicle_local_position",
                                                      "vehicle_local_position_groundtruth"]).data_list}
    pv, gt = px["vehicle_local_position"], px["vehicle_local_position_groundtruth"]
    a, b, _, _ = map_clocks(t_nv, {ax: nv[ax] for ax in "xyz"}, pv["timestamp"] / 1e6, {ax: pv[ax] for ax in "xyz"})
    t_gt = (gt["timestamp"] / 1e6 - a) / b
    out = {"t": t, "ref": ref, "est": {k: np.asarray(est[k], dtype=float) for k in ("x", "y", "z", "vx", "vy", "vz")}}
    for ax in "xy":
        y, e = np.interp(t, t_gt, gt[ax]), out["est"][ax]
        pre = (t >= 13.0) & (t < 15.0)  # EKF2's frame before the x / y step (the scenario's 15 s)
        out["true_" + ax] = y + float(np.median(e[pre] - y[pre]))
        out["true_v" + ax] = np.interp(t, t_gt, gt["v" + ax])
    return out


def _node_correction(f: dict) -> np.ndarray:
    """What the jmavsim_iris profile's correction adds to north and east over the flight (m)."""
    from px4_smc.estimation.consistency import PositionErrorState, correct_position
    from px4_smc.offboard.profile import load_profile

    model, st = load_profile("jmavsim_iris").ekf_position_error, PositionErrorState()
    e, out = f["est"], np.zeros((f["t"].size, 2))
    for k in range(f["t"].size):
        p, st = correct_position(model, st, float(f["t"][k]), (e["x"][k], e["y"][k], e["z"][k]),
                                 (e["vx"][k], e["vy"][k], e["vz"][k]))
        out[k] = p[0] - e["x"][k], p[1] - e["y"][k]
    return out


def _mp_ts(t, y, r, band):
    from px4_smc.metrics import axis_metrics

    sel = t <= 40.0  # up to the yaw step
    m = axis_metrics(t[sel], y[sel], np.asarray(r, dtype=float)[sel], 15.0, settling_band=band)
    return m.get("overshoot_pct") or 0.0, m.get("settling_time_s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sitl", nargs="+", required=True, type=Path)
    ap.add_argument("--fake", nargs="*", default=[], type=Path)
    ap.add_argument("--band", type=float, default=0.02)
    ap.add_argument("--t", nargs=3, type=float, default=(15.0, 22.0, 0.5), metavar=("T0", "T1", "DT"))
    args = ap.parse_args(argv)
    flights = {}
    try:
        for d in args.sitl:
            flights[f"SITL {d.name}"] = _load(d / "step_smc_node.ulg", d / "px4.ulg")
        for d in args.fake:
            veh = sorted((d / "veh").glob("*.ulg"))
            if not veh:
                raise ValueError(f"{d}: no veh/*.ulg (fly with --vehicle-log {d}/veh)")
            flights[f"fake {d.name}"] = _load(next(d.glob("*node*.ulg")), veh[-1])
    except (OSError, ValueError, KeyError, StopIteration) as exc:
        print(f"compare_fake_sitl_step: {exc}", file=sys.stderr)
        return 2
    for f in flights.values():
        f["corr"] = _node_correction(f)
    print(f"| flight | x estimate Mp % / Ts s | x truth | y estimate | y truth |  (Ts in a {args.band:.0%} band)")
    print("|---|---|---|---|---|")
    for name, f in flights.items():
        cells = []
        for ax in "xy":
            for y in (f["est"][ax], f["true_" + ax]):
                mp, ts = _mp_ts(f["t"], y, f["ref"][ax], args.band)
                cells.append(f"{mp:.2f} / {ts:.2f}" if ts is not None else f"{mp:.2f} / never")
        print(f"| {name} | " + " | ".join(cells) + " |")
    sitl = [n for n in flights if n.startswith("SITL")]
    cols = ["SITL mean"] + [n for n in flights if not n.startswith("SITL")]
    grid = np.arange(args.t[0], args.t[1] + 1e-9, args.t[2])
    quantities = (("estimate m", lambda f, ax, i: f["est"][ax]), ("truth m", lambda f, ax, i: f["true_" + ax]),
                  ("truth - estimate m", lambda f, ax, i: f["true_" + ax] - f["est"][ax]),
                  ("left by the node's correction m", lambda f, ax, i: f["true_" + ax] - f["est"][ax] - f["corr"][:, i]),
                  ("velocity error m/s", lambda f, ax, i: f["est"]["v" + ax] - f["true_v" + ax]))
    for i, ax in enumerate("xy"):
        print(f"\n{ax}: t s | " + " | ".join(f"{q} ({', '.join(cols)})" for q, _ in quantities))
        for g in grid:
            cells = []
            for _, fn in quantities:
                vals = [np.mean([np.interp(g, flights[n]["t"], fn(flights[n], ax, i)) for n in sitl])]
                vals += [np.interp(g, flights[n]["t"], fn(flights[n], ax, i)) for n in cols[1:]]
                cells.append(" ".join(f"{v:+.3f}" for v in vals))
            print(f"{g:5.2f} | " + " | ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
