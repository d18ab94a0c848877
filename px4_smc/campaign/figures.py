"""A campaign's figures: each metric's distribution per controller, and a metric against its most
sensitive parameter (matplotlib, no screen needed)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..plots import _plt, save_figure
from .spec import CampaignSpec

__all__ = ["plot_campaign"]


def _finite(vals: list[float]) -> np.ndarray:
    a = np.asarray(vals, dtype=float)
    return a[np.isfinite(a)]


def plot_campaign(rows: list[dict[str, Any]], summary: dict[str, Any], spec: CampaignSpec, out: Path) -> list[Path]:
    """Write ``<scenario>_distributions.png`` and ``<scenario>_sensitivity.png`` into ``out``; their paths."""
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    labels = [e.label for e in spec.controllers]
    written = []
    for sc in spec.scenarios:
        rs = [r for r in rows if r["scenario"] == sc]
        axes = [ax for ax in ("x", "y", "z", "yaw") if any(f"{ax}_settling_time_s" in r or f"{ax}_err_rms" in r
                                                           for r in rs)]
        metrics = ["overshoot_pct", "settling_time_s"] if any("x_settling_time_s" in r or "z_settling_time_s" in r
                                                               for r in rs) else ["err_rms", "iae"]
        if not axes:
            continue
        fig, grid = plt.subplots(len(metrics), len(axes), figsize=(3.2 * len(axes), 2.8 * len(metrics)),
                                 squeeze=False)
        for i, m in enumerate(metrics):
            for j, ax in enumerate(axes):
                g = grid[i][j]
                data, never = [], []
                for label in labels:
                    vals = [math.inf if r["diverged"] or r.get(f"{ax}_{m}") is None else float(r[f"{ax}_{m}"])
                            for r in rs if r["controller"] == label]
                    fin = _finite(vals)
                    data.append(fin if fin.size else np.array([np.nan]))
                    never.append(len(vals) - fin.size)
                g.boxplot(data, whis=(5, 95), showfliers=True, flierprops={"markersize": 2})
                g.set_xticks(range(1, len(labels) + 1),
                             [f"{lb}\n({n} never)" if n else lb for lb, n in zip(labels, never)], fontsize=7)
                g.set_title(f"{ax} {m}", fontsize=9)
                g.grid(alpha=0.3)
        fig.suptitle(f"{spec.name} / {sc}: whiskers p5-p95, {summary['samples']} samples")
        fig.tight_layout()
        p = out / f"{sc}_distributions.png"
        save_figure(fig, p)
        written.append(p)
        if not spec.varied:
            continue
        fig, grid = plt.subplots(1, len(axes), figsize=(3.4 * len(axes), 3.0), squeeze=False)
        m = metrics[1]
        for j, ax in enumerate(axes):
            g = grid[0][j]
            rho = summary["controllers"][labels[0]]["scenarios"][sc]["sensitivity"].get(ax, {}).get(m, {})
            finite = {p: v for p, v in rho.items() if v == v}
            if not finite:
                continue
            par = max(finite, key=lambda p: abs(finite[p]))
            for label in labels:
                pts = [(r[f"p_{par}"], float(r[f"{ax}_{m}"])) for r in rs if r["controller"] == label
                       and not r["diverged"] and r.get(f"{ax}_{m}") is not None
                       and math.isfinite(float(r[f"{ax}_{m}"]))]
                if pts:
                    xs, ys = zip(*pts)
                    g.scatter(xs, ys, s=4, alpha=0.6, label=label)
            g.set_xlabel(par)
            g.set_title(f"{ax} {m} (rho {finite[par]:+.2f}, {labels[0]})", fontsize=9)
            g.grid(alpha=0.3)
        grid[0][0].legend(fontsize=7)
        fig.tight_layout()
        p = out / f"{sc}_sensitivity.png"
        save_figure(fig, p)
        written.append(p)
    return written
