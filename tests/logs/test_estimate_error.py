"""EKF2's position error on real PX4 SITL logs, and the model the node adds back.

The jMAVSim logs of ../shared/px4-sitl-flights hold EKF2's output beside jMAVSim's ground truth.
On the paper's 4 m dash EKF2's position falls 0.5 m behind the vehicle (jMAVSim's GPS is 200 ms
late, EKF2_GPS_DELAY 110 ms). The jmavsim_iris profile's :class:`PositionErrorModel` must explain
most of that on every log and axis, and a fit on each log must land near it.
"""

from __future__ import annotations

import lzma
import math
from pathlib import Path

import numpy as np
import pytest

from px4_smc.estimation.consistency import PositionErrorModel, PositionErrorState, correct_position
from px4_smc.logs.estimate_error import fit_position_error, model_rms, position_error_window
from px4_smc.offboard.profile import load_profile

FLIGHTS = Path(__file__).resolve().parents[2].parent / "shared" / "px4-sitl-flights"
JMAVSIM = ("jmavsim_smc_default_px4", "jmavsim_smc_delaycomp_off_px4")


@pytest.fixture(scope="module")
def jmavsim_logs(tmp_path_factory):
    if not FLIGHTS.is_dir():
        pytest.skip(f"{FLIGHTS} not available")
    out = tmp_path_factory.mktemp("ekf_error")
    paths = []
    for name in JMAVSIM:
        dst = out / f"{name}.ulg"
        dst.write_bytes(lzma.decompress((FLIGHTS / f"{name}.ulg.xz").read_bytes()))
        paths.append(dst)
    return paths


def test_constant_velocity_settles_to_gain_times_velocity():
    """Closed form: at a constant velocity the low-pass settles on it, the correction on gain * v."""
    m = PositionErrorModel(0.12, 3.0, 0.6)
    st = PositionErrorState()
    v = np.array([2.0, -1.0, 0.5])
    for k in range(2001):  # 20 s at 100 Hz, 4 / (zeta wn) = 2.2 s settling
        p, st = correct_position(m, st, k * 0.01, np.zeros(3), v)
    assert p[0] == pytest.approx(0.24, abs=1e-6) and p[1] == pytest.approx(-0.12, abs=1e-6)
    assert p[2] == 0.0  # down is left as it is


def test_step_response_overshoots_as_a_second_order_system():
    """A velocity step through wn 3 rad/s, zeta 0.6: overshoot exp(-pi zeta / sqrt(1 - zeta^2)) = 9.5 %."""
    m = PositionErrorModel(1.0, 3.0, 0.6)
    st = PositionErrorState()
    peak = 0.0
    dt = 1e-4
    for k in range(60000):
        p, st = correct_position(m, st, k * dt, np.zeros(3), np.array([1.0, 0.0, 0.0]))
        peak = max(peak, p[0])
    assert peak - 1.0 == pytest.approx(math.exp(-math.pi * 0.6 / math.sqrt(1 - 0.36)), abs=2e-3)


def test_a_repeated_sample_changes_nothing():
    m = PositionErrorModel(0.12, 3.0, 0.6)
    p1, st = correct_position(m, PositionErrorState(), 0.0, np.zeros(3), np.ones(3))
    p2, st2 = correct_position(m, st, 0.01, np.zeros(3), np.ones(3))
    p3, st3 = correct_position(m, st2, 0.01, np.zeros(3), np.ones(3))
    assert st3 == st2 and np.array_equal(p3, p2) and p2[0] > p1[0]


@pytest.mark.parametrize("axis", ["x", "y"])
def test_profile_model_explains_ekf2_error_on_jmavsim_logs(jmavsim_logs, axis):
    model = load_profile("jmavsim_iris").ekf_position_error
    assert model.gain_s > 0
    for path in jmavsim_logs:
        win = position_error_window(path, axis)
        raw = float(np.sqrt(np.mean((win.true_p - win.est_p[:, "xy".index(axis)]) ** 2)))
        corrected = model_rms(win, axis, model)
        assert raw > 0.09, (path.name, raw)  # EKF2 is 10-18 cm off over the dash and its tail
        # measured: x 0.183 -> 0.034, 0.133 -> 0.023 m; y 0.136 -> 0.054, 0.104 -> 0.021 m
        assert corrected < raw / 2.3, (path.name, axis, raw, corrected)


def test_fit_on_the_shared_logs_lands_near_the_profile(jmavsim_logs):
    """The profile was fitted on these two logs and seven flights of 2026-12-22: the two alone give it back."""
    model, fits = fit_position_error(jmavsim_logs, terms=2)
    prof = load_profile("jmavsim_iris").ekf_position_error
    assert model.gain_s == pytest.approx(prof.gain_s, abs=0.03) and 2.0 <= model.wn_rad_s <= 4.0
    assert model.slow_gain_s < 0.0  # EKF2 catches up and overshoots after the stop
    raw = np.sqrt(np.mean([f.rms_raw_m ** 2 for f in fits]))
    fitted = np.sqrt(np.mean([f.rms_model_m ** 2 for f in fits]))
    assert fitted < raw / 3.0, (raw, fitted)


def test_a_log_without_the_topics_is_refused(tmp_path):
    path = Path(__file__).resolve().parent / "data" / "sih_px4_position_node.ulg.xz"
    log = tmp_path / "node.ulg"
    log.write_bytes(lzma.decompress(path.read_bytes()))
    with pytest.raises(ValueError, match="vehicle_local_position_groundtruth"):
        fit_position_error(log)


def test_sih_profile_models_no_error():
    """SIH's EKF2 fuses its GPS without a mismatched delay (EKF2_GPS_DELAY 0): nothing to add back."""
    assert load_profile("px4_sih_quadx").ekf_position_error.gain_s == 0.0


def test_vertical_term_settles_to_its_gain_times_the_down_velocity_and_leaves_north_east_alone():
    base = PositionErrorModel(0.12, 3.0, 0.6)
    both = PositionErrorModel(0.12, 3.0, 0.6, down_gain_s=0.1, down_wn_rad_s=2.0, down_zeta=1.0)
    assert not PositionErrorModel().active and base.active and PositionErrorModel(down_gain_s=0.1).active
    sa, sb = PositionErrorState(), PositionErrorState()
    v = np.array([2.0, -1.0, -13.0])  # the climb's 13 m/s up
    for k in range(2001):
        pa, sa = correct_position(base, sa, k * 0.01, np.zeros(3), v)
        pb, sb = correct_position(both, sb, k * 0.01, np.zeros(3), v)
        assert pa[0] == pb[0] and pa[1] == pb[1]  # the vertical term touches down only, bit for bit
    assert pb[2] == pytest.approx(-1.3, abs=1e-6) and pa[2] == 0.0


def test_vertical_term_fits_the_climb_of_both_shared_logs(jmavsim_logs):
    """EKF2's altitude falls about 1 m behind the 13 m/s climb (0.35-0.37 m RMS over it); one term of the
    horizontal model's form, fitted on each log alone, takes that to 0.05 m, and the profile's term (fitted on
    ten 2026-12-22 flights, other gains) fits both as well: the same 0.1 s GNSS mismatch, vertical."""
    from px4_smc.logs.estimate_error import fit_down_error

    prof = load_profile("jmavsim_iris").ekf_position_error
    assert prof.down_gain_s > 0.0
    for log in jmavsim_logs:
        model, (fit,) = fit_down_error([log], prof)
        assert 0.09 <= model.down_gain_s <= 0.13 and 1.5 <= model.down_wn_rad_s <= 2.5, model
        assert fit.rms_raw_m > 0.3 and fit.rms_model_m < 0.2 * fit.rms_raw_m, fit
        assert model_rms(position_error_window(log, "z"), "z", prof) < 0.07
        assert (model.gain_s, model.wn_rad_s) == (prof.gain_s, prof.wn_rad_s)  # north and east kept


@pytest.mark.parametrize("axis", ["x", "y"])
def test_fake_vehicles_emulation_reproduces_ekf2s_error_on_the_shared_logs(jmavsim_logs, axis):
    """The fake jMAVSim's EKF2 (sitl.estimation.Ekf2Error, configs/px4_ekf2/jmavsim_iris.yaml, fitted on the
    five campaign flights of 2026-12-22 04:33-04:47 UTC) run on these two older logs' ground truth (other
    gains): the position it reports is EKF2's to well under the raw error, and its velocity error takes
    some of EKF2's off, most on the flight that flew the step as intended (delay compensation off, x 2.3 %;
    the default one swung out 51 %). Measured (default, delaycomp off): position x 0.183 -> 0.031,
    0.133 -> 0.023 m, y 0.136 -> 0.048, 0.104 -> 0.020 m; velocity x 0.146 -> 0.099, 0.100 -> 0.034 m/s,
    y 0.123 -> 0.111, 0.062 -> 0.032 m/s."""
    from px4_smc.estimate import StateEstimate
    from px4_smc.logs.estimate_error import truth_error_window
    from sitl.estimation import Ekf2Error, load_ekf2_emulation

    model = load_ekf2_emulation("jmavsim_iris")
    assert model is not None and model.active
    i = "xy".index(axis)
    for path in jmavsim_logs:
        t, err_p, err_v, v_true = truth_error_window(path, axis)
        emu, got_p, got_v = Ekf2Error(model), np.empty(t.size), np.empty(t.size)
        for k in range(t.size):
            vel = np.zeros(3)
            vel[i] = v_true[k]
            rep = emu.apply(StateEstimate(t=float(t[k]), position=np.zeros(3), velocity=vel, euler=np.zeros(3),
                                          rates=np.zeros(3)))
            got_p[k], got_v[k] = -rep.position[i], vel[i] - rep.velocity[i]  # true less reported
        rms = lambda a: float(np.sqrt(np.mean(a * a)))  # noqa: E731
        assert rms(err_p - got_p) < rms(err_p) / 2.5, (path.name, rms(err_p), rms(err_p - got_p))
        bound = 0.6 if "delaycomp_off" in path.name else 0.95
        assert rms(err_v - got_v) < bound * rms(err_v), (path.name, rms(err_v), rms(err_v - got_v))

