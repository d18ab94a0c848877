"""The project's EKF on a real PX4 SIH log's own sensors (px4_smc.logs.ekf_replay, scripts/px4_ekf_replay.py).

The log is ``../shared/px4-sitl-flights/sih_smc_default_px4.ulg.xz`` (PX4 main of Feb 2025, SIH quadx, the
node's step flight). Measured on it, 17-97 s, N / E / D, with configs/px4_sensors/sih.yaml (EKF2's fusion
horizon, output predictor and GNSS height variance): velocity error RMS 0.189 / 0.186 / 0.166 m/s for the
project's EKF against EKF2's 0.195 / 0.194 / 0.192 (before those three: 0.164 / 0.161 / 0.153); attitude RMS
roll / pitch 0.72 / 0.46 deg against 0.75 / 0.73. The bounds below hold the replay to EKF2 on the same data:
north and east within 10 %, down within a third.
"""

from __future__ import annotations

import lzma
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from px4_smc.logs.ekf_replay import band_std, compare_estimates, replay_estimator
from px4_smc.model.px4_airframe import load_px4_sensors

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"
LOG = SHARED / "px4-sitl-flights" / "sih_smc_default_px4.ulg.xz"


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    if not LOG.exists():
        pytest.skip(f"{LOG} not present")
    out = tmp_path_factory.mktemp("ekf_replay") / LOG.name[:-3]
    with lzma.open(LOG) as f, open(out, "wb") as g:
        shutil.copyfileobj(f, g)
    sensors, overrides = load_px4_sensors("sih")
    return replay_estimator(out, sensors, overrides)


def test_project_ekf_on_sih_sensors_is_as_good_as_ekf2(replay):
    c = compare_estimates(replay)
    lo, hi = c["window_s"]
    assert hi - lo > 60.0  # the armed flight, less 5 s at each end
    for axis in range(3):
        ours, ekf2 = c["ours"]["vel_rms"][axis], c["ekf2"]["vel_rms"][axis]
        rel = 0.10 if axis < 2 else 1 / 3
        assert 0.0 < ours < 0.3 and ours == pytest.approx(ekf2, rel=rel), ("NED"[axis], ours, ekf2)
        assert c["ours"]["pos_wander"][axis] < 0.5
    for axis in range(2):  # roll and pitch
        assert c["ours"]["att_rms_deg"][axis] < 1.5 and c["ekf2"]["att_rms_deg"][axis] < 1.5


def test_the_field_is_sihs_world_magnetic_model_at_its_home(replay):
    """The field the replay compares the magnetometer with, from the true attitude at rest: SIH's home is
    47.398 N 8.546 E (Zurich, SIH_LOC_LAT0 / LON0), where the world magnetic model's field dips 63-64 deg
    below the horizon and is 0.47-0.49 G strong (SIH's mag noise, 0.02-0.03 G a sample, averages out
    over 3 s of samples)."""
    lat, lon, _ = replay.home
    assert lat == pytest.approx(47.398, abs=0.01) and lon == pytest.approx(8.546, abs=0.01)
    n, e, d = replay.field_ned
    assert math.degrees(math.atan2(d, math.hypot(n, e))) == pytest.approx(63.5, abs=1.0)
    assert math.sqrt(n * n + e * e + d * d) == pytest.approx(0.48, abs=0.015)


def test_band_std_splits_a_sine_into_its_band():
    """A 0.5 Hz sine of amplitude 0.2 has std 0.2 / sqrt(2), all of it in the 0.3-1 Hz band."""
    t = np.arange(0.0, 40.0, 0.02)
    bands = band_std(0.2 * np.sin(2 * np.pi * 0.5 * t), 50.0)
    assert bands[2] == pytest.approx(0.2 / math.sqrt(2), rel=0.01)
    assert max(bands[0], bands[1], bands[3]) < 0.01


def test_script_bad_input_is_one_line_and_exit_2(tmp_path):
    no_truth = SHARED / "ulog" / "px4_real_flight_small.ulg"
    if not no_truth.exists():
        pytest.skip(f"{no_truth} not present")
    for args in ([str(no_truth)], [str(tmp_path / "missing.ulg")], [str(no_truth), "--sensors", "nope"]):
        r = subprocess.run([sys.executable, str(ROOT / "scripts" / "px4_ekf_replay.py"), *args],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and r.stdout == ""
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr
