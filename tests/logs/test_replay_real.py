"""Golden output: ``px4-smc replay`` on the real PX4 log prints what it found in that flight.

golden/px4_real_flight_small_replay.json is the ``--json`` output, stored once and
reviewed against the facts of the log (see test_real_log.py, established from pyulog):
PX4 v1.11.2 on a CubeOrange, MANUAL throughout, already armed when logging starts,
disarmed by landing at 5.52 s after the log start, no position setpoint topic, a
vehicle_attitude_setpoint at 10 Hz. So the only scorable metric is attitude-setpoint
tracking; the attitude setpoint has jumps (pitch up to 13.6 deg) but none is held,
so no step is scored. One check below recomputes a tracking figure from pyulog
directly, independently of px4_smc.logs.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from px4_smc.cli import main

LOG = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"
GOLDEN = Path(__file__).parent / "golden" / "px4_real_flight_small_replay.json"

pytestmark = pytest.mark.skipif(not LOG.exists(), reason=f"{LOG} not available")


def assert_same(got, want, path="$"):
    """Equal structure; floats within 1e-9 relative (numpy versions may differ in the last bits)."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), path
        for k in want:
            assert_same(got[k], want[k], f"{path}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), path
        for i, (g, w) in enumerate(zip(got, want)):
            assert_same(g, w, f"{path}[{i}]")
    elif isinstance(want, float):
        assert isinstance(got, (int, float)) and not isinstance(got, bool), path
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12), path
    else:
        assert got == want, path


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


def test_replay_json_is_the_golden_one(golden, capsys):
    assert main(["replay", str(LOG), "--json"]) == 0
    assert_same(json.loads(capsys.readouterr().out), golden)


def test_golden_says_what_the_flight_was(golden):
    ex = golden["extras"]
    assert golden["scenario"] == "px4_real_flight_small" and golden["controller"] == "px4"
    assert ex["px4_release"] == "v1.11.2" and ex["ver_hw"] == "CUBEPILOT_CUBEORANGE"
    assert ex["armed_at_start"] is True
    assert ex["armed"] == [[pytest.approx(-0.088409), pytest.approx(25.829736 - 20.309082, abs=1e-6)]]
    assert [m[2] for m in ex["modes"]] == ["MANUAL"]
    assert ex["setpoints"] == {"position": 0, "attitude": 65}
    assert ex["steps"] == []
    assert list(golden["axes"]) == ["att_r", "att_p", "att_y"]
    assert ex["not_scored"] == ["position steps and tracking: no position setpoint in the log"]
    assert [e[1] for e in ex["events"]][-1] == "[commander] Disarmed by landing"


def test_text_output_prints_what_it_found(capsys):
    assert main(["replay", str(LOG)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("log px4_real_flight_small.ulg: PX4 v1.11.2 (v1.11.2_w_rc_sysid) on CUBEPILOT_CUBEORANGE")
    assert "armed: -0.09 .. 5.52 s (already armed when the log starts)" in out
    assert "modes: MANUAL" in out and "steps: none found" in out
    assert "not scored: position steps and tracking: no position setpoint in the log" in out
    assert "  att_p " in out and "scenario px4_real_flight_small  controller px4" in out


def _euler_roll_pitch_yaw(q):
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def test_attitude_tracking_recomputed_from_pyulog(golden):
    u = ULog(str(LOG), ["vehicle_attitude", "vehicle_attitude_setpoint", "vehicle_status"])
    att = u.get_dataset("vehicle_attitude").data
    sp = u.get_dataset("vehicle_attitude_setpoint").data
    st = u.get_dataset("vehicle_status").data
    ta = att["timestamp"].astype(np.int64)
    ts = sp["timestamp"].astype(np.int64)
    qa = np.array([att[f"q[{i}]"] for i in range(4)], dtype=float)
    qs = np.array([sp[f"q_d[{i}]"] for i in range(4)], dtype=float)
    ea, es = _euler_roll_pitch_yaw(qa), _euler_roll_pitch_yaw(qs)
    armed = st["arming_state"] == 2
    t_arm0, t_disarm = st["timestamp"][0], st["timestamp"][np.flatnonzero(~armed)[0]]
    k = np.searchsorted(ts, ta, side="right") - 1
    sel = (ta >= t_arm0) & (ta <= t_disarm) & (k >= 0)
    for i, ax in enumerate(("att_r", "att_p", "att_y")):
        e = np.degrees(ea[i, sel] - es[i, k[sel]])
        e = (e + 180.0) % 360.0 - 180.0
        assert golden["axes"][ax]["samples"] == int(sel.sum())
        assert golden["axes"][ax]["err_mean"] == pytest.approx(float(e.mean()), rel=1e-6)
        assert golden["axes"][ax]["err_rms"] == pytest.approx(math.sqrt(float(np.mean(e * e))), rel=1e-6)


def test_rerun_on_the_real_log_says_why_not(capsys):
    assert main(["replay", str(LOG), "--rerun"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--rerun: cannot re-run the law" in err and "position setpoint" in err


def test_console_script_replay(tmp_path):
    out = subprocess.run([sys.executable, "-m", "px4_smc.cli", "replay", str(LOG), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "armed:" in out.stdout
    assert (tmp_path / "px4_real_flight_small_replay.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "px4_real_flight_small_replay.json").read_text())["axes"]
