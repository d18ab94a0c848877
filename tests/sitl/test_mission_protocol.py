"""The mission protocol and PX4's Mission mode of the fake vehicle, driven with pymavlink messages
(no sockets: VehicleCore.handle / advance), against PX4's rules (sitl/mission.py, sitl/navigator.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from px4_smc.model.sensors import ned_to_geodetic
from sitl.core import VehicleCore
from sitl.mission import RETRY_US

ACC, TEMP = 0, 1


class Gcs:
    """A pymavlink client of the core: sends packed and decoded messages, reads the outbox."""

    def __init__(self, core, sysid=255, compid=190):
        self.core = core
        self.mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.dec = M.MAVLink(None)

    def send(self, msg):
        self.core.outbox.clear()
        self.core.handle(self.dec.decode(bytearray(msg.pack(self.mav))), "onboard")
        return [m for m, _ in self.core.outbox]

    def of(self, msgs, mtype):
        return [m for m in msgs if m.get_type() == mtype]

    def command(self, cmd, *p):
        p = list(p) + [0.0] * (7 - len(p))
        return self.of(self.send(self.mav.command_long_encode(1, 1, cmd, 0, *p)), "COMMAND_ACK")[0].result

    def item(self, seq, cmd, n=0.0, e=0.0, alt=5.0, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, p1=0.0, p2=0.0,
             p4=math.nan):
        h = self.core.home
        lat, lon, _ = ned_to_geodetic(self.core.origin[0] + n, self.core.origin[1] + e, 0.0, h.lat, h.lon, h.alt)
        x, y = (int(round(lat * 1e7)), int(round(lon * 1e7))) if frame != M.MAV_FRAME_MISSION else (0, 0)
        return self.mav.mission_item_int_encode(1, 1, seq, frame, cmd, 0, 1, p1, p2, 0.0, p4, x, y, alt, 0)

    def upload(self, items):
        """The whole upload; returns (requested seqs, final MISSION_ACK type)."""
        out = self.send(self.mav.mission_count_encode(1, 1, len(items), 0))
        asked = []
        while True:
            reqs = self.of(out, "MISSION_REQUEST_INT")
            acks = self.of(out, "MISSION_ACK")
            if acks:
                return asked, acks[0].type
            assert len(reqs) == 1
            asked.append(reqs[0].seq)
            out = self.send(items[reqs[0].seq])


@pytest.fixture
def core():
    return VehicleCore()


def square(g):
    W, T, L = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND
    return [g.item(0, T, 0, 0, 5), g.item(1, W, 20, 0, 5, p1=1.0), g.item(2, W, 20, 10, 8),
            g.item(3, L, 0, 10, 0)]


def test_upload_download_roundtrip(core):
    g = Gcs(core)
    items = square(g)
    asked, ack = g.upload(items)
    assert (asked, ack) == ([0, 1, 2, 3], M.MAV_MISSION_ACCEPTED)
    out = g.send(g.mav.mission_request_list_encode(1, 1, 0))
    assert g.of(out, "MISSION_COUNT")[0].count == 4
    for sent in items:
        got = g.of(g.send(g.mav.mission_request_int_encode(1, 1, sent.seq, 0)), "MISSION_ITEM_INT")[0]
        for f in ("seq", "frame", "command", "x", "y", "autocontinue"):
            assert getattr(got, f) == getattr(sent, f), f
        assert got.z == pytest.approx(sent.z) and got.param1 == pytest.approx(sent.param1)
    # the float request is answered with a float item in degrees
    got = g.of(g.send(g.mav.mission_request_encode(1, 1, 1, 0)), "MISSION_ITEM")[0]
    assert got.x == pytest.approx(items[1].x * 1e-7, abs=1e-6) and got.command == M.MAV_CMD_NAV_WAYPOINT
    g.send(g.mav.mission_ack_encode(1, 1, 0, 0))
    assert core.missions.state == "idle"
    # the last item sent again after the ACK is acknowledged again (its ACK was lost)
    assert g.of(g.send(items[3]), "MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED
    # clear: nothing left, MISSION_CURRENT says "no mission" (total UINT16_MAX)
    assert g.of(g.send(g.mav.mission_clear_all_encode(1, 1, 0)), "MISSION_ACK")[0].type == M.MAV_MISSION_ACCEPTED
    assert core.missions.plans[0] == [] and core.missions.mission_current().total == 65535


def test_upload_refusals_as_px4(core):
    g = Gcs(core)
    W = M.MAV_CMD_NAV_WAYPOINT
    # more than SITL's 500 items
    assert g.of(g.send(g.mav.mission_count_encode(1, 1, 501, 0)), "MISSION_ACK")[0].type == M.MAV_MISSION_NO_SPACE
    # a command PX4 does not parse, a frame it does not take: the transfer ends with that code
    bad_cmd = g.item(0, M.MAV_CMD_DO_FENCE_ENABLE, frame=M.MAV_FRAME_MISSION)
    assert g.upload([bad_cmd])[1] == M.MAV_MISSION_UNSUPPORTED
    bad_frame = g.mav.mission_item_int_encode(1, 1, 0, M.MAV_FRAME_LOCAL_NED, W, 0, 1, 0, 0, 0, 0, 1, 2, 3, 0)
    assert g.upload([bad_frame])[1] == M.MAV_MISSION_UNSUPPORTED_FRAME
    # out of sequence: ignored; a second client's upload mid-transfer: refused
    out = g.send(g.mav.mission_count_encode(1, 1, 2, 0))
    assert g.of(out, "MISSION_REQUEST_INT")[0].seq == 0
    assert g.send(g.item(1, W)) == []
    other = Gcs(core, sysid=254)
    assert other.of(other.send(other.mav.mission_count_encode(1, 1, 1, 0)), "MISSION_ACK")[0].type == \
        M.MAV_MISSION_ERROR
    # no answer for 250 ms: the request is sent again
    core.outbox.clear()
    core.advance(int(RETRY_US / 1000) + 10)
    core.service()
    assert [m.seq for m, _ in core.outbox if m.get_type() == "MISSION_REQUEST_INT"] == [0]


def test_feasibility_failures_said_and_mission_mode_refused(core):
    g = Gcs(core)
    W, T, L = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND
    cases = [([g.item(0, L, 5, 0, 0)], "Mission rejected: starts with landing"),
             ([g.item(0, T, 0, 0, 0)], "Mission rejected: Takeoff altitude below home altitude!"),
             ([g.item(0, W, 5, 0, 5), g.item(1, T, 0, 0, 5)], "Mission rejected: takeoff not first waypoint item")]
    for items, text in cases:
        n_said = len(core.statustexts)
        assert g.upload(items)[1] == M.MAV_MISSION_ACCEPTED  # PX4 stores it and says why it will not fly it
        assert [t for _, _, t in core.statustexts[n_said:]] == [text]
        assert g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4) == TEMP and core.mode == "HOLD"
    # no mission at all: Mission mode is not available either
    g.send(g.mav.mission_clear_all_encode(1, 1, 0))
    assert g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4) == TEMP
    assert g.upload(square(g))[1] == M.MAV_MISSION_ACCEPTED
    assert g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4) == ACC and core.mode == "MISSION"


def _fly(core, g, until, seconds):
    """Advance in 20 ms frames; record (t, estimate position, MISSION_ITEM_REACHED seqs)."""
    rec = []
    for _ in range(int(seconds / 0.02)):
        core.outbox.clear()
        core.advance(20)
        core.service()
        reached = [m.seq for m, _ in core.outbox if m.get_type() == "MISSION_ITEM_REACHED"]
        rec.append((core.t, core.est.position.copy(), core.est.velocity.copy(), reached, core.mode,
                    float(core.est.euler[2])))
        if until(core):
            break
    return rec


def test_mission_flight_speeds_acceptance_and_landing(core):
    g = Gcs(core)
    assert g.upload(square(g))[1] == M.MAV_MISSION_ACCEPTED
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACC
    assert g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4) == ACC
    rec = _fly(core, g, lambda c: not c.armed, 90.0)
    assert not core.armed and any("Disarmed by landing" in t for _, _, t in core.statustexts)
    said = [t for _, _, t in core.statustexts]
    assert "Climb to 5.0 meters above home" in said and "Mission finished, landed" in said
    first = {}
    for t, p, v, reached, *_ in rec:
        for s in reached:
            first.setdefault(s, (t, p))
    assert sorted(first) == [0, 1, 2, 3]
    o = core.origin
    P = core.params
    # each waypoint reached inside NAV_ACC_RAD horizontally and NAV_MC_ALT_RAD vertically of it
    for seq, (n, e, alt) in ((1, (20, 0, 5)), (2, (20, 10, 8))):
        t, p = first[seq]
        assert math.hypot(p[0] - o[0] - n, p[1] - o[1] - e) <= P["NAV_ACC_RAD"]
        assert abs(-(p[2] - o[2]) - alt) <= P["NAV_MC_ALT_RAD"] + 0.05
    # the takeoff is reached by altitude alone: above 5 m - NAV_MC_ALT_RAD
    assert -(first[0][1][2] - o[2]) >= 5.0 - P["NAV_MC_ALT_RAD"]
    # the 20 m leg north flies at MPC_XY_CRUISE (5 m/s): the fastest horizontal speed on it
    leg = [np.hypot(v[0], v[1]) for t, p, v, *_ in rec if first[0][0] < t < first[1][0]]
    assert max(leg) == pytest.approx(P["MPC_XY_CRUISE"], rel=0.1)
    # item 1 holds 1 s (param1) after arriving before it counts as reached
    arrive = next(t for t, p, v, *_ in rec if t > first[0][0] and math.hypot(p[0] - o[0] - 20, p[1] - o[1])
                  <= P["NAV_ACC_RAD"])
    assert first[1][0] - arrive >= 1.0 - 0.02
    # MPC_YAW_MODE 0: the nose turns to each leg's bearing (north, then east) at MPC_YAWRAUTO_MAX
    yaw_at = {seq: next(y for t, *_, y in rec if t >= first[seq][0]) for seq in (1, 2)}
    assert math.degrees(yaw_at[1]) == pytest.approx(0.0, abs=5.0)
    assert math.degrees(yaw_at[2]) == pytest.approx(90.0, abs=5.0)
    # the landing: at the item (0 N, 10 E), the final descent at MPC_LAND_SPEED
    assert math.hypot(core.state[0] - o[0], core.state[1] - o[1] - 10) < 0.5
    descent = [-v[2] for t, p, v, *_ in rec if t > first[2][0] and -(p[2] - o[2]) < P["MPC_LAND_ALT2"] - 1.0
               and -(p[2] - o[2]) > 0.5]
    assert np.median(descent) == pytest.approx(-P["MPC_LAND_SPEED"], rel=0.15)


def test_cruise_speed_parameter_and_change_speed_item(core):
    g = Gcs(core)
    W, T = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF
    speed = g.item(2, M.MAV_CMD_DO_CHANGE_SPEED, frame=M.MAV_FRAME_MISSION, p1=1.0, p2=2.0)
    items = [g.item(0, T, 0, 0, 5), g.item(1, W, 15, 0, 5), speed, g.item(3, W, 15, 15, 5)]
    assert g.upload(items)[1] == M.MAV_MISSION_ACCEPTED
    g.send(g.mav.param_set_encode(1, 1, b"MPC_XY_CRUISE", 3.0, M.MAV_PARAM_TYPE_REAL32))
    assert core.params["MPC_XY_CRUISE"] == 3.0
    g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)
    rec = _fly(core, g, lambda c: c.navigator.finished, 80.0)
    assert core.navigator.finished and core.mode == "MISSION"  # hovering at the last item
    assert "Mission finished, loitering" in [t for _, _, t in core.statustexts]
    t_reached = {}
    for t, p, v, reached, *_ in rec:
        for s in reached:
            t_reached.setdefault(s, t)
    # the speed along each leg (the north speed left from the first leg decays on the second)
    east_leg = [v[1] for t, p, v, *_ in rec if t_reached[2] < t < t_reached[3]]
    north_leg = [v[0] for t, p, v, *_ in rec if t_reached[0] < t < t_reached[1]]
    assert max(north_leg) == pytest.approx(3.0, rel=0.1)  # MPC_XY_CRUISE as set
    assert max(east_leg) == pytest.approx(2.0, rel=0.1)  # DO_CHANGE_SPEED param2


def test_set_current_and_rtl_item(core):
    g = Gcs(core)
    W, T = M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF
    items = [g.item(0, T, 0, 0, 5), g.item(1, W, 30, 0, 5), g.item(2, W, 0, 10, 5),
             g.item(3, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, frame=M.MAV_FRAME_MISSION)]
    assert g.upload(items)[1] == M.MAV_MISSION_ACCEPTED
    out = g.send(g.mav.mission_set_current_encode(1, 1, 2))
    assert [m.seq for m in g.of(out, "MISSION_CURRENT")] == [2] and core.missions.current_seq == 2
    g.send(g.mav.mission_set_current_encode(1, 1, 9))
    assert core.statustexts[-1][2] == "WPM: MISSION_SET_CURRENT seq out of bounds" and core.missions.current_seq == 2
    g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)
    rec = _fly(core, g, lambda c: not c.armed, 90.0)
    reached = [s for *_, r, _, _ in rec for s in r]
    assert 1 not in reached and {2, 3} <= set(reached)  # started at item 2; item 1 never flown
    assert any(mode == "RTL" for *_, mode, _ in rec) and not core.armed
    assert math.hypot(core.state[0] - core.origin[0], core.state[1] - core.origin[1]) < 1.0  # landed at home


def test_absurd_items_fly_without_raising():
    """Items with NaN / inf / 3e38 parameters, far positions and huge altitudes (what a fuzzer sends):
    accepted or refused as PX4 does, flown without an exception, the state stays finite."""
    rng = np.random.default_rng(5)
    core = VehicleCore()
    g = Gcs(core)
    cmds = [M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_TAKEOFF, M.MAV_CMD_NAV_LAND, M.MAV_CMD_NAV_DELAY,
            M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_NAV_LOITER_TIME, M.MAV_CMD_NAV_LOITER_UNLIM]
    odd = [math.nan, math.inf, -math.inf, 3e38, -3e38, 0.0, -1.0, 1e-30]
    g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    for round_ in range(6):
        items = []
        for seq in range(4):
            frame = int(rng.choice([M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_MISSION]))
            p = [float(rng.choice(odd)) if rng.random() < 0.5 else float(rng.uniform(0, 20)) for _ in range(4)]
            x = int(rng.integers(-900_000_000, 900_000_000)) if rng.random() < 0.3 else g.item(0, 16, 10).x
            z = float(rng.choice([3e38, -3e38, 5.0, 1e6, 0.0]))
            items.append(g.mav.mission_item_int_encode(1, 1, seq, frame, int(rng.choice(cmds)), 0, 1, *p, x,
                                                       g.item(0, 16, 0, 10).y, z, 0))
        g.upload(items)
        g.command(M.MAV_CMD_DO_SET_MODE, 1, 4, 4)
        g.send(g.mav.mission_set_current_encode(1, 1, int(rng.integers(0, 4))))
        for _ in range(100):
            core.advance(20)
            core.service()
        assert np.all(np.isfinite(core.state)), round_
