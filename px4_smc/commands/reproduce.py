"""``px4-smc reproduce``: every experiment x every controller, with a report beside the paper."""

from __future__ import annotations

import argparse
import json

from ..report import reproduce
from .common import number

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce", help="fly every experiment of section 3 and write report.md",
        description="Fly every scenario of the paper's section 3 with every controller (PSO-tuned "
        "and printed gains) and write report.md: our Table 10 beside the paper's, the paper's "
        "claims marked holds / does not hold, figures.",
    )
    p.add_argument("--out", default="out/reproduce", metavar="DIR", help="output folder (default out/reproduce)")
    p.add_argument("--estimator", choices=["truth", "ekf"], default="ekf")
    p.add_argument("--seed", type=number(int, ge=0), default=0)
    p.add_argument("--quick", action="store_true", help="the step scenario only (CI)")
    p.add_argument("--workers", type=number(int, ge=1), help="processes (default: every core)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    summary = reproduce(args.out, estimator=args.estimator, seed=args.seed, quick=args.quick,
                        workers=args.workers)
    if args.json:
        print(json.dumps(summary, indent=1, allow_nan=False))
    else:
        print(f"wrote {args.out}/report.md ({len(summary['results'])} flights)")
    return 0
