"""What a campaign says: per controller and axis, target shares, divergence, percentiles, sensitivity.

Conventions (also in docs/campaigns.md):

* a metric that could not be measured (a step never settled, a diverged flight) counts as
  ``+inf``, the worst value, so a p95 of ``inf`` says more than 5 % of flights never got there;
* percentiles are order statistics (numpy's ``inverted_cdf``): each is a flown value, never an
  interpolation between a settled flight and one that never settled;
* the sensitivity of a metric to a parameter is Spearman's rank correlation over the flights of
  one controller (average ranks for ties; ``+inf`` ranks last), reported for every varied parameter.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any, Iterable, Sequence

import numpy as np

from .flight import ID_COLUMNS
from .spec import CampaignSpec

__all__ = ["SUMMARY_METRICS", "percentiles", "spearman", "wilson_interval", "summarise", "summary_markdown",
           "rows_csv", "columns"]

#: The metrics summarised per axis (those a scenario has): step metrics, then tracking errors.
SUMMARY_METRICS = ("overshoot_pct", "settling_time_s", "rise_time_s", "iae", "itae", "err_rms", "err_max_abs")
_AXES = ("x", "y", "z", "yaw")


def _worst(v: Any) -> float:
    return math.inf if v is None or (isinstance(v, float) and v != v) else float(v)


def percentiles(values: Sequence[float], qs: Sequence[float] = (5, 50, 95)) -> dict[str, float]:
    """``{"p5": ..., "p50": ..., "p95": ...}``: order statistics (a flown value each), inf allowed."""
    a = np.asarray(values, dtype=float)
    if a.size == 0:
        return {f"p{q:g}": math.nan for q in qs}
    return {f"p{q:g}": float(np.percentile(a, q, method="inverted_cdf")) for q in qs}


def _ranks(a: np.ndarray) -> np.ndarray:
    """Average ranks (1..n) with ties sharing their mean rank; +inf sorts last."""
    order = np.argsort(a, kind="mergesort")
    s = a[order]
    ranks = np.empty(a.size)
    i = 0
    while i < a.size:
        j = i
        while j + 1 < a.size and s[j + 1] == s[i]:
            j += 1
        ranks[order[i:j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return ranks


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman's rank correlation of ``x`` and ``y`` (nan when either is constant or n < 3)."""
    xa, ya = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if xa.size < 3:
        return math.nan
    rx, ry = _ranks(xa), _ranks(ya)
    rx -= rx.mean()
    ry -= ry.mean()
    den = math.sqrt(float(rx @ rx) * float(ry @ ry))
    return float(rx @ ry) / den if den > 0 else math.nan


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a share k / n (95 % by default)."""
    if n == 0:
        return math.nan, math.nan
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


def columns(rows: Iterable[dict[str, Any]]) -> list[str]:
    """Every column of the rows: the id columns, the parameters, then the metrics in first-seen order."""
    seen: dict[str, None] = {}
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    pars = [k for k in seen if k.startswith("p_")]
    rest = [k for k in seen if k not in ID_COLUMNS and not k.startswith("p_")]
    return [c for c in ID_COLUMNS if c in seen] + pars + rest


def rows_csv(rows: list[dict[str, Any]]) -> str:
    """The rows as CSV (``inf`` / ``nan`` spelled out, an absent value empty)."""
    cols = columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        out = []
        for c in cols:
            v = r.get(c)
            out.append("" if v is None else (repr(float(v)) if isinstance(v, float) else v))
        w.writerow(out)
    return buf.getvalue()


def _metric(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [math.inf if r["diverged"] else _worst(r.get(key)) for r in rows]


def summarise(run_rows: list[dict[str, Any]], spec: CampaignSpec, wall_s: float) -> dict[str, Any]:
    """The ``--json`` summary (see docs/campaigns.md for the schema)."""
    labels = [e.label for e in spec.controllers]
    out: dict[str, Any] = {"campaign": spec.name, "samples": spec.samples, "flights": len(run_rows),
                           "wall_time_s": wall_s, "estimator": spec.estimator,
                           "parameters": {n: d.describe() for n, d in spec.parameters},
                           "targets": {ax: dict(m) for ax, m in spec.targets}, "controllers": {}}
    for label in labels:
        mine = [r for r in run_rows if r["controller"] == label]
        judged = [r for r in mine if r.get("targets_met") is not None]
        k = sum(1 for r in judged if r["targets_met"])
        lo, hi = wilson_interval(k, len(judged))
        entry: dict[str, Any] = {
            "flights": len(mine),
            "targets_met_share": k / len(judged) if judged else None,
            "targets_met_ci95": [lo, hi] if judged else None,
            "diverged_share": sum(1 for r in mine if r["diverged"]) / len(mine) if mine else None,
            "scenarios": {},
        }
        for sc in spec.scenarios:
            rs = [r for r in mine if r["scenario"] == sc]
            axes: dict[str, Any] = {}
            sens: dict[str, Any] = {}
            for ax in _AXES:
                for m in SUMMARY_METRICS:
                    key = f"{ax}_{m}"
                    if not any(key in r for r in rs):
                        continue
                    vals = _metric(rs, key)
                    axes.setdefault(ax, {})[m] = percentiles(vals)
                    if m in ("overshoot_pct", "settling_time_s", "iae", "err_rms"):
                        sens.setdefault(ax, {})[m] = {p: spearman([r[f"p_{p}"] for r in rs], vals)
                                                      for p in spec.varied}
            entry["scenarios"][sc] = {"flights": len(rs), "axes": axes, "sensitivity": sens}
        first = entry["scenarios"][spec.scenarios[0]]
        entry["axes"] = first["axes"]  # the schema: the axes of the (first) scenario
        out["controllers"][label] = entry
    return out


def _f(v: Any, nd: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isinf(v):
            return "never" if v > 0 else "-inf"
        if v != v:
            return "-"
        return f"{v:.{nd}g}"
    return str(v)


def summary_markdown(summary: dict[str, Any], spec: CampaignSpec) -> str:
    """``summary.md``: the tables a reader wants first."""
    L = [f"# Campaign `{summary['campaign']}`\n"]
    if spec.description:
        L.append(spec.description.strip() + "\n")
    L.append(f"{summary['samples']} samples x {len(spec.scenarios)} scenario(s) x {len(spec.controllers)} "
             f"controller(s) = {summary['flights']} flights, estimator `{spec.estimator}`"
             + (f", airframe `{spec.airframe}`" if spec.airframe else "") + f", seed {spec.seed}; "
             f"{summary['wall_time_s']:.1f} s wall for the flights this run flew.\n")
    if summary["parameters"]:
        L.append("| parameter | distribution |\n|---|---|")
        L += [f"| {n} | {d} |" for n, d in summary["parameters"].items()]
        L.append("")
    if summary["targets"]:
        tg = "; ".join(f"{ax} " + ", ".join(f"{k.replace('_pct', '').replace('_s', '')} <= {v:g}"
                                              for k, v in m.items()) for ax, m in summary["targets"].items())
        L.append(f"Targets (every one on the same flight): {tg}.\n")
    L.append("| controller | flights | targets met (95 % CI) | diverged |\n|---|---|---|---|")
    for label, c in summary["controllers"].items():
        share = c["targets_met_share"]
        ci = c["targets_met_ci95"]
        met = "-" if share is None else f"{100 * share:.1f} % ({100 * ci[0]:.1f}-{100 * ci[1]:.1f})"
        L.append(f"| {label} | {c['flights']} | {met} | {100 * c['diverged_share']:.1f} % |")
    L.append("")
    for sc in spec.scenarios:
        L.append(f"## {sc}: p5 / p50 / p95 (a metric never reached counts as `never`)\n")
        metrics = [m for m in SUMMARY_METRICS
                   if any(m in a for c in summary["controllers"].values() for a in c["scenarios"][sc]["axes"].values())]
        L.append("| controller | axis | " + " | ".join(metrics) + " |")
        L.append("|---|---|" + "---|" * len(metrics))
        for label, c in summary["controllers"].items():
            for ax, ms in c["scenarios"][sc]["axes"].items():
                cells = []
                for m in metrics:
                    p = ms.get(m)
                    cells.append("-" if p is None else " / ".join(_f(p[q]) for q in ("p5", "p50", "p95")))
                L.append(f"| {label} | {ax} | " + " | ".join(cells) + " |")
        L.append("")
        if spec.varied:
            L.append(f"### {sc}: sensitivity (Spearman rank correlation; the largest |rho| in bold)\n")
            L.append("| controller | axis | metric | " + " | ".join(spec.varied) + " |")
            L.append("|---|---|---|" + "---|" * len(spec.varied))
            for label, c in summary["controllers"].items():
                for ax, ms in c["scenarios"][sc]["sensitivity"].items():
                    for m, rho in ms.items():
                        finite = {p: v for p, v in rho.items() if v == v}
                        top = max(finite, key=lambda p: abs(finite[p])) if finite else None
                        cells = [("**" + _f(v, 2) + "**") if p == top else _f(v, 2) for p, v in rho.items()]
                        L.append(f"| {label} | {ax} | {m} | " + " | ".join(cells) + " |")
            L.append("")
    return "\n".join(L)
