#!/usr/bin/env python3
"""Run the project's EKF on a PX4 SITL log's own sensor samples and compare it with EKF2, against the truth.

    python scripts/px4_ekf_replay.py LOG.ulg[.xz] [--sensors sih] [--from S] [--to S] [--json]

The samples EKF2 fused (``sensor_combined``, ``vehicle_gps_position``, ``vehicle_magnetometer``,
``vehicle_air_data``) go, in time order, to the estimator the fake vehicle flies with (``--sensors``:
a PX4 simulator's sensor file in ``configs/px4_sensors/`` or a YAML path; its estimator figures are
EKF2's parameters as that simulator runs them). Printed per filter, over the window (s on the log's
clock, from its first IMU sample; default the armed span less 5 s at each end): the velocity error's
RMS and its standard deviation per frequency band, the position error's wander (its std: the filters'
local frames differ by a constant) and the attitude error's RMS, all against PX4's ground truth
(:mod:`px4_smc.logs.ekf_replay`). The same data, no closed loop: what differs is the filter.
Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import lzma
import shutil
import sys
import tempfile
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log", help="a PX4 SITL .ulg (or .ulg.xz) with ground truth")
    ap.add_argument("--sensors", default="sih", help="configs/px4_sensors/ name or YAML path (default sih)")
    ap.add_argument("--from", dest="t_from", type=float, help="window start, s on the log's clock")
    ap.add_argument("--to", dest="t_to", type=float, help="window end, s on the log's clock")
    ap.add_argument("--json", action="store_true", help="print the comparison as JSON")
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0) and 2
    from px4_smc.config import ConfigError
    from px4_smc.logs.ekf_replay import BANDS_HZ, compare_estimates, replay_estimator
    from px4_smc.logs.reader import ULogReadError
    from px4_smc.model.px4_airframe import load_px4_sensors

    log = Path(args.log)
    try:
        sensors, overrides = load_px4_sensors(args.sensors)
        with tempfile.TemporaryDirectory() as tmp:
            if log.suffix == ".xz":
                plain = Path(tmp) / log.stem
                with lzma.open(log) as src, open(plain, "wb") as dst:
                    shutil.copyfileobj(src, dst)
            else:
                plain = log
            res = compare_estimates(replay_estimator(plain, sensors, overrides), args.t_from, args.t_to)
    except ConfigError as exc:
        print(f"px4_ekf_replay: {exc}", file=sys.stderr)
        return 2
    except (OSError, ValueError, KeyError, ULogReadError, lzma.LZMAError) as exc:
        print(f"px4_ekf_replay: {log}: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res, indent=1))
        return 0
    lo, hi = res["window_s"]
    bands = " | ".join(f"{a:g}-{b:g} Hz" for a, b in BANDS_HZ)
    print(f"{log}: {lo:.1f}-{hi:.1f} s on the log's clock, errors against PX4's ground truth, N / E / D")
    print("| filter | velocity RMS m/s | position wander m | attitude RMS deg (roll / pitch / yaw) |")
    print("|---|---|---|---|")
    for name, label in (("ekf2", "PX4 EKF2"), ("ours", "project EKF")):
        r = res[name]
        print(f"| {label} | " + " / ".join(f"{v:.3f}" for v in r["vel_rms"]) + " | "
              + " / ".join(f"{v:.3f}" for v in r["pos_wander"]) + " | "
              + " / ".join(f"{v:.2f}" for v in r["att_rms_deg"]) + " |")
    print(f"velocity error std per band ({bands}):")
    for name, label in (("ekf2", "PX4 EKF2"), ("ours", "project EKF")):
        for axis, row in zip("NED", res[name]["vel_bands"]):
            print(f"  {label:<11} {axis}: " + " | ".join(f"{v:.4f}" for v in row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
