"""Figures of a replayed log, in the style of :func:`px4_smc.plots.plot_flight` (matplotlib, Agg)."""

from __future__ import annotations

import os

import numpy as np

from ..plots import _plt, save_figure
from .score import FlightSeries

__all__ = ["plot_log", "plot_compare"]


def plot_log(s: FlightSeries, scored: dict, path: str | os.PathLike[str]) -> None:
    """x, y, altitude, yaw against the position setpoint; roll, pitch against the attitude setpoint.

    Steps found are marked with vertical dotted lines, the scored window is shaded.

    Parameters
    ----------
    s : FlightSeries
    scored : dict
        :func:`~px4_smc.logs.score.score_log` of ``s``.
    path : path-like
        PNG to write.
    """
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    panels = (("x (m)", 0, 1.0), ("y (m)", 1, 1.0), ("altitude (m)", 2, -1.0), ("yaw (deg)", 3, 1.0))
    for ax, (lab, i, sign) in zip(axs.flat[:4], panels):
        if s.psp is not None:
            ref = s.psp[:, i] if i < 3 else np.degrees(s.psp[:, 3])
            ax.step(s.psp_t, sign * ref, "k--", lw=1, where="post", label="setpoint")
        if s.pos is not None:
            t, y = s.pos_t, (s.pos[:, i] if i < 3 else s.yaw)
            ok = np.isfinite(y)
            t, y = t[ok], y[ok]
            if i == 3:
                y = np.degrees(np.unwrap(y))
            ax.plot(t, sign * y, lw=1.2, label="flown")
        ax.set_ylabel(lab)
    for k, (lab, i) in enumerate((("roll (deg)", 0), ("pitch (deg)", 1))):
        ax = axs[2, k]
        if s.asp is not None:
            ax.step(s.asp_t, np.degrees(s.asp[:, i]), "k--", lw=1, where="post", label="setpoint")
        if s.att is not None:
            ax.plot(s.att_t, np.degrees(s.att[:, i]), lw=1.0, label="attitude")
        ax.set_ylabel(lab)
        ax.set_xlabel("time (s)")
    for ax in axs.flat:
        for t0, t1 in scored["extras"].get("scored_window", []):
            ax.axvspan(t0, t1, color="0.92", zorder=0)
        for st in scored["extras"].get("steps", []):
            ax.axvline(st["t_s"], color="0.5", ls=":", lw=0.8)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{s.name}: {scored['controller']} ({s.source} log; t in {s.time_base})", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def plot_compare(series: list[FlightSeries], path: str | os.PathLike[str]) -> None:
    """The flown x, y, altitude, yaw, roll and pitch of several logs overlaid (first log's setpoint dashed).

    Parameters
    ----------
    series : list of FlightSeries
        Each on its own time base (see ``FlightSeries.time_base``).
    path : path-like
        PNG to write.
    """
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    first = series[0]
    panels = (("x (m)", 0, 1.0), ("y (m)", 1, 1.0), ("altitude (m)", 2, -1.0), ("yaw (deg)", 3, 1.0))
    if first.psp is not None:
        for ax, (_, i, sign) in zip(axs.flat[:4], panels):
            ref = first.psp[:, i] if i < 3 else np.degrees(first.psp[:, 3])
            ax.step(first.psp_t, sign * ref, "k--", lw=1, where="post", label=f"setpoint ({first.name})")
    for s in series:
        if s.pos is not None:
            for ax, (lab, i, sign) in zip(axs.flat[:4], panels):
                t, y = s.pos_t, (s.pos[:, i] if i < 3 else s.yaw)
                ok = np.isfinite(y)
                t, y = t[ok], y[ok]
                if i == 3:
                    y = np.degrees(np.unwrap(y))
                ax.plot(t, sign * y, lw=1.1, label=s.name)
                ax.set_ylabel(lab)
        if s.att is not None:
            for k in range(2):
                axs[2, k].plot(s.att_t, np.degrees(s.att[:, k]), lw=1.0, label=s.name)
    axs[2, 0].set_ylabel("roll (deg)")
    axs[2, 1].set_ylabel("pitch (deg)")
    for ax in axs[2]:
        ax.set_xlabel("time (s)")
    for ax in axs.flat:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best", fontsize=7)
    fig.suptitle("compare: " + " vs ".join(s.name for s in series), fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
