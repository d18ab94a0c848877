"""Round trip: ULogWriter -> pyulog and ULogWriter -> load_flight, and old PX4 layouts."""

from __future__ import annotations

import numpy as np
import pytest
from pyulog import ULog

from px4_smc.logs import (
    ARMING_STATE_ARMED,
    ARMING_STATE_DISARMED,
    NAV_STATE,
    PX4_TOPIC_SCHEMAS as S,
    ULogWriter,
    load_flight,
)

T0 = 5_000_000  # log start [us since boot]


def euler_to_q(roll, pitch, yaw):
    """ZYX Euler [rad] -> quaternion [w, x, y, z] (independent of the reader)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack(
        [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
         cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=-1)


def f32(a):
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def t_s(ts_us):
    return (np.asarray(ts_us, dtype=np.float64) - T0) * 1e-6


@pytest.fixture(scope="module")
def flight_log(tmp_path_factory):
    """A 4 s flight written like the fake vehicle would; returns (path, truth)."""
    rng = np.random.default_rng(7)
    path = tmp_path_factory.mktemp("rt") / "roundtrip.ulg"
    truth: dict = {}
    ts250 = T0 + 4000 * np.arange(1000)          # 250 Hz for 4 s
    ts50 = T0 + 2000 + 20_000 * np.arange(200)   # 50 Hz
    ts2 = T0 + 500_000 * np.arange(8)            # vehicle_status, 2 Hz
    n = len(ts250)
    pos = rng.normal(size=(n, 3)).cumsum(axis=0) * 0.01
    vel = rng.normal(size=(n, 3))
    eul = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-3, 3, n)])
    q = euler_to_q(*eul.T)
    gyro, acc = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) + [0, 0, -9.81]
    sp_eul = np.column_stack([rng.uniform(-0.3, 0.3, 200), rng.uniform(-0.3, 0.3, 200), rng.uniform(-3, 3, 200)])
    sp_q = euler_to_q(*sp_eul.T)
    thrust = -rng.uniform(0.3, 0.7, 200)
    rates = rng.normal(size=(200, 3))
    pwm = rng.uniform(1000, 2000, size=(200, 16))
    arming = [ARMING_STATE_DISARMED, ARMING_STATE_DISARMED, ARMING_STATE_ARMED, ARMING_STATE_ARMED,
              ARMING_STATE_ARMED, ARMING_STATE_ARMED, ARMING_STATE_ARMED, ARMING_STATE_DISARMED]
    nav = [NAV_STATE["POSCTL"]] * 3 + [NAV_STATE["OFFBOARD"]] * 4 + [NAV_STATE["AUTO_LAND"]]
    truth.update(ts250=ts250, ts50=ts50, ts2=ts2, pos=pos, vel=vel, eul=eul, q=q, gyro=gyro, acc=acc,
                 sp_eul=sp_eul, sp_q=sp_q, thrust=thrust, rates=rates, pwm=pwm, arming=arming, nav=nav)

    with ULogWriter(path, start_timestamp_us=T0) as w:
        w.add_info("sys_name", "px4-smc fake vehicle")
        w.add_info("ver_hw", "PX4_SMC_FAKE")
        w.add_info("ver_sw", "0123456789abcdef")
        w.add_info("ver_sw_release", 0x010E0000, "uint32_t")
        w.add_info_multiple("boot_console_output", ["line 1\n", "line 2\n"])
        w.add_parameter("MC_ROLL_P", 6.5)
        w.add_parameter("MPC_XY_P", 0.95)
        w.add_parameter("SYS_AUTOSTART", 4001)
        lpos = w.add_topic("vehicle_local_position", S["vehicle_local_position"])
        lsp = w.add_topic("vehicle_local_position_setpoint", S["vehicle_local_position_setpoint"])
        traj = w.add_topic("trajectory_setpoint", S["trajectory_setpoint"])
        att = w.add_topic("vehicle_attitude", S["vehicle_attitude"])
        attsp = w.add_topic("vehicle_attitude_setpoint", S["vehicle_attitude_setpoint"])
        rsp = w.add_topic("vehicle_rates_setpoint", S["vehicle_rates_setpoint"])
        ao = [w.add_topic("actuator_outputs", S["actuator_outputs"], multi_id=m) for m in (0, 1)]
        sc = w.add_topic("sensor_combined", S["sensor_combined"])
        vs = w.add_topic("vehicle_status", S["vehicle_status"])
        j50 = 0
        for i, ts in enumerate(ts250):
            ts = int(ts)
            k2 = np.flatnonzero(ts2 == ts)
            if k2.size:
                k = int(k2[0])
                vs.write(ts, arming_state=arming[k], nav_state=nav[k], nav_state_timestamp=ts)
                if k == 2:
                    w.log("INFO", "[commander] Armed by external command", ts)
                if k == 3:
                    w.log("INFO", "[commander] Offboard mode", ts, tag=1)
                if k == 4:
                    w.add_parameter("MC_ROLL_P", 7.25)
            sc.write(ts, gyro_rad=gyro[i], accelerometer_m_s2=acc[i], gyro_integral_dt=4000)
            att.write(ts, timestamp_sample=ts - 100, q=q[i])
            if i % 2 == 0:
                lpos.write(ts, x=pos[i, 0], y=pos[i, 1], z=pos[i, 2], vx=vel[i, 0], vy=vel[i, 1], vz=vel[i, 2],
                           xy_valid=True, z_valid=True, v_xy_valid=True, v_z_valid=True)
            while j50 < len(ts50) and ts50[j50] <= ts + 2000:
                tj = int(ts50[j50])
                lsp.write(tj, x=1.0, y=2.0, z=-3.0 - j50 * 0.01, vx=np.nan, vy=np.nan, vz=0.5, yaw=0.25)
                traj.write(tj, position=(9, 9, 9), yaw=1.0)
                attsp.write(tj, roll_body=sp_eul[j50, 0], pitch_body=sp_eul[j50, 1], yaw_body=sp_eul[j50, 2],
                            q_d=sp_q[j50], thrust_body=(0.0, 0.0, thrust[j50]))
                rsp.write(tj, (*rates[j50], (0.0, 0.0, thrust[j50]), False))  # one item per field
                ao[0].write(tj, noutputs=4, output=pwm[j50])
                ao[1].write(tj, (8, *pwm[j50][::-1]))  # flat
                j50 += 1
        w.log("WARNING", "[commander] Disarmed by landing", int(ts2[7]) + 10)
    return path, truth


def test_pyulog_reads_what_was_written(flight_log):
    path, tr = flight_log
    u = ULog(str(path))
    assert not u.file_corruption
    assert u.start_timestamp == T0
    assert u.msg_info_dict["sys_name"] == "px4-smc fake vehicle"
    assert u.msg_info_dict["ver_sw_release"] == 0x010E0000
    assert u.msg_info_multiple_dict["boot_console_output"] == [["line 1\n", "line 2\n"]]
    assert u.initial_parameters == {"MC_ROLL_P": 6.5, "MPC_XY_P": np.float32(0.95), "SYS_AUTOSTART": 4001}
    assert u.changed_parameters == [(int(tr["ts2"][4]), "MC_ROLL_P", 7.25)]
    names = sorted((d.name, d.multi_id) for d in u.data_list)
    assert names == sorted([
        ("vehicle_local_position", 0), ("vehicle_local_position_setpoint", 0), ("trajectory_setpoint", 0),
        ("vehicle_attitude", 0), ("vehicle_attitude_setpoint", 0), ("vehicle_rates_setpoint", 0),
        ("actuator_outputs", 0), ("actuator_outputs", 1), ("sensor_combined", 0), ("vehicle_status", 0),
    ])
    for name, schema in S.items():
        if (name, 0) in names:
            fields = [f.field_name for f in u.get_dataset(name).field_data]
            assert fields[0] == "timestamp" and len(fields) == sum(
                int(t.split("[")[1][:-1]) if "[" in t else 1 for _, t in schema)

    lp = u.get_dataset("vehicle_local_position").data
    np.testing.assert_array_equal(lp["timestamp"], tr["ts250"][::2])
    for k, axis in enumerate("xyz"):
        np.testing.assert_array_equal(lp[axis], np.float32(tr["pos"][::2, k]))
        np.testing.assert_array_equal(lp["v" + axis], np.float32(tr["vel"][::2, k]))
    assert lp["xy_valid"].all() and not lp["ax"].any()
    at = u.get_dataset("vehicle_attitude").data
    for i in range(4):
        np.testing.assert_array_equal(at[f"q[{i}]"], np.float32(tr["q"][:, i]))
    np.testing.assert_array_equal(at["timestamp_sample"], tr["ts250"] - 100)
    a1 = u.get_dataset("actuator_outputs", 1).data
    np.testing.assert_array_equal(a1["output[0]"], np.float32(tr["pwm"][:, 15]))
    assert set(a1["noutputs"]) == {8}
    vs = u.get_dataset("vehicle_status").data
    assert vs["arming_state"].tolist() == tr["arming"] and vs["nav_state"].tolist() == tr["nav"]
    assert [(m.log_level_str(), m.timestamp, m.message) for m in u.logged_messages] == [
        ("INFO", int(tr["ts2"][2]), "[commander] Armed by external command"),
        ("WARNING", int(tr["ts2"][7]) + 10, "[commander] Disarmed by landing"),
    ]
    assert [m.message for m in u.logged_messages_tagged[1]] == ["[commander] Offboard mode"]


def test_load_flight_reads_what_was_written(flight_log):
    path, tr = flight_log
    f = load_flight(path)
    assert not f.partial, f.notes
    assert f.notes == ()
    assert f.start_timestamp_us == T0
    assert f.duration == t_s(max(tr["ts250"][-1], tr["ts50"][-1]))  # the last sample of any series
    assert f.info["ver_hw"] == "PX4_SMC_FAKE"
    assert f.parameters["MC_ROLL_P"] == 6.5 and f.parameters["MPC_XY_P"] == np.float32(0.95)
    assert f.changed_parameters == ((t_s(tr["ts2"][4]).item(), "MC_ROLL_P", 7.25),)

    lp = f.local_position
    np.testing.assert_array_equal(lp.t, t_s(tr["ts250"][::2]))
    np.testing.assert_array_equal(np.column_stack([lp.x, lp.y, lp.z]), f32(tr["pos"][::2]))
    np.testing.assert_array_equal(np.column_stack([lp.vx, lp.vy, lp.vz]), f32(tr["vel"][::2]))

    sp = f.position_setpoint  # vehicle_local_position_setpoint wins over trajectory_setpoint
    assert sp.source == "vehicle_local_position_setpoint"
    np.testing.assert_array_equal(sp.t, t_s(tr["ts50"]))
    assert np.all(sp.x == 1.0) and np.isnan(sp.vx).all() and np.all(sp.vz == 0.5)
    np.testing.assert_array_equal(sp.z, f32(-3.0 - np.arange(200) * 0.01))
    assert np.all(sp.yaw == 0.25)

    att = f.attitude
    assert att.source == "vehicle_attitude"
    np.testing.assert_array_equal(att.q, f32(tr["q"]))
    np.testing.assert_allclose(att.roll, tr["eul"][:, 0], atol=2e-6)
    np.testing.assert_allclose(att.pitch, tr["eul"][:, 1], atol=2e-6)
    np.testing.assert_allclose(np.angle(np.exp(1j * (att.yaw - tr["eul"][:, 2]))), 0, atol=2e-6)

    asp = f.attitude_setpoint
    np.testing.assert_array_equal(asp.q_d, f32(tr["sp_q"]))
    np.testing.assert_allclose(asp.roll, tr["sp_eul"][:, 0], atol=2e-6)
    np.testing.assert_allclose(asp.pitch, tr["sp_eul"][:, 1], atol=2e-6)
    np.testing.assert_array_equal(asp.thrust_body[:, 2], f32(tr["thrust"]))
    assert not asp.thrust_body[:, :2].any()

    rs = f.rates_setpoint
    np.testing.assert_array_equal(np.column_stack([rs.roll, rs.pitch, rs.yaw]), f32(tr["rates"]))
    np.testing.assert_array_equal(rs.thrust_body[:, 2], f32(tr["thrust"]))

    assert sorted(f.actuator_outputs) == [0, 1]
    np.testing.assert_array_equal(f.actuator_outputs[0].output, f32(tr["pwm"]))
    np.testing.assert_array_equal(f.actuator_outputs[1].output, f32(tr["pwm"][:, ::-1]))
    assert set(f.actuator_outputs[0].noutputs) == {4.0}

    sc = f.sensor_combined
    np.testing.assert_array_equal(sc.gyro, f32(tr["gyro"]))
    np.testing.assert_array_equal(sc.accel, f32(tr["acc"]))

    ts2 = t_s(tr["ts2"])
    assert f.status.arming_state.tolist() == tr["arming"]
    assert f.armed_at_start is False
    assert f.arm_times == (ts2[2],) and f.disarm_times == (ts2[7],)
    assert [(m.t, m.nav_state, m.name) for m in f.mode_changes] == [
        (ts2[0], 2, "POSCTL"), (ts2[3], 14, "OFFBOARD"), (ts2[7], 18, "AUTO_LAND")]
    assert [(m.level_name, m.tag, m.text) for m in f.messages] == [
        ("INFO", None, "[commander] Armed by external command"),
        ("INFO", 1, "[commander] Offboard mode"),
        ("WARNING", None, "[commander] Disarmed by landing"),
    ]
    assert f.messages[0].t == ts2[2] and f.messages[0].timestamp_us == int(tr["ts2"][2])
    assert len(f.commander_messages) == 3


def test_extra_topics(flight_log):
    path, tr = flight_log
    f = load_flight(path, extra_topics=["actuator_outputs", "not_there"])
    ex = f.extra[("actuator_outputs", 1)]
    np.testing.assert_array_equal(ex.t, t_s(tr["ts50"]))
    assert ex.fields["output[3]"].dtype == np.float32
    assert any("not_there" in n for n in f.notes) and not f.partial


def test_old_2017_layout(tmp_path):
    """control_state, roll_body & scalar thrust, q_d_valid, gyro_rad_s, trajectory_setpoint x/y/z."""
    p = tmp_path / "old.ulg"
    eul = np.array([[0.1, -0.2, 1.0], [0.05, 0.0, -2.0]])
    q = euler_to_q(*eul.T)
    with ULogWriter(p, start_timestamp_us=1_000_000) as w:
        w.add_topic("vehicle_local_position", [("x", "float"), ("y", "float"), ("z", "float"),
                                               ("vx", "float"), ("vy", "float"), ("vz", "float")])
        w.add_topic("trajectory_setpoint", [("x", "float"), ("y", "float"), ("z", "float"), ("yaw", "float")])
        w.add_topic("control_state", [("x_acc", "float"), ("q", "float[4]"), ("roll_rate", "float")])
        w.add_topic("vehicle_attitude_setpoint", [
            ("roll_body", "float"), ("pitch_body", "float"), ("yaw_body", "float"),
            ("q_d", "float[4]"), ("q_d_valid", "bool"), ("thrust", "float")])
        w.add_topic("vehicle_rates_setpoint", [("roll", "float"), ("pitch", "float"), ("yaw", "float"),
                                               ("thrust", "float")])
        w.add_topic("sensor_combined", [("gyro_rad_s", "float[3]"), ("accelerometer_m_s2", "float[3]")])
        w.add_topic("actuator_outputs", [("noutputs", "uint32_t"), ("output", "float[8]")])
        for k in range(2):
            ts = 1_000_000 + 10_000 * k
            w.write("vehicle_local_position", 0, ts, x=k, z=-k)
            w.write("trajectory_setpoint", 0, ts, x=1, y=2, z=3, yaw=0.5)
            w.write("control_state", 0, ts, q=q[k])
            w.write("vehicle_attitude_setpoint", 0, ts, roll_body=eul[k, 0], pitch_body=eul[k, 1],
                    yaw_body=eul[k, 2], q_d=(1, 0, 0, 0), q_d_valid=False, thrust=0.6)
            w.write("vehicle_rates_setpoint", 0, ts, roll=0.1, thrust=0.5)
            w.write("sensor_combined", 0, ts, gyro_rad_s=(1, 2, 3), accelerometer_m_s2=(0, 0, -9.8))
            w.write("actuator_outputs", 0, ts, noutputs=4, output=[1100] * 8)
    f = load_flight(p)
    assert not f.partial, f.notes
    assert f.attitude.source == "control_state"
    np.testing.assert_allclose(np.column_stack([f.attitude.roll, f.attitude.pitch, f.attitude.yaw]), eul, atol=2e-6)
    asp = f.attitude_setpoint
    assert np.isnan(asp.q_d).all()  # q_d_valid false -> not used
    np.testing.assert_array_equal(asp.roll, f32(eul[:, 0]))
    np.testing.assert_array_equal(asp.thrust_body, [[0, 0, -np.float32(0.6)]] * 2)
    np.testing.assert_array_equal(f.rates_setpoint.thrust_body[:, 2], [-0.5, -0.5])
    assert f.position_setpoint.source == "trajectory_setpoint"
    assert np.isnan(f.position_setpoint.vx).all()
    assert f.sensor_combined.gyro.tolist() == [[1, 2, 3]] * 2
    assert f.actuator_outputs[0].output.shape == (2, 8)
    assert f.status is None and f.arm_times == () and f.armed_at_start is None
    assert any("vehicle_status not in log" in n for n in f.notes)
    assert any("velocity" in n for n in f.notes)


def test_2016_attitude_euler_and_new_trajectory_layout(tmp_path):
    p = tmp_path / "old2016.ulg"
    with ULogWriter(p) as w:
        w.add_topic("vehicle_attitude", [("roll", "float"), ("pitch", "float"), ("yaw", "float")])
        w.add_topic("trajectory_setpoint", S["trajectory_setpoint"])
        w.write("vehicle_attitude", 0, 10, roll=0.25, pitch=-0.5, yaw=2.0)
        w.write("trajectory_setpoint", 0, 10, position=(1, 2, -3), velocity=(0.5, 0, 0), yaw=0.1)
    f = load_flight(p)
    assert f.attitude.roll.tolist() == [0.25] and np.isnan(f.attitude.q).all()
    sp = f.position_setpoint
    assert (sp.x[0], sp.y[0], sp.z[0], sp.vx[0]) == (1, 2, -3, 0.5)
    assert f.local_position is None and not f.partial


def test_unknown_layout_is_partial_not_an_exception(tmp_path):
    p = tmp_path / "weird.ulg"
    with ULogWriter(p) as w:
        w.add_topic("vehicle_local_position", [("x", "float"), ("y", "float")])  # no z, no velocity
        w.add_topic("vehicle_attitude", [("something", "float")])
        w.write("vehicle_local_position", 0, 10, x=1)
        w.write("vehicle_attitude", 0, 10, something=1)
    f = load_flight(p)
    assert f.partial
    assert f.local_position is None and f.attitude is None
    assert any("vehicle_local_position: field 'z' not in log" in n for n in f.notes)
