"""How far PX4's estimate is from the vehicle: EKF2's position against the simulator's ground truth.

A PX4 SITL log holds both ``vehicle_local_position`` (EKF2's output, what the offboard node
receives) and ``vehicle_local_position_groundtruth`` (the simulator's state).
:func:`fit_position_error` identifies :class:`~px4_smc.estimation.consistency.PositionErrorModel`
on the first manoeuvre of each horizontal axis of one or more logs: the one or two second-order
low-passes of EKF2's velocity that, times their gains, best account for the true position less
EKF2's (:func:`~px4_smc.estimation.consistency.correct_position`, the node's own correction, run
over the log). ``scripts/px4_estimate_error.py`` prints it; the jmavsim_iris profile's model comes
from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..estimation.consistency import PositionErrorModel, PositionErrorState, correct_position
from .reader import ULog

__all__ = ["MOVING_SPEED", "PositionErrorFit", "truth_z_up_positive", "position_error_window", "model_rms",
           "fit_position_error", "fit_down_error", "TruthDrivenFit", "truth_error_window", "fit_truth_driven_error"]

#: m/s: the manoeuvre starts where the true speed on the axis first exceeds this.
MOVING_SPEED = 0.5
#: s: the window, from before that start to after it (the paper's 4 m step, its settling and EKF2's tail).
WINDOW = (-1.0, 10.0)
_WN = (0.5, 0.8, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0)
_ZETA = (0.3, 0.45, 0.6, 0.8, 1.0)


@dataclass(frozen=True)
class PositionErrorFit:
    """The model fitted on one axis and the position error (m, RMS over the window) without and with it."""

    axis: str
    model: PositionErrorModel
    rms_raw_m: float
    rms_model_m: float
    samples: int


@dataclass(frozen=True)
class _Window:
    t: np.ndarray
    est_p: np.ndarray  # (n, 3) EKF2's position, its offset before the manoeuvre removed
    est_v: np.ndarray  # (n, 3)
    true_p: np.ndarray  # (n,) the axis' true position at the estimate's times


def _topics(log: str | Path | ULog) -> tuple[dict, dict]:
    u = log if isinstance(log, ULog) else ULog(str(log), ["vehicle_local_position",
                                                           "vehicle_local_position_groundtruth"])
    names = {d.name for d in u.data_list}
    for n in ("vehicle_local_position", "vehicle_local_position_groundtruth"):
        if n not in names:
            raise ValueError(f"{log}: no {n} in the log")
    return (u.get_dataset("vehicle_local_position").data, u.get_dataset("vehicle_local_position_groundtruth").data)


def truth_z_up_positive(truth_z, est_z) -> bool:
    """The ground truth's z runs against EKF2's (m, on the same samples): PX4's jMAVSim bridge logs
    ``vehicle_local_position_groundtruth`` z (and vz) up-positive, SIH's NED, as EKF2 reports."""
    return bool(np.corrcoef(np.asarray(truth_z, dtype=float), np.asarray(est_z, dtype=float))[0, 1] < 0)


def position_error_window(log: str | Path | ULog, axis: str) -> _Window:
    """EKF2's estimate and the truth on ``axis`` ("x", "y" or "z") around its first manoeuvre."""
    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis: expected x, y or z, got {axis!r}")
    e, g = _topics(log)
    te, tg = e["timestamp"] * 1e-6, g["timestamp"] * 1e-6
    g = {k: g[k] for k in (axis, "v" + axis)}
    if axis == "z" and truth_z_up_positive(np.interp(te, tg, g["z"]), e["z"]):
        g = {k: -v for k, v in g.items()}
    vt = np.interp(te, tg, g["v" + axis])
    moving = np.flatnonzero(np.abs(vt) > MOVING_SPEED)
    if moving.size == 0:
        raise ValueError(f"{log}: the vehicle never moved on {axis} (|v| > {MOVING_SPEED} m/s)")
    t0 = te[moving[0]]
    w = (te >= t0 + WINDOW[0]) & (te <= t0 + WINDOW[1])
    pt = np.interp(te, tg, g[axis])
    i = "xyz".index(axis)
    est_p = np.column_stack([e["x"], e["y"], e["z"]])
    est_v = np.column_stack([e["vx"], e["vy"], e["vz"]])
    before = (te > t0 - 3.0) & (te < t0 - 0.5)  # EKF2's slow drift from the truth, held over the window
    off = float(np.median((pt - est_p[:, i])[before])) if before.any() else 0.0
    est_p = est_p.copy()
    est_p[:, i] += off
    return _Window(te[w], est_p[w], est_v[w], pt[w])


def _correction(win: _Window, axis: str, model: PositionErrorModel) -> np.ndarray:
    """What ``model`` adds to EKF2's position on ``axis`` over the window (m), as the node adds it."""
    i = "xyz".index(axis)
    st = PositionErrorState()
    y = np.empty(win.t.size)
    for k in range(win.t.size):
        p, st = correct_position(model, st, float(win.t[k]), win.est_p[k], win.est_v[k])
        y[k] = p[i] - win.est_p[k, i]
    return y


def model_rms(win: _Window, axis: str, model: PositionErrorModel) -> float:
    """RMS (m) of the true position less EKF2's corrected by ``model`` over the window."""
    d = win.true_p - win.est_p[:, "xyz".index(axis)] - _correction(win, axis, model)
    return float(np.sqrt(np.mean(d * d)))


def _unit_response(win: _Window, axis: str, wn: float, zeta: float) -> np.ndarray:
    """The correction of a one-term model of unit gain over the window (m per s of gain)."""
    if axis == "z":
        return _correction(win, axis, PositionErrorModel(down_gain_s=1.0, down_wn_rad_s=wn, down_zeta=zeta))
    return _correction(win, axis, PositionErrorModel(1.0, wn, zeta))


def fit_down_error(logs, horizontal: PositionErrorModel = PositionErrorModel(),
                   ) -> tuple[PositionErrorModel, list[PositionErrorFit]]:
    """Fit the vertical term of :class:`PositionErrorModel` on the first climb of every log.

    The same grid over (wn, zeta) and least squares gain as :func:`fit_position_error`, on EKF2's
    down position against the truth's. ``horizontal``: the model whose north and east terms are kept.

    Returns
    -------
    (PositionErrorModel, list of PositionErrorFit)
        ``horizontal`` with the fitted ``down_*``, and per log the RMS without and with it.
    """
    from dataclasses import replace

    logs = [logs] if isinstance(logs, (str, Path, ULog)) else list(logs)
    wins = [position_error_window(log, "z") for log in logs]
    errs = [w.true_p - w.est_p[:, 2] for w in wins]
    e_all = np.concatenate(errs)
    best = None
    for wn in _WN:
        for z in _ZETA:
            a = np.concatenate([_unit_response(w, "z", wn, z) for w in wins])
            gain = float(a @ e_all / (a @ a))
            rms = float(np.sqrt(np.mean((e_all - gain * a) ** 2)))
            if best is None or rms < best[0]:
                best = (rms, gain, wn, z)
    _, gain, wn, z = best
    if gain < 0.0:
        raise ValueError("the fitted vertical term is negative: the logs show no EKF2 lag on the climb")
    model = replace(horizontal, down_gain_s=min(gain, 1.0), down_wn_rad_s=wn, down_zeta=z)
    fits = [PositionErrorFit("z", model, float(np.sqrt(np.mean(e * e))), model_rms(w, "z", model), int(w.t.size))
            for w, e in zip(wins, errs)]
    return model, fits


def fit_position_error(logs, axes: tuple[str, ...] = ("x", "y"), terms: int = 1,
                       ) -> tuple[PositionErrorModel, list[PositionErrorFit]]:
    """Fit one :class:`PositionErrorModel` on every axis of every log: a grid over each term's
    (wn, zeta), the gains by least squares (the correction is linear in them).

    Parameters
    ----------
    logs : path, ULog or a sequence of them
    axes : tuple of str
    terms : {1, 2}
        One term, or a main term and a ``slow_*`` one.

    Returns
    -------
    (PositionErrorModel, list of PositionErrorFit)
        The model, and per log and axis the RMS without and with it.
    """
    if terms not in (1, 2):
        raise ValueError(f"terms: expected 1 or 2, got {terms!r}")
    logs = [logs] if isinstance(logs, (str, Path, ULog)) else list(logs)
    wins = [(log, ax, position_error_window(log, ax)) for log in logs for ax in axes]
    errs = [w.true_p - w.est_p[:, "xyz".index(ax)] for _, ax, w in wins]
    grid = [(wn, z) for wn in _WN for z in _ZETA]
    units = {g: [_unit_response(w, ax, *g) for _, ax, w in wins] for g in grid}
    e_all = np.concatenate(errs)
    best = None
    pairs = [(a,) for a in grid] if terms == 1 else [(a, b) for i, a in enumerate(grid) for b in grid[i + 1:]]
    for combo in pairs:
        a_mat = np.column_stack([np.concatenate(units[g]) for g in combo])
        gains, *_ = np.linalg.lstsq(a_mat, e_all, rcond=None)
        rms = float(np.sqrt(np.mean((e_all - a_mat @ gains) ** 2)))
        if best is None or rms < best[0]:
            best = (rms, combo, gains)
    _, combo, gains = best
    order = np.argsort([-abs(g) for g in gains])  # the larger gain is the main term
    combo, gains = [combo[k] for k in order], [float(gains[k]) for k in order]
    if gains[0] < 0.0:
        raise ValueError("the fitted main term is negative: the logs show no EKF2 lag to model")
    kw = dict(gain_s=min(gains[0], 1.0), wn_rad_s=combo[0][0], zeta=combo[0][1])
    if terms == 2:
        kw.update(slow_gain_s=max(min(gains[1], 1.0), -1.0), slow_wn_rad_s=combo[1][0], slow_zeta=combo[1][1])
    model = PositionErrorModel(**kw)
    fits = [PositionErrorFit(ax, model, float(np.sqrt(np.mean(e * e))), model_rms(w, ax, model), int(w.t.size))
            for (_, ax, w), e in zip(wins, errs)]
    return model, fits


@dataclass(frozen=True)
class TruthDrivenFit:
    """EKF2's horizontal error as a response to the vehicle's *true* motion (what a simulator has).

    ``position``: true less EKF2's position = sum gain x L(v_true) (the :class:`PositionErrorModel` form,
    on the ground truth's velocity instead of EKF2's); true less EKF2's velocity = ``vel_gain_s`` x the rate
    of L(v_true; ``vel_wn_rad_s``, ``vel_zeta``), a low-passed true acceleration (s; rad/s; -). RMS over the
    windows of every log and axis: position (m) and velocity (m/s), raw and with the model.
    """

    position: PositionErrorModel
    vel_gain_s: float
    vel_wn_rad_s: float
    vel_zeta: float
    pos_rms_raw_m: float
    pos_rms_model_m: float
    vel_rms_raw_m_s: float
    vel_rms_model_m_s: float


def truth_error_window(log, axis: str):
    """(t, true - EKF2 position, true - EKF2 velocity, true velocity) on ``axis`` around its first manoeuvre,
    EKF2's position offset before it removed as in :func:`position_error_window`."""
    e, g = _topics(log)
    te, tg = e["timestamp"] * 1e-6, g["timestamp"] * 1e-6
    vt, pt = np.interp(te, tg, g["v" + axis]), np.interp(te, tg, g[axis])
    moving = np.flatnonzero(np.abs(vt) > MOVING_SPEED)
    if moving.size == 0:
        raise ValueError(f"{log}: the vehicle never moved on {axis} (|v| > {MOVING_SPEED} m/s)")
    t0 = te[moving[0]]
    w = (te >= t0 + WINDOW[0]) & (te <= t0 + WINDOW[1])
    before = (te > t0 - 3.0) & (te < t0 - 0.5)
    off = float(np.median((pt - e[axis])[before])) if before.any() else 0.0
    return te[w], (pt - e[axis] - off)[w], (vt - e["v" + axis])[w], vt[w]


def _lowpass_of(t, v, wn: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """L(v) and its rate over ``t``: the node's own low-pass (:func:`correct_position`, unit gain, north)."""
    m, st = PositionErrorModel(1.0, wn, zeta), PositionErrorState()
    y, yd = np.empty(t.size), np.empty(t.size)
    for k in range(t.size):
        p, st = correct_position(m, st, float(t[k]), (0.0, 0.0, 0.0), (float(v[k]), 0.0, 0.0))
        y[k], yd[k] = p[0], st.yd[0][0]
    return y, yd


def fit_truth_driven_error(logs, axes: tuple[str, ...] = ("x", "y"),
                           down: PositionErrorModel = PositionErrorModel()) -> TruthDrivenFit:
    """Fit EKF2's horizontal position and velocity error on the ground truth's velocity (see
    :class:`TruthDrivenFit`): the grid over (wn, zeta) of :func:`fit_position_error`, two position terms
    and one velocity term, gains by least squares. What the fake vehicle emulates: it knows its true
    state, not EKF2's velocity, so :func:`fit_position_error`'s model (a response to EKF2's velocity,
    which the node inverts) run on the true velocity would make the node's correction exact by
    construction. ``down``: the model whose ``down_*`` terms are kept (EKF2's vertical error is not
    refitted here).
    """
    from dataclasses import replace

    logs = [logs] if isinstance(logs, (str, Path, ULog)) else list(logs)
    wins = [truth_error_window(log, ax) for log in logs for ax in axes]
    ep = np.concatenate([w[1] for w in wins])
    ev = np.concatenate([w[2] for w in wins])
    grid = [(wn, z) for wn in _WN for z in _ZETA]
    units = {g: [_lowpass_of(w[0], w[3], *g) for w in wins] for g in grid}
    y_of = {g: np.concatenate([u[0] for u in units[g]]) for g in grid}
    yd_of = {g: np.concatenate([u[1] for u in units[g]]) for g in grid}
    best = None
    for i, a in enumerate(grid):
        for b in grid[i + 1:]:
            a_mat = np.column_stack([y_of[a], y_of[b]])
            gains, *_ = np.linalg.lstsq(a_mat, ep, rcond=None)
            rms = float(np.sqrt(np.mean((ep - a_mat @ gains) ** 2)))
            if best is None or rms < best[0]:
                best = (rms, (a, b), gains)
    pos_rms, combo, gains = best
    k = int(np.argmax(np.abs(gains)))
    (wn0, z0), (wn1, z1) = combo[k], combo[1 - k]
    position = replace(down, gain_s=float(min(max(gains[k], 0.0), 1.0)), wn_rad_s=wn0, zeta=z0,
                       slow_gain_s=float(max(min(gains[1 - k], 1.0), -1.0)), slow_wn_rad_s=wn1, slow_zeta=z1)
    vbest = None
    for g in grid:
        a = yd_of[g]
        gain = float(a @ ev / (a @ a))
        rms = float(np.sqrt(np.mean((ev - gain * a) ** 2)))
        if vbest is None or rms < vbest[0]:
            vbest = (rms, gain, g)
    vel_rms, vgain, (vwn, vz) = vbest
    return TruthDrivenFit(position, vgain, vwn, vz, float(np.sqrt(np.mean(ep * ep))), pos_rms,
                          float(np.sqrt(np.mean(ev * ev))), vel_rms)
