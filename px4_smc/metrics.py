"""Performance metrics of the paper: step characteristics, error integrals, PSO score.

Everything here is pure numpy, takes arrays from the caller and does no I/O.
The definitions (and the places where the paper is silent and a choice was
made) are written out in each docstring and collected in ``docs/metrics.md``.

Conventions
-----------
* ``t`` is a 1-D array of sample times in seconds, non-decreasing, measured
  from the start of the run (the scenario's t = 0). Non-finite samples
  (NaN/inf in ``t`` or in the signal) are dropped before any computation.
* Signals are in the caller's units (m for positions, deg or rad for angles;
  see ``docs/metrics.md`` on the yaw unit). Angles must be unwrapped by the
  caller.
* Step characteristics (rise, settling, peak times) are reported relative to
  the time of the reference step ``t_step``.
* A quantity that cannot be computed from the data is ``inf`` when it means
  "longer than the record" (a signal that never rises or never settles) and
  ``nan`` when it is undefined (e.g. a zero-size step). No function raises on
  such data; only malformed input (mismatched shapes, decreasing time)
  raises ``ValueError``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

__all__ = [
    "StepInfo",
    "step_info",
    "ErrorIntegrals",
    "error_integrals",
    "iae",
    "itae",
    "ise",
    "itse",
    "paper_window",
    "axis_metrics",
    "tracking_stats",
    "error_histogram",
    "hold_radius",
    "convergence_time",
    "chattering",
    "moving_mean",
    "best_lag",
    "swing_count",
    "normal_score",
    "ScoreSigmas",
    "ScoreBreakdown",
    "PARTS",
    "CRITERIA",
    "score_criteria",
    "pso_score",
    "json_value",
]

# --------------------------------------------------------------------------- #
# helpers
# --------------------------------------------------------------------------- #


def _as_series(t, *signals):
    """Validate and clean time series.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s], non-decreasing.
    *signals : array_like, shape (n,) or scalar
        Signals sampled at ``t``; scalars are broadcast.

    Returns
    -------
    tuple of ndarray
        ``(t, *signals)`` as float arrays with every sample at which any input
        is non-finite removed.

    Raises
    ------
    ValueError
        If the arrays are not 1-D of equal length or ``t`` decreases.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ValueError(f"t must be 1-D, got shape {t.shape}")
    out = []
    for s in signals:
        a = np.asarray(s, dtype=float)
        if a.ndim == 0:
            a = np.full_like(t, float(a))
        if a.shape != t.shape:
            raise ValueError(f"signal shape {a.shape} does not match t shape {t.shape}")
        out.append(a)
    ok = np.isfinite(t)
    for a in out:
        ok &= np.isfinite(a)
    t = t[ok]
    out = [a[ok] for a in out]
    if t.size > 1 and np.any(np.diff(t) < 0):
        raise ValueError("t must be non-decreasing")
    return (t, *out)


def _interp_at(t, y, tq):
    """Value of the piecewise-linear interpolant of ``(t, y)`` at ``tq`` [s]."""
    return float(np.interp(tq, t, y))


def _from_time(t, y, t_start):
    """Samples at ``t >= t_start``, with an interpolated sample at ``t_start``.

    If ``t_start`` falls strictly between two samples, a sample interpolated at
    ``t_start`` is prepended, so that times measured from ``t_start`` are not
    biased by the sampling grid.
    """
    k = int(np.searchsorted(t, t_start, side="left"))
    ts, ys = t[k:], y[k:]
    if 0 < k < t.size and t[k] > t_start:
        ts = np.concatenate(([t_start], ts))
        ys = np.concatenate(([_interp_at(t, y, t_start)], ys))
    return ts, ys


def _first_crossing(t, g):
    """First time at which ``g`` becomes ``>= 0``, linearly interpolated.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    g : ndarray, shape (n,)
        Signed distance to the level (positive once the level is reached).

    Returns
    -------
    float
        Crossing time [s] (absolute, same base as ``t``); ``t[0]`` if
        ``g[0] >= 0``; ``inf`` if ``g`` never reaches 0.
    """
    idx = np.flatnonzero(g >= 0.0)
    if idx.size == 0:
        return math.inf
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    g0, g1 = g[i - 1], g[i]  # g0 < 0 <= g1
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-g0) / (g1 - g0))


def _time_to_stay_within(t, err, band):
    """First time after which ``|err| <= band`` holds up to the end of the data.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times [s].
    err : ndarray, shape (n,)
        Error signal [any unit].
    band : float or ndarray, shape (n,)
        Non-negative tolerance, same unit as ``err``.

    Returns
    -------
    float
        Absolute time [s]. ``t[0]`` if inside from the first sample on;
        ``inf`` if the last sample is outside the band (not settled within the
        record). Between the last sample outside and the first sample inside,
        ``|err| - band`` is interpolated linearly to place the exit.
    """
    if t.size == 0:
        return math.inf
    g = np.abs(err) - band  # > 0: outside
    outside = np.flatnonzero(g > 0.0)
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    if k == t.size - 1:
        return math.inf
    g0, g1 = float(g[k]), float(g[k + 1])  # g0 > 0 >= g1
    return float(t[k] + (t[k + 1] - t[k]) * g0 / (g0 - g1))


def _trapezoid(y, t):
    """Trapezoidal integral of samples ``y`` over times ``t`` [unit(y) s]."""
    return float(0.5 * np.sum((y[1:] + y[:-1]) * np.diff(t)))


def json_value(x):
    """Map a number to a JSON-safe value.

    Parameters
    ----------
    x : float, int, bool or None
        Value to convert.

    Returns
    -------
    float, int, bool or None
        ``None`` if ``x`` is None or a non-finite float (NaN, +-inf, which
        JSON cannot represent); otherwise ``x`` as a plain Python number.
        Note that ``inf`` (e.g. "never settled") and ``nan`` ("undefined")
        both become ``None``: the distinction is lost in JSON.
    """
    if x is None or isinstance(x, bool):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    return x if math.isfinite(x) else None


# --------------------------------------------------------------------------- #
# step characteristics
# --------------------------------------------------------------------------- #


@dataclass(frozen=True)
class StepInfo:
    """Step-response characteristics (MATLAB ``stepinfo`` definitions).

    Attributes
    ----------
    rise_time : float
        Time [s] from the first crossing of ``rise_limits[0]`` to the first
        crossing of ``rise_limits[1]`` of the change ``y_final - y_initial``;
        ``inf`` if the upper level is never reached, ``nan`` for a zero step.
    settling_time : float
        Time [s] after ``t_step`` from which on ``|y - y_final| <= band *
        |y_final - y_initial|`` holds until the end of the record; ``inf`` if
        the last sample is outside the band, ``nan`` for a zero step.
    settling_min, settling_max : float
        Minimum / maximum of ``y`` [unit of y] once the response has risen
        (samples from the first crossing of the upper rise level on);
        ``nan`` if it never rises.
    overshoot : float
        Overshoot [%] = ``100 * max(0, max(yn) - 1)`` with the normalised
        response ``yn = (y - y_initial) / (y_final - y_initial)``.
    undershoot : float
        Undershoot [%] = ``100 * max(0, -min(yn))``.
    peak : float
        Peak deviation ``max |y - y_initial|`` [unit of y].
    peak_time : float
        Time [s] after ``t_step`` of the (first) sample attaining ``peak``.
    y_initial, y_final : float
        The values [unit of y] the characteristics are relative to.
    t_step : float
        Absolute time [s] of the reference step; all times above are relative
        to it.
    """

    rise_time: float
    settling_time: float
    settling_min: float
    settling_max: float
    overshoot: float
    undershoot: float
    peak: float
    peak_time: float
    y_initial: float
    y_final: float
    t_step: float

    @property
    def osus(self) -> float:
        """``|overshoot| + |undershoot|`` [%], the OsUs criterion of section 2.4.1."""
        return abs(self.overshoot) + abs(self.undershoot)


def step_info(
    t,
    y,
    y_final=None,
    y_initial=None,
    t_step=0.0,
    settling_band=0.02,
    rise_limits=(0.1, 0.9),
) -> StepInfo:
    """Step-response characteristics with MATLAB ``stepinfo`` definitions.

    Only samples at ``t >= t_step`` are used (with a sample interpolated at
    ``t_step`` if it falls between samples). With the normalised response
    ``yn(t) = (y(t) - y_initial) / (y_final - y_initial)`` (so the definitions
    hold unchanged for negative steps such as NED z from 0 to -20 m):

    * rise time: first time ``yn`` reaches ``rise_limits[1]`` minus first time
      it reaches ``rise_limits[0]``; each crossing linearly interpolated
      between the two samples around it;
    * settling time: first time ``T`` (minus ``t_step``) such that
      ``|y(t) - y_final| <= settling_band * |y_final - y_initial|`` for all
      ``t >= T`` in the record, the exit from the band interpolated linearly.
      This is MATLAB's ``SettlingTime`` (not its ``TransientTime``, whose band
      is relative to the peak error);
    * settling min / max: min / max of ``y`` from the upper rise crossing on;
    * overshoot [%]: ``100 * max(0, max(yn) - 1)``;
    * undershoot [%]: ``100 * max(0, -min(yn))``;
    * peak: ``max |y - y_initial|``; peak time: time of that sample (not
      interpolated; at 1 kHz the error is at most 0.5 ms).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] since the start of the run, non-decreasing.
    y : array_like, shape (n,)
        Response [any unit, e.g. m or deg].
    y_final : float, optional
        Steady-state (target) value [unit of y]. Default: the last sample of
        ``y`` (as MATLAB). For tracking, pass the reference after the step.
    y_initial : float, optional
        Value before the step [unit of y]. Default: ``y`` interpolated at
        ``t_step`` (MATLAB uses 0; the value at the step is the meaningful
        offset for a flight that does not start at 0).
    t_step : float, optional
        Absolute time [s] at which the reference steps; times are reported
        relative to it. Default 0.
    settling_band : float, optional
        Settling band as a fraction of ``|y_final - y_initial|`` [-].
        Default 0.02 (2 %).
    rise_limits : tuple of float, optional
        Lower and upper rise levels as fractions of the change [-].
        Default (0.1, 0.9).

    Returns
    -------
    StepInfo
        See :class:`StepInfo`. Never raises for signals that do not rise or
        settle: those give ``inf`` times. A zero step
        (``y_final == y_initial``) or fewer than two samples after ``t_step``
        give ``nan`` for everything relative to the step size.

    Raises
    ------
    ValueError
        If ``t`` and ``y`` have different lengths, ``t`` decreases, or the
        band / limits are out of range.
    """
    lo, hi = float(rise_limits[0]), float(rise_limits[1])
    if not 0.0 <= lo < hi:
        raise ValueError(f"rise_limits must satisfy 0 <= lower < upper, got {rise_limits}")
    if not settling_band >= 0.0:
        raise ValueError(f"settling_band must be >= 0, got {settling_band}")
    t, y = _as_series(t, y)
    t_step = float(t_step)
    nan = math.nan
    ts, ys = _from_time(t, y, t_step)

    if ts.size == 0:
        yi = nan if y_initial is None else float(y_initial)
        yf = nan if y_final is None else float(y_final)
        return StepInfo(nan, nan, nan, nan, nan, nan, nan, nan, yi, yf, t_step)

    yi = _interp_at(t, y, t_step) if y_initial is None else float(y_initial)
    yf = float(y[-1]) if y_final is None else float(y_final)

    dev = np.abs(ys - yi)
    ipk = int(np.argmax(dev))
    peak, peak_time = float(dev[ipk]), float(ts[ipk] - t_step)

    change = yf - yi
    if ts.size < 2 or change == 0.0 or not math.isfinite(change):
        return StepInfo(nan, nan, nan, nan, nan, nan, peak, peak_time, yi, yf, t_step)

    yn = (ys - yi) / change
    overshoot = 100.0 * max(0.0, float(np.max(yn)) - 1.0)
    undershoot = 100.0 * max(0.0, -float(np.min(yn)))

    t_lo = _first_crossing(ts, yn - lo)
    t_hi = _first_crossing(ts, yn - hi)
    if math.isinf(t_hi):
        rise_time, smin, smax = math.inf, nan, nan
    else:
        rise_time = t_hi - t_lo
        risen = ys[ts >= t_hi]
        if risen.size == 0:  # crossing interpolated after the last sample: impossible
            risen = ys[-1:]
        smin, smax = float(np.min(risen)), float(np.max(risen))

    t_settle = _time_to_stay_within(ts, ys - yf, settling_band * abs(change))
    settling_time = t_settle - t_step

    return StepInfo(
        rise_time=float(rise_time),
        settling_time=float(settling_time),
        settling_min=smin,
        settling_max=smax,
        overshoot=overshoot,
        undershoot=undershoot,
        peak=peak,
        peak_time=peak_time,
        y_initial=yi,
        y_final=yf,
        t_step=t_step,
    )


# --------------------------------------------------------------------------- #
# error integrals
# --------------------------------------------------------------------------- #


@dataclass(frozen=True)
class ErrorIntegrals:
    """Error integrals over a time window.

    Attributes
    ----------
    iae : float
        ``int |e| dt`` [unit(e) s].
    itae : float
        ``int t |e| dt`` [unit(e) s^2], ``t`` the absolute time of the run.
    ise : float
        ``int e^2 dt`` [unit(e)^2 s].
    itse : float
        ``int t e^2 dt`` [unit(e)^2 s^2].
    t0, t1 : float
        Window actually integrated over [s] (after clipping to the data).
    t0_requested, t1_requested : float
        Window asked for [s].
    clipped : bool
        True if the requested window extended beyond the data (or was empty
        or non-finite), so ``[t0, t1]`` is shorter than requested.
    """

    iae: float
    itae: float
    ise: float
    itse: float
    t0: float
    t1: float
    t0_requested: float
    t1_requested: float
    clipped: bool

    @property
    def mean_time(self) -> float:
        """``itae / iae`` [s]: the |e|-weighted mean time, always within [t0, t1]."""
        return self.itae / self.iae if self.iae > 0 else math.nan


def _window_samples(t, e, t0, t1):
    """Samples of ``e`` on ``[t0, t1]`` with interpolated end points."""
    inside = (t > t0) & (t < t1)
    tw = np.concatenate(([t0], t[inside], [t1]))
    ew = np.concatenate(([_interp_at(t, e, t0)], e[inside], [_interp_at(t, e, t1)]))
    return tw, ew


def error_integrals(t, e, t0, t1) -> ErrorIntegrals:
    """IAE, ITAE, ISE and ITSE of an error signal over ``[t0, t1]``.

    ``IAE = int |e| dt``, ``ITAE = int t |e| dt``, ``ISE = int e^2 dt``,
    ``ITSE = int t e^2 dt``, each by the trapezoidal rule on the samples inside
    the window plus samples linearly interpolated at ``t0`` and ``t1``.

    The time weight is the absolute time ``t`` of the run, not ``t - t0``:
    ``ITAE / IAE`` is the |e|-weighted mean of the weight over the window, so
    with ``t - t0`` it could never exceed the 10 s window length, whereas the
    paper's Table 10 ratios are 48-55 s (x, y), 30-32 s (z) and 63 s (yaw).
    (They lie 10-28 s after the scenario's windows, and no single clock offset
    fits all four axes: see ``docs/metrics.md``.)

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] since the start of the run, non-decreasing.
    e : array_like, shape (n,)
        Error [any unit], e.g. ``y - ref``.
    t0, t1 : float
        Window [s], absolute times. Clipped to ``[t[0], t[-1]]``.

    Returns
    -------
    ErrorIntegrals
        The four integrals and the window used. If the clipped window is empty
        or ``t0``/``t1`` are not finite, the integrals are ``nan`` and
        ``clipped`` is True.
    """
    t, e = _as_series(t, e)
    t0r, t1r = float(t0), float(t1)
    nan = math.nan
    if t.size < 2 or not (math.isfinite(t0r) and math.isfinite(t1r)):
        return ErrorIntegrals(nan, nan, nan, nan, nan, nan, t0r, t1r, True)
    a, b = max(t0r, float(t[0])), min(t1r, float(t[-1]))
    clipped = (a != t0r) or (b != t1r)
    if not b > a:
        return ErrorIntegrals(nan, nan, nan, nan, a, b, t0r, t1r, True)
    tw, ew = _window_samples(t, e, a, b)
    ae, se = np.abs(ew), ew * ew
    return ErrorIntegrals(
        iae=_trapezoid(ae, tw),
        itae=_trapezoid(tw * ae, tw),
        ise=_trapezoid(se, tw),
        itse=_trapezoid(tw * se, tw),
        t0=a,
        t1=b,
        t0_requested=t0r,
        t1_requested=t1r,
        clipped=bool(clipped),
    )


def iae(t, e, t0, t1) -> float:
    """Integral of absolute error ``int_{t0}^{t1} |e| dt`` [unit(e) s].

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    e : array_like, shape (n,)
        Error [any unit].
    t0, t1 : float
        Window [s], clipped to the data (see :func:`error_integrals`).

    Returns
    -------
    float
        IAE [unit(e) s]; ``nan`` if the window is empty.
    """
    return error_integrals(t, e, t0, t1).iae


def itae(t, e, t0, t1) -> float:
    """Integral of time-weighted absolute error ``int_{t0}^{t1} t |e| dt`` [unit(e) s^2].

    The weight ``t`` is the absolute time of the run (see :func:`error_integrals`).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] since the start of the run.
    e : array_like, shape (n,)
        Error [any unit].
    t0, t1 : float
        Window [s], clipped to the data.

    Returns
    -------
    float
        ITAE [unit(e) s^2]; ``nan`` if the window is empty.
    """
    return error_integrals(t, e, t0, t1).itae


def ise(t, e, t0, t1) -> float:
    """Integral of squared error ``int_{t0}^{t1} e^2 dt`` [unit(e)^2 s].

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    e : array_like, shape (n,)
        Error [any unit].
    t0, t1 : float
        Window [s], clipped to the data.

    Returns
    -------
    float
        ISE [unit(e)^2 s]; ``nan`` if the window is empty.
    """
    return error_integrals(t, e, t0, t1).ise


def itse(t, e, t0, t1) -> float:
    """Integral of time-weighted squared error ``int_{t0}^{t1} t e^2 dt`` [unit(e)^2 s^2].

    The weight ``t`` is the absolute time of the run (see :func:`error_integrals`).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] since the start of the run.
    e : array_like, shape (n,)
        Error [any unit].
    t0, t1 : float
        Window [s], clipped to the data.

    Returns
    -------
    float
        ITSE [unit(e)^2 s^2]; ``nan`` if the window is empty.
    """
    return error_integrals(t, e, t0, t1).itse


def paper_window(ts, t_step, duration=10.0):
    """Integration window of section 3.1: from 2 Ts for 10 s, counted from the step.

    Returns ``(t_step + 2 ts, t_step + 2 ts + duration)``.

    Why from the step: Ts is a duration measured from the step (stepinfo
    reports it so), and in the step scenario the references step at 5 s (z),
    15 s (x, y) and 40 s (yaw). Counted from t = 0, the x window of the SMC
    (Ts = 2.22 s) would be [4.4, 14.4] s, which ends before the x step
    happens, and the yaw window would lie entirely in the hover before the
    yaw step: the error would be zero and the metrics meaningless. Hence
    ``2 Ts`` is an offset after ``t_step``, i.e. the window starts once the
    response has been settled for as long again as it took to settle.

    Parameters
    ----------
    ts : float
        Settling time [s], relative to the step (``StepInfo.settling_time``).
    t_step : float
        Absolute time of the step [s].
    duration : float, optional
        Window length [s]. Default 10 (the paper's).

    Returns
    -------
    tuple of float
        ``(t0, t1)`` absolute times [s]. ``(nan, nan)`` if ``ts`` is not
        finite (the response never settled, so the paper's window does not
        exist); :func:`error_integrals` then returns ``nan`` integrals.
        Clipping to the data is done by :func:`error_integrals`.
    """
    ts = float(ts)
    if not math.isfinite(ts):
        return (math.nan, math.nan)
    t0 = float(t_step) + 2.0 * ts
    return (t0, t0 + float(duration))


# --------------------------------------------------------------------------- #
# one axis of a step scenario
# --------------------------------------------------------------------------- #


def axis_metrics(
    t,
    y,
    ref,
    t_step,
    settling_band=0.02,
    rise_limits=(0.1, 0.9),
    window_s=10.0,
    y_initial=None,
) -> dict:
    """Table 10 metrics of one axis for a single reference step, JSON-ready.

    The step is taken from the reference: ``y_final`` is the last reference
    sample and ``y_initial`` the last reference sample before ``t_step``; if
    the record has no sample before ``t_step`` (a flight whose setpoint is
    the target from the first sample, as in the PSO flights), ``y_initial``
    is the response at ``t_step``, i.e. where the vehicle starts. So ``ref``
    must hold one step (slice multi-step records first). Overshoot and settling are thus relative
    to the commanded change, not to where the vehicle happened to end up. The
    error ``e = y - ref`` is integrated over :func:`paper_window`
    ``(Ts, t_step)``, clipped to the data.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s] since the start of the run.
    y : array_like, shape (n,)
        Measured response [m for positions, deg or rad for yaw, unwrapped].
    ref : array_like, shape (n,) or float
        Reference [unit of y], sampled at ``t``.
    t_step : float
        Absolute time of the reference step [s].
    settling_band : float, optional
        Settling band, fraction of the step size [-]. Default 0.02.
    rise_limits : tuple of float, optional
        Rise levels, fractions of the step size [-]. Default (0.1, 0.9).
    window_s : float, optional
        Length of the integration window [s]. Default 10.
    y_initial : float, optional
        Value before the step [unit of y], overriding the rule above.

    Returns
    -------
    dict
        ``overshoot_pct`` [%], ``undershoot_pct`` [%], ``settling_time_s`` [s],
        ``rise_time_s`` [s], ``iae`` [unit s], ``itae`` [unit s^2],
        ``ise`` [unit^2 s], ``itse`` [unit^2 s^2], ``window_t0_s`` and
        ``window_t1_s`` [s, absolute, as integrated] and ``window_clipped``
        (bool). Non-finite values (``inf`` = never rose / settled, ``nan`` =
        undefined, e.g. integrals when Ts is infinite) are ``None`` so that
        the dict serialises to strict JSON.
    """
    t, y, ref = _as_series(t, y, ref)
    t_step = float(t_step)
    before = np.flatnonzero(t < t_step)
    if ref.size == 0:
        y_initial = y_final = math.nan
    else:
        if y_initial is None:
            y_initial = float(ref[before[-1]]) if before.size else _interp_at(t, y, t_step)
        y_final = float(ref[-1])
    info = step_info(
        t,
        y,
        y_final=y_final,
        y_initial=y_initial,
        t_step=t_step,
        settling_band=settling_band,
        rise_limits=rise_limits,
    )
    w0, w1 = paper_window(info.settling_time, t_step, window_s)
    ints = error_integrals(t, y - ref, w0, w1)
    out = {
        "overshoot_pct": info.overshoot,
        "undershoot_pct": info.undershoot,
        "settling_time_s": info.settling_time,
        "rise_time_s": info.rise_time,
        "iae": ints.iae,
        "itae": ints.itae,
        "ise": ints.ise,
        "itse": ints.itse,
        "window_t0_s": ints.t0,
        "window_t1_s": ints.t1,
        "window_clipped": ints.clipped,
    }
    return {k: json_value(v) for k, v in out.items()}


# --------------------------------------------------------------------------- #
# continuous references, holds, observers
# --------------------------------------------------------------------------- #


def tracking_stats(e) -> dict:
    """Summary statistics of a tracking error (ramps, flower trajectory).

    Parameters
    ----------
    e : array_like
        Tracking error samples [any unit], e.g. ``y - ref``; non-finite
        samples are ignored. Samples are weighted equally, so ``e`` should be
        uniformly sampled in time.

    Returns
    -------
    dict
        ``min``, ``max``, ``mean``, ``rms``, ``p05``, ``p95`` (5th / 95th
        percentile, linear interpolation), all [unit of e], and ``n`` (number
        of finite samples). With no finite sample the statistics are ``None``
        (JSON-ready, like :func:`axis_metrics`).
    """
    e = np.asarray(e, dtype=float).ravel()
    e = e[np.isfinite(e)]
    if e.size == 0:
        return {k: None for k in ("min", "max", "mean", "rms", "p05", "p95")} | {"n": 0}
    p05, p95 = np.percentile(e, [5.0, 95.0])
    return {
        "min": float(e.min()),
        "max": float(e.max()),
        "mean": float(e.mean()),
        "rms": float(np.sqrt(np.mean(e * e))),
        "p05": float(p05),
        "p95": float(p95),
        "n": int(e.size),
    }


def error_histogram(e, bins=50, range=None):
    """Histogram of a tracking error (Figures 15, 17, 18).

    Parameters
    ----------
    e : array_like
        Error samples [any unit]; non-finite samples are ignored.
    bins : int or array_like, optional
        Number of equal-width bins, or the bin edges [unit of e] (use the same
        edges for the controllers being compared). Default 50.
    range : tuple of float, optional
        ``(lo, hi)`` [unit of e] when ``bins`` is an int; default the data
        range.

    Returns
    -------
    counts : ndarray of int, shape (nbins,)
        Number of samples per bin.
    edges : ndarray of float, shape (nbins + 1,)
        Bin edges [unit of e], as :func:`numpy.histogram`.
    """
    e = np.asarray(e, dtype=float).ravel()
    e = e[np.isfinite(e)]
    counts, edges = np.histogram(e, bins=bins, range=range)
    return counts, edges


def hold_radius(t, x, y, x0, y0, t0, t1) -> float:
    """Largest horizontal distance from a hold point within a time window.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    x, y : array_like, shape (n,)
        Horizontal position [m] (NED north, east).
    x0, y0 : float
        Hold point [m].
    t0, t1 : float
        Window [s], absolute, inclusive.

    Returns
    -------
    float
        ``max sqrt((x - x0)^2 + (y - y0)^2)`` over the samples with
        ``t0 <= t <= t1`` [m]; ``nan`` if the window holds no sample.
    """
    t, x, y = _as_series(t, x, y)
    m = (t >= t0) & (t <= t1)
    if not np.any(m):
        return math.nan
    return float(np.max(np.hypot(x[m] - x0, y[m] - y0)))


def convergence_time(t, estimate, truth, t_start, tol=0.05, atol=0.0) -> float:
    """Time for an estimate to converge to the truth for good (observer convergence).

    The estimate has converged at the first time ``T >= t_start`` such that
    ``|estimate - truth| <= max(tol * |truth|, atol)`` for all later samples;
    the exit from the band is linearly interpolated, as for the settling time.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    estimate : array_like, shape (n,)
        Estimated quantity, e.g. the DOB's disturbance estimate [m/s^2].
    truth : array_like, shape (n,) or float
        True value [unit of estimate].
    t_start : float
        Absolute time [s] from which convergence is measured (e.g. the onset
        of the disturbance).
    tol : float, optional
        Relative tolerance [-]. Default 0.05.
    atol : float, optional
        Absolute tolerance floor [unit of estimate], needed when ``truth`` is
        0. Default 0.

    Returns
    -------
    float
        ``T - t_start`` [s]; 0 if within the band from ``t_start`` on; ``inf``
        if the last sample is outside the band or there is no sample after
        ``t_start``.
    """
    t, est, tru = _as_series(t, estimate, truth)
    t_start = float(t_start)
    if t.size == 0:
        return math.inf
    ts, err = _from_time(t, est - tru, t_start)
    _, tr = _from_time(t, tru, t_start)
    band = np.maximum(tol * np.abs(tr), atol)
    return _time_to_stay_within(ts, err, band) - t_start


def chattering(t, tilt_cmd, tau, tau_lo, tau_hi, tilt_limit_deg=None, rtol=1e-9) -> dict:
    """How much the commands move, and how long they sit at a limit (a chattering measure).

    Parameters
    ----------
    t : array_like, shape (n,)
        Control-step times [s], uniformly sampled.
    tilt_cmd : array_like, shape (n, 2)
        The outer law's commanded roll and pitch, des_phi and des_theta [rad].
    tau : array_like, shape (n, 4)
        The applied virtual controls [tau_T, tau_P, tau_R, tau_Y] [-].
    tau_lo, tau_hi : array_like, shape (4,)
        Their limits (section 2.1).
    tilt_limit_deg : float, optional
        The law's tilt limit [deg] (None: the tilt is not checked against a limit).
    rtol : float
        A value within ``rtol`` of the range width of its limit is at the limit.

    Returns
    -------
    dict
        ``tilt_cmd_total_variation_deg_s``: the length of the path of the commanded tilt
        vector, sum over steps of ``hypot(d des_phi, d des_theta)`` [deg], divided by the
        record's duration ``t[-1] - t[0]`` [deg/s];
        ``tau_total_variation_per_s``: sum over the four channels and the steps of
        ``|d tau|``, divided by the duration [1/s];
        ``time_at_limit_share``: the share of samples at which any tau is at its limit or the
        commanded tilt ``arccos(cos des_phi cos des_theta)`` is at ``tilt_limit_deg`` [-].
        All ``None`` with fewer than two finite samples.
    """
    t = np.asarray(t, dtype=float)
    tilt = np.asarray(tilt_cmd, dtype=float).reshape(-1, 2)
    tau = np.asarray(tau, dtype=float).reshape(-1, 4)
    if not (t.shape[0] == tilt.shape[0] == tau.shape[0]):
        raise ValueError(f"chattering: t, tilt_cmd and tau differ in length ({t.shape[0]}, {tilt.shape[0]}, "
                         f"{tau.shape[0]})")
    ok = np.isfinite(t) & np.all(np.isfinite(tilt), axis=1) & np.all(np.isfinite(tau), axis=1)
    t, tilt, tau = t[ok], tilt[ok], tau[ok]
    keys = ("tilt_cmd_total_variation_deg_s", "tau_total_variation_per_s", "time_at_limit_share")
    if t.size < 2 or not t[-1] > t[0]:
        return dict.fromkeys(keys)
    if np.any(np.diff(t) < 0):
        raise ValueError("chattering: t must be non-decreasing")
    duration = float(t[-1] - t[0])
    d = np.diff(np.degrees(tilt), axis=0)
    tv_tilt = float(np.sum(np.hypot(d[:, 0], d[:, 1])))
    tv_tau = float(np.sum(np.abs(np.diff(tau, axis=0))))
    lo, hi = np.asarray(tau_lo, dtype=float), np.asarray(tau_hi, dtype=float)
    tol = rtol * (hi - lo)
    at = np.any((tau <= lo + tol) | (tau >= hi - tol), axis=1)
    if tilt_limit_deg is not None:
        tilt_deg = np.degrees(np.arccos(np.clip(np.cos(tilt[:, 0]) * np.cos(tilt[:, 1]), -1.0, 1.0)))
        at |= tilt_deg >= float(tilt_limit_deg) * (1.0 - 1e-6)
    return {keys[0]: tv_tilt / duration, keys[1]: tv_tau / duration, keys[2]: float(np.mean(at))}


# --------------------------------------------------------------------------- #
# PSO score, eq. (45) and Table 6
# --------------------------------------------------------------------------- #

PARTS = ("xy", "z", "yaw")
"""Parameter groups scored separately (section 2.4.1)."""

CRITERIA = ("itae", "ts", "osus")
"""Criteria of section 2.4.1: ITAE, settling time Ts [s], OsUs [%]."""


def moving_mean(t, y, window_s):
    """Centred moving mean of ``y`` over ``window_s`` [s] (uniform sampling of ``t`` assumed).

    Near the ends the window is cut to the data, so the output has the length of ``y``.
    """
    t, y = _as_series(t, y)
    if t.size < 2:
        return y.copy()
    n = max(1, int(round(window_s / float(np.median(np.diff(t))))))
    c = np.concatenate(([0.0], np.cumsum(y)))
    i = np.arange(y.size)
    lo = np.clip(i - n // 2, 0, y.size)
    hi = np.clip(i - n // 2 + n, 0, y.size)
    return (c[hi] - c[lo]) / (hi - lo)


def best_lag(t, y, ref, max_lag_s=3.0, resolution_s=0.01) -> float:
    """Delay [s] by which ``y`` follows ``ref``: the lag of their cross-correlation peak.

    The lag ``tau`` in ``[-max_lag_s, max_lag_s]`` (grid ``resolution_s``) that
    maximises the correlation coefficient of ``y(t)`` and ``ref(t - tau)`` over
    the samples where ``t - tau`` lies in the record (``ref`` interpolated
    linearly): normalised, so an amplitude error is no lag. Positive: ``y``
    lags ``ref``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    y, ref : array_like, shape (n,)
        Response and reference [same unit].
    max_lag_s, resolution_s : float, optional
        Search range and grid [s].

    Returns
    -------
    float
        The lag [s]; NaN with fewer than three samples or a constant signal.
    """
    t, y, ref = _as_series(t, y, ref)
    if t.size < 3:
        return math.nan
    lags = np.arange(-max_lag_s, max_lag_s + 0.5 * resolution_s, resolution_s)
    corr = np.full(lags.size, -np.inf)
    for k, tau in enumerate(lags):
        ok = (t - tau >= t[0]) & (t - tau <= t[-1])
        if ok.sum() >= 3:
            a = y[ok] - np.mean(y[ok])
            b = np.interp(t[ok] - tau, t, ref)
            b = b - np.mean(b)
            den = math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
            if den > 0:
                corr[k] = float(np.dot(a, b)) / den
    if not np.isfinite(corr).any():
        return math.nan
    return round(float(lags[int(np.argmax(corr))]), 9) + 0.0  # on the grid (arange leaves 1e-14s)


def swing_count(e, band) -> int:
    """How many times ``e`` swings from below ``-band`` to above ``+band`` about its mean, or back.

    An oscillation around a reference (the error changing sign) counted with a
    hysteresis of ``band`` [unit of e], so that noise inside the band is not an
    oscillation.
    """
    e = np.asarray(e, dtype=float)
    e = e[np.isfinite(e)]
    if e.size == 0:
        return 0
    e = e - float(np.mean(e))
    side = 0
    n = 0
    for v in e:
        s = 1 if v > band else (-1 if v < -band else 0)
        if s and s != side:
            n += side != 0
            side = s
    return n


def normal_score(x, sigma):
    """Score of eq. (45): ``100 / (sigma sqrt(2 pi)) exp(-x^2 / (2 sigma^2))``.

    Parameters
    ----------
    x : float or array_like
        Criterion value [unit of the criterion: ITAE in unit s^2, Ts in s,
        OsUs in %].
    sigma : float
        Width [same unit as x], > 0 (Table 6).

    Returns
    -------
    float or ndarray
        Score [-]; its maximum, at ``x = 0``, is ``100 / (sigma sqrt(2 pi))``.
        Non-finite ``x`` (a flight that never settled, or failed) scores 0,
        the worst score, never NaN.

    Raises
    ------
    ValueError
        If ``sigma`` is not a positive finite number.
    """
    sigma = float(sigma)
    if not (sigma > 0.0 and math.isfinite(sigma)):
        raise ValueError(f"sigma must be positive and finite, got {sigma}")
    xa = np.asarray(x, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        s = 100.0 / (sigma * math.sqrt(2.0 * math.pi)) * np.exp(-(xa * xa) / (2.0 * sigma * sigma))
    s = np.where(np.isfinite(xa), s, 0.0)
    return float(s) if s.ndim == 0 else s


@dataclass(frozen=True)
class ScoreSigmas:
    """Widths sigma of eq. (45), Table 6, one per part and criterion.

    Attributes
    ----------
    itae_xy, itae_z, itae_yaw : float
        ITAE widths [unit s^2]: 18, 36, 3.
    osus_xy, osus_z, osus_yaw : float
        OsUs widths [%]: 15, 0.5, 15.
    ts_xy, ts_z, ts_yaw : float
        Settling-time widths [s]: 25, 4, 19.
    """

    itae_xy: float = 18.0
    itae_z: float = 36.0
    itae_yaw: float = 3.0
    osus_xy: float = 15.0
    osus_z: float = 0.5
    osus_yaw: float = 15.0
    ts_xy: float = 25.0
    ts_z: float = 4.0
    ts_yaw: float = 19.0

    def sigma(self, part: str, criterion: str) -> float:
        """Width for ``part`` in :data:`PARTS` and ``criterion`` in :data:`CRITERIA`.

        Parameters
        ----------
        part : str
            "xy", "z" or "yaw".
        criterion : str
            "itae", "ts" or "osus".

        Returns
        -------
        float
            Sigma [unit of the criterion].
        """
        if part not in PARTS or criterion not in CRITERIA:
            raise KeyError(f"unknown part/criterion {part!r}/{criterion!r}")
        return float(getattr(self, f"{criterion}_{part}"))


@dataclass(frozen=True)
class ScoreBreakdown:
    """PSO score of one flight, broken down by part and criterion.

    Attributes
    ----------
    scores : dict
        ``scores[part][criterion]`` = :func:`normal_score` of that criterion [-].
    part_totals : dict
        ``part_totals[part]`` = sum of the three criterion scores of the part [-].
    total : float
        Sum of ``part_totals`` [-]; higher is better; always finite.
    criteria : dict
        The criterion values scored, ``criteria[part][criterion]``.
    """

    scores: dict = field(default_factory=dict)
    part_totals: dict = field(default_factory=dict)
    total: float = 0.0
    criteria: dict = field(default_factory=dict)


def _num(v):
    return math.nan if v is None else float(v)


def score_criteria(x: Mapping, y: Mapping, z: Mapping, yaw: Mapping) -> dict:
    """Criteria per part from per-axis :func:`axis_metrics` dicts.

    ``ITAE = itae``, ``Ts = settling_time_s``, ``OsUs = |overshoot_pct| +
    |undershoot_pct|``. For the x+y part each criterion is the sum of the x
    and y values (Table 6 labels the part "x+y"; the sum also keeps the part
    from hiding a bad axis behind a good one, which a mean would halve and a
    max would ignore). ``None`` (never settled, undefined) becomes ``nan``,
    which :func:`pso_score` scores 0.

    Parameters
    ----------
    x, y, z, yaw : Mapping
        Per-axis metrics with keys ``itae``, ``settling_time_s``,
        ``overshoot_pct``, ``undershoot_pct``.

    Returns
    -------
    dict
        ``{"xy": {"itae", "ts", "osus"}, "z": {...}, "yaw": {...}}`` in the
        axes' units (ITAE [unit s^2], Ts [s], OsUs [%]).
    """

    def one(m):
        return {
            "itae": _num(m.get("itae")),
            "ts": _num(m.get("settling_time_s")),
            "osus": abs(_num(m.get("overshoot_pct"))) + abs(_num(m.get("undershoot_pct"))),
        }

    cx, cy = one(x), one(y)
    return {
        "xy": {c: cx[c] + cy[c] for c in CRITERIA},
        "z": one(z),
        "yaw": one(yaw),
    }


def pso_score(criteria_per_part: Mapping, sigmas: ScoreSigmas = ScoreSigmas()) -> ScoreBreakdown:
    """Total PSO score of a flight: eq. (45) summed over criteria and parts.

    ``total = sum_{part in xy, z, yaw} sum_{c in ITAE, Ts, OsUs}
    normal_score(criteria[part][c], sigma[part, c])``. The paper gives the
    per-criterion formula and says each part has its own scoring system; it
    does not say how they are combined. Summing with equal weights is the
    simplest reading consistent with "a total score" that PSO maximises.
    Taken literally, eq. (45)'s ``1/sigma`` factor makes the best attainable
    score differ between criteria (79.8 for OsUs_z with sigma 0.5, 1.6 for
    Ts_xy with sigma 25), so the total weights the narrow criteria most.

    A missing or non-finite criterion (never settled, failed flight) scores 0,
    the worst value, so the total is always finite.

    Parameters
    ----------
    criteria_per_part : Mapping
        ``{part: {criterion: value}}`` with parts "xy", "z", "yaw" and
        criteria "itae" [unit s^2], "ts" [s], "osus" [%] (see
        :func:`score_criteria`; for "xy" the sums of the x and y values).
    sigmas : ScoreSigmas, optional
        Widths; default Table 6.

    Returns
    -------
    ScoreBreakdown
        Per-criterion scores, per-part sums and the total [-].
    """
    scores, totals, crit = {}, {}, {}
    for part in PARTS:
        values = criteria_per_part.get(part, {}) or {}
        scores[part], crit[part] = {}, {}
        for c in CRITERIA:
            v = _num(values.get(c))
            crit[part][c] = v
            scores[part][c] = float(normal_score(v, sigmas.sigma(part, c)))
        totals[part] = float(sum(scores[part].values()))
    return ScoreBreakdown(scores=scores, part_totals=totals, total=float(sum(totals.values())), criteria=crit)
