"""Score a flight of a scenario: the same numbers for in-process, MAVLink and logged flights.

:func:`score_flight` takes plain time series (so a :class:`~px4_smc.simulate.SimResult`,
a flight of the offboard node and a replayed ULog are scored by the same code)
and returns the JSON schema of ``px4-smc simulate --json``::

    {"scenario": ..., "controller": ..., "seed": ...,
     "axes": {"x": {"overshoot_pct": ..., "settling_time_s": ..., "rise_time_s": ...,
                    "iae": ..., "itae": ..., "ise": ..., "itse": ...}, "y": ..., "z": ..., "yaw": ...},
     "extras": {...}}

Positions are NED in m; yaw is scored in degrees (the paper's unit for Table 10).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from . import metrics
from .config import ConfigError
from .model.mixer import TAU_MAX, TAU_MIN
from .scenarios import Scenario

__all__ = ["AXES", "TARGET_METRICS", "Targets", "score_flight", "format_table", "step_axes", "step_metrics",
           "parse_targets", "target_ratios"]

AXES = ("x", "y", "z", "yaw")
_KEYS = ("overshoot_pct", "settling_time_s", "rise_time_s", "iae", "itae", "ise", "itse")
#: The metrics a target may bound (upper limits, in the flight JSON's units: % and s).
TARGET_METRICS = ("overshoot_pct", "settling_time_s")
#: Targets as ``((axis, ((metric, limit), ...)), ...)``: hashable, for frozen specs.
Targets = tuple[tuple[str, tuple[tuple[str, float], ...]], ...]


def parse_targets(data: Any, f: str, key: str = "targets") -> Targets:
    """Targets from a YAML mapping ``{axis: {overshoot_pct: %, settling_time_s: s}}``.

    Raises :class:`px4_smc.config.ConfigError` (file ``f``, the key, what was expected) on bad input.
    """
    if data is None:
        return ()
    if not isinstance(data, Mapping):
        raise ConfigError(f, key, "a mapping of axis: {overshoot_pct, settling_time_s}", data)
    out = []
    for ax, m in data.items():
        if ax not in AXES:
            raise ConfigError(f, f"{key}.{ax}", "an axis (x, y, z, yaw)")
        if not isinstance(m, Mapping) or not m or set(m) - set(TARGET_METRICS):
            raise ConfigError(f, f"{key}.{ax}", "{overshoot_pct: %, settling_time_s: s}", m)
        limits = []
        for k, v in m.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ConfigError(f, f"{key}.{ax}.{k}", "a finite number > 0", v)
            limits.append((str(k), float(v)))
        out.append((str(ax), tuple(limits)))
    return tuple(out)


def target_ratios(axes: Mapping[str, Mapping[str, Any]], targets: Targets) -> list[tuple[str, str, float]]:
    """Each target's measured value over its limit, ``(axis, metric, ratio)``; <= 1 is met.

    A target on an axis without step metrics is left out; a metric that was never reached (``None``:
    never settled, not computable) is ``inf``, as is the overshoot of an axis that never rose to 90 %
    of its step (its 0 % would otherwise be met by not moving).
    """
    out = []
    for ax, limits in targets:
        m = axes.get(ax)
        if m is None or "settling_time_s" not in m:
            continue
        for k, limit in limits:
            v = m.get(k)
            if k == "overshoot_pct" and m.get("rise_time_s") is None:
                v = None
            out.append((ax, k, math.inf if v is None or not math.isfinite(float(v)) else abs(float(v)) / limit))
    return out


def step_axes(sc: Scenario) -> dict[str, float]:
    """Axes of ``sc`` whose reference is one step, with the step time (s).

    The one rule for which axis steps when, for the ``--json`` metrics and the PSO score of
    eq. (45) alike: an axis steps if its reference is a single non-zero step term (x and y not
    under the flower trajectory); any other axis has no step metrics.
    """
    out = {}
    for ax in AXES:
        terms = getattr(sc, ax)
        if len(terms) == 1 and terms[0].type == "step" and terms[0].value != 0.0:
            if ax in ("x", "y") and sc.flower is not None:
                continue
            out[ax] = terms[0].t0
    return out


def _clean(d: Mapping[str, Any]) -> dict[str, Any]:
    return {k: metrics.json_value(v) if isinstance(v, (float, np.floating)) else v for k, v in d.items()}


def step_metrics(sc: Scenario, t: np.ndarray, position: np.ndarray, yaw: np.ndarray,
                 setpoint: np.ndarray, settling_band: float = 0.02) -> dict[str, dict[str, Any]]:
    """:func:`px4_smc.metrics.axis_metrics` of each axis of :func:`step_axes` (positions in m, yaw in deg).

    ``sc``, ``t`` (s), ``position`` (N, 3; NED m), ``yaw`` (N; rad, unwrapped here) and
    ``setpoint`` (N, 4; m and rad) as :func:`score_flight`; ``settling_band`` the share of the step
    the settling time's band spans.

    Returns
    -------
    dict
        ``{axis: metrics}`` for the axes that step; an axis that does not step is absent.
    """
    t = np.asarray(t, dtype=float)
    flown = {"x": position[:, 0], "y": position[:, 1], "z": position[:, 2],
             "yaw": np.degrees(np.unwrap(np.asarray(yaw, dtype=float)))}
    refs = {"x": setpoint[:, 0], "y": setpoint[:, 1], "z": setpoint[:, 2],
            "yaw": np.degrees(np.asarray(setpoint[:, 3], dtype=float))}
    return {ax: _clean(metrics.axis_metrics(t, flown[ax], refs[ax], t_step, settling_band))
            for ax, t_step in step_axes(sc).items()}


def score_flight(
    sc: Scenario,
    t: np.ndarray,
    position: np.ndarray,
    yaw: np.ndarray,
    setpoint: np.ndarray,
    *,
    controller: str = "",
    seed: int | None = None,
    observers: Mapping[str, np.ndarray] | None = None,
    force_dist: np.ndarray | None = None,
    torque_dist: np.ndarray | None = None,
    diverged: bool = False,
    tilt_cmd: np.ndarray | None = None,
    tau: np.ndarray | None = None,
    tilt_limit_deg: float | None = None,
    settling_band: float = 0.02,
) -> dict[str, Any]:
    """Metrics of one flight in the ``--json`` schema.

    Parameters
    ----------
    sc : Scenario
    t : numpy.ndarray, shape (N,)
        Time (s) from the scenario's start.
    position : numpy.ndarray, shape (N, 3)
        Flown position, NED (m).
    yaw : numpy.ndarray, shape (N,)
        Flown yaw (rad); unwrapped here.
    setpoint : numpy.ndarray, shape (N, 4)
        des_x, des_y, des_z (m), des_psi (rad).
    observers : mapping, optional
        DOB estimates ``d_x, d_y, d_z`` (m/s^2) and ``d_p, d_q, d_r`` (rad/s^2).
    force_dist, torque_dist : numpy.ndarray, shape (N, 3), optional
        True disturbances, for the DOB convergence time.
    tilt_cmd : numpy.ndarray, shape (N, 2), optional
        Commanded des_phi, des_theta (rad); with ``tau`` the chattering measures of
        :func:`px4_smc.metrics.chattering` go into the extras.
    tau : numpy.ndarray, shape (N, 4), optional
        Applied [tau_T, tau_P, tau_R, tau_Y].
    tilt_limit_deg : float, optional
        The law's tilt limit (deg), for ``time_at_limit_share``.
    settling_band : float
        Settling band as a share of the step (0.02: MATLAB's ``stepinfo``; the PX4 SITL
        campaigns score SIH in 0.05).

    Returns
    -------
    dict
    """
    t = np.asarray(t, dtype=float)
    yaw_deg = np.degrees(np.unwrap(np.asarray(yaw, dtype=float)))
    ref_yaw_deg = np.degrees(np.asarray(setpoint[:, 3], dtype=float))
    flown = {"x": position[:, 0], "y": position[:, 1], "z": position[:, 2], "yaw": yaw_deg}
    refs = {"x": setpoint[:, 0], "y": setpoint[:, 1], "z": setpoint[:, 2], "yaw": ref_yaw_deg}
    axes: dict[str, Any] = {}
    extras: dict[str, Any] = {"diverged": bool(diverged), "duration_s": float(t[-1]) if len(t) else 0.0}
    if sc.metrics == "step":
        axes.update(step_metrics(sc, t, position, yaw, setpoint, settling_band))
    start = sc.hold_from
    sel = t >= start
    if sc.metrics in ("tracking", "hold") and np.any(sel):
        for ax in AXES:
            e = flown[ax][sel] - refs[ax][sel]
            st = metrics.tracking_stats(e)
            ints = metrics.error_integrals(t[sel], e, start, float(t[sel][-1]))
            axes[ax] = _clean({**{f"err_{k}": v for k, v in st.items() if k != "n"},
                               "iae": ints.iae, "itae": ints.itae, "ise": ints.ise, "itse": ints.itse})
        if sc.metrics == "hold":  # a hold point exists only when the reference holds still
            hx, hy = float(refs["x"][sel][0]), float(refs["y"][sel][0])
            extras["hold_radius_m"] = metrics.json_value(
                metrics.hold_radius(t, flown["x"], flown["y"], hx, hy, start, float(t[-1])))
    if observers is not None and sc.metrics == "hold":
        pairs = (("d_x", force_dist, 0), ("d_y", force_dist, 1), ("d_z", force_dist, 2),
                 ("d_p", torque_dist, 0), ("d_q", torque_dist, 1), ("d_r", torque_dist, 2))
        for name, truth, i in pairs:
            if truth is None or name not in observers:
                continue
            tr = truth[:, i]
            nz = np.flatnonzero(np.abs(tr) > 0)
            if len(nz) == 0:
                continue
            t_on = float(t[nz[0]])
            ct = metrics.convergence_time(t, observers[name], tr, t_on, tol=0.05)
            extras[f"dob_{name}_convergence_s"] = metrics.json_value(ct)
            # the same for its 1 s moving mean, and the estimate's noise once converged: with the noisy
            # estimator the sample-wise estimate of a small disturbance (1 rad/s^2 in yaw) leaves a 5 %
            # band by noise alone (eq. 38 passes k_ob times the measured rate), so "for good" never comes
            mean = metrics.moving_mean(t, observers[name], 1.0)
            ct_mean = metrics.convergence_time(t, mean, tr, t_on, tol=0.05)
            extras[f"dob_{name}_mean_convergence_s"] = metrics.json_value(ct_mean)
            late = t >= t_on + 0.5 * (float(t[-1]) - t_on)
            err = observers[name][late] - tr[late]
            extras[f"dob_{name}_noise_std"] = metrics.json_value(float(np.std(err))) if err.size else None
            extras[f"dob_{name}_bias"] = metrics.json_value(float(np.mean(err))) if err.size else None
            extras[f"dob_{name}_final"] = metrics.json_value(float(observers[name][-1]))
            extras[f"dob_{name}_truth"] = float(tr[-1])
        if "hold_radius_m" in extras:
            tail = t >= t[-1] - 5.0
            err = np.hypot(flown["x"][tail] - refs["x"][tail], flown["y"][tail] - refs["y"][tail])
            extras["steady_state_error_m"] = metrics.json_value(float(np.max(err)))
            extras["steady_state_error_z_m"] = metrics.json_value(
                float(np.max(np.abs(flown["z"][tail] - refs["z"][tail]))))
    if tilt_cmd is not None and tau is not None:
        ch = metrics.chattering(t, tilt_cmd, tau, TAU_MIN, TAU_MAX, tilt_limit_deg)
        extras.update({k: metrics.json_value(v) for k, v in ch.items()})
    return {"scenario": sc.name, "controller": controller, "seed": seed, "axes": axes, "extras": extras}


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, float)):
        if not math.isfinite(v):
            return "-"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def format_table(results: list[dict[str, Any]]) -> str:
    """A plain-text metrics table of one or more scored flights."""
    lines = []
    for r in results:
        lines.append(f"scenario {r['scenario']}  controller {r['controller']}  seed {r['seed']}")
        keys: list[str] = []
        for ax in r["axes"].values():
            for k in ax:
                if k not in keys and not k.startswith("window"):
                    keys.append(k)
        if keys:
            lines.append("  " + "axis".ljust(6) + "".join(k.ljust(16) for k in keys))
            for name, ax in r["axes"].items():
                lines.append("  " + name.ljust(6) + "".join(_fmt(ax.get(k)).ljust(16) for k in keys))
        for k, v in r["extras"].items():
            lines.append(f"  {k}: {_fmt(v)}")
    return "\n".join(lines)
