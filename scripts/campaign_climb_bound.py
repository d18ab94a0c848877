#!/usr/bin/env python3
"""How far each flight of a campaign is from its own plant's fastest possible climb.

    python scripts/campaign_climb_bound.py CAMPAIGN_DIR [--samples 100] [--height 20]

A campaign samples the plant (mass, thrust constant, drag), but its z target is one number for
every plant (issue 4's 1.3 x the minimum-time climb of the Table 5 vehicle). This script asks
whether a sample's z target can be met at all: for each sample of the campaign folder (the first
``--samples`` of its ``flights.csv``, the spec from its ``spec.json``) it computes that plant's
minimum-time climb (:func:`px4_smc.report.min_time_climb` on the sampled vehicle: full thrust, then
motors off, the switch timed so that the apex is the step's height; the time the band is first
entered, a bound no controller beats), then prints

* how many samples no controller could meet the z settling target on (bound above the target),
* per controller, its z settling time as a multiple of its plant's bound (p5 / p50 / p95, and the
  correlation of the two), and
* the share of samples on which a law settling at q x each plant's bound would meet the target,
  for q from 1.05 to 1.3: what a z law has to achieve for a given share.

Pure Python RK4: about 4 s per sample on this machine. Bad input: one line, exit code 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from px4_smc.campaign.flight import draw_sample, sample_config  # noqa: E402
from px4_smc.campaign.runner import SPEC_FILE  # noqa: E402
from px4_smc.campaign.spec import spec_from_mapping  # noqa: E402
from px4_smc.commands.common import OneLineParser, number  # noqa: E402
from px4_smc.config import load_config  # noqa: E402
from px4_smc.report import min_time_climb  # noqa: E402

SHARES_AT = (1.05, 1.1, 1.15, 1.2, 1.25, 1.3)


def plant_climb_bound(cfg, spec, index: int, height: float) -> float:
    """Minimum-time climb (s) of sample ``index``'s plant, into the 2 % band of ``height`` (m)."""
    sample = draw_sample(spec, index)
    c = sample_config(cfg, spec, sample, cfg.vehicle)
    return min_time_climb(replace(c, vehicle=c.plant, plant_overrides=()), height=height)


def main(argv: list[str] | None = None) -> int:
    ap = OneLineParser(prog="campaign_climb_bound", description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", help="a px4-smc campaign folder (flights.csv, spec.json)")
    ap.add_argument("--samples", type=number(int, ge=1), default=100, help="the first N samples (default 100)")
    ap.add_argument("--height", type=number(float, gt=0.0), default=20.0, help="the climb (m, default 20: the step)")
    args = ap.parse_args(argv)
    folder = Path(args.campaign)
    try:
        spec = spec_from_mapping(json.loads((folder / SPEC_FILE).read_text()), str(folder / SPEC_FILE))
        with open(folder / "flights.csv", newline="") as f:
            rows = [r for r in csv.DictReader(f) if int(r["sample"]) < args.samples]
    except (OSError, ValueError, KeyError) as exc:  # a ConfigError (a ValueError) names its file and key
        print(f"campaign_climb_bound: {folder}: {exc}", file=sys.stderr)
        return 2
    if spec.airframe:
        print(f"campaign_climb_bound: {folder}: airframe campaigns fly PX4's collective, not eq. (4)'s: "
              "expected a campaign on the paper's plant", file=sys.stderr)
        return 2
    target = dict(dict(spec.targets).get("z", {})).get("settling_time_s")
    if target is None:
        print(f"campaign_climb_bound: {folder / SPEC_FILE}: targets.z.settling_time_s: expected a z settling target",
              file=sys.stderr)
        return 2
    cfg = load_config()
    indices = sorted({int(r["sample"]) for r in rows})
    bound = {i: plant_climb_bound(cfg, spec, i, args.height) for i in indices}
    b = np.array([bound[i] for i in indices])
    print(f"{len(indices)} samples of {folder}; z target Ts <= {target:g} s; nominal plant's bound "
          f"{min_time_climb(cfg, height=args.height):.3f} s")
    print(f"plant bound p5 / p50 / p95 / max: {' / '.join(f'{v:.3f}' for v in np.percentile(b, [5, 50, 95]))} / "
          f"{b.max():.3f} s; samples no controller can meet z on (bound > target): {(b > target).sum()}")
    print("| a z law settling at q x its plant's bound | " + " | ".join(f"{q:g}" for q in SHARES_AT) + " |")
    print("|---|" + "---|" * len(SHARES_AT))
    print("| share of samples meeting the z Ts target | "
          + " | ".join(f"{100 * (q * b <= target).mean():.0f} %" for q in SHARES_AT) + " |")
    print("| controller | z Ts / bound p5 / p50 / p95 | corr(Ts, bound) | z Ts fails |")
    print("|---|---|---|---|")
    for label in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == label]
        ts = np.array([float(r["z_settling_time_s"]) if r.get("z_settling_time_s") else math.inf for r in mine])
        tb = np.array([bound[int(r["sample"])] for r in mine])
        ok = np.isfinite(ts)
        ratio = ts / tb
        corr = float(np.corrcoef(ts[ok], tb[ok])[0, 1]) if ok.sum() > 2 else math.nan
        pct = " / ".join(f"{v:.3f}" for v in np.percentile(ratio, [5, 50, 95], method="inverted_cdf"))
        print(f"| {label} | {pct} | {corr:.2f} | {(ts > target).sum()} of {len(ts)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
