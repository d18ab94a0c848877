#!/usr/bin/env python3
"""Fit EKF2's horizontal position error model on PX4 SITL logs and print it with the RMS per log and axis.

    python scripts/px4_estimate_error.py LOG.ulg [LOG.ulg ...] [--terms 1|2] [--profile jmavsim_iris]
    python scripts/px4_estimate_error.py LOG.ulg [LOG.ulg ...] --truth-driven [--profile jmavsim_iris]

Each log needs ``vehicle_local_position`` and ``vehicle_local_position_groundtruth`` (PX4 SITL logs
them). One model is fitted on every log and axis together
(:func:`px4_smc.logs.estimate_error.fit_position_error`); ``--profile`` also prints the RMS with that
vehicle profile's ``ekf_position_error``. ``--truth-driven`` fits instead what the fake vehicle emulates
(:func:`px4_smc.logs.estimate_error.fit_truth_driven_error`: EKF2's position and velocity error as responses
to the true velocity; ``configs/px4_ekf2/``), the vertical term kept from ``--profile``. Bad input: one line,
exit code 2.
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
    ap.add_argument("--truth-driven", action="store_true",
                    help="fit the fake vehicle's emulation (position and velocity error on the true velocity)")
    args = ap.parse_args(argv)
    if args.truth_driven:
        return _truth_driven(args)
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


def _truth_driven(args) -> int:
    from px4_smc.estimation.consistency import PositionErrorModel
    from px4_smc.logs.estimate_error import fit_truth_driven_error

    try:
        down = PositionErrorModel()
        if args.profile:
            from px4_smc.offboard.profile import load_profile

            down = load_profile(args.profile).ekf_position_error
        fit = fit_truth_driven_error(args.logs, down=down)
    except (OSError, ValueError) as exc:
        print(f"px4_estimate_error: {exc}", file=sys.stderr)
        return 2
    m = fit.position
    print(f"fitted on {len(args.logs)} logs (x and y), on the true velocity:")
    print(f"  position: {m.gain_s:.4f} s x L({m.wn_rad_s}, {m.zeta}) {m.slow_gain_s:+.4f} s x L({m.slow_wn_rad_s}, "
          f"{m.slow_zeta}): {fit.pos_rms_raw_m:.3f} m RMS raw, {fit.pos_rms_model_m:.3f} m with it")
    print(f"  velocity: {fit.vel_gain_s:.4f} s x d/dt L({fit.vel_wn_rad_s}, {fit.vel_zeta}): "
          f"{fit.vel_rms_raw_m_s:.3f} m/s RMS raw, {fit.vel_rms_model_m_s:.3f} m/s with it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
