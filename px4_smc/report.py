"""``px4-smc reproduce``: every experiment of section 3 x every controller, beside the paper.

Writes ``report.md`` with our Table 10 beside the paper's (values and
ratios), the paper's claims of section 3 each marked holds / does not hold
with our numbers, the largest steady wind each controller holds, and one PNG
figure per scenario and gain set with the three controllers overlaid.

Layout, so that the report can be committed as it is written:
``reproduce(out="docs/results")`` writes the figures and ``results.json`` into
``docs/results/``, ``docs/results/report.md`` (figure links relative to that
folder) and ``docs/results.md`` beside the folder (the same report, links
``results/<figure>.png``).
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from . import metrics
from .config import load_config
from .gains import CONTROLLERS, gain_path, load_gains, make_controller
from .io_util import atomic_write_bytes, atomic_write_text
from .model.dynamics import initial_state, rk4_step
from .model.mixer import TAU_MAX, motors_from_virtual
from .model.profiles import Profile, Ramp
from .params import Config
from .plots import _plt
from .scenarios import Scenario, load_scenario
from .scoring import score_flight
from .simulate import simulate

__all__ = ["PAPER_TABLE10", "min_time_climb", "min_time_yaw", "max_wind", "reproduce", "Job"]

#: Table 10 of the paper: axis -> controller -> (Mp %, Ts s, Tr s, IAE, ITAE, ISE, ITSE).
PAPER_TABLE10: dict[str, dict[str, tuple[float, ...]]] = {
    "x": {"pid-position": (52.0197, 4.6427, 0.7134, 0.2610, 14.2687, 0.0077, 0.4232),
          "pid-rate": (14.0381, 3.1368, 0.8642, 0.1677, 8.4630, 0.0037, 0.1854),
          "smc": (4.5037, 2.2240, 1.3705, 0.1773, 8.9542, 0.0038, 0.1915)},
    "y": {"pid-position": (6.6901, 2.6134, 0.8304, 0.2556, 12.6073, 0.0074, 0.3599),
          "pid-rate": (7.4420, 3.7456, 0.8379, 0.1305, 6.7214, 0.0025, 0.1258),
          "smc": (3.8777, 2.3412, 1.4672, 0.1096, 5.2685, 0.0017, 0.0823)},
    "z": {"pid-position": (15.0943, 3.9990, 1.5232, 0.8560, 27.4586, 0.0817, 2.5453),
          "pid-rate": (6.0805, 3.4192, 1.7296, 0.2363, 7.1725, 0.0077, 0.2246),
          "smc": (3.0367, 2.4962, 1.6328, 0.0606, 1.8577, 0.0006, 0.0174)},
    "yaw": {"pid-position": (2.6836, 1.5183, 1.0185, 0.9969, 62.8274, 0.1010, 6.3625),
            "pid-rate": (2.7375, 1.6036, 1.0796, 6.4843, 409.2521, 4.2104, 265.3702),
            "smc": (0.0390, 1.4370, 0.9618, 0.0951, 5.9757, 0.0013, 0.0838)},
}
METRIC_KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "iae", "itae", "ise", "itse")
METRIC_NAMES = ("Mp %", "Ts s", "Tr s", "IAE", "ITAE", "ISE", "ITSE")

SCENARIOS = ("step", "ramp_x", "ramp_y", "ramp_z", "ramp_yaw", "flower", "force_x", "force_y", "force_z",
             "crosswind", "torque_roll", "torque_pitch", "torque_yaw")


def _bang_bang(fly, target: float, t_max: float = 10.0) -> float:
    """Bisect the switch time of a bang-bang manoeuvre so it stops at ``target``; its band-entry time.

    ``fly(t_switch) -> (where it stopped, time of first entry into the band)``;
    the stop grows with the switch time.
    """
    lo, hi = 0.0, t_max
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if fly(mid)[0] > target:
            hi = mid
        else:
            lo = mid
    return fly(hi)[1]


def min_time_climb(cfg: Config, height: float = 20.0, band: float = 0.02) -> float:
    """Shortest time for the Table 5 vehicle to first reach the band of a ``height`` (m) climb.

    Full thrust, then motors off, with the switch time chosen (bisection) so
    that the apex is exactly at ``height``: the physical lower bound on a
    climb's settling time, whatever the controller (Table 10's z row is below it).

    Returns
    -------
    float
        Time (s) at which the altitude first enters ``(1 - band) * height``.
    """
    v, g = cfg.vehicle, cfg.home.gravity
    dt = 1e-3
    full = motors_from_virtual(np.array([2.0, 0, 0, 0]), v)
    off = np.zeros(4)

    def fly(t_switch: float) -> tuple[float, float]:
        s = initial_state()
        t, t_band, apex = 0.0, math.inf, 0.0
        while t < 30.0:
            s = rk4_step(s, full if t < t_switch else off, dt, v, g)
            t += dt
            apex = max(apex, -s[2])
            if math.isinf(t_band) and -s[2] >= (1 - band) * height:
                t_band = t
            if t > t_switch and s[5] > 0:  # falling again: apex passed
                break
        return apex, t_band

    return _bang_bang(fly, height)


def min_time_yaw(cfg: Config, angle_deg: float = 90.0, band: float = 0.02) -> float:
    """Shortest time for the Table 5 vehicle, hovering, to first reach the band of a ``angle_deg`` yaw step.

    Hover thrust, tau_Y at +0.1 (the top of its range, section 2.1) then at
    -0.1, with the switch time chosen (bisection) so that the yaw rate comes to
    zero exactly at ``angle_deg``: kept level, with tau_Y in +-0.1, no
    controller can settle the step sooner. (Eq. 29 lets pitch torque turn the
    heading of a rolled vehicle; a controller that held x and y would not tilt
    for it, and the step scenario's yaw step comes with x and y held.)
    Stopped there, the vehicle stays in the band, so the first entry is the
    settling time of this bang-bang manoeuvre.

    Returns
    -------
    float
        Time (s) at which yaw first enters ``(1 - band) * angle_deg``.
    """
    v, g = cfg.vehicle, cfg.home.gravity
    dt = 1e-3
    hover = 1.0 + v.mass * g / (4.0 * v.T_max)  # eq. (5): 4 Tmax (tau_T - 1) = m g
    tau_y = float(TAU_Y_RANGE)
    plus = motors_from_virtual(np.array([hover, 0.0, 0.0, tau_y]), v)
    minus = motors_from_virtual(np.array([hover, 0.0, 0.0, -tau_y]), v)
    target = math.radians(angle_deg)

    def fly(t_switch: float) -> tuple[float, float]:
        s = initial_state()
        s[2] = -20.0  # clear of the ground
        t, t_band = 0.0, math.inf
        while t < 30.0:
            s = rk4_step(s, plus if t < t_switch else minus, dt, v, g)
            t += dt
            if math.isinf(t_band) and s[8] >= (1 - band) * target:
                t_band = t
            if t > t_switch and s[11] <= 0.0:  # yaw rate back to zero: the turn is over
                break
        return float(s[8]), t_band

    return _bang_bang(fly, target)


def _wind_scenario(speed: float, duration: float) -> Scenario:
    base = load_scenario("crosswind")
    ramp = min(10.0, duration / 3)
    # along north: eq. (1)'s drag is per NED axis, so a diagonal wind would be
    # resisted by sqrt(2) less drag per unit of speed than a wind along an axis
    return replace(base, name=f"wind_{speed:.1f}", duration=duration,
                   wind=Profile((Ramp(t0=5.0, value=(speed, 0.0, 0.0), rise=ramp),)), hold_from=5.0 + ramp)


def holds_wind(ctl: Any, cfg: Config, speed: float, *, tol: float = 1.0, duration: float = 40.0) -> bool:
    """True when ``ctl`` keeps the hover point within ``tol`` (m) in a steady north wind of ``speed`` (m/s)."""
    sc = _wind_scenario(speed, duration)
    r = simulate(sc, ctl, cfg, estimator="truth")
    if r.diverged:
        return False
    sel = r.t >= duration - 10.0
    err = np.hypot(*(r.state[sel, :2] - r.setpoint[sel, :2]).T)
    airborne = np.all(r.state[sel, 2] < -1.0)  # horizontal hold only: Table 7's climb is slow
    return bool(np.max(err) <= tol and airborne)


def max_wind(ctl: Any, cfg: Config, lo: float = 0.0, hi: float = 40.0, steps: int = 7) -> float:
    """The largest steady wind (m/s, from the north) ``ctl`` holds, by bisection (paper: 30.5 m/s).

    The tilt limit bounds it: drag K1 w^2 = m g tan(50 deg) gives w = 30.6 m/s for Table 5.
    """
    if not holds_wind(ctl, cfg, lo):
        return 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if holds_wind(ctl, cfg, mid):
            lo = mid
        else:
            hi = mid
    return lo


@dataclass(frozen=True)
class Job:
    """One flight of the reproduction."""

    scenario: str
    controller: str
    gains: str  # "paper" | "tuned"
    estimator: str
    seed: int
    out: str
    duration: float | None = None


def _gains_file(controller: str, which: str) -> Path | None:
    p = gain_path(controller, which)
    return p if p.exists() else None


#: Section 2.1's range of tau_Y (+-), as the mixer clips it.
TAU_Y_RANGE = float(TAU_MAX[3])

#: Figures sample the 250 Hz record every this many control steps (50 Hz: the same curves, smaller PNGs).
PLOT_EVERY = 5


def figure_name(scenario: str, gains: str) -> str:
    """The PNG of one scenario and gain set (every controller in it)."""
    return f"{scenario}_{gains}.png"


def run_job(job: Job) -> dict[str, Any]:
    """Fly one job; returns its scored JSON (with its figure's file name) and, under ``_series``,
    the time series the figure needs, sampled every :data:`PLOT_EVERY` control steps."""
    cfg = load_config()
    path = _gains_file(job.controller, job.gains)
    if path is None:
        return {"scenario": job.scenario, "controller": job.controller, "gains": job.gains, "missing": True}
    loaded = load_gains(path, job.controller)
    ctl = make_controller(loaded, cfg, allow_unstable=False)
    sc = load_scenario(job.scenario)
    res = simulate(sc, ctl, cfg, estimator=job.estimator, seed=job.seed, duration=job.duration)
    scored = score_flight(sc, res.t, res.state[:, :3], res.state[:, 8], res.setpoint, controller=job.controller,
                          seed=job.seed, observers=res.outputs, force_dist=res.force_dist,
                          torque_dist=res.torque_dist, diverged=res.diverged, tilt_cmd=res.target[:, :2],
                          tau=res.tau, tilt_limit_deg=getattr(loaded.gains, "tilt_max_deg", None))
    scored["gains"] = job.gains
    scored["estimator"] = job.estimator
    scored["figure"] = figure_name(job.scenario, job.gains)
    scored["extras"].update(claim_measures(sc, res, cfg))
    tau_y = np.abs(res.tau[:, 3])
    scored["extras"]["tau_y_max_abs"] = float(np.max(tau_y)) if tau_y.size else None
    scored["extras"]["tau_y_saturated_pct"] = float(100.0 * np.mean(tau_y >= TAU_Y_RANGE - 1e-12)) \
        if tau_y.size else None
    k = slice(None, None, PLOT_EVERY)
    scored["_series"] = {
        "t": res.t[k], "state": res.state[k], "setpoint": res.setpoint[k], "tau": res.tau[k],
        "target": res.target[k], "force_dist": res.force_dist[k], "torque_dist": res.torque_dist[k],
        "wind": res.wind[k], "yaw_deg": np.degrees(np.unwrap(res.state[:, 8]))[k],
        "outputs": {n: v[k] for n, v in res.outputs.items() if n in ("d_x", "d_y", "d_z", "d_p", "d_q", "d_r")},
    }
    return scored


#: Hysteresis of an oscillation about a ramp (a swing of the error across +-this about its mean) [m, deg].
SWING_BAND = {"x": 0.02, "y": 0.02, "z": 0.02, "yaw": 0.5}
#: The disturbed attitude is judged on its moving mean over this window [s] (the estimate's noise jitters it).
ATT_MEAN_WINDOW_S = 0.5
#: The first stretch of a torque disturbance, where the paper compares the drifts (3.2.3: t < 30 s) [s].
TORQUE_DRIFT_WINDOW_S = 10.0


def claim_measures(sc: Scenario, res: Any, cfg: Config) -> dict[str, Any]:
    """What the claims of section 3 need beyond the scored metrics, from one flight's time series.

    * ``ramp_<axis>``: ``ramp_swings`` (the error's swings across +- :data:`SWING_BAND` about its mean
      while the ramp moves: oscillation about the reference) and ``ramp_err_std``;
    * ``flower``: ``lag_x_s``, ``lag_y_s``, the delay of the flown x, y behind the reference
      (:func:`px4_smc.metrics.best_lag`, the cross-correlation peak), from the start of the flower on;
    * ``crosswind``: the wind speed the SMC's force observers imply (eq. 1's drag solved for the
      air-relative velocity) against the true one: ``dob_wind_rms_err_m_s``, ``wind_mean_m_s``;
    * ``torque_<axis>``: the disturbed attitude angle's peak deviation ``att_peak_deg`` (of its
      :data:`ATT_MEAN_WINDOW_S` moving mean, from the onset) and ``att_recovery_s``: back for good
      within ``att_band_deg``, twice the largest deviation of the 5 s before the onset (the
      controller's own level without the disturbance); and the horizontal drift ``drift_peak_m``
      over the first :data:`TORQUE_DRIFT_WINDOW_S`.

    Units: m, deg, s, m/s.
    """
    t = res.t
    out: dict[str, Any] = {}
    jv = metrics.json_value
    if sc.name.startswith("ramp_"):
        axis = sc.name.split("_", 1)[1]
        i = {"x": 0, "y": 1, "z": 2, "yaw": 3}[axis]
        if axis == "yaw":
            y, r = np.degrees(np.unwrap(res.state[:, 8])), np.degrees(res.setpoint[:, 3])
        else:
            y, r = res.state[:, i], res.setpoint[:, i]
        moving = np.abs(np.gradient(r, t)) > 1e-6
        if np.any(moving):
            e = (y - r)[moving]
            out["ramp_swings"] = metrics.swing_count(e, SWING_BAND[axis])
            out["ramp_err_std"] = jv(float(np.std(e)))
    elif sc.name == "flower":
        sel = t >= sc.hold_from
        for i, ax in ((0, "x"), (1, "y")):
            out[f"lag_{ax}_s"] = jv(metrics.best_lag(t[sel], res.state[sel, i], res.setpoint[sel, i]))
    elif sc.name == "crosswind" and "d_x" in res.outputs:
        k = cfg.vehicle.K1 / cfg.vehicle.mass
        w_hat = []
        for i, name in ((0, "d_x"), (1, "d_y")):
            vel = res.state[:, 3 + i]
            # the observer's d is the drag its model (eq. 37, ground velocity) misses:
            # k [v|v| - (v - w)|v - w|] = d  ->  (v - w)|v - w| = v|v| - d / k
            u = vel * np.abs(vel) - res.outputs[name] / k
            w_hat.append(vel - np.sign(u) * np.sqrt(np.abs(u)))
        speed_hat = np.hypot(*w_hat)
        speed = np.hypot(res.wind[:, 0], res.wind[:, 1])
        windy = speed > 1.0
        if np.any(windy):
            err = speed_hat[windy] - speed[windy]
            out["dob_wind_rms_err_m_s"] = jv(float(np.sqrt(np.mean(err ** 2))))
            out["dob_wind_mean_err_m_s"] = jv(float(np.mean(err)))
            out["wind_mean_m_s"] = jv(float(np.mean(speed[windy])))
            out["wind_max_m_s"] = jv(float(np.max(speed)))
    elif sc.name.startswith("torque_"):
        axis = sc.name.split("_", 1)[1]
        nz = np.flatnonzero(np.any(res.torque_dist != 0.0, axis=1))
        if nz.size:
            t_on = float(t[nz[0]])
            if axis == "yaw":
                dev = np.degrees(np.unwrap(res.state[:, 8]) - res.setpoint[:, 3])
            else:
                dev = np.degrees(res.state[:, 6 if axis == "roll" else 7])
            # the response, not the jitter the noisy estimate gives every controller: its 0.5 s mean
            dev = metrics.moving_mean(t, dev, ATT_MEAN_WINDOW_S)
            after = t >= t_on
            pre = (t >= t_on - 5.0) & (t < t_on)
            band = 2.0 * float(np.max(np.abs(dev[pre]))) if np.any(pre) else 0.0
            band = max(band, 1e-3)
            out["att_peak_deg"] = jv(float(np.max(np.abs(dev[after]))))
            out["att_band_deg"] = jv(band)
            out["att_recovery_s"] = jv(metrics.convergence_time(t, dev, 0.0, t_on, tol=0.0, atol=band))
            first = after & (t <= t_on + TORQUE_DRIFT_WINDOW_S)
            drift = np.hypot(res.state[first, 0] - res.setpoint[first, 0], res.state[first, 1] - res.setpoint[first, 1])
            out["drift_peak_m"] = jv(float(np.max(drift)))
    return out


def _run_max_wind(controller: str) -> tuple[str, float | None]:
    cfg = load_config()
    path = _gains_file(controller, "tuned") or _gains_file(controller, "paper")
    if path is None:
        return controller, None
    return controller, max_wind(make_controller(load_gains(path, controller), cfg), cfg)


_COLORS = {"smc": "tab:blue", "pid-position": "tab:orange", "pid-rate": "tab:green", "asmc": "tab:purple"}


def plot_scenario(flights: list[dict[str, Any]], path: Path, title: str) -> None:
    """One scenario, one gain set, every controller: x, y, altitude and yaw against the reference,
    roll and pitch, and a scenario-specific panel in the spirit of Figures 13-22 (step: tau_Y
    against its +-0.1 range; ramps: error histograms; flower: top view; disturbances and
    crosswind: the SMC's DOB estimates against the true disturbance)."""
    plt = _plt()
    fig, axs = plt.subplots(3, 2, figsize=(9, 7))
    sc = flights[0]["scenario"]
    ref = flights[0]["_series"]
    axs[0, 0].plot(ref["t"], ref["setpoint"][:, 0], "k--", lw=0.9, label="reference")
    axs[0, 1].plot(ref["t"], ref["setpoint"][:, 1], "k--", lw=0.9)
    axs[1, 0].plot(ref["t"], -ref["setpoint"][:, 2], "k--", lw=0.9)
    axs[1, 1].plot(ref["t"], np.degrees(ref["setpoint"][:, 3]), "k--", lw=0.9)
    for f in flights:
        d, c, col = f["_series"], f["controller"], _COLORS.get(f["controller"])
        axs[0, 0].plot(d["t"], d["state"][:, 0], color=col, lw=1, label=c)
        axs[0, 1].plot(d["t"], d["state"][:, 1], color=col, lw=1)
        axs[1, 0].plot(d["t"], -d["state"][:, 2], color=col, lw=1)
        axs[1, 1].plot(d["t"], d["yaw_deg"], color=col, lw=1)
        axs[2, 0].plot(d["t"], np.degrees(d["state"][:, 6]), color=col, lw=0.8)
        axs[2, 0].plot(d["t"], np.degrees(d["state"][:, 7]), color=col, lw=0.8, ls=":")
    for ax, lab in ((axs[0, 0], "x (m)"), (axs[0, 1], "y (m)"), (axs[1, 0], "altitude (m)"),
                    (axs[1, 1], "yaw (deg)"), (axs[2, 0], "roll (-), pitch (:) (deg)")):
        ax.set_ylabel(lab)
        ax.set_xlabel("time (s)")
    axs[0, 0].legend(loc="best", fontsize=7)
    ax = axs[2, 1]
    if sc == "flower":
        ax.plot(ref["setpoint"][:, 1], ref["setpoint"][:, 0], "k--", lw=0.9)
        for f in flights:
            d = f["_series"]
            ax.plot(d["state"][:, 1], d["state"][:, 0], color=_COLORS.get(f["controller"]), lw=1)
        ax.set_xlabel("y / east (m)")
        ax.set_ylabel("x / north (m)")
        ax.set_aspect("equal", "datalim")
    elif sc.startswith("ramp_"):
        axis = sc.split("_", 1)[1]
        i = {"x": 0, "y": 1, "z": 2, "yaw": 3}[axis]
        for f in flights:
            d = f["_series"]
            y = d["yaw_deg"] if axis == "yaw" else d["state"][:, i]
            r = np.degrees(d["setpoint"][:, 3]) if axis == "yaw" else d["setpoint"][:, i]
            moving = np.abs(np.gradient(r, d["t"])) > 1e-6
            if np.any(moving):
                ax.hist(y[moving] - r[moving], bins=40, histtype="step", color=_COLORS.get(f["controller"]))
        ax.set_xlabel(f"{axis} tracking error while the ramp moves ({'deg' if axis == 'yaw' else 'm'})")
        ax.set_ylabel("samples")
    elif sc == "step":
        for f in flights:
            d = f["_series"]
            ax.plot(d["t"], d["tau"][:, 3], color=_COLORS.get(f["controller"]), lw=0.8)
        ax.axhline(0.1, color="k", lw=0.6, ls="--")
        ax.axhline(-0.1, color="k", lw=0.6, ls="--")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("tau_Y applied (range +-0.1)")
    else:
        d = next((f["_series"] for f in flights if f["_series"]["outputs"]), None)
        if d is not None:
            for name, truth, i in (("d_x", "force_dist", 0), ("d_y", "force_dist", 1), ("d_z", "force_dist", 2),
                                   ("d_p", "torque_dist", 0), ("d_q", "torque_dist", 1),
                                   ("d_r", "torque_dist", 2)):
                tr = d[truth][:, i]
                if name in d["outputs"] and (np.any(tr) or (sc == "crosswind" and name in ("d_x", "d_y"))):
                    line, = ax.plot(d["t"], d["outputs"][name], lw=1, label=f"SMC DOB {name}")
                    if np.any(tr):
                        ax.plot(d["t"], tr, "--", color=line.get_color(), lw=1, label="true")
            if sc == "crosswind":
                ax2 = ax.twinx()
                ax2.plot(d["t"], np.hypot(d["wind"][:, 0], d["wind"][:, 1]), "k:", lw=0.8)
                ax2.set_ylabel("wind speed (m/s, dotted)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="best", fontsize=7)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("disturbance estimate (m/s^2, rad/s^2)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    _save_small_png(fig, path)


def _save_small_png(fig: Any, path: Path, dpi: int = 90, colors: int = 96) -> None:
    """Save a figure as a palette PNG (a few colours of line art need no 24-bit pixels): a committed
    report stays small. Falls back to a plain PNG without Pillow."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _plt().close(fig)
    data = buf.getvalue()
    try:
        from PIL import Image

        img = Image.open(io.BytesIO(data)).convert("RGB").quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
        out = io.BytesIO()
        img.save(out, format="PNG", optimize=True)
        data = out.getvalue()
    except ImportError:  # pragma: no cover - Pillow comes with matplotlib
        pass
    atomic_write_bytes(path, data)


def _progress(done: int, total: int, label: str) -> None:
    width = 30
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<40}")
    sys.stderr.flush()
    if done == total:
        sys.stderr.write("\n")


def reproduce(out: str | os.PathLike[str], *, estimator: str = "ekf", seed: int = 0,
              scenarios: tuple[str, ...] = SCENARIOS, quick: bool = False, workers: int | None = None,
              ) -> dict[str, Any]:
    """Fly every scenario with every controller and gain set; write ``report.md``.

    Parameters
    ----------
    out : path-like
        Folder for report.md, results.json and the figures.
    estimator : {"ekf", "truth"}
        What the controllers see (the paper's section 3 is the PX4 stage: ekf).
    quick : bool
        A short version for CI: the step scenario only, paper and tuned gains.
    """
    t0 = time.perf_counter()
    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    if quick:
        scenarios = ("step",)
    jobs = [Job(s, c, g, estimator, seed, str(outdir)) for s in scenarios for c in CONTROLLERS
            for g in ("tuned", "paper")]
    workers = min(len(jobs), workers or os.cpu_count() or 1)  # more processes than flights would only idle
    winds: dict[str, float] = {}
    with ProcessPoolExecutor(max_workers=workers) as pool:
        # the max-wind bisections are the longest tasks: start them first so they overlap the flights
        wind_futs = [] if quick else [pool.submit(_run_max_wind, c) for c in CONTROLLERS]
        results: list[dict[str, Any]] = []
        for i, r in enumerate(pool.map(run_job, jobs), 1):
            results.append(r)
            _progress(i, len(jobs), f"{r['scenario']} {r['controller']} {r.get('gains')}")
        for fut in wind_futs:
            c, w = fut.result()
            if w is not None:
                winds[c] = w
        # one figure per scenario and gain set, the controllers overlaid, drawn in the workers too
        groups = {}
        for r in results:
            if not r.get("missing"):
                groups.setdefault((r["scenario"], r["gains"]), []).append(r)
        figs = [pool.submit(plot_scenario, fl, outdir / figure_name(s, g),
                            f"{s}: {', '.join(f['controller'] for f in fl)}, {g} gains ({estimator})")
                for (s, g), fl in groups.items()]
        for f in figs:
            f.result()
    for r in results:
        r.pop("_series", None)
    cfg = load_config()
    t_min = min_time_climb(cfg)
    summary = {"estimator": estimator, "seed": seed, "pso_history": load_histories(),
               "min_time_climb_20m_s": t_min,
               "min_time_yaw_90deg_s": min_time_yaw(cfg), "max_wind_m_s": winds,
               "wall_s": round(time.perf_counter() - t0, 1), "workers": workers, "results": results}
    atomic_write_text(outdir / "results.json", json.dumps(summary, indent=1, allow_nan=False) + "\n")
    atomic_write_text(outdir / "report.md", render_report(summary))
    atomic_write_text(outdir.parent / f"{outdir.name}.md", render_report(summary, figure_prefix=f"{outdir.name}/"))
    return summary


def load_histories(folder: Path | None = None) -> dict[str, dict]:
    """The tuning runs' histories kept beside the gain files (``<gains>.history.json``), by gain-file name."""
    folder = folder or gain_path("smc", "tuned").parent
    out = {}
    for p in sorted(Path(folder).glob("*.history.json")):
        try:
            h = json.loads(p.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(h, dict) and isinstance(h.get("best"), list) and h["best"]:
            out[p.name[: -len(".history.json")]] = {"best": h["best"], "mean": h.get("mean", []),
                                                     "source": h.get("source", "")}
    return out


def _fmt(v: Any, nd: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.{nd}g}"
    return str(v)


def _find(results: list[dict], scenario: str, controller: str, gains: str) -> dict | None:
    for r in results:
        if r["scenario"] == scenario and r["controller"] == controller and r.get("gains") == gains \
                and not r.get("missing"):
            return r
    return None


def render_report(summary: dict[str, Any], figure_prefix: str = "") -> str:
    """report.md from the summary of :func:`reproduce`; figure links are ``figure_prefix + name``."""
    res = summary["results"]
    L: list[str] = []
    L.append("# Reproduction of the paper's section 3\n")
    seen = ("Table 1 sensor noise through the estimator" if summary["estimator"] == "ekf"
            else "the true state (no sensor noise)")
    L.append(f"In-process, Table 5 model, controllers see {seen} (estimator `{summary['estimator']}`), "
             f"seed {summary['seed']}. Generated by `px4-smc reproduce`; every number below is measured "
             "by that run. `tuned` = PSO-tuned gains shipped in configs/gains (`--gains tuned`), "
             "`paper` = Tables 7-9 as printed.\n")
    L.append(f"Minimum-time 20 m climb of the Table 5 vehicle (full thrust, then motors off, first entry "
             f"into the 2 % band): **{summary['min_time_climb_20m_s']:.3f} s**. Table 10's SMC z "
             "settling time (2.4962 s) is below it.\n")
    t_yaw = summary.get("min_time_yaw_90deg_s")
    if t_yaw is not None:
        L.append(f"Minimum-time 90 deg yaw step from a level hover (tau_Y at +0.1 then -0.1, its section 2.1 range; "
                 f"first entry into the 2 % band): **{t_yaw:.3f} s**. Table 10's SMC yaw settling time "
                 "(1.437 s) is below it.\n")
    L.append("## Table 10: step tracking, ours beside the paper's\n")
    L.append("Ratio = ours / paper. ITAE and ITSE weight by time since the run's start, over "
             "[t_step + 2 Ts, t_step + 2 Ts + 10 s] (docs/metrics.md).\n")
    for ax in ("x", "y", "z", "yaw"):
        L.append(f"### {ax}\n")
        L.append("| controller | gains | " + " | ".join(METRIC_NAMES) + " |")
        L.append("|---|---|" + "---|" * len(METRIC_NAMES))
        for c in CONTROLLERS:
            paper = PAPER_TABLE10[ax].get(c)  # None for a law not in the paper (the adaptive SMC): no ratio
            if paper is not None:
                L.append(f"| {c} | paper's Table 10 | " + " | ".join(_fmt(p) for p in paper) + " |")
            else:
                paper = (None,) * len(METRIC_KEYS)
            for g in ("tuned", "paper"):
                r = _find(res, "step", c, g)
                if r is None or ax not in r["axes"]:
                    continue
                a = r["axes"][ax]
                cells = []
                for k, p in zip(METRIC_KEYS, paper):
                    v = a.get(k)
                    ratio = f" ({v / p:.2f}x)" if isinstance(v, (int, float)) and v is not None and p else ""
                    cells.append(_fmt(v) + ratio)
                L.append(f"| {c} | ours, {g} | " + " | ".join(cells) + " |")
        L.append("")
    L.extend(_targets_section(summary))
    L.append("## The paper's claims\n")
    L.append("| claim (section) | ours | verdict |")
    L.append("|---|---|---|")
    for claim, ours, verdict in _claims(summary):
        if isinstance(verdict, bool):
            verdict = "holds" if verdict else "does not hold"
        L.append(f"| {claim} | {ours} | {verdict} |")
    L.append("")
    L.append("## Every flight\n")
    L.append("| scenario | controller | gains | key numbers | figure |")
    L.append("|---|---|---|---|---|")
    for r in res:
        if r.get("missing"):
            continue
        L.append(f"| {r['scenario']} | {r['controller']} | {r['gains']} | {_key_numbers(r)} | "
                 f"[png]({figure_prefix}{r['figure']}) |")
    L.append("")
    return "\n".join(L)


def _targets_section(summary: dict) -> list[str]:
    """The project's targets for the tuned SMC (issue 4), each met or not, with the reason where known."""
    res = summary["results"]
    smc = _find(res, "step", "smc", "tuned")
    if smc is None:
        return []
    t_min = summary["min_time_climb_20m_s"]
    pids = [r for c in ("pid-position", "pid-rate") for r in [_find(res, "step", c, "tuned")] if r]
    inf = math.inf

    def val(r: dict | None, ax: str, key: str) -> float:
        v = None if r is None else r["axes"].get(ax, {}).get(key)
        return inf if v is None else float(v)

    why_xy = ("the PSO's optimum of eq. (45) (OsUs_xy sigma 15 %) trades overshoot for ITAE and Ts "
              "(docs/paper-deviations.md, PSO tuning)")
    rows: list[tuple[str, str, bool, str]] = []
    for ax in ("x", "y"):
        mp, ts = val(smc, ax, "overshoot_pct"), val(smc, ax, "settling_time_s")
        rows.append((f"{ax}: Mp <= 4.5 %, Ts <= 2.4 s", f"{_fmt(mp, 3)} %, {_fmt(ts, 3)} s",
                     mp <= 4.5 and ts <= 2.4, why_xy))
    mp, ts = val(smc, "z", "overshoot_pct"), val(smc, "z", "settling_time_s")
    rows.append((f"z: Mp <= 3.1 %, Ts <= 1.3 x the minimum-time climb ({1.3 * t_min:.3f} s)",
                 f"{_fmt(mp, 3)} %, {_fmt(ts, 3)} s", mp <= 3.1 and ts <= 1.3 * t_min,
                 f"the vehicle cannot settle a 20 m climb before {t_min:.3f} s"))
    mp, ts = val(smc, "yaw", "overshoot_pct"), val(smc, "yaw", "settling_time_s")
    t_yaw = summary.get("min_time_yaw_90deg_s")
    if t_yaw is not None and t_yaw > 1.5:
        why_yaw = (f"out of reach: level, with tau_Y in +-0.1, the vehicle cannot settle a 90 deg yaw step "
                   f"before {t_yaw:.3f} s (bang-bang, above); ours is {_fmt(ts, 3)} s: faster yaw gains overshoot "
                   "on the 2.4.2 flight, which the PSO objective also scores (docs/paper-deviations.md, PSO tuning)")
    else:
        why_yaw = "eq. (45) barely sees yaw Ts (sigma 19 s)"
    ty = smc["extras"].get("tau_y_max_abs")
    sat = smc["extras"].get("tau_y_saturated_pct")
    rows.append(("yaw: Mp <= 0.5 %, Ts <= 1.5 s, tau_Y within +-0.1",
                 f"{_fmt(mp, 3)} %, {_fmt(ts, 3)} s, max abs tau_Y {_fmt(ty, 3)} (at the limit "
                 f"{_fmt(sat, 2)} % of the flight)",
                 mp <= 0.5 and ts <= 1.5 and ty is not None and ty <= TAU_Y_RANGE + 1e-12,
                 why_yaw))
    for key, word in (("overshoot_pct", "Mp"), ("settling_time_s", "Ts")):
        worse = [ax for ax in ("x", "y", "z", "yaw")
                 if not all(val(smc, ax, key) < val(p, ax, key) for p in pids)]
        rows.append((f"SMC {word} below both tuned PIDs on every axis",
                     "; ".join(f"{ax} {_fmt(val(smc, ax, key), 3)} vs "
                               + "/".join(_fmt(val(p, ax, key), 3) for p in pids) for ax in ("x", "y", "z", "yaw")),
                     bool(pids) and not worse, f"not on {', '.join(worse)}" if worse else ""))
    fx = _find(res, "force_x", "smc", "tuned")
    if fx is not None:
        conv = fx["extras"].get("dob_d_x_convergence_s")
        sse = fx["extras"].get("steady_state_error_m")
        rows.append(("force_x: DOB within 5 % of the truth by 1.0 s", f"{_fmt(conv, 3)} s",
                     conv is not None and conv <= 1.0, ""))
        rows.append(("force_x: SMC steady-state error < 0.02 m", f"{_fmt(sse, 3)} m", sse is not None and sse < 0.02,
                     ""))
    cw = _find(res, "crosswind", "smc", "tuned")
    if cw is not None:
        r = cw["extras"].get("hold_radius_m")
        rows.append(("crosswind: SMC within +-0.20 m of the hold point", f"hold radius {_fmt(r, 3)} m",
                     r is not None and r <= 0.20, ""))
    L = ["## The project's targets (issue 4; tuned SMC)\n",
         "Mp / Ts per axis from the step scenario above; the targets are the project's, not the paper's, and "
         "the gains were not tuned to them (the PSO objective is eq. (45) on the 2.4.2 flight plus the step "
         "scenario, docs/paper-deviations.md).\n",
         "| target | ours | verdict | why, where not met |", "|---|---|---|---|"]
    for target, ours, ok, why in rows:
        L.append(f"| {target} | {ours} | {'met' if ok else 'not met'} | {'' if ok else why} |")
    L.append("")
    return L


def _key_numbers(r: dict) -> str:
    ex = r["extras"]
    if r["scenario"] == "step":
        parts = [f"{ax} Mp {_fmt(a.get('overshoot_pct'), 3)} % Ts {_fmt(a.get('settling_time_s'), 3)} s"
                 for ax, a in r["axes"].items()]
    elif "hold_radius_m" in ex:
        parts = [f"hold radius {_fmt(ex.get('hold_radius_m'), 3)} m"]
        for k in ("steady_state_error_m", "steady_state_error_z_m"):
            if k in ex:
                parts.append(f"{k} {_fmt(ex[k], 3)}")
        parts += [f"{k} {_fmt(v, 3)}" for k, v in ex.items() if k.endswith("_convergence_s")]
    else:
        parts = [f"{ax} err p05..p95 {_fmt(a.get('err_p05'), 3)}..{_fmt(a.get('err_p95'), 3)} "
                 f"rms {_fmt(a.get('err_rms'), 3)}" for ax, a in r["axes"].items()
                 if a.get("err_rms") and a.get("err_rms") > 1e-9]
    if ex.get("diverged"):
        parts.append("DIVERGED")
    return "; ".join(parts)


def _claims(summary: dict) -> list[tuple[str, str, bool]]:
    res = summary["results"]
    out: list[tuple[str, str, bool]] = []
    smc = _find(res, "step", "smc", "tuned") or _find(res, "step", "smc", "paper")
    pids = [r for c in ("pid-position", "pid-rate") for r in [_find(res, "step", c, "tuned")
                                                               or _find(res, "step", c, "paper")] if r]
    if smc and pids:
        for key, word in (("overshoot_pct", "overshoot"), ("settling_time_s", "settling time")):
            rows, ok = [], True
            for ax in ("x", "y", "z", "yaw"):
                s = smc["axes"].get(ax, {}).get(key)
                others = [p["axes"].get(ax, {}).get(key) for p in pids]
                val = lambda v: math.inf if v is None else v  # noqa: E731
                good = all(val(s) <= val(o) for o in others)
                ok &= good
                rows.append(f"{ax}: {_fmt(s, 3)} vs " + "/".join(_fmt(o, 3) for o in others))
            out.append((f"SMC has the smallest {word} on every axis (3.1.1)", "; ".join(rows), ok))
    for sc_name, axis_name in (("ramp_x", "x"), ("ramp_y", "y"), ("ramp_z", "z"), ("ramp_yaw", "yaw")):
        s = _find(res, sc_name, "smc", "tuned")
        ps = [_find(res, sc_name, c, "tuned") for c in ("pid-position", "pid-rate")]
        if s and all(ps):
            sv = s["axes"][axis_name]["err_rms"]
            pv = [p["axes"][axis_name]["err_rms"] for p in ps]
            out.append((f"SMC tracks the {axis_name} ramp best (3.1.2)",
                        f"rms error {_fmt(sv, 3)} vs {'/'.join(_fmt(v, 3) for v in pv)}",
                        all(sv is not None and v is not None and sv <= v for v in pv)))
    s = _find(res, "flower", "smc", "tuned")
    if s:
        ax, ay = s["axes"]["x"], s["axes"]["y"]
        within = (ax["err_p05"] is not None and ax["err_p05"] >= -0.19 - 0.05 and ax["err_p95"] <= 0.06 + 0.05
                  and ay["err_p05"] >= -0.08 - 0.05 and ay["err_p95"] <= 0.23 + 0.05)
        out.append(("Flower: SMC x error in -0.19..0.06 m, y in -0.08..0.23 m (3.1.3; ours p05..p95, +-5 cm)",
                    f"x {_fmt(ax['err_p05'], 3)}..{_fmt(ax['err_p95'], 3)}, "
                    f"y {_fmt(ay['err_p05'], 3)}..{_fmt(ay['err_p95'], 3)}", bool(within)))
    for name, key in (("force_x", "dob_d_x_convergence_s"), ("force_y", "dob_d_y_convergence_s"),
                      ("force_z", "dob_d_z_convergence_s")):
        s = _find(res, name, "smc", "tuned")
        if s and key in s["extras"]:
            v = s["extras"][key]
            out.append((f"{name}: the DOB estimate converges quickly (3.2.1; ours: within 5 % by 1.0 s)",
                        f"{_fmt(v, 3)} s", v is not None and v <= 1.0))
            sse = s["extras"].get("steady_state_error_m")
            pid_sse = [(_find(res, name, c, "tuned") or {}).get("extras", {}).get("steady_state_error_m")
                       for c in ("pid-position", "pid-rate")]
            if sse is not None:
                out.append((f"{name}: SMC has a smaller steady-state error than the PIDs (3.2.1)",
                            f"{_fmt(sse, 3)} m vs {'/'.join(_fmt(v, 3) for v in pid_sse)}",
                            all(v is None or sse <= v for v in pid_sse)))
    s = _find(res, "crosswind", "smc", "tuned")
    if s:
        r = s["extras"].get("hold_radius_m")
        out.append(("Crosswind: SMC holds within +-20 cm (3.2.2)", f"hold radius {_fmt(r, 3)} m",
                    r is not None and r <= 0.20))
        pid = [(_find(res, "crosswind", c, "tuned") or {}).get("extras", {}).get("hold_radius_m")
               for c in ("pid-position", "pid-rate")]
        out.append(("Crosswind: PIDs drift up to 75 cm, more than SMC (3.2.2)",
                    "PID hold radius " + "/".join(_fmt(v, 3) for v in pid),
                    all(v is not None and r is not None and v > r for v in pid)))
    for c, w in summary.get("max_wind_m_s", {}).items():
        out.append((f"Maximum steady wind held: 30.5 m/s (3.2.2), {c}", f"{w:.1f} m/s", abs(w - 30.5) <= 2.0))
    out.extend(_more_claims(summary))
    return out


def _tuned(res: list[dict], scenario: str, controller: str) -> dict | None:
    return _find(res, scenario, controller, "tuned") or _find(res, scenario, controller, "paper")


_PIDS = ("pid-position", "pid-rate")
_NOT_FLOWN = "cannot be checked: the scenario was not flown in this run (reproduce without --quick)"


def _lag(v: Any) -> str:
    """A lag on best_lag's 0.01 s grid."""
    return "-" if v is None else f"{round(v, 2) + 0.0:.2f}"


def _num(v: Any) -> float:
    return math.inf if v is None else float(v)


def _more_claims(summary: dict) -> list[tuple[str, str, bool | str]]:
    """Rise time, error integrals, ramps, flower lag, crosswind observer, torques, PSO (issue 16)."""
    res = summary["results"]
    out: list[tuple[str, str, bool | str]] = []
    smc = _tuned(res, "step", "smc")
    pids = [_tuned(res, "step", c) for c in _PIDS]
    # --- 3.1.1 rise time: slightly longer in x, y; shorter in z, yaw
    if smc and all(pids):
        for axes, longer in ((("x", "y"), True), (("z", "yaw"), False)):
            rows, ok = [], True
            for ax in axes:
                s = smc["axes"].get(ax, {}).get("rise_time_s")
                o = [p["axes"].get(ax, {}).get("rise_time_s") for p in pids]
                good = all((_num(s) > _num(v)) if longer else (_num(s) < _num(v)) for v in o)
                ok &= good and s is not None
                rows.append(f"{ax}: Tr {_fmt(s, 3)} vs {'/'.join(_fmt(v, 3) for v in o)} s")
            word = "longer" if longer else "shorter"
            out.append((f"SMC rise time {word} than both PIDs in {' and '.join(axes)} (3.1.1; Table 10: "
                        f"{'1.37/1.47 vs 0.71-0.86 s' if longer else 'z 1.63 vs 1.52/1.73, yaw 0.96 vs 1.02/1.08 s'})",
                        "; ".join(rows) + " (SMC vs PID-position/PID-rate)", ok))
        # --- 3.1.1 error integrals in z and yaw
        rows, ok = [], True
        for ax in ("z", "yaw"):
            for k, name in (("iae", "IAE"), ("itae", "ITAE"), ("ise", "ISE"), ("itse", "ITSE")):
                s = smc["axes"].get(ax, {}).get(k)
                o = [p["axes"].get(ax, {}).get(k) for p in pids]
                good = s is not None and all(_num(s) < _num(v) for v in o)
                ok &= good
                if not good or k == "iae":
                    rows.append(f"{ax} {name} {_fmt(s, 3)} vs {'/'.join(_fmt(v, 3) for v in o)}")
        out.append(("SMC has the smallest IAE, ITAE, ISE and ITSE in z and yaw (3.1.1)",
                    "; ".join(rows) + ("" if ok else " (rows shown: IAE, and every integral where SMC is not "
                                       "the smallest)"), ok))
    else:
        out.append(("SMC rise time / error integrals vs the PIDs (3.1.1)", "-", _NOT_FLOWN))
    # --- 3.1.2 ramps: PID-position oscillates, PID-rate much larger tracking error
    ramps = [(sc, sc.split("_", 1)[1]) for sc in ("ramp_x", "ramp_y", "ramp_z", "ramp_yaw")]
    flown = [(sc, ax, {c: _tuned(res, sc, c) for c in ("smc", *_PIDS)}) for sc, ax in ramps]
    flown = [(sc, ax, d) for sc, ax, d in flown if all(d.values())]
    if flown:
        rows, ok = [], True
        for sc, ax, d in flown:
            sw = {c: d[c]["extras"].get("ramp_swings") for c in d}
            if ax in ("x", "y"):  # the paper's panels a and c
                ok &= _num(sw["pid-position"]) > _num(sw["smc"]) if sw["smc"] is not None else False
            rows.append(f"{ax}: swings SMC {sw['smc']}, PID-position {sw['pid-position']}, "
                        f"PID-rate {sw['pid-rate']}")
        out.append(("Ramps: PID-position oscillates about the reference, more than SMC, in x and y (3.1.2; "
                    "ours: swings of the error across +-2 cm (yaw +-0.5 deg) about its mean while the ramp moves)",
                    "; ".join(rows), ok))
        rows, ok = [], True
        for sc, ax, d in flown:
            rms = {c: d[c]["axes"].get(ax, {}).get("err_rms") for c in d}
            good = all(_num(rms["pid-rate"]) > _num(rms[c]) for c in ("smc", "pid-position"))
            ok &= good
            ratio = (rms["pid-rate"] / rms["smc"]) if rms["smc"] and rms["pid-rate"] is not None else None
            rows.append(f"{ax}: rms SMC {_fmt(rms['smc'], 3)}, PID-position {_fmt(rms['pid-position'], 3)}, "
                        f"PID-rate {_fmt(rms['pid-rate'], 3)} ({_fmt(ratio, 3)}x SMC)")
        out.append(("Ramps: PID-rate has much larger tracking error than the others (3.1.2)", "; ".join(rows), ok))
    else:
        out.append(("Ramps: PID-position oscillates, PID-rate larger error (3.1.2)", "-", _NOT_FLOWN))
    # --- 3.1.3 flower: PID-rate lags about 1 s
    d = {c: _tuned(res, "flower", c) for c in ("smc", *_PIDS)}
    if all(d.values()):
        lags = {c: (d[c]["extras"].get("lag_x_s"), d[c]["extras"].get("lag_y_s")) for c in d}
        pr = lags["pid-rate"]
        ok = (all(v is not None and 0.5 <= v <= 1.5 for v in pr)
              and all(_num(a) > _num(b) for a, b in zip(pr, lags["smc"])))
        out.append(("Flower: PID-rate lags the reference by about 1 s, SMC less (3.1.3; ours: the lag of the "
                    "cross-correlation peak of flown x, y with the reference, 'about 1 s' read as 0.5-1.5 s)",
                    "; ".join(f"{c} x {_lag(lags[c][0])} s, y {_lag(lags[c][1])} s" for c in d), ok))
    else:
        out.append(("Flower: PID-rate lags about 1 s (3.1.3)", "-", _NOT_FLOWN))
    # --- 3.2.2 crosswind: the observers' estimate matches the actual wind
    cw = _tuned(res, "crosswind", "smc")
    if cw and cw["extras"].get("dob_wind_rms_err_m_s") is not None:
        ex = cw["extras"]
        rms, mean = ex["dob_wind_rms_err_m_s"], ex["wind_mean_m_s"]
        out.append(("Crosswind: the SMC observers' wind estimate matches the actual wind speed (3.2.2; ours: the "
                    "wind speed eq. 1's drag gives for the d_x, d_y estimates, rms error <= 10 % of the mean wind)",
                    f"rms error {_fmt(rms, 3)} m/s, mean error {_fmt(ex.get('dob_wind_mean_err_m_s'), 3)} m/s, "
                    f"over a wind of mean {_fmt(mean, 3)} m/s (max {_fmt(ex.get('wind_max_m_s'), 3)} m/s)",
                    rms <= 0.10 * mean))
    else:
        out.append(("Crosswind: the observers' estimate matches the wind (3.2.2)", "-", _NOT_FLOWN))
    # --- 3.2.3 torque disturbances, on the attitude
    for axis in ("roll", "pitch", "yaw"):
        sc = f"torque_{axis}"
        d = {c: _tuned(res, sc, c) for c in ("smc", *_PIDS)}
        if not all(d.values()):
            out.append((f"{sc}: SMC drifts less and corrects faster (3.2.3)", "-", _NOT_FLOWN))
            continue
        ex = {c: d[c]["extras"] for c in d}
        peak = {c: ex[c].get("att_peak_deg") for c in d}
        rec = {c: ex[c].get("att_recovery_s") for c in d}
        drift = {c: ex[c].get("drift_peak_m") for c in d}
        # recovery: "faster" or as fast (a controller that never leaves its band recovers at 0 s)
        ok = all(_num(peak["smc"]) < _num(peak[c]) and _num(rec["smc"]) <= _num(rec[c]) for c in _PIDS)
        band = {c: ex[c].get("att_band_deg") for c in d}
        ours = "; ".join(f"{c} peak {_fmt(peak[c], 3)} deg, back within {_fmt(band[c], 2)} deg after "
                         f"{_fmt(rec[c], 3) if rec[c] is not None else 'never (run end)'} s, drift "
                         f"{_fmt(drift[c], 3)} m" for c in d)
        out.append((f"{sc}: SMC's {axis} drifts less and corrects faster than both PIDs (3.2.3; ours: the disturbed "
                    f"angle's {ATT_MEAN_WINDOW_S:g} s mean: peak deviation, time to stay within twice its "
                    f"pre-onset level; horizontal drift in the first {TORQUE_DRIFT_WINDOW_S:g} s printed)", ours, ok))
        if axis == "yaw":
            slow = [c for c in _PIDS if rec[c] is None or _num(rec[c]) > 10.0]
            out.append(("torque_yaw: the PIDs compensate the yaw torque very slowly (settling beyond the plot), "
                        "PID-position slower than PID-rate (3.2.3; ours: > 10 s or never)",
                        "; ".join(f"{c} {_fmt(rec[c], 3) if rec[c] is not None else 'never'} s" for c in _PIDS),
                        len(slow) == 2 and _num(rec["pid-position"]) >= _num(rec["pid-rate"])))
            out.append(_yaw_observer_claim(ex["smc"]))
    # --- 2.4.2 PSO
    out.extend(_pso_claims(summary.get("pso_history") or {}))
    return out


def _yaw_observer_claim(ex: dict) -> tuple[str, str, bool | str]:
    """Whether the yaw DOB converges: sample-wise, and on its 1 s mean, with the estimate's noise."""
    c, cm = ex.get("dob_d_r_convergence_s"), ex.get("dob_d_r_mean_convergence_s")
    noise, bias, truth = ex.get("dob_d_r_noise_std"), ex.get("dob_d_r_bias"), ex.get("dob_d_r_truth")
    if cm is None and c is None:
        return ("torque_yaw: the yaw DOB estimate converges (3.2.3, Fig. 22f)", "-",
                "cannot be checked: no yaw observer output (not the SMC, or the observers off)")
    band = None if truth is None else 0.05 * abs(truth)
    ours = (f"sample-wise within 5 % for good after {_fmt(c, 3)} s; its 1 s mean after {_fmt(cm, 3)} s; "
            f"once converged bias {_fmt(bias, 3)}, noise std {_fmt(noise, 3)} rad/s^2 against a 5 % band of "
            f"+-{_fmt(band, 3)} rad/s^2")
    if noise is not None and band is not None and c is not None and c > 5.0 and cm is not None and cm <= 2.0:
        ours += (": the estimate converges (unbiased, its mean within 5 % in about a second) but eq. (38) adds "
                 "k_ob times the measured yaw rate to it, so the rate's noise (through the EKF) leaves the narrow "
                 "band of a 1 rad/s^2 truth again and again, and the sample-wise time reads the run's length "
                 "(the true state gives 0.59 s = ln 20 / k_ob)")
    return ("torque_yaw: the yaw DOB estimate converges (3.2.3, Fig. 22f; ours: its 1 s mean within 5 % of "
            "the truth by 2 s)", ours, cm is not None and cm <= 2.0)


def _pso_claims(histories: dict) -> list[tuple[str, str, bool | str]]:
    """Section 2.4.2 / Fig. 12 from the tuning runs' own per-iteration history."""
    if not histories:
        return [("PSO: the swarm nearly converges at about 20 iterations, the total score rises monotonically "
                 "(2.4.2, Fig. 12)", "-",
                 "cannot be checked: no tuning history beside the tuned gains (configs/gains/*.history.json, "
                 "written by px4-smc tune)")]
    out = []
    for name, h in histories.items():
        best = [float(v) for v in h["best"]]
        mean = [float(v) for v in h.get("mean", [])]
        gain = best[-1] - best[0]
        k95 = next((k for k, b in enumerate(best) if gain <= 0 or b - best[0] >= 0.95 * gain), None)
        k99 = next((k for k, b in enumerate(best) if gain <= 0 or b - best[0] >= 0.99 * gain), None)
        rises = all(b1 >= b0 for b0, b1 in zip(best, best[1:]))
        falls = sum(1 for b0, b1 in zip(mean, mean[1:]) if b1 < b0)
        out.append((f"PSO ({name}): the swarm nearly converges at about 20 iterations (2.4.2, Fig. 12; ours: the "
                    "iteration where Gbest has made 95 % of its total gain, 'about 20' read as <= 30)",
                    f"{len(best)} iterations, Gbest {best[0]:.1f} -> {best[-1]:.1f}; 95 % of the gain at iteration "
                    f"{k95}, 99 % at {k99}", k95 is not None and k95 <= 30))
        out.append((f"PSO ({name}): the total score rises monotonically (2.4.2, Fig. 12)",
                    f"Gbest never falls ({'true' if rises else 'false'}; it cannot, eq. 44 keeps the best found); "
                    f"the swarm's mean score falls in {falls} of {max(len(mean) - 1, 0)} iterations",
                    rises))
    return out
