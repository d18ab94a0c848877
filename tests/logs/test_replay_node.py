"""Replay is the regression harness: a log from ``px4-smc fly`` re-runs to identical setpoints.

One short lockstep flight (the step scenario cut to 7 s: the z step at 5 s is
held for 2 s, so it is found and scored) is flown once per module through the
CLI entry point; every test replays its ULog.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.cli import main  # noqa: E402
from px4_smc.gains import gain_path  # noqa: E402
from px4_smc.logs import load_flight  # noqa: E402
from px4_smc.offboard.rerun import rerun, rerun_inputs, setup_from_log  # noqa: E402
from px4_smc.logs.node_log import NODE_TOPICS  # noqa: E402
from px4_smc.logs.score import flight_series, score_log  # noqa: E402

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    out = tmp_path_factory.mktemp("fly")
    rc = main(["fly", "--duration", "7", "--gains", "paper", "--out", str(out), "--json"])
    assert rc == 0
    log = out / "step_smc_node.ulg"
    fly = json.loads((out / "step_smc_fly.json").read_text())
    return log, fly


def run(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_node_log_has_the_law_io_and_setup(flown):
    log, _ = flown
    f = load_flight(log, NODE_TOPICS)
    assert ("offboard_law_io", 0) in f.extra and "replay_setup" in f.info
    io = f.extra[("offboard_law_io", 0)]
    assert io.fields["dt"].dtype == np.float64 and io.fields["roll_d"].dtype == np.float64
    assert len(io.t) == 700


def test_rerun_with_the_logged_law_is_bit_exact(flown, capsys):
    log, _ = flown
    rc, out, err = run(capsys, "replay", str(log), "--rerun", "--json")
    assert rc == 0, err
    rr = json.loads(out)["extras"]["rerun"]
    assert rr["bit_exact"] is True
    assert rr["steps"] == 700 and rr["gains"] == "log"
    for name, ch in rr["channels"].items():
        assert ch["identical_steps"] == 700, name
        assert ch["max_abs"] == 0.0, name
    assert rr["refused_steps"] == 1  # the first step (dt = 0) is refused by the node and by the re-run
    # the observers and surfaces, logged in float32, match the re-run rounded to float32
    assert {k: v["identical_steps"] for k, v in rr["observers_float32"].items()} == dict.fromkeys(
        ("s_x", "s_y", "s_z", "d_x", "d_y", "d_z"), 700)


def test_rerun_with_the_same_gain_file_is_bit_exact(flown, capsys):
    log, _ = flown
    rc, out, err = run(capsys, "replay", str(log), "--rerun", "--controller", "smc", "--gains", "paper", "--json")
    assert rc == 0, err
    rr = json.loads(out)["extras"]["rerun"]
    assert rr["bit_exact"] is True and rr["gains"] != "log"


def test_a_changed_gain_shows_up_as_a_diff(flown, tmp_path, capsys):
    log, _ = flown
    data = yaml.safe_load(gain_path("smc", "paper").read_text())
    data["gains"]["b3"] = data["gains"]["b3"] * 1.5  # z reaching gain (eq. 16): thrust during the climb
    changed = tmp_path / "smc_b3.yaml"
    changed.write_text(yaml.safe_dump(data))
    rc, out, err = run(capsys, "replay", str(log), "--rerun", "--gains", str(changed), "--out", str(tmp_path))
    assert rc == 0, err
    assert "differs from the log" in out
    rc, out, err = run(capsys, "replay", str(log), "--rerun", "--gains", str(changed), "--json")
    rr = json.loads(out)["extras"]["rerun"]
    assert rr["bit_exact"] is False
    thrust = rr["channels"]["tau_thrust"]
    assert thrust["max_abs"] > 1e-3 and thrust["t_max_s"] >= 5.0  # after the z step at 5 s
    assert rr["channels"]["roll_d"]["max_abs"] == 0.0  # x/y hold at 0: no roll command either way
    assert rr["observers_float32"]["d_z"]["max_abs"] > 1e-3  # the z observer sees the other thrust
    assert (tmp_path / "step_smc_node_rerun.png").stat().st_size > 10_000


def test_rerun_core_api(flown):
    log, _ = flown
    f = load_flight(log, NODE_TOPICS)
    res = rerun(rerun_inputs(f), setup_from_log(f))
    assert res.bit_exact
    assert np.array_equal(res.rerun, res.inputs.logged, equal_nan=True)


def test_replay_scores_the_node_log_as_fly_did(flown, capsys):
    log, fly = flown
    rc, out, err = run(capsys, "replay", str(log), "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert set(d) == {"scenario", "controller", "seed", "axes", "extras"}
    assert d["scenario"] == "step_smc_node" and d["controller"] == "smc"
    ex = d["extras"]
    assert ex["log_source"] == "node" and ex["partial"] is False
    assert [(s["axis"], s["from"], s["to"]) for s in ex["steps"]] == [("z", 0.0, -20.0)]
    assert ex["steps"][0]["t_s"] == pytest.approx(5.0, abs=0.011)
    # the same metric code on the same samples: fly's numbers (step time from the scenario) within 1e-9
    for k, v in fly["axes"]["z"].items():
        got = d["axes"]["z"][k]
        if isinstance(v, float) and isinstance(got, float):
            assert got == pytest.approx(v, rel=1e-9, abs=1e-9), k
        else:
            assert got == v, k
    assert {"x~", "y~", "z~", "yaw~", "att_r", "att_p", "att_y"} <= set(d["axes"])
    assert d["axes"]["x~"]["err_rms"] == 0.0  # lockstep, true state: x held exactly


def test_replay_text_and_figures(flown, tmp_path, capsys):
    log, _ = flown
    rc, out, err = run(capsys, "replay", str(log), "--out", str(tmp_path))
    assert rc == 0, err
    assert "steps: z at 5.00 s (0 -> -20)" in out
    assert "scenario step_smc_node  controller smc" in out
    assert (tmp_path / "step_smc_node_replay.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "step_smc_node_replay.json").read_text())["axes"]


def test_from_to_window(flown, capsys):
    log, _ = flown
    rc, out, err = run(capsys, "replay", str(log), "--from", "1", "--to", "4", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["extras"]["scored_window"] == [[1.0, 4.0]] and d["extras"]["steps"] == []
    assert d["axes"]["z~"]["samples"] == 301
    rc, _, err = run(capsys, "replay", str(log), "--from", "4", "--to", "1")
    assert rc == 2 and err.count("\n") == 1 and "--from/--to" in err


def test_compare_ratios(flown, capsys, tmp_path):
    log, _ = flown
    rc, out, err = run(capsys, "compare", str(log), str(log), "--json", "--out", str(tmp_path))
    assert rc == 0, err
    assert json.loads((tmp_path / "compare.json").read_text()) == json.loads(out)
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    d = json.loads(out)
    assert len(d["logs"]) == 2 and len(d["ratios"]) == 1
    z = d["ratios"][0]["axes"]["z"]
    assert z["overshoot_pct"] is None  # 0 / 0
    assert d["ratios"][0]["axes"]["z~"]["iae"] == 1.0  # the same log: every non-zero metric has ratio 1
    if REAL.exists():
        rc, out, err = run(capsys, "compare", str(log), str(REAL))
        assert rc == 0, err
        assert "px4_real_flight_small.ulg / step_smc_node.ulg" in out
        assert "att_r" in out


def test_series_of_node_log_use_scenario_time(flown):
    log, _ = flown
    s = flight_series(load_flight(log, NODE_TOPICS))
    assert s.source == "node" and s.pos_t[0] == 0.0
    ex = score_log(s)["extras"]
    # vehicle_status as the node heard it: armed just before its first control step, disarmed after landing
    [(t_arm, t_disarm)] = ex["armed"]
    assert -1.0 < t_arm < 0.0 and t_disarm > 7.0 and ex["armed_at_start"] is False
    labels = [m for _, _, m in ex["modes"]]
    assert labels[0] == "AUTO_LOITER" and "OFFBOARD" in labels and labels[-1] == "AUTO_LAND"
    t0, t1, _ = ex["modes"][labels.index("OFFBOARD")]
    assert t0 <= 0.0 and t1 >= 7.0  # OFFBOARD for the whole scenario


def test_scenario_time_going_backwards_is_reordered_not_a_traceback(flown):
    """A corrupted double in offboard_law_io.t (found by the mutation fuzz): one clock for the metrics."""
    log, _ = flown
    f = load_flight(log, NODE_TOPICS)
    t = f.extra[("offboard_law_io", 0)].fields["t"]
    t[300], t[301] = t[301] + 0.5, t[300]  # two rows out of order
    s = flight_series(f)
    assert any("not monotonic" in n for n in s.notes)
    assert np.all(np.diff(s.pos_t) >= 0)
    scored = score_log(s)
    clean = score_log(flight_series(load_flight(log, NODE_TOPICS)))
    assert set(scored["axes"]) == set(clean["axes"])  # the same steps and tracking channels found
    assert scored["axes"]["x~"]["samples"] == clean["axes"]["x~"]["samples"] == 700
    assert scored["axes"]["z"]["overshoot_pct"] == clean["axes"]["z"]["overshoot_pct"]


def test_node_log_also_writes_px4_topics_with_px4_field_names(flown):
    """The node's log carries vehicle_local_position, vehicle_attitude, trajectory_setpoint and
    vehicle_attitude_setpoint (PX4's names and fields), each sample equal to the node's own topic's."""
    log, _ = flown
    f = load_flight(log, NODE_TOPICS)
    est = f.extra[("offboard_estimate", 0)]
    ref = f.extra[("offboard_reference", 0)]
    tgt = f.extra[("offboard_attitude_target", 0)]
    n = len(est.t)
    assert n == 700
    lp, att, psp, asp = f.local_position, f.attitude, f.position_setpoint, f.attitude_setpoint
    assert att.source == "vehicle_attitude" and psp.source == "trajectory_setpoint"
    for series in (lp, att, psp, asp):
        np.testing.assert_array_equal(series.t, est.t)  # one PX4 sample per node sample, same timestamp
    for k in ("x", "y", "z", "vx", "vy", "vz"):
        np.testing.assert_array_equal(getattr(lp, k), est.fields[k])
        np.testing.assert_array_equal(getattr(psp, k), ref.fields[k])
    np.testing.assert_array_equal(psp.yaw, ref.fields["yaw"])
    # the quaternion is computed from the logged float32 Euler angles: back to them within float32 rounding
    for k in ("roll", "pitch", "yaw"):
        d = np.angle(np.exp(1j * (getattr(att, k) - est.fields[k])))
        assert np.max(np.abs(d)) < 1e-6, k
    np.testing.assert_array_equal(asp.q_d, np.column_stack([tgt.fields[f"q_d[{i}]"] for i in range(4)]))
    np.testing.assert_array_equal(asp.thrust_body[:, 2], -tgt.fields["thrust"])
    assert np.all(asp.thrust_body[:, :2] == 0.0)
    # what PX4's tools read: pyulog finds the topics under PX4's names with PX4's field names
    from pyulog import ULog

    u = ULog(str(log))
    names = {d.name: d for d in u.data_list}
    for topic, fields in (("vehicle_local_position", ("x", "y", "z", "vx", "vy", "vz", "heading", "xy_valid")),
                          ("vehicle_attitude", ("q[0]", "q[1]", "q[2]", "q[3]")),
                          ("trajectory_setpoint", ("position[0]", "position[2]", "velocity[1]", "yaw")),
                          ("vehicle_attitude_setpoint", ("q_d[0]", "q_d[3]", "thrust_body[2]", "roll_body"))):
        assert topic in names, topic
        for k in fields:
            assert k in names[topic].data, (topic, k)
    np.testing.assert_array_equal(names["vehicle_local_position"].data["heading"], est.fields["yaw"])
    np.testing.assert_array_equal(names["vehicle_attitude_setpoint"].data["pitch_body"], tgt.fields["pitch_d"])
