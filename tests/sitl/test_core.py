"""The fake vehicle's PX4 behaviour, driven without sockets (VehicleCore.handle / advance)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as M

from sitl import custom_mode
from sitl.core import VehicleCore

TEMP, ACC, UNSUP = 1, 0, 3


class Client:
    def __init__(self, core):
        self.core = core
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.dec = M.MAVLink(None)

    def send(self, msg):
        self.core.handle(self.dec.decode(bytearray(msg.pack(self.mav))), "onboard")

    def command(self, cmd, *p, confirmation=0):
        p = list(p) + [0.0] * (7 - len(p))
        self.core.outbox.clear()
        self.send(self.mav.command_long_encode(1, 1, cmd, confirmation, *p))
        acks = [m for m, _ in self.core.outbox if m.get_type() == "COMMAND_ACK"]
        assert len(acks) == 1
        return acks[0].result

    def setpoint(self, thrust=0.3):
        self.send(self.mav.set_attitude_target_encode(self.core.time_boot_ms, 1, 1, 7, [1, 0, 0, 0], 0, 0, 0, thrust))

    def stream(self, seconds, thrust=0.3):
        for _ in range(int(seconds / 0.02)):
            self.setpoint(thrust)
            self.core.advance(20)


@pytest.fixture
def core():
    return VehicleCore()


def test_boots_in_hold(core):
    hb = core.heartbeat()
    assert (hb.custom_mode, hb.base_mode, hb.system_status) == (50593792, 29, M.MAV_STATE_STANDBY)
    assert hb.type == M.MAV_TYPE_QUADROTOR and hb.autopilot == M.MAV_AUTOPILOT_PX4


def test_arm_in_hold_accepted_and_preflight_autodisarm(core):
    c = Client(core)
    assert c.command(400, 1) == ACC and core.armed
    assert core.heartbeat().base_mode == 29 | 128
    core.advance(int(core.params["COM_DISARM_PRFLT"] * 1000) - 10)
    assert core.armed
    core.advance(20)
    assert not core.armed
    assert any("preflight" in t for _, _, t in core.statustexts)


def test_offboard_selectable_disarmed_without_setpoints_but_arming_refused(core):
    c = Client(core)
    assert c.command(176, 1, 6) == ACC and core.mode == "OFFBOARD"
    assert c.command(400, 1) == TEMP and not core.armed
    c.stream(0.2)
    assert c.command(400, 1) == ACC and core.armed


def test_switch_to_offboard_while_armed_without_stream_refused(core):
    c = Client(core)
    assert c.command(400, 1) == ACC
    assert c.command(176, 1, 6) == TEMP and core.mode == "HOLD"
    c.stream(0.2)
    assert c.command(176, 1, 6) == ACC and core.mode == "OFFBOARD"


def test_setpoint_loss_failsafe_to_position(core):
    c = Client(core)
    c.stream(0.2, thrust=core.hover + 0.2)
    assert c.command(176, 1, 6) == ACC and c.command(400, 1) == ACC
    c.stream(2.0, thrust=core.hover + 0.2)
    assert core.state[2] < -0.5
    t_last = core.last_sp_us
    while core.mode == "OFFBOARD":
        core.advance(1)
    dt = (core.t_us - t_last) * 1e-6
    assert core.params["COM_OF_LOSS_T"] <= dt <= core.params["COM_OF_LOSS_T"] + 0.5
    assert core.mode == "POSCTL" and core.heartbeat().custom_mode == custom_mode("POSCTL")
    assert "Offboard signal lost" in core.statustexts[-1][2]


def test_failsafe_action_is_a_parameter(core):
    c = Client(core)
    core.set_param("COM_OBL_RC_ACT", 4)
    c.stream(0.2, thrust=core.hover + 0.2)
    c.command(176, 1, 6), c.command(400, 1)
    c.stream(1.0, thrust=core.hover + 0.2)
    core.advance(1600)
    assert core.mode == "LAND"


def test_unknown_command_unsupported_and_resent_copies_acted_once(core):
    c = Client(core)
    assert c.command(31337) == UNSUP
    n = core.commands_acted
    for conf in range(4):
        assert c.command(512, 148, confirmation=conf) == ACC
        assert [m.get_type() for m, _ in core.outbox].count("AUTOPILOT_VERSION") == (1 if conf == 0 else 0)
    assert core.commands_acted == n + 1


def test_set_message_interval_honoured(core):
    c = Client(core)
    assert c.command(511, M.MAVLINK_MSG_ID_ALTITUDE, 20000) == ACC  # 50 Hz
    core.outbox.clear()
    core.advance(1000)
    assert [m.get_type() for m, _ in core.outbox].count("ALTITUDE") in (50, 51)
    assert c.command(511, M.MAVLINK_MSG_ID_ALTITUDE, -1) == ACC
    core.outbox.clear()
    core.advance(500)
    assert [m.get_type() for m, _ in core.outbox].count("ALTITUDE") == 0


def test_default_stream_rates(core):
    core.advance(1)
    core.outbox.clear()
    core.advance(2000)
    names = [m.get_type() for m, _ in core.outbox]
    for name, hz in (("ATTITUDE", 96), ("LOCAL_POSITION_NED", 29), ("GPS_RAW_INT", 7.5), ("HEARTBEAT", 1)):
        assert abs(names.count(name) / 2.0 - hz) <= max(1.0, 0.05 * hz), name


def test_params_and_disturbance_injection(core):
    c = Client(core)
    core.outbox.clear()
    c.send(c.mav.param_request_list_encode(1, 1))
    vals = [m for m, _ in core.outbox if m.get_type() == "PARAM_VALUE"]
    assert len(vals) == len(core.params) and {"COM_OF_LOSS_T", "MPC_THR_HOVER"} <= {v.param_id for v in vals}
    c.send(c.mav.param_set_encode(1, 1, b"COM_OF_LOSS_T", 0.5, 9))
    assert core.params["COM_OF_LOSS_T"] == 0.5
    c.send(c.mav.named_value_float_encode(0, b"DIST_FX", 1.5))
    core.advance(4)
    assert core.force_dist[0] == 1.5
    core.set_disturbance(torque=(0.0, 2.0, 0.0))
    core.advance(100)
    core.outbox.clear()
    core.advance(100)
    dv = [m for m, _ in core.outbox if m.get_type() == "DEBUG_VECT" and m.name == "DIST_T"]
    assert dv and dv[-1].y == 2.0


def test_position_setpoints_fly_the_px4_cascade(core):
    c = Client(core)
    def pos_sp():
        c.send(c.mav.set_position_target_local_ned_encode(core.time_boot_ms, 1, 1, 1, 0b110111111000,
                                                          1.0, 0.0, -3.0, 0, 0, 0, 0, 0, 0, 0, 0))
    for _ in range(10):
        pos_sp(); core.advance(20)
    assert c.command(176, 1, 6) == ACC and c.command(400, 1) == ACC
    for _ in range(500):
        pos_sp(); core.advance(20)
    assert abs(core.state[0] - 1.0) < 0.1 and abs(core.state[2] + 3.0) < 0.1


def test_smc_inner_loop_holds_attitude():
    core = VehicleCore(inner="smc")
    c = Client(core)
    c.stream(0.2, thrust=core.hover + 0.1)
    c.command(176, 1, 6), c.command(400, 1)
    c.stream(2.0, thrust=core.hover + 0.1)
    assert core.state[2] < -0.5 and abs(core.state[6]) < 0.05 and abs(core.state[7]) < 0.05
