"""Fuzzed MAVLink into the fake vehicle and the node (short budgets; the full 1e6: scripts/fuzz_mavlink.py
--target all), and the defects that fuzzing found, pinned one by one."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import common as mav
from rb_helpers import load_script, run_async

import sitl.vehicle  # noqa: F401  (our own package: an import error is a failure, not a skip)

from px4_smc.link import open_connection  # noqa: E402
from sitl import FakeVehicle, VehicleCore  # noqa: E402

fz = load_script("fuzz_mavlink")


def test_20k_messages_into_the_vehicle_core():
    rep = fz.fuzz_vehicle_core(20_000, seed=9)
    assert not rep.check(), (rep.check(), rep.as_dict())
    assert rep.decoded > 15_000 and len(rep.by_type) > 150
    assert rep.extra["commands_acted"] > 1000  # the commands did reach _execute, not only the filters


def test_20k_messages_into_the_node_handlers():
    rep = fz.fuzz_node_handlers(20_000, seed=9)
    assert not rep.check(), (rep.check(), rep.as_dict())
    assert rep.extra["steps"] > 2000 and rep.sent_checked > 2000  # the law kept stepping and sending


def test_fuzzed_datagrams_over_udp_into_a_running_vehicle_and_a_flying_node():
    for rep in (run_async(fz.fuzz_vehicle_udp(5000, seed=9), timeout=60),
                run_async(fz.fuzz_node_udp(3000, seed=9), timeout=60)):
        assert not rep.check(), (rep.check(), rep.as_dict())


# ------------------------------------------------------------------ found by the fuzz, fixed
def _pv(core):
    return [m for m, _ in core.outbox if m.get_type() == "PARAM_VALUE"]


@pytest.mark.parametrize("name,value", [("SIM_MASS", 3.4e38), ("SIM_MASS", 0.0), ("SIM_DIST_FX", -3.4e38),
                                        ("SIM_WIND_E", 1e6), ("MPC_XY_P", -1.0), ("COM_OF_LOSS_T", 1e9),
                                        ("MPC_THR_HOVER", 2.0)])
def test_param_set_outside_the_range_is_refused_and_the_kept_value_returned(name, value):
    core = VehicleCore()
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    before = core.params[name]
    core.handle(m.param_set_encode(1, 1, name.encode(), value, mav.MAV_PARAM_TYPE_REAL32))
    assert core.params[name] == before and core.params_rejected == 1
    pv = _pv(core)
    assert len(pv) == 1 and pv[0].param_value == pytest.approx(before)
    core.advance(200)
    assert all(math.isfinite(v) for v in core.state)


def test_named_value_float_disturbance_outside_the_range_is_ignored():
    core = VehicleCore()
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    core.handle(m.named_value_float_encode(0, b"DIST_FZ", -3.4e38))
    core.handle(m.named_value_float_encode(0, b"WIND_N", 5.0))
    assert core.params["SIM_DIST_FZ"] == 0.0 and core.params["SIM_WIND_N"] == 5.0 and core.params_rejected == 1


def test_every_default_parameter_is_inside_its_range():
    core = VehicleCore()
    assert all(core.params.in_range(n, core.params[n]) for n in core.params.names)


@pytest.mark.parametrize("alt", [math.inf, 3.4e38])
def test_takeoff_to_an_absurd_altitude_is_denied(alt):
    core = VehicleCore()
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, alt))
    ack = [x for x, _ in core.outbox if x.get_type() == "COMMAND_ACK"][0]
    assert ack.result == mav.MAV_RESULT_DENIED
    assert math.isfinite(core.params["MIS_TAKEOFF_ALT"])


def test_message_interval_beyond_int32_is_denied_so_the_reply_encodes():
    core = VehicleCore()
    m = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    for iv in (3.4e38, math.nan, 2.0**31):
        core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 32, iv, 0, 0, 0, 0, 0))
    core.handle(m.command_long_encode(1, 1, mav.MAV_CMD_GET_MESSAGE_INTERVAL, 0, 32, 0, 0, 0, 0, 0, 0))
    for x, _ in core.outbox:
        x.pack(core.mav)  # raised struct.error inside FakeVehicle._flush before
    acks = [x.result for x, _ in core.outbox if x.get_type() == "COMMAND_ACK"]
    assert acks[:3] == [mav.MAV_RESULT_DENIED] * 3


def test_udpin_answers_the_first_request_of_a_new_peer():
    """The link registered a udpin peer after its listeners ran: a reply to a new peer's first frame was lost."""
    async def main():
        v = await FakeVehicle(urls=["udpin://127.0.0.1:0"], speed=1.0).start()
        try:
            got = []
            for _ in range(3):  # three new clients, one request each, no retry
                c = await open_connection(f"udpout://127.0.0.1:{v.local_addresses[0][1]}", source_system=245,
                                          source_component=191)
                q = c.subscribe("PARAM_VALUE")
                c.send(c.mav.param_request_read_encode(1, 1, b"COM_OF_LOSS_T", -1))
                got.append((await asyncio.wait_for(q.get(), 2.0)).param_value)
                c.close()
            return got
        finally:
            await v.stop()

    assert run_async(main()) == [1.0, 1.0, 1.0]


def test_lockstep_vehicle_stays_responsive_after_a_setpoint_stamped_in_the_future():
    """A setpoint stamped 2^32 - 1 ms 'answered' every frame: the vehicle ran frames without ever yielding."""
    async def main():
        v = await FakeVehicle(urls=["udpin://127.0.0.1:0"], speed="lockstep", lockstep_period=0.01).start()
        try:
            c = await open_connection(f"udpout://127.0.0.1:{v.local_addresses[0][1]}", source_system=245,
                                      source_component=190)
            q = c.subscribe("PARAM_VALUE")
            c.send(c.mav.set_attitude_target_encode(2**32 - 1, 1, 1, 0x07, [1.0, 0, 0, 0], 0, 0, 0, 0.0))
            await asyncio.sleep(0.2)
            c.send(c.mav.param_request_read_encode(1, 1, b"COM_OF_LOSS_T", -1))
            msg = await asyncio.wait_for(q.get(), 2.0)
            c.close()
            return msg, v.core.t
        finally:
            await asyncio.wait_for(v.stop(), 2.0)

    msg, t = run_async(main(), timeout=10)
    assert msg.param_value == 1.0 and t > 0.1


def _airborne():
    core, _ = fz._airborne_core(0)
    core.outbox.clear()
    return core, mav.MAVLink(None, srcSystem=245, srcComponent=190)


@pytest.mark.parametrize("yaw_rate", [math.nan, math.inf, 3.4e38])
def test_attitude_setpoint_with_an_absurd_yaw_rate_never_makes_the_torques_nan(yaw_rate):
    core, m = _airborne()
    core.handle(m.set_attitude_target_encode(core.time_boot_ms, 1, 1, 0, [1.0, 0, 0, 0], 0, 0, yaw_rate, 0.6))
    core.advance(200)
    assert all(math.isfinite(v) for v in (*core.state, *core.tau, *core.motors))


@pytest.mark.parametrize("field,value", [("y", -math.inf), ("vy", -3.4e38), ("afx", math.inf), ("x", 3.4e38),
                                         ("yaw_rate", math.inf)])
def test_position_setpoint_with_inf_or_absurd_components_is_refused(field, value):
    core, m = _airborne()
    kw = dict(x=1.0, y=1.0, z=-3.0, vx=0.0, vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=0.0, yaw_rate=0.0)
    kw[field] = value
    before = core.setpoint
    core.handle(m.set_position_target_local_ned_encode(core.time_boot_ms, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0, *kw.values()))
    assert core.setpoint is before
    core.advance(200)
    assert all(math.isfinite(v) for v in (*core.state, *core.tau, *core.motors))


def test_telemetry_of_a_hypersonic_vehicle_still_encodes():
    """GLOBAL_POSITION_INT's int16 cm/s velocities overflowed beyond 327 m/s (a 100 m/s^2 disturbance for a
    few seconds): struct.error in the link's send. Integer fields saturate now, as PX4's."""
    from sitl.telemetry import BUILDERS

    core, _ = _airborne()
    core.est.velocity[:] = (500.0, -500.0, 400.0)
    for name in ("GLOBAL_POSITION_INT", "GPS_RAW_INT", "SCALED_PRESSURE", "HOME_POSITION", "LOCAL_POSITION_NED"):
        out = BUILDERS[name](core, core.t_us)
        for m in out if isinstance(out, list) else [out]:
            m.pack(core.mav)
    g = BUILDERS["GLOBAL_POSITION_INT"](core, core.t_us)
    assert (g.vx, g.vy, g.vz) == (32767, -32768, 32767)


def test_barometer_above_the_standard_atmosphere_ceiling_is_a_float():
    """Above 44.3 km the ISA formula's base goes negative and ** 5.26 gave a complex pressure, which
    SCALED_PRESSURE could not encode (found when the fuzz flew the vehicle there with a 100 m/s^2 push)."""
    from px4_smc.model.sensors import altitude_from_pressure, pressure_from_altitude

    for alt in (44_400.0, 1e5, 1e7):
        p = pressure_from_altitude(alt)
        assert isinstance(p, float) and p == 0.0
    assert isinstance(altitude_from_pressure(-1.0), float)
    assert pressure_from_altitude(1000.0) == pytest.approx(898.746, abs=1e-3)
