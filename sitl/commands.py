"""The fake vehicle's MAVLink command service: COMMAND_LONG / COMMAND_INT, acked as PX4 does.

:class:`CommandService` answers every command with a COMMAND_ACK (then any message the command
asked for: MESSAGE_INTERVAL, AUTOPILOT_VERSION, a requested stream's message). A resent copy (the
same command and parameters from the same sender within :data:`DUPLICATE_WINDOW_US`) is answered
again with the first answer and not acted on twice; a TEMPORARILY_REJECTED command is always
evaluated again ("try again later"). What PX4 refuses is refused here: arming in OFFBOARD without
a live setpoint stream, disarming in the air without force, switching an armed vehicle to OFFBOARD
without a stream, TAKEOFF disarmed, MISSION without a feasible plan.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from . import modes
from .telemetry import BUILDERS

__all__ = ["CommandService", "MAV_RESULT", "DUPLICATE_WINDOW_US"]

MAV_RESULT = {"ACCEPTED": 0, "TEMPORARILY_REJECTED": 1, "DENIED": 2, "UNSUPPORTED": 3, "FAILED": 4}
_ACC, _TEMP, _DENIED, _UNSUP, _FAILED = 0, 1, 2, 3, 4
#: MAV_CMD_COMPONENT_ARM_DISARM param2: arm / disarm whatever the checks say.
_FORCE_ARM = 21196
#: A command equal to the previous one from the same sender within this time (us) is a resent copy;
#: a TEMPORARILY_REJECTED command is always evaluated again ("try again later").
DUPLICATE_WINDOW_US = 3_000_000


class CommandService:
    """Commands to one :class:`~sitl.core.VehicleCore` (its commander, missions, streams).

    Parameters
    ----------
    core : VehicleCore
    """

    def __init__(self, core) -> None:
        self.core = core
        self._last: dict[tuple[int, int, int], tuple[tuple, int, int]] = {}
        self._after_ack: list = []
        #: Commands acted on (resent copies not counted).
        self.acted = 0

    def on_command_long(self, msg, link) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.command(msg.command, params, msg, link)

    def on_command_int(self, msg, link) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self.command(msg.command, params, msg, link)

    def command(self, cmd: int, params: tuple, msg, link) -> None:
        """Act on one command (once per copy) and ack it on ``link``."""
        c = self.core
        src = (msg.get_srcSystem(), msg.get_srcComponent(), int(cmd))
        prev = self._last.get(src)
        key = tuple(float("nan") if p != p else p for p in params)
        if (prev is not None and prev[2] != _TEMP and _same(prev[0], key)
                and c.t_us - prev[1] <= DUPLICATE_WINDOW_US):
            result = prev[2]  # a resent copy: answer again, act once
        else:
            try:
                result = self.execute(int(cmd), params, link)
            except (ValueError, OverflowError):  # NaN / out-of-range where a number is needed
                result = _DENIED
            self.acted += 1
            self._last[src] = (key, c.t_us, result)
        c._send(c.mav.command_ack_encode(int(cmd), result, 0, 0, src[0], src[1]), link)
        for m in self._after_ack:
            c._send(m, link)
        self._after_ack = []

    def execute(self, cmd: int, p: tuple, link) -> int:
        """Do one command; returns its MAV_RESULT."""
        M = mavlink
        c = self.core
        cm = c.commander
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = p[1] == _FORCE_ARM
            if p[0] >= 0.5:
                if cm.armed:
                    return _ACC
                if cm.mode == "OFFBOARD" and not cm.offboard_live() and not force:
                    c.say(4, "Arming denied: offboard signal lost")
                    return _TEMP
                c._arm()
                return _ACC
            if not cm.armed:
                return _ACC
            if not c.landed and not force:
                c.say(4, "Disarming denied: not landed")
                return _DENIED
            c._disarm("Disarmed by external command")
            return _ACC
        if cmd == M.MAV_CMD_DO_SET_MODE:
            name = modes.mode_from_custom(p[1], p[2]) if int(p[0]) & 1 else None
            if name is None:
                return _DENIED
            if name == "OFFBOARD" and cm.armed and not cm.offboard_live():
                c.say(4, "Switching to Offboard is currently not possible")
                return _TEMP
            if name == "TAKEOFF" and not cm.armed:
                return _DENIED
            if name == "MISSION" and cm.mode != "MISSION" and not c.navigator.can_run():
                c.say(2, "Switching to Mission is currently not available")  # PX4's printRejectMode
                return _TEMP
            cm.failsafe = False
            c._set_mode(name)
            return _ACC
        if cmd == M.MAV_CMD_MISSION_START:
            if not c.navigator.can_run():
                c.say(2, "Switching to Mission is currently not available")
                return _TEMP
            first = int(p[0]) if p[0] == p[0] else 0
            if 0 < first < len(c.missions.plans[0]):
                c.missions.set_current(first)
            cm.failsafe = False
            c._set_mode("MISSION")
            return _ACC
        if cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return _ACC if c.missions.set_current(int(p[0])) else _DENIED
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            if not cm.armed:
                return _DENIED
            if p[6] == p[6] and p[6] != 0:  # AMSL altitude given
                alt = max(0.5, p[6] - (c.home.alt - c.origin[2]))
                if not c.params.in_range("MIS_TAKEOFF_ALT", alt):  # inf or 3e38 m: no take-off to there
                    return _DENIED
                c.params.set("MIS_TAKEOFF_ALT", alt)
            c._set_mode("TAKEOFF")
            cm.hold_target = None
            return _ACC
        if cmd == M.MAV_CMD_NAV_LAND:
            c._set_mode("LAND")
            return _ACC
        if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            c._set_mode("RTL")
            return _ACC
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = _msg_name(int(p[0]))
            if name is None or name not in BUILDERS:
                return _UNSUP
            if not p[1] < 2**31:  # MESSAGE_INTERVAL.interval_us is an int32 (NaN fails this too)
                return _DENIED
            c.scheduler.set_interval(name, p[1], link, c.t_us)
            c._update_sensor_sampling()
            return _ACC
        if cmd == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            name = _msg_name(int(p[0]))
            if name is None:
                return _UNSUP
            self._after_ack = [c.mav.message_interval_encode(int(p[0]), c.scheduler.interval_on(name, link))]
            return _ACC
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            name = _msg_name(int(p[0]))
            if name == "AUTOPILOT_VERSION":
                self._after_ack = [self.autopilot_version()]
                return _ACC
            if name is not None and name in BUILDERS:
                self._after_ack = [c._build(name, c.t_us)]
                return _ACC
            return _UNSUP
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._after_ack = [self.autopilot_version()]
            return _ACC
        return _UNSUP

    def autopilot_version(self):
        """AUTOPILOT_VERSION: PX4 v1.15.0's capabilities that the fake serves."""
        M = mavlink
        caps = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                | M.MAV_PROTOCOL_CAPABILITY_FTP)
        version = (1 << 24) | (15 << 16) | (0 << 8) | 255  # "PX4 v1.15.0" (official)
        return self.core.mav.autopilot_version_encode(caps, version, version, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                      0, 0, 1, [0] * 18)


def _same(a: tuple, b: tuple) -> bool:
    return all((x == y) or (x != x and y != y) for x, y in zip(a, b))


def _msg_name(msg_id: int) -> str | None:
    cls = mavlink.mavlink_map.get(msg_id)
    return None if cls is None else cls.msgname
