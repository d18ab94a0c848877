"""Figures in the spirit of the paper's Figures 13-22 (matplotlib, no screen needed)."""

from __future__ import annotations

import io
import os
from typing import Any

import numpy as np

from .io_util import atomic_write_bytes

__all__ = ["plot_flight", "save_figure"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | os.PathLike[str]) -> None:
    """Save a matplotlib figure as PNG atomically and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    _plt().close(fig)
    atomic_write_bytes(path, buf.getvalue())


def plot_flight(res: Any, path: str | os.PathLike[str]) -> None:
    """x, y, altitude, yaw against their references; roll/pitch; DOB estimates vs truth.

    Parameters
    ----------
    res : SimResult
    path : path-like
        PNG to write.
    """
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    t = res.t
    labels = (("x (m)", 0), ("y (m)", 1))
    for ax, (lab, i) in zip(axs[0], labels):
        ax.plot(t, res.setpoint[:, i], "k--", lw=1, label="reference")
        ax.plot(t, res.state[:, i], lw=1.2, label=res.controller)
        ax.set_ylabel(lab)
        ax.legend(loc="best", fontsize=8)
    axs[1, 0].plot(t, -res.setpoint[:, 2], "k--", lw=1)
    axs[1, 0].plot(t, -res.state[:, 2], lw=1.2)
    axs[1, 0].set_ylabel("altitude (m)")
    axs[1, 1].plot(t, np.degrees(res.setpoint[:, 3]), "k--", lw=1)
    axs[1, 1].plot(t, np.degrees(np.unwrap(res.state[:, 8])), lw=1.2)
    axs[1, 1].set_ylabel("yaw (deg)")
    axs[2, 0].plot(t, np.degrees(res.state[:, 6]), lw=1, label="roll")
    axs[2, 0].plot(t, np.degrees(res.state[:, 7]), lw=1, label="pitch")
    axs[2, 0].plot(t, np.degrees(res.target[:, 0]), ":", lw=1, label="des roll")
    axs[2, 0].plot(t, np.degrees(res.target[:, 1]), ":", lw=1, label="des pitch")
    axs[2, 0].set_ylabel("angle (deg)")
    axs[2, 0].legend(loc="best", fontsize=8)
    ax = axs[2, 1]
    for name, truth, i in (("d_x", res.force_dist, 0), ("d_y", res.force_dist, 1), ("d_z", res.force_dist, 2),
                           ("d_p", res.torque_dist, 0), ("d_q", res.torque_dist, 1), ("d_r", res.torque_dist, 2)):
        if name in res.outputs and (np.any(truth[:, i]) or name in ("d_x", "d_y")):
            line, = ax.plot(t, res.outputs[name], lw=1, label=f"DOB {name}")
            if np.any(truth[:, i]):
                ax.plot(t, truth[:, i], "--", color=line.get_color(), lw=1)
    ax.set_ylabel("disturbance estimate")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize=8)
    for a in axs[2]:
        a.set_xlabel("time (s)")
    fig.suptitle(f"{res.scenario}: {res.controller} ({res.estimator})")
    fig.tight_layout()
    save_figure(fig, path)
