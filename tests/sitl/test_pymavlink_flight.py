"""A pymavlink-only client flies the fake vehicle over UDP, as it would fly PX4 SITL."""

from __future__ import annotations

import os
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from sitl import custom_mode  # noqa: E402


OFFBOARD = custom_mode("OFFBOARD")
POSCTL = custom_mode("POSCTL")


def _client(port):
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                      dialect="common")


def _wait(m, types, cond=lambda msg: True, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = m.recv_match(type=types, blocking=True, timeout=0.1)
        if msg is not None and cond(msg):
            return msg
    raise AssertionError(f"no {types} within {timeout} s")


def _command(m, cmd, *params, timeout=3.0):
    p = list(params) + [0.0] * (7 - len(params))
    m.mav.command_long_send(1, 1, cmd, 0, *p)
    return _wait(m, "COMMAND_ACK", lambda a: a.command == cmd, timeout).result


def _setpoint(m, thrust, t0):
    m.mav.set_attitude_target_send(int((time.monotonic() - t0) * 1000), 1, 1, 0b00000111,
                                   [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, thrust)


def test_pymavlink_offboard_flight_and_failsafe(vehicle_factory, udp_port):
    port = udp_port
    m = _client(port)
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{port}"], speed=1.0)
    hb = _wait(m, "HEARTBEAT", lambda h: h.get_srcSystem() == 1)
    assert hb.type == mavutil.mavlink.MAV_TYPE_QUADROTOR and hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
    assert hb.custom_mode == 50593792 and hb.base_mode == 29
    att = _wait(m, "ATTITUDE")
    pos = _wait(m, "LOCAL_POSITION_NED")
    assert abs(att.roll) < 1e-6 and abs(pos.z) < 1e-6
    # arming in HOLD on the ground is accepted; disarm again
    assert _command(m, 400, 1) == 0
    assert _command(m, 400, 0) == 0
    # stream attitude setpoints at ~50 Hz, then OFFBOARD and arm
    t0 = time.monotonic()
    hover = fv.core.hover
    for _ in range(25):
        _setpoint(m, hover + 0.15, t0)
        time.sleep(0.02)
    assert _command(m, 176, 1, 6) == 0
    assert _command(m, 400, 1) == 0
    hb = _wait(m, "HEARTBEAT", lambda h: h.custom_mode == OFFBOARD and h.base_mode & 128)
    end = time.monotonic() + 2.5
    while time.monotonic() < end:
        _setpoint(m, hover + 0.15, t0)
        m.recv_match(blocking=False)
        time.sleep(0.02)
    pos = _wait(m, "LOCAL_POSITION_NED", lambda p: p.z < -1.0, timeout=2.0)  # climbs: thrust > hover
    assert pos.vz < 0
    # stop streaming: PX4 leaves OFFBOARD for Position after COM_OF_LOSS_T
    t_stop = time.monotonic()
    sp_stop_us = fv.core.last_sp_us
    hb = _wait(m, "HEARTBEAT", lambda h: h.custom_mode != OFFBOARD, timeout=4.0)
    assert hb.custom_mode == POSCTL
    assert time.monotonic() - t_stop <= 1.0 + 0.5 + 0.3  # wall clock, speed 1 (+ scheduling slack)
    t_fs = [t for t, _, text in fv.core.statustexts if "Offboard signal lost" in text]
    assert t_fs and (t_fs[0] - sp_stop_us) * 1e-6 <= fv.core.params["COM_OF_LOSS_T"] + 0.5
    txt = _wait(m, "STATUSTEXT", lambda s: "Offboard" in s.text, timeout=2.0)
    assert "Position" in txt.text
    m.close()
