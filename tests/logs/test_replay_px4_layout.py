"""Segmentation and scoring of a PX4-layout log with known answers, and the pure segment functions.

A synthetic 20 s log (PX4 >= 1.13 layout, ``trajectory_setpoint``): disarmed until
1 s, POSCTL then OFFBOARD at 2 s, an x step 0 -> 2 m at 5 s, a yaw step 0 -> 45 deg
at 8 s, a y ramp from 12 s to 16 s, AUTO_LAND at 18 s, disarmed at 19 s. The vehicle
follows every reference through a first-order lag (tau = 0.5 s), so the step metrics
have closed forms: Mp = 0, Tr (10-90 %) = tau ln 9, Ts (2 %) = tau ln 50.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from px4_smc.cli import main
from px4_smc.logs import ARMING_STATE_ARMED, ARMING_STATE_DISARMED, NAV_STATE, PX4_TOPIC_SCHEMAS as S, ULogWriter
from px4_smc.logs.segments import armed_intervals, intersect, mode_intervals, segment_reference, zoh

T0 = 3_000_000
TAU = 0.5
DT = 0.01


def euler_to_q(roll, pitch, yaw):
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=-1)


def reference(t):
    x = np.where(t >= 5.0, 2.0, 0.0)
    y = np.clip((t - 12.0) * 0.5, 0.0, 2.0)
    z = np.full_like(t, -5.0)
    yaw = np.where(t >= 8.0, math.radians(45.0), 0.0)
    return np.column_stack([x, y, z, yaw])


@pytest.fixture(scope="module")
def px4_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("px4") / "synthetic_px4.ulg"
    t = np.arange(0.0, 20.0, DT)
    ref = reference(t)
    flown = np.zeros_like(ref)
    flown[0] = ref[0]
    a = DT / TAU
    for k in range(1, len(t)):  # exact discretisation of a first-order lag of a held input
        flown[k] = flown[k - 1] + (1.0 - math.exp(-a)) * (ref[k - 1] - flown[k - 1])
    with ULogWriter(path, start_timestamp_us=T0) as w:
        w.add_info("sys_name", "PX4")
        w.add_parameter("MPC_THR_HOVER", 0.5)
        lp = w.add_topic("vehicle_local_position", S["vehicle_local_position"])
        va = w.add_topic("vehicle_attitude", S["vehicle_attitude"])
        ts = w.add_topic("trajectory_setpoint", S["trajectory_setpoint"])
        vas = w.add_topic("vehicle_attitude_setpoint", S["vehicle_attitude_setpoint"])
        st = w.add_topic("vehicle_status", S["vehicle_status"])
        for k, tk in enumerate(t):
            us = T0 + int(round(tk * 1e6))
            if k % 50 == 0:
                armed = 1.0 <= tk < 19.0
                nav = NAV_STATE["POSCTL"] if tk < 2.0 else (NAV_STATE["OFFBOARD"] if tk < 18.0 else
                                                            NAV_STATE["AUTO_LAND"])
                st.write(us, arming_state=ARMING_STATE_ARMED if armed else ARMING_STATE_DISARMED, nav_state=nav)
            f = flown[k]
            lp.write(us, x=f[0], y=f[1], z=f[2], vx=0.0, vy=0.0, vz=0.0)
            va.write(us, q=tuple(euler_to_q(0.0, 0.0, f[3])))
            r = ref[k]
            ts.write(us, position=(r[0], r[1], r[2]), velocity=(math.nan,) * 3, yaw=r[3])
            vas.write(us, q_d=tuple(euler_to_q(0.0, 0.0, r[3])), thrust_body=(0.0, 0.0, -0.5))
    return path


def replay(capsys, *argv):
    rc = main(["replay", *argv, "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out)


def test_found_armed_modes_and_steps(px4_log, capsys):
    d = replay(capsys, str(px4_log))
    ex = d["extras"]
    assert ex["armed"] == [[pytest.approx(1.0), pytest.approx(19.0)]] and ex["armed_at_start"] is False
    assert [m[2] for m in ex["modes"]] == ["POSCTL", "OFFBOARD", "AUTO_LAND"]
    assert [m[0] for m in ex["modes"]] == [pytest.approx(0.0), pytest.approx(2.0), pytest.approx(18.0)]
    steps = {s["axis"]: s for s in ex["steps"]}
    assert set(steps) == {"x", "yaw", "hdg"}  # the y ramp is continuous
    assert steps["hdg"]["source"] == "attitude setpoint" and steps["hdg"]["t_s"] == pytest.approx(8.0)
    assert steps["x"]["t_s"] == pytest.approx(5.0) and steps["x"]["to"] == pytest.approx(2.0)
    assert steps["yaw"]["t_s"] == pytest.approx(8.0) and steps["yaw"]["to"] == pytest.approx(45.0)


def test_step_metrics_have_the_closed_forms(px4_log, capsys):
    d = replay(capsys, str(px4_log))
    for ax in ("x", "yaw"):
        m = d["axes"][ax]
        assert m["overshoot_pct"] == pytest.approx(0.0, abs=1e-6), ax
        assert m["rise_time_s"] == pytest.approx(TAU * math.log(9.0), abs=0.02), ax
        assert m["settling_time_s"] == pytest.approx(TAU * math.log(50.0), abs=0.02), ax
    assert d["axes"]["x"]["iae"] is not None  # window [5 + 2 Ts, +10 s] clipped to the hold


def test_continuous_references_and_attitude_tracking(px4_log, capsys):
    d = replay(capsys, str(px4_log))
    y = d["axes"]["y~"]
    # a ramp of 0.5 m/s through a lag of 0.5 s: the error settles at -0.25 m
    assert y["err_min"] == pytest.approx(-0.25, abs=0.01) and y["err_max"] <= 1e-9
    assert d["axes"]["att_y"]["err_min"] == pytest.approx(-45.0, abs=1.0)
    assert "z" not in d["axes"] and d["axes"]["z~"]["err_rms"] == pytest.approx(0.0, abs=1e-5)


def test_from_to_restricts_the_steps(px4_log, capsys):
    d = replay(capsys, str(px4_log), "--from", "7", "--to", "11")
    assert [s["axis"] for s in d["extras"]["steps"]] == ["yaw", "hdg"]
    assert d["extras"]["scored_window"] == [[7.0, 11.0]]


def test_rerun_on_a_px4_layout_log_compares(px4_log, capsys):
    d = replay(capsys, str(px4_log), "--rerun")
    rr = d["extras"]["rerun"]
    assert rr["inputs"].startswith("PX4 topics") and rr["bit_exact"] is False
    assert set(rr["channels"]) == {"roll_d", "pitch_d", "yaw_d", "thrust"}
    assert rr["steps"] == 2000 and rr["vehicle_profile"] == "px4_sih_quadx"
    assert rr["channels"]["yaw_d"]["max_abs"] == pytest.approx(0.0, abs=1e-6)  # the law passes yaw through


# ------------------------------------------------------------------ pure functions


def test_segment_reference_steps_and_pieces():
    t = np.arange(0.0, 10.0, 0.1)
    ref = np.where(t >= 2.0, 1.0, 0.0) + np.where(t >= 6.0, np.clip(t - 6.0, 0, None), 0.0)
    seg = segment_reference(t, ref, 0.5)
    # the ramp has no jump > 0.5, so it is in the piece of the jump at 2 s: not held, not a step
    assert seg.steps == () and [(p.kind, p.t0) for p in seg.pieces] == [("continuous", 0.0),
                                                                         ("continuous", pytest.approx(2.0))]
    seg = segment_reference(t, ref, 0.05)  # now every ramp sample is a jump: one-sample pieces, continuous
    assert [(s.t, s.before, s.after) for s in seg.steps] == [(pytest.approx(2.0), 0.0, 1.0)]
    assert seg.steps[0].t_end == pytest.approx(6.1) and len(seg.continuous) == len(seg.pieces) - 1


def test_segment_reference_short_hold_and_nan():
    t = np.arange(0.0, 3.0, 0.1)
    ref = np.where(t >= 2.5, 1.0, 0.0)
    assert segment_reference(t, ref, 0.5).steps == ()  # held 0.4 s < min_hold_s
    ref = ref.copy()
    ref[10] = np.nan
    seg = segment_reference(t, ref, 0.5, min_hold_s=0.1)
    assert len(seg.steps) == 1
    assert segment_reference(np.zeros(0), np.zeros(0), 1.0).pieces == ()


def test_armed_modes_zoh_intersect():
    iv = armed_intervals(np.array([0.0, 1.0, 2.0, 3.0, 4.0]), np.array([True, True, False, True, True]), 9.0)
    assert [(i.t0, i.t1) for i in iv] == [(0.0, 2.0), (3.0, 9.0)]
    m = mode_intervals(((0.0, "MANUAL"), (5.0, "OFFBOARD")), 9.0)
    assert [(i.t0, i.t1, i.label) for i in m] == [(0.0, 5.0, "MANUAL"), (5.0, 9.0, "OFFBOARD")]
    assert [(i.t0, i.t1) for i in intersect(iv, 1.0, 4.0)] == [(1.0, 2.0), (3.0, 4.0)]
    z = zoh(np.array([1.0, 2.0]), np.array([10.0, 20.0]), np.array([0.5, 1.0, 1.5, 2.5]))
    assert np.isnan(z[0]) and list(z[1:]) == [10.0, 10.0, 20.0]


def test_a_hold_ends_at_a_mode_change():
    """Stock PX4's y in the step scenario: 0 -> 4 m at 10 s, held, then AUTO_LAND at 20 s lands where the
    vehicle is (its setpoint drifts 0.2 m, out of the 2 % band of the step): the hold ends at the mode change."""
    t = np.arange(0.0, 30.0, 0.1)
    ref = np.where(t >= 10.0, 4.0, 0.0) + np.where(t >= 20.0, 0.02 * (t - 20.0), 0.0)
    assert segment_reference(t, ref, 0.2).steps == ()  # the drift spoils the hold
    seg = segment_reference(t, ref, 0.2, breaks=(20.0,))
    assert [(s.t, s.before, s.after, s.from_estimate) for s in seg.steps] == [(pytest.approx(10.0), 0.0, 4.0, False)]
    assert seg.steps[0].t_end == pytest.approx(20.0)
    # the AUTO_LAND piece starts at the break: no jump is seen across it, and it is continuous
    assert [(p.t0, p.kind) for p in seg.pieces][-1] == (pytest.approx(20.0), "continuous")


def test_first_setpoint_after_a_gap_is_a_step_from_the_estimate():
    """PX4 logs NaN setpoints until OFFBOARD takes over; the first finite one (-20 m) is the climb from
    where the vehicle stood (its estimate, -0.35 m on the ground), a step when the vehicle held there."""
    t = np.arange(0.0, 20.0, 0.1)
    ref = np.where(t >= 5.0, -20.0, np.nan)
    ground = np.full_like(t, -0.35)
    assert segment_reference(t, ref, 0.2).steps == ()  # without the estimate nothing says where it came from
    seg = segment_reference(t, ref, 0.2, flown=ground)
    assert [(s.t, s.before, s.after, s.from_estimate) for s in seg.steps] == [
        (pytest.approx(5.0), -0.35, -20.0, True)]
    # moving before (a 1 m/s drift: 1 m over the look-back, > 2 % of the 19.65 m step): not holding, no step
    assert segment_reference(t, ref, 0.2, flown=-0.35 - 1.0 * t).steps == ()
    # already where the setpoint is (AUTO_LAND after OFFBOARD): no step
    assert segment_reference(t, ref, 0.2, flown=np.full_like(t, -20.05)).steps == ()
    # the same after a break instead of a gap, with a finite setpoint before it from another mode
    ref2 = np.where(t >= 5.0, -20.0, 0.0)
    seg = segment_reference(t, ref2, 0.2, breaks=(5.0,), flown=np.where(t >= 5.0, np.nan, -0.35))
    assert seg.steps == ()  # the estimate at the step is unknown
    seg = segment_reference(t, ref2, 0.2, breaks=(5.0,), flown=ground)
    assert [(s.before, s.from_estimate) for s in seg.steps] == [(-0.35, True)]


def test_zoh_max_age():
    z = zoh(np.array([1.0, 2.0]), np.array([10.0, 20.0]), np.array([1.5, 2.5, 3.5]), max_age=1.0)
    assert list(z[:2]) == [10.0, 20.0] and np.isnan(z[2])  # 1.5 s after the last sample: stale
