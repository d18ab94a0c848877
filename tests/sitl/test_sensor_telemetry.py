"""One sensor suite: what the fake vehicle sends is what its estimator fused."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as M

from px4_smc.config import load_config
from sitl.core import VehicleCore


@pytest.mark.parametrize("estimator", ["ekf", "truth"])
def test_highres_imu_baro_gps_sent_are_the_samples_the_estimator_took(estimator):
    core = VehicleCore(load_config(sets=[f"simulation.estimator={estimator}"]), seed=5)
    chain = core.estimator if estimator == "ekf" else core.estimator._sensors
    fused = {"imu": None, "baro": None, "gps": None}
    inner = chain.estimator
    update = inner.update

    def record(smp):
        kind = type(smp).__name__.replace("Sample", "").lower()
        if kind in fused:
            fused[kind] = smp
        update(smp)

    inner.update = record  # the estimator (EKF, or nothing with truth) sees each sample through this
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    dec = M.MAVLink(None)
    core.handle(dec.decode(bytearray(mav.command_long_encode(1, 1, 511, 0, M.MAVLINK_MSG_ID_HIGHRES_IMU, 4000,
                                                               0, 0, 0, 0, 0).pack(mav))), "onboard")
    seen = {"HIGHRES_IMU": 0, "SCALED_PRESSURE": 0, "GPS_RAW_INT": 0}
    for _ in range(1500):
        core.outbox.clear()
        core.advance(1)
        for msg, _link in core.outbox:
            kind = msg.get_type()
            if kind == "HIGHRES_IMU" and fused["imu"] is not None:
                imu = fused["imu"]
                assert (msg.xacc, msg.yacc, msg.zacc) == imu.accel
                assert (msg.xgyro, msg.ygyro, msg.zgyro) == imu.gyro
                seen[kind] += 1
            elif kind == "SCALED_PRESSURE" and fused["baro"] is not None:
                assert msg.press_abs == fused["baro"].pressure
                seen[kind] += 1
            elif kind == "GPS_RAW_INT" and fused["gps"] is not None:
                g = fused["gps"]
                assert (msg.lat, msg.lon, msg.alt, msg.time_usec) == (g.lat_e7, g.lon_e7, g.alt_mm, int(g.t * 1e6))
                seen[kind] += 1
    assert seen["HIGHRES_IMU"] >= 300 and seen["SCALED_PRESSURE"] >= 5 and seen["GPS_RAW_INT"] >= 8, seen


def _command(core, mav, dec, *args):
    core.handle(dec.decode(bytearray(mav.command_long_encode(1, 1, *args).pack(mav))), "onboard")


def test_truth_estimator_samples_sensors_only_while_something_reads_them():
    """With ``truth`` the samples only feed HIGHRES_IMU / SCALED_PRESSURE / GPS_RAW_INT (and the log):
    stopped, the suite is not sampled and the flight is the same; asked for again, fresh samples."""
    cfg = load_config(sets=["simulation.estimator=truth"])
    mav, dec = M.MAVLink(None, srcSystem=255, srcComponent=190), M.MAVLink(None)
    quiet, loud = VehicleCore(cfg, seed=3), VehicleCore(cfg, seed=3)
    for mid in (M.MAVLINK_MSG_ID_HIGHRES_IMU, M.MAVLINK_MSG_ID_SCALED_PRESSURE, M.MAVLINK_MSG_ID_GPS_RAW_INT):
        _command(quiet, mav, dec, 511, 0, mid, -1, 0, 0, 0, 0, 0)
    taken = []
    update = quiet.estimator._sensors.suite.update
    quiet.estimator._sensors.suite.update = lambda t, *a: taken.append(t) or update(t, *a)
    for core in (quiet, loud):  # armed, a thrust step: the plant moves
        _command(core, mav, dec, 176, 0, 1, 6, 0, 0, 0, 0, 0)
        for _ in range(40):
            core.handle(dec.decode(bytearray(mav.set_attitude_target_encode(
                core.time_boot_ms, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.8).pack(mav))), "onboard")
            if core.time_boot_ms == 100:
                _command(core, mav, dec, 400, 0, 1, 0, 0, 0, 0, 0, 0)
            core.advance(20)
    assert taken == [] and loud.estimator.latest  # no sample without a reader; the loud one sampled
    assert loud.state[2] < -0.1  # it climbed
    assert quiet.state.tolist() == loud.state.tolist()  # the same flight, bit for bit
    _command(quiet, mav, dec, 511, 0, M.MAVLINK_MSG_ID_HIGHRES_IMU, 4000, 0, 0, 0, 0, 0)
    t_on = quiet.t
    quiet.outbox.clear()
    quiet.advance(200)
    imu = [m for m, _ in quiet.outbox if m.get_type() == "HIGHRES_IMU"]
    assert len(imu) >= 45 and taken and min(taken) >= t_on
    assert quiet.imu is not None and quiet.imu.t >= t_on
    assert (imu[-1].xacc, imu[-1].yacc, imu[-1].zacc) == quiet.imu.accel
