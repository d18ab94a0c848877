"""Tests of px4_smc.metrics against closed forms.

Reference responses are sampled at 1 kHz, like the in-process simulation.
"""

import json
import math

import numpy as np
import pytest

from px4_smc.metrics import (
    CRITERIA,
    PARTS,
    ScoreSigmas,
    axis_metrics,
    convergence_time,
    error_histogram,
    error_integrals,
    hold_radius,
    iae,
    ise,
    itae,
    itse,
    json_value,
    normal_score,
    paper_window,
    pso_score,
    score_criteria,
    step_info,
    tracking_stats,
)

DT = 1e-3
T = np.arange(0.0, 15.0 + DT / 2, DT)

# second-order underdamped step response
ZETA, WN = 0.5, 3.0
WD = WN * math.sqrt(1.0 - ZETA**2)
PHI = math.acos(ZETA)
MP = math.exp(-math.pi * ZETA / math.sqrt(1.0 - ZETA**2))
TAU = 0.5


def second_order(t):
    t = np.asarray(t, dtype=float)
    return 1.0 - np.exp(-ZETA * WN * t) / math.sqrt(1.0 - ZETA**2) * np.sin(WD * t + PHI)


def first_order(t):
    return 1.0 - np.exp(-np.asarray(t, dtype=float) / TAU)


def bisect(f, a, b, tol=1e-13):
    """Root of f on [a, b] (f(a), f(b) of opposite signs)."""
    fa = f(a)
    assert fa * f(b) < 0
    while b - a > tol:
        m = 0.5 * (a + b)
        fm = f(m)
        if fa * fm <= 0:
            b = m
        else:
            a, fa = m, fm
    return 0.5 * (a + b)


def exact_second_order_settling(band=0.02):
    """Settling time of second_order by brute force under the envelope.

    For t >= T_env the envelope exp(-zeta wn t)/sqrt(1-zeta^2) is below the
    band, so the last exit lies before T_env; scan a fine grid over the two
    periods before it and refine the last exit by bisection.
    """
    t_env = -math.log(band * math.sqrt(1.0 - ZETA**2)) / (ZETA * WN)
    tt = np.arange(t_env - 4.0 * math.pi / WD, t_env, 1e-6)
    out = np.flatnonzero(np.abs(second_order(tt) - 1.0) > band)
    k = out[-1]
    return bisect(lambda s: abs(float(second_order(s)) - 1.0) - band, tt[k], tt[k + 1]), t_env


# --------------------------------------------------------------------------- #
# step_info
# --------------------------------------------------------------------------- #


def test_second_order_closed_form():
    info = step_info(T, second_order(T), y_final=1.0, y_initial=0.0)
    tp = math.pi / WD
    assert info.overshoot == pytest.approx(100.0 * MP, abs=1e-4)
    assert info.undershoot == pytest.approx(0.0, abs=1e-12)  # y(0) rounds to -2e-16
    assert info.peak == pytest.approx(1.0 + MP, abs=1e-6)
    assert info.peak_time == pytest.approx(tp, abs=DT / 2 + 1e-12)
    assert info.settling_max == pytest.approx(1.0 + MP, abs=1e-6)
    # once risen, the minimum is the first sample past the 90 % crossing
    assert 0.9 <= info.settling_min < 0.9 + 2 * WN * DT

    t10 = bisect(lambda s: float(second_order(s)) - 0.1, 0.0, tp)
    t90 = bisect(lambda s: float(second_order(s)) - 0.9, 0.0, tp)
    assert info.rise_time == pytest.approx(t90 - t10, abs=1e-6)

    ts_exact, t_env = exact_second_order_settling()
    assert t_env - math.pi / WD < ts_exact < t_env
    assert info.settling_time == pytest.approx(ts_exact, abs=1e-6)


def test_first_order_closed_form():
    info = step_info(T, first_order(T), y_final=1.0, y_initial=0.0)
    assert info.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-6)
    assert info.settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-6)
    assert info.overshoot == 0.0
    assert info.undershoot == 0.0
    assert info.osus == 0.0


def test_band_and_limits_options():
    info = step_info(T, first_order(T), 1.0, 0.0, settling_band=0.05, rise_limits=(0.05, 0.95))
    assert info.settling_time == pytest.approx(TAU * math.log(20.0), abs=1e-6)
    assert info.rise_time == pytest.approx(TAU * math.log(19.0), abs=1e-6)


def test_defaults_final_is_last_sample_initial_is_value_at_step():
    y = 3.0 + 2.0 * first_order(T)
    info = step_info(T, y)
    assert info.y_initial == pytest.approx(3.0)
    assert info.y_final == pytest.approx(y[-1])
    assert info.rise_time == pytest.approx(TAU * math.log(9.0), abs=1e-4)


def test_undershoot_closed_form():
    # y = 1 - (1 + 3t) e^-t dips to 1 - 3 e^(-2/3) at t = 2/3, never exceeds 1
    y = 1.0 - (1.0 + 3.0 * T) * np.exp(-T)
    info = step_info(T, y, 1.0, 0.0)
    assert info.undershoot == pytest.approx(100.0 * (3.0 * math.exp(-2.0 / 3.0) - 1.0), abs=1e-4)
    assert info.overshoot == 0.0
    assert info.osus == pytest.approx(info.undershoot)


@pytest.mark.parametrize("shape", [second_order, first_order, lambda t: 1.0 - (1.0 + 3.0 * t) * np.exp(-t)])
def test_negative_step_mirrors_positive(shape):
    pos = step_info(T, shape(T), y_final=1.0, y_initial=0.0)
    # NED climb: z from 0 to -20 m, and the same with an offset start
    for z0 in (0.0, 7.5):
        neg = step_info(T, z0 - 20.0 * shape(T), y_final=z0 - 20.0, y_initial=z0)
        assert neg.overshoot == pytest.approx(pos.overshoot, abs=1e-9)
        assert neg.undershoot == pytest.approx(pos.undershoot, abs=1e-9)
        assert neg.rise_time == pytest.approx(pos.rise_time, abs=1e-9)
        assert neg.settling_time == pytest.approx(pos.settling_time, abs=1e-9)
        assert neg.peak_time == pytest.approx(pos.peak_time, abs=1e-12)
        assert neg.peak == pytest.approx(20.0 * pos.peak, rel=1e-12)
        assert neg.settling_min == pytest.approx(z0 - 20.0 * pos.settling_max, abs=1e-9)
        assert neg.settling_max == pytest.approx(z0 - 20.0 * pos.settling_min, abs=1e-9)


def test_shifted_step_time_reports_relative_times():
    t_step = 7.3456  # between samples
    t = np.arange(0.0, t_step + 15.0, DT)
    y = np.where(t < t_step, 0.0, second_order(np.clip(t - t_step, 0.0, None)))
    ref = step_info(T, second_order(T), 1.0, 0.0)
    info = step_info(t, y, 1.0, 0.0, t_step=t_step)
    assert info.t_step == t_step
    assert info.rise_time == pytest.approx(ref.rise_time, abs=1e-6)
    assert info.settling_time == pytest.approx(ref.settling_time, abs=1e-6)
    assert info.overshoot == pytest.approx(ref.overshoot, abs=1e-4)
    assert info.peak_time == pytest.approx(math.pi / WD, abs=DT)
    # the hover before the step does not count: a pre-step excursion is ignored
    y2 = y.copy()
    y2[(t > 2.0) & (t < 3.0)] = 5.0
    assert step_info(t, y2, 1.0, 0.0, t_step=t_step) == info


def test_never_settling_and_never_rising_do_not_raise():
    osc = step_info(T, 1.0 + 0.5 * np.sin(2.0 * T) * (T > 0), y_final=1.0, y_initial=0.0)
    assert osc.settling_time == math.inf
    assert math.isfinite(osc.rise_time)
    assert osc.overshoot == pytest.approx(50.0, abs=1e-3)

    lazy = step_info(T, 0.5 * first_order(T), y_final=1.0, y_initial=0.0)
    assert lazy.rise_time == math.inf
    assert lazy.settling_time == math.inf
    assert math.isnan(lazy.settling_min) and math.isnan(lazy.settling_max)

    flat = step_info(T, np.zeros_like(T), y_final=0.0, y_initial=0.0)
    assert math.isnan(flat.overshoot) and math.isnan(flat.settling_time)

    late = step_info(T, first_order(T), 1.0, 0.0, t_step=100.0)
    assert math.isnan(late.rise_time)


def test_already_settled_and_nan_samples():
    info = step_info(T, np.ones_like(T), y_final=1.0, y_initial=0.0)
    assert info.settling_time == 0.0
    assert info.rise_time == 0.0
    y = first_order(T)
    y[::97] = np.nan  # dropped samples
    assert step_info(T, y, 1.0, 0.0).settling_time == pytest.approx(TAU * math.log(50.0), abs=1e-5)


def test_malformed_input_raises():
    with pytest.raises(ValueError):
        step_info(T, T[:-1])
    with pytest.raises(ValueError):
        step_info(T[::-1], T)
    with pytest.raises(ValueError):
        step_info(T, T, rise_limits=(0.9, 0.1))


# --------------------------------------------------------------------------- #
# error integrals
# --------------------------------------------------------------------------- #


def closed_form_integrals(a, b):
    ea, eb = math.exp(-a), math.exp(-b)
    return {
        "iae": ea - eb,
        "itae": (a + 1.0) * ea - (b + 1.0) * eb,
        "ise": (ea**2 - eb**2) / 2.0,
        "itse": ((2.0 * a + 1.0) * ea**2 - (2.0 * b + 1.0) * eb**2) / 4.0,
    }


@pytest.mark.parametrize("window", [(1.2345, 3.4567), (0.0, 10.0), (5.0, 15.0)])
def test_integrals_of_exponential(window):
    e = np.exp(-T)
    r = error_integrals(T, e, *window)
    ref = closed_form_integrals(*window)
    for k, v in ref.items():
        assert getattr(r, k) == pytest.approx(v, rel=1e-6), k
    assert not r.clipped
    assert (r.t0, r.t1) == window
    assert iae(T, e, *window) == r.iae
    assert itae(T, e, *window) == r.itae
    assert ise(T, e, *window) == r.ise
    assert itse(T, e, *window) == r.itse
    # sign of the error does not matter
    assert error_integrals(T, -e, *window) == r


def test_itae_weights_absolute_time():
    e = np.ones_like(T)
    r = error_integrals(T, e, 4.0, 14.0)
    assert r.iae == pytest.approx(10.0)
    assert r.itae == pytest.approx((14.0**2 - 4.0**2) / 2.0)  # 90, not 50
    assert r.mean_time == pytest.approx(9.0)
    assert r.itse == pytest.approx(r.itae)


def test_window_clipped_and_reported():
    e = np.exp(-T)
    r = error_integrals(T, e, -1.0, 25.0)
    assert r.clipped
    assert (r.t0, r.t1, r.t0_requested, r.t1_requested) == (0.0, 15.0, -1.0, 25.0)
    assert r.iae == pytest.approx(closed_form_integrals(0.0, 15.0)["iae"], rel=1e-6)
    empty = error_integrals(T, e, 20.0, 30.0)
    assert empty.clipped and math.isnan(empty.iae)
    undefined = error_integrals(T, e, math.nan, math.nan)
    assert undefined.clipped and math.isnan(undefined.itae)


def test_paper_window_counts_from_the_step():
    assert paper_window(2.224, 15.0) == pytest.approx((19.448, 29.448))
    assert paper_window(1.0, 40.0, duration=5.0) == (42.0, 47.0)
    assert all(math.isnan(v) for v in paper_window(math.inf, 5.0))


# --------------------------------------------------------------------------- #
# axis_metrics
# --------------------------------------------------------------------------- #


def test_axis_metrics_negative_z_step():
    t_step, h = 5.0, -20.0
    t = np.arange(0.0, 30.0 + DT / 2, DT)
    ref = np.where(t < t_step, 0.0, h)
    y = h * first_order(np.clip(t - t_step, 0.0, None))
    m = axis_metrics(t, y, ref, t_step)
    json.dumps(m, allow_nan=False)
    assert m["overshoot_pct"] == 0.0 and m["undershoot_pct"] == 0.0
    assert m["rise_time_s"] == pytest.approx(TAU * math.log(9.0), abs=1e-6)
    ts = TAU * math.log(50.0)
    assert m["settling_time_s"] == pytest.approx(ts, abs=1e-6)
    a, b = t_step + 2 * ts, t_step + 2 * ts + 10.0
    assert (m["window_t0_s"], m["window_t1_s"]) == pytest.approx((a, b), abs=1e-6)
    assert m["window_clipped"] is False
    # e = y - ref = 20 exp(-(t - 5)/tau) after the step
    ea, eb = math.exp(-(a - t_step) / TAU), math.exp(-(b - t_step) / TAU)
    assert m["iae"] == pytest.approx(20.0 * TAU * (ea - eb), rel=1e-5)
    assert m["ise"] == pytest.approx(400.0 * TAU / 2.0 * (ea**2 - eb**2), rel=1e-5)
    assert m["itae"] / m["iae"] > a  # absolute-time weight


def test_axis_metrics_without_pre_step_sample_uses_start_state():
    y = -20.0 * first_order(T)
    m = axis_metrics(T, y, -20.0, 0.0)
    assert m["settling_time_s"] == pytest.approx(TAU * math.log(50.0), abs=1e-6)


def test_axis_metrics_never_settling_gives_none():
    ref = np.ones_like(T)
    y = 1.0 + 0.5 * np.sin(2.0 * T)
    m = axis_metrics(T, y, ref, 0.0, y_initial=0.0)
    assert m["settling_time_s"] is None
    assert m["iae"] is None and m["itae"] is None
    assert m["window_clipped"] is True
    assert m["overshoot_pct"] == pytest.approx(50.0, abs=1e-3)
    json.dumps(m, allow_nan=False)


def test_axis_metrics_window_beyond_data_is_clipped():
    t = np.arange(0.0, 8.0, DT)
    m = axis_metrics(t, first_order(t), np.ones_like(t), 0.0, y_initial=0.0)
    assert m["window_clipped"] is True
    assert m["window_t1_s"] == pytest.approx(t[-1])


def test_json_value():
    assert json_value(math.inf) is None
    assert json_value(math.nan) is None
    assert json_value(None) is None
    assert json_value(np.float64(1.5)) == 1.5
    assert json_value(True) is True


# --------------------------------------------------------------------------- #
# tracking statistics, hold, observer convergence
# --------------------------------------------------------------------------- #


def test_tracking_stats():
    e = np.linspace(-1.0, 1.0, 2001)
    s = tracking_stats(np.concatenate((e, [np.nan])))
    assert s["n"] == 2001
    assert (s["min"], s["max"]) == (-1.0, 1.0)
    assert s["mean"] == pytest.approx(0.0, abs=1e-12)
    assert s["p05"] == pytest.approx(-0.9) and s["p95"] == pytest.approx(0.9)
    assert s["rms"] == pytest.approx(math.sqrt(1.0 / 3.0), rel=1e-3)
    ph = np.linspace(0.0, 2.0 * math.pi, 100000, endpoint=False)
    assert tracking_stats(0.2 + np.sin(ph))["rms"] == pytest.approx(math.sqrt(0.04 + 0.5), rel=1e-9)
    empty = tracking_stats([np.nan])
    assert empty["n"] == 0 and empty["rms"] is None


def test_error_histogram():
    e = np.array([-0.15, -0.05, -0.04, 0.01, 0.02, 0.03, 0.12, np.nan])
    counts, edges = error_histogram(e, bins=[-0.2, -0.1, 0.0, 0.1, 0.2])
    assert counts.tolist() == [1, 2, 3, 1]
    assert edges.tolist() == [-0.2, -0.1, 0.0, 0.1, 0.2]
    counts, edges = error_histogram(e, bins=4, range=(-0.2, 0.2))
    assert counts.sum() == 7 and len(edges) == 5


def test_hold_radius():
    x0, y0, r = 1.0, -2.0, 0.3
    x = x0 + r * np.cos(T)
    y = y0 + r * np.sin(T)
    x[T < 1.0] += 5.0  # excursion before the window
    assert hold_radius(T, x, y, x0, y0, 1.0, 12.0) == pytest.approx(r, rel=1e-12)
    assert hold_radius(T, x, y, x0, y0, 0.0, 12.0) > 5.0
    assert math.isnan(hold_radius(T, x, y, x0, y0, 20.0, 30.0))


def test_convergence_time():
    t_on, k = 3.0, 5.0  # observer with a 1/k time constant
    truth = np.where(T < t_on, 0.0, 1.0)
    est = np.where(T < t_on, 0.0, 1.0 - np.exp(-k * np.clip(T - t_on, 0.0, None)))
    assert convergence_time(T, est, truth, t_on) == pytest.approx(math.log(20.0) / k, abs=1e-6)
    assert convergence_time(T, est, truth, t_on, tol=0.02) == pytest.approx(math.log(50.0) / k, abs=1e-6)
    # zero truth needs an absolute floor
    assert convergence_time(T, np.exp(-T), 0.0, 0.0, tol=0.0, atol=0.01) == pytest.approx(
        math.log(100.0), abs=1e-6
    )
    assert convergence_time(T, 0.5 * est, truth, t_on) == math.inf


def test_best_lag_swing_count_moving_mean():
    from px4_smc.metrics import best_lag, moving_mean, swing_count

    t = np.arange(0.0, 50.0, 0.02)
    ref = 10 * np.cos(-0.125 * t + 3.75) * np.sin(0.25 * t - 7.5)  # the flower's x (3.1.3)
    for lag in (0.0, 0.37, 1.0, -0.5):
        y = 10 * np.cos(-0.125 * (t - lag) + 3.75) * np.sin(0.25 * (t - lag) - 7.5)
        assert best_lag(t, y, ref, max_lag_s=1.5) == pytest.approx(lag, abs=0.006)  # 0.01 s grid
    assert best_lag(t, 0.5 * ref, ref, max_lag_s=1.5) == pytest.approx(0.0, abs=0.006)  # amplitude alone is no lag
    # sin(t) over 20 s: a swing across +-0.5 at every half period after the first
    e = np.sin(np.arange(0.0, 20.0, 0.001))
    assert swing_count(e, 0.5) == 6 and swing_count(0.4 * e, 0.5) == 0  # inside the band: no swing
    assert swing_count(e + 3.0, 0.5) == 6  # about its mean
    m = moving_mean(T, np.where(T < 5.0, 0.0, 1.0), 1.0)
    assert m[np.searchsorted(T, 5.0)] == pytest.approx(0.5, abs=0.02) and m[-1] == 1.0 and m[0] == 0.0


# --------------------------------------------------------------------------- #
# PSO score
# --------------------------------------------------------------------------- #


def test_normal_score():
    for sigma in (0.5, 3.0, 18.0, 36.0):
        peak = 100.0 / (sigma * math.sqrt(2.0 * math.pi))
        assert normal_score(0.0, sigma) == pytest.approx(peak, rel=1e-15)
        assert normal_score(sigma, sigma) == pytest.approx(peak * math.exp(-0.5), rel=1e-15)
        assert normal_score(-sigma, sigma) == normal_score(sigma, sigma)
    assert normal_score(math.nan, 4.0) == 0.0
    assert normal_score(math.inf, 4.0) == 0.0
    assert normal_score(1e200, 4.0) == 0.0
    v = normal_score(np.array([0.0, np.nan, 2.0]), 2.0)
    assert v[1] == 0.0 and v[0] > v[2] > 0.0
    with pytest.raises(ValueError):
        normal_score(1.0, 0.0)


def test_table6_sigmas():
    s = ScoreSigmas()
    table6 = {
        ("xy", "itae"): 18, ("z", "itae"): 36, ("yaw", "itae"): 3,
        ("xy", "osus"): 15, ("z", "osus"): 0.5, ("yaw", "osus"): 15,
        ("xy", "ts"): 25, ("z", "ts"): 4, ("yaw", "ts"): 19,
    }  # fmt: skip
    for (part, c), v in table6.items():
        assert s.sigma(part, c) == v
    with pytest.raises(Exception):
        s.itae_z = 1.0  # frozen


def test_pso_score_total_and_nan():
    s = ScoreSigmas()
    perfect = {p: {c: 0.0 for c in CRITERIA} for p in PARTS}
    best = sum(100.0 / (s.sigma(p, c) * math.sqrt(2.0 * math.pi)) for p in PARTS for c in CRITERIA)
    r = pso_score(perfect, s)
    assert r.total == pytest.approx(best, rel=1e-14)
    assert r.total == pytest.approx(100.0 / math.sqrt(2.0 * math.pi) * sum(1.0 / v for v in (18, 36, 3, 15, 0.5, 15, 25, 4, 19)))
    assert r.part_totals["z"] == pytest.approx(sum(r.scores["z"].values()))

    crit = {"xy": {"itae": 14.2, "ts": 4.6, "osus": 8.4}, "z": {"itae": 1.9, "ts": math.nan, "osus": 3.0},
            "yaw": {"itae": 6.0, "ts": 1.4, "osus": 0.04}}  # fmt: skip
    r = pso_score(crit)
    assert r.scores["z"]["ts"] == 0.0
    assert math.isfinite(r.total)
    assert r.scores["xy"]["itae"] == pytest.approx(normal_score(14.2, 18.0))
    expect = sum(normal_score(crit[p][c], s.sigma(p, c)) if math.isfinite(crit[p][c]) else 0.0
                 for p in PARTS for c in CRITERIA)  # fmt: skip
    assert r.total == pytest.approx(expect, rel=1e-14)
    # a missing part scores 0 too
    assert pso_score({"xy": crit["xy"]}).total == pytest.approx(r.part_totals["xy"])


def test_score_criteria_sums_x_and_y():
    x = {"itae": 9.0, "settling_time_s": 2.2, "overshoot_pct": 4.5, "undershoot_pct": 1.0}
    y = {"itae": 5.0, "settling_time_s": 2.3, "overshoot_pct": 3.9, "undershoot_pct": 0.0}
    z = {"itae": 1.9, "settling_time_s": None, "overshoot_pct": 3.0, "undershoot_pct": 0.0}
    yaw = {"itae": 6.0, "settling_time_s": 1.4, "overshoot_pct": 0.04, "undershoot_pct": 0.5}
    c = score_criteria(x, y, z, yaw)
    assert c["xy"] == pytest.approx({"itae": 14.0, "ts": 4.5, "osus": 9.4})
    assert c["yaw"]["osus"] == pytest.approx(0.54)
    assert math.isnan(c["z"]["ts"])
    r = pso_score(c)
    assert r.scores["z"]["ts"] == 0.0 and math.isfinite(r.total)


# --------------------------------------------------------------------------- chattering


def test_chattering_hand_computed():
    """Five samples over 2 s: every quantity by hand."""
    from px4_smc.metrics import chattering

    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    # the commanded tilt goes 0 -> (3, 4) deg -> 0 -> (3, 4) -> (3, 4): path 5 + 5 + 5 + 0 = 15 deg in 2 s
    phi = np.radians([0.0, 3.0, 0.0, 3.0, 3.0])
    theta = np.radians([0.0, 4.0, 0.0, 4.0, 4.0])
    lo, hi = np.array([1.0, -0.05, -0.05, -0.1]), np.array([2.0, 0.05, 0.05, 0.1])
    tau = np.array([[1.5, 0.0, 0.0, 0.0],
                    [1.5, 0.01, 0.0, 0.0],
                    [1.5, -0.01, 0.0, 0.1],    # tau_Y at its limit
                    [1.5, 0.01, 0.0, 0.0],
                    [2.0, 0.01, 0.0, 0.0]])    # tau_T at its limit
    # |d tau| summed: tau_P 0.01 + 0.02 + 0.02 + 0 = 0.05, tau_Y 0.1 + 0.1 = 0.2, tau_T 0.5: 0.75 in 2 s
    ch = chattering(t, np.column_stack([phi, theta]), tau, lo, hi)
    assert ch["tilt_cmd_total_variation_deg_s"] == pytest.approx(15.0 / 2.0)
    assert ch["tau_total_variation_per_s"] == pytest.approx(0.75 / 2.0)
    assert ch["time_at_limit_share"] == pytest.approx(2 / 5)
    # with a tilt limit of 5 deg, the three samples at (3, 4) deg (tilt arccos(cos 3 cos 4) = 4.999 deg) are
    # below it; at 4.99 deg they are at it: 4 of 5 samples (one of them is also tau_T's)
    tilt = math.degrees(math.acos(math.cos(math.radians(3.0)) * math.cos(math.radians(4.0))))
    assert 4.99 < tilt < 5.0
    assert chattering(t, np.column_stack([phi, theta]), tau, lo, hi, 5.0)["time_at_limit_share"] == 2 / 5
    assert chattering(t, np.column_stack([phi, theta]), tau, lo, hi, 4.99)["time_at_limit_share"] == 4 / 5


def test_chattering_of_a_sine_is_its_amplitude_times_four_per_period():
    """tilt = A sin(2 pi f t) about one axis: total variation 4 A f per second."""
    from px4_smc.metrics import chattering

    t = np.arange(0, 10.0 + 1e-9, 1e-3)
    a, f = 2.0, 1.5
    phi = np.radians(a) * np.sin(2 * np.pi * f * t)
    tau = np.column_stack([np.full_like(t, 1.5), 0.02 * np.sin(2 * np.pi * f * t), np.zeros_like(t),
                           np.zeros_like(t)])
    ch = chattering(t, np.column_stack([phi, np.zeros_like(t)]), tau, [1, -0.05, -0.05, -0.1], [2, 0.05, 0.05, 0.1])
    assert ch["tilt_cmd_total_variation_deg_s"] == pytest.approx(4 * a * f, rel=1e-4)
    assert ch["tau_total_variation_per_s"] == pytest.approx(4 * 0.02 * f, rel=1e-4)
    assert ch["time_at_limit_share"] == 0.0


def test_chattering_degenerate_and_bad_input():
    from px4_smc.metrics import chattering

    lo, hi = [1, -0.05, -0.05, -0.1], [2, 0.05, 0.05, 0.1]
    one = chattering([0.0], np.zeros((1, 2)), np.ones((1, 4)), lo, hi)
    assert all(v is None for v in one.values())
    with pytest.raises(ValueError, match="differ in length"):
        chattering([0.0, 1.0], np.zeros((3, 2)), np.ones((2, 4)), lo, hi)
    # a non-finite sample is dropped: the same as without it
    t = np.array([0.0, 1.0, 2.0])
    tilt = np.radians([[0.0, 0.0], [np.nan, 0.0], [2.0, 0.0]])
    tau = np.tile([1.5, 0.0, 0.0, 0.0], (3, 1))
    assert chattering(t, tilt, tau, lo, hi)["tilt_cmd_total_variation_deg_s"] == pytest.approx(2.0 / 2.0)
