#!/usr/bin/env python3
"""Fit EKF2's horizontal position error model on PX4 SITL logs and print it with the RMS per log and axis.

    python scripts/px4_estimate_error.py LOG.ulg [LOG.ulg ...] [--terms 1|2] [--profile jmavsim_iris]

Each log needs ``vehicle_local_position`` and ``vehicle_local_position_groundtruth`` (PX4 SITL logs
them). One model is fitted on every log and axis together
(:func:`px4_smc.logs.estimate_error.fit_position_error`); ``--profile`` also prints the RMS with that
vehicle profile's ``ekf_position_error``. Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import sys

from px4_smc.logs.estimate_error import fit_position_error, model_rms, position_error_window


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("logs", nargs="+")
    ap.add_argument("--terms", type=int, choices=(1, 2), default=2)
    ap.add_argument("--profile", help="a vehicle profile whose ekf_position_error is compared")
    args = ap.parse_args(argv)
    given = None
    try:
        if args.profile:
            from px4_smc.offboard.profile import load_profile

            given = load_profile(args.profile).ekf_position_error
        model, fits = fit_position_error(args.logs, terms=args.terms)
    except (OSError, ValueError) as exc:
        print(f"px4_estimate_error: {exc}", file=sys.stderr)
        return 2
    print(f"fitted on {len(args.logs)} logs: {model}")
    print("| log | axis | RMS raw m | RMS fitted m |" + (f" RMS {args.profile} m |" if given else ""))
    print("|---|---|---|---|" + ("---|" if given else ""))
    for path, f in zip([p for p in args.logs for _ in ("x", "y")], fits):
        row = f"| {path} | {f.axis} | {f.rms_raw_m:.3f} | {f.rms_model_m:.3f} |"
        if given:
            row += f" {model_rms(position_error_window(path, f.axis), f.axis, given):.3f} |"
        print(row)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
