"""Lockstep: a client that answers every frame gets the same flight, log and all, every time."""

from __future__ import annotations

import os
import time

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402
from pyulog import ULog  # noqa: E402


def fly_lockstep(vehicle_factory, port, log_dir, sim_seconds=3.0):
    """Hover-climb to 2 m with a P-D thrust law answering each frame; return the vehicle."""
    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255, source_component=190,
                                   dialect="common")
    fv = vehicle_factory(urls=[f"udpout://127.0.0.1:{port}"], speed="lockstep", seed=7, log_dir=log_dir)
    hover = fv.core.hover
    assert m.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
    m.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)  # OFFBOARD while disarmed: accepted
    assert m.recv_match(type="COMMAND_ACK", blocking=True, timeout=3).result == 0
    m.mav.set_attitude_target_send(0, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, hover)  # starts the clock
    z = vz = 0.0
    armed = answered = False
    last = -1
    end = time.monotonic() + 20
    while time.monotonic() < end:
        msg = m.recv_match(blocking=True, timeout=1.0)
        if msg is None:
            continue
        t = msg.get_type()
        if t == "LOCAL_POSITION_NED":
            z, vz = msg.z, msg.vz
        elif t == "SYSTEM_TIME" and msg.time_boot_ms > last:
            last = msg.time_boot_ms
            if not armed:
                m.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                armed = True
            thrust = float(np.clip(hover + 0.08 * (z + 2.0) + 0.06 * vz, 0.0, 1.0))
            m.mav.set_attitude_target_send(last, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, thrust)
            answered = True
            if last >= sim_seconds * 1000:
                break
    assert answered and last >= sim_seconds * 1000
    m.close()
    return fv


def _topics(path):
    u = ULog(str(path))
    return {(d.name, d.multi_id): d.data for d in u.data_list}


def test_lockstep_same_seed_same_log(vehicle_factory, free_port_factory, tmp_path):
    free_udp_port = free_port_factory
    runs = []
    for i in range(2):
        fv = fly_lockstep(vehicle_factory, free_udp_port(), tmp_path / f"run{i}")
        assert fv.vehicle.lockstep_timeouts == 0
        assert fv.core.state[2] < -1.0  # it flew
        fv.call(fv.core.close)
        runs.append(fv)
    a, b = (_topics(r.core.log_paths[0]) for r in runs)
    assert a.keys() == b.keys() and ("vehicle_local_position_groundtruth", 0) in a
    # compare everything before the end of the flight (the last frame races with stopping)
    for key in a:
        ka = a[key]["timestamp"] <= 2_900_000
        kb = b[key]["timestamp"] <= 2_900_000
        assert ka.sum() == kb.sum() and ka.sum() > 0, key
        for field, col in a[key].items():
            np.testing.assert_array_equal(col[ka], b[key][field][kb], err_msg=f"{key} {field}")
    assert a[("vehicle_local_position", 0)]["timestamp"].size > 100


def test_held_clock_greets_a_new_client_at_once():
    """A udpin link knows no peer before a client speaks, so the held clock's first wall-second
    HEARTBEAT went nowhere and a client waited up to a second for one (issue 17: a second of every
    ``px4-smc fly``); the first message on a link is answered by a HEARTBEAT at once."""
    import asyncio

    from px4_smc.link import open_connection
    from sitl import FakeVehicle

    async def main():
        async with FakeVehicle(urls=["udpin://127.0.0.1:0"], speed="lockstep") as fv:
            await asyncio.sleep(0.05)  # the clock task's first (lost) HEARTBEAT has gone
            port = fv.local_addresses[0][1]
            conn = await open_connection(f"udpout://127.0.0.1:{port}", source_system=245, source_component=190)
            try:
                q = conn.subscribe("HEARTBEAT")
                t0 = time.monotonic()
                conn.send(conn.mav.heartbeat_encode(18, 8, 0, 0, 4))
                hb = await asyncio.wait_for(q.get(), 2.0)
                waited = time.monotonic() - t0
            finally:
                conn.close()
            assert fv.core.t == 0.0  # still held: no setpoint yet
        return hb, waited

    hb, waited = asyncio.run(main())
    assert hb.autopilot == 12  # MAV_AUTOPILOT_PX4
    assert waited < 0.5, waited  # was 0.95 s (the next wall second)


def test_frames_lengthen_only_when_every_stream_is_slower():
    """A lockstep frame is ``lockstep_period`` while any stream is due that often, the whole multiple of
    it the fastest stream allows when all are slower, and at most MAX_FRAME_S when none is on."""
    from sitl.vehicle import MAX_FRAME_S, FakeVehicle

    fv = FakeVehicle(urls=["udpout://127.0.0.1:9"], speed="lockstep", lockstep_period=0.01)
    sch, t = fv.core.scheduler, fv.core.t_us
    assert fv.frame_length() == 10  # PX4's onboard defaults: ATTITUDE at 96 Hz
    for name in list(next(iter(sch.links.values())).interval):
        sch.set_interval(name, -1, None, t)
    assert fv.frame_length() == int(MAX_FRAME_S * 1000)  # nothing to send: the longest frame
    sch.set_interval("HEARTBEAT", 1e6, None, t)
    assert fv.frame_length() == 1000
    sch.set_interval("LOCAL_POSITION_NED", 1e5, None, t)  # 10 Hz: 100 ms frames
    assert fv.frame_length() == 100
    sch.set_interval("EXTENDED_SYS_STATE", 2.5e4, None, t)  # 40 Hz: 25 ms, two whole 10 ms frames
    assert fv.frame_length() == 20
    sch.set_interval("ATTITUDE_QUATERNION", 4e3, None, t)  # 250 Hz, faster than the frame: the frame
    assert fv.frame_length() == 10
    fv.core.close()
