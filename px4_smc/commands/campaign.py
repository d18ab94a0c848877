"""``px4-smc campaign``: a Monte Carlo campaign (configs/campaigns) flown locally or on Dask."""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

from ..campaign.spec import list_specs, load_spec, spec_from_mapping
from ..config import ConfigError
from .common import number

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "campaign", help="fly a Monte Carlo campaign and summarise it",
        description="Fly every controller of a campaign spec over its sampled vehicles, winds and sensors "
        "(the same samples for every controller), then write flights.csv, summary.md, summary.json and "
        "figures into --out. Shipped specs: " + ", ".join(list_specs()),
    )
    p.add_argument("spec", nargs="?", help="campaign name (configs/campaigns) or YAML path; with --resume, "
                   "optional (the folder holds its spec)")
    p.add_argument("--samples", type=number(int, ge=1), help="override the spec's number of samples")
    p.add_argument("--executor", default="local",
                   help="local (one process per core, default) | local:N | serial | dask://HOST:PORT")
    p.add_argument("--out", metavar="DIR", help="folder for the journal and results (default campaign-NAME)")
    p.add_argument("--resume", metavar="DIR", help="continue the campaign in DIR (after a kill, or to finish it)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd)


def _cmd(args: argparse.Namespace) -> int:
    from ..campaign.figures import plot_campaign
    from ..campaign.runner import SPEC_FILE, progress_bar, run_campaign
    from ..campaign.summary import rows_csv, summarise, summary_markdown
    from ..io_util import atomic_write_text

    if args.spec is None and args.resume is None:
        raise ConfigError("campaign", "spec", "a campaign name or YAML path (or --resume DIR)")
    if args.resume and args.out and Path(args.out) != Path(args.resume):
        raise ConfigError("campaign", "--out", "no --out with --resume (the campaign stays in its folder)", args.out)
    if args.spec is not None:
        spec = load_spec(args.spec, args.samples)
    else:
        path = Path(args.resume) / SPEC_FILE
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            raise ConfigError(str(path), "", "the spec a px4-smc campaign wrote") from None
        if args.samples is not None:
            data["samples"] = args.samples
        spec = spec_from_mapping(data, str(path))
    out = Path(args.resume or args.out or f"campaign-{spec.name}")
    progress = None if args.quiet else progress_bar()
    run = run_campaign(spec, out, args.executor, resume=bool(args.resume), progress=progress)
    summary = summarise(run.rows, spec, run.wall_s)
    summary["executor"] = run.executor
    summary["flown_this_run"] = run.flown
    atomic_write_text(out / "flights.csv", rows_csv(run.rows))
    if importlib.util.find_spec("pyarrow") is not None:
        _write_parquet(run.rows, out / "flights.parquet")
    atomic_write_text(out / "summary.json", json.dumps(_json_safe(summary), indent=2, allow_nan=False) + "\n")
    atomic_write_text(out / "summary.md", summary_markdown(summary, spec) + "\n")
    if not args.no_figures:
        plot_campaign(run.rows, summary, spec, out / "figures")
    if args.json:
        print(json.dumps(_json_safe(summary), indent=2, allow_nan=False))
    else:
        print(summary_markdown(summary, spec))
        print(f"results: {out}/ (flights.csv, summary.md, summary.json)", file=sys.stderr)
    return 0


def _json_safe(x):
    """inf -> "inf" (a metric never reached), nan -> None: JSON has neither."""
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, float):
        if x != x:
            return None
        if x in (float("inf"), float("-inf")):
            return "inf" if x > 0 else "-inf"
    return x


def _write_parquet(rows, path: Path) -> None:
    import io

    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..campaign.summary import columns
    from ..io_util import atomic_write_bytes

    cols = columns(rows)
    table = pa.table({c: [r.get(c) for r in rows] for c in cols})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    atomic_write_bytes(path, buf.getvalue())
