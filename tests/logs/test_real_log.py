"""Golden test: a real PX4 log, read by pyulog directly and by load_flight.

The expected values live in golden/px4_real_flight_small.json, produced once
from pyulog by make_golden.py (not by px4_smc.logs).

Facts of this log established that way (see the README next to it for its
origin): PX4 v1.11.2 on a CubeOrange (ver_sw_branch v1.11.2_w_rc_sysid),
header timestamp 20.309082 s after boot; the flight topics span 6.51 s
(up to 26.822868 s after boot), while pyulog's last_timestamp is 1194.37 s
because of one ``mission`` sample with an unrelated timestamp. The vehicle is
already armed when logging starts (no arming transition in the log) and
disarms at 25.829736 s, together with "[commander] Disarmed by landing".
"""

from __future__ import annotations

import datetime
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

from px4_smc.frames import quats_to_euler
from px4_smc.logs import Flight, load_flight

LOG = Path(__file__).resolve().parents[2].parent / "shared" / "ulog" / "px4_real_flight_small.ulg"
GOLDEN = Path(__file__).parent / "golden" / "px4_real_flight_small.json"

pytestmark = pytest.mark.skipif(not LOG.exists(), reason=f"{LOG} not available")


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text())


@pytest.fixture(scope="module")
def ulog() -> ULog:
    return ULog(str(LOG))


@pytest.fixture(scope="module")
def flight() -> Flight:
    return load_flight(LOG)


def hms(timestamp_us: int) -> str:
    """Boot time as pyulog's ulog_messages prints it, e.g. '0:00:22'."""
    return str(datetime.timedelta(seconds=int(timestamp_us // 1_000_000)))


def t_of(golden: dict, timestamp_us: int) -> float:
    return (timestamp_us - golden["start_timestamp_us"]) * 1e-6


def test_log_file_is_the_golden_one(golden):
    raw = LOG.read_bytes()
    assert len(raw) == golden["size_bytes"]
    assert hashlib.sha256(raw).hexdigest() == golden["sha256"], (
        "the real log changed: re-run tests/logs/make_golden.py and review the diff"
    )


# ---------------------------------------------------------------- pyulog itself


def test_pyulog_reads_the_golden_facts(ulog, golden):
    assert ulog.start_timestamp == golden["start_timestamp_us"] == 20_309_082
    assert ulog.last_timestamp == golden["pyulog_last_timestamp_us"]
    assert not ulog.file_corruption
    assert {k: ulog.msg_info_dict[k] for k in golden["info"]} == golden["info"]
    assert ulog.msg_info_dict["sys_name"] == "PX4"
    assert len(ulog.initial_parameters) == golden["n_parameters"] == 980
    topics = [
        [d.name, d.multi_id, len(d.data["timestamp"]), int(d.data["timestamp"][0]), int(d.data["timestamp"][-1])]
        for d in ulog.data_list
    ]
    assert topics == golden["topics"]


def test_expected_topics_exist(golden):
    names = {t[0] for t in golden["topics"]}
    for name in (
        "vehicle_local_position",
        "vehicle_attitude",
        "vehicle_attitude_setpoint",
        "vehicle_rates_setpoint",
        "actuator_outputs",
        "sensor_combined",
        "vehicle_status",
    ):
        assert name in names
    # absent in this (v1.11) log: the reader must cope
    for name in ("vehicle_local_position_setpoint", "trajectory_setpoint", "control_state"):
        assert name not in names
    counts = {(t[0], t[1]): t[2] for t in golden["topics"]}
    assert counts[("vehicle_local_position", 0)] == 636
    assert counts[("vehicle_attitude", 0)] == 1298
    assert counts[("actuator_outputs", 0)] == counts[("actuator_outputs", 1)] == 65


def test_commander_messages_match_readme(golden):
    msgs = golden["logged_messages"]
    assert [(hms(ts), text) for ts, _, _, text in msgs] == [
        ("0:00:22", "[commander] Takeoff detected"),
        ("0:00:23", "[commander] Landing detected"),
        ("0:00:25", "[commander] Disarmed by landing"),
    ]


# ---------------------------------------------------------------- load_flight


def test_flight_overview(flight, golden):
    assert not flight.partial
    assert flight.start_timestamp_us == golden["start_timestamp_us"]
    assert flight.duration == pytest.approx(golden["flight_duration_s"], abs=1e-9)
    assert flight.duration == pytest.approx(6.513786, abs=1e-9)
    assert flight.info["ver_hw"] == "CUBEPILOT_CUBEORANGE"
    assert flight.info["ver_sw_branch"] == "v1.11.2_w_rc_sysid"
    assert len(flight.parameters) == 980
    for k, v in golden["parameters"].items():
        assert flight.parameters[k] == v
    assert flight.changed_parameters == ()
    assert set(flight.formats) == set(golden["formats"])
    # the only thing missing is a local position setpoint (not logged by v1.11 here)
    assert flight.position_setpoint is None
    assert len(flight.notes) == 1 and "position setpoint" in flight.notes[0]


def test_flight_topics_and_counts(flight, golden):
    expected = {(n, m): (c, first, last) for n, m, c, first, last in golden["topics"]}
    for name, mid, n in flight.topics:
        assert expected[(name, mid)][0] == n
    lp = flight.local_position
    n, first, last = expected[("vehicle_local_position", 0)]
    assert len(lp.t) == n == 636
    assert lp.t[0] == pytest.approx(t_of(golden, first), abs=1e-9)
    assert lp.t[-1] == pytest.approx(t_of(golden, last), abs=1e-9)
    assert lp.t[0] == pytest.approx(20_321_827e-6 - 20_309_082e-6, abs=1e-9)
    assert np.all(np.diff(lp.t) > 0)
    assert len(flight.attitude.t) == expected[("vehicle_attitude", 0)][0]
    assert len(flight.rates_setpoint.t) == expected[("vehicle_rates_setpoint", 0)][0]
    assert len(flight.sensor_combined.t) == expected[("sensor_combined", 0)][0]
    assert sorted(flight.actuator_outputs) == [0, 1]


def _check_samples(golden, name, t, columns):
    g = golden["samples"][name]
    idx = g["index"]
    np.testing.assert_allclose(t[idx], [t_of(golden, ts) for ts in g["timestamp"]], rtol=0, atol=1e-9)
    for field, values in columns.items():
        assert list(values[idx]) == g[field], f"{name}.{field}"


def test_flight_sample_values(flight, golden):
    lp = flight.local_position
    _check_samples(golden, "vehicle_local_position", lp.t,
                   {"x": lp.x, "y": lp.y, "z": lp.z, "vx": lp.vx, "vy": lp.vy, "vz": lp.vz})
    att = flight.attitude
    assert att.source == "vehicle_attitude"
    _check_samples(golden, "vehicle_attitude", att.t, {f"q[{i}]": att.q[:, i] for i in range(4)})
    sp = flight.attitude_setpoint
    _check_samples(golden, "vehicle_attitude_setpoint", sp.t,
                   {**{f"q_d[{i}]": sp.q_d[:, i] for i in range(4)},
                    **{f"thrust_body[{i}]": sp.thrust_body[:, i] for i in range(3)}})
    rs = flight.rates_setpoint
    _check_samples(golden, "vehicle_rates_setpoint", rs.t,
                   {"roll": rs.roll, "pitch": rs.pitch, "yaw": rs.yaw,
                    **{f"thrust_body[{i}]": rs.thrust_body[:, i] for i in range(3)}})
    sc = flight.sensor_combined
    _check_samples(golden, "sensor_combined", sc.t,
                   {**{f"gyro_rad[{i}]": sc.gyro[:, i] for i in range(3)},
                    **{f"accelerometer_m_s2[{i}]": sc.accel[:, i] for i in range(3)}})
    for mid in (0, 1):
        ao = flight.actuator_outputs[mid]
        _check_samples(golden, f"actuator_outputs/{mid}", ao.t,
                       {"noutputs": ao.noutputs, **{f"output[{k}]": ao.output[:, k] for k in range(16)}})
    # a few values spelled out, so the golden file is not the only record
    assert lp.z[0] == np.float32(-1.1676559448242188)
    assert flight.actuator_outputs[0].output[0, :4].tolist() == [1596.0, 1491.0, 950.0, 1508.0]


def test_euler_angles_agree_with_px4(flight, golden, ulog):
    # PX4 v1.11 logs both q_d and roll/pitch/yaw_body: our q_d -> Euler must match them.
    sp = flight.attitude_setpoint
    g = golden["samples"]["vehicle_attitude_setpoint"]
    idx = g["index"]
    np.testing.assert_allclose(sp.roll[idx], g["roll_body"], atol=2e-6)
    np.testing.assert_allclose(sp.pitch[idx], g["pitch_body"], atol=2e-6)
    np.testing.assert_allclose(sp.yaw[idx], g["yaw_body"], atol=2e-6)
    d = ulog.get_dataset("vehicle_attitude_setpoint").data
    np.testing.assert_allclose(sp.roll, d["roll_body"], atol=1e-5)
    np.testing.assert_allclose(sp.pitch, d["pitch_body"], atol=1e-5)
    np.testing.assert_allclose(sp.yaw, d["yaw_body"], atol=1e-5)
    # attitude yaw vs. the EKF heading logged in vehicle_local_position
    lp = ulog.get_dataset("vehicle_local_position").data
    att = flight.attitude
    ts_att = ulog.get_dataset("vehicle_attitude").data["timestamp"]
    common, i_att, i_lp = np.intersect1d(ts_att, lp["timestamp"], return_indices=True)
    assert len(common) > 100
    dyaw = np.angle(np.exp(1j * (att.yaw[i_att] - lp["heading"][i_lp])))
    assert np.max(np.abs(dyaw)) < 1e-4
    roll, pitch, yaw = quats_to_euler(att.q)
    np.testing.assert_array_equal(roll, att.roll)


def test_arming_and_modes_match_commander_messages(flight, golden):
    vs = golden["vehicle_status"]
    st = flight.status
    assert st.arming_state.tolist() == vs["arming_state"]
    assert st.nav_state.tolist() == vs["nav_state"]
    assert flight.armed_at_start is True  # logging started with the vehicle armed
    assert flight.arm_times == ()
    assert len(flight.disarm_times) == 1
    assert flight.disarm_times[0] == pytest.approx(t_of(golden, 25_829_736), abs=1e-9)
    [mode] = flight.mode_changes
    assert (mode.nav_state, mode.name) == (0, "MANUAL")

    cm = flight.commander_messages
    assert [(hms(m.timestamp_us), m.text, m.level_name) for m in cm] == [
        ("0:00:22", "[commander] Takeoff detected", "INFO"),
        ("0:00:23", "[commander] Landing detected", "INFO"),
        ("0:00:25", "[commander] Disarmed by landing", "INFO"),
    ]
    assert [m.timestamp_us for m in cm] == [m[0] for m in golden["logged_messages"]]
    disarm_msg = cm[2]
    assert abs(flight.disarm_times[0] - disarm_msg.t) < 0.1
    # takeoff and landing happen while armed
    takeoff, landing = cm[0].t, cm[1].t
    assert 0 < takeoff < landing < flight.disarm_times[0]
    armed_then = st.armed[np.searchsorted(st.t, [takeoff, landing]) - 1]
    assert armed_then.all()
