"""The MAVLink mission protocol as PX4 serves it (``mavlink_mission.cpp``), without sockets or clocks.

Upload (client: MISSION_COUNT; vehicle: MISSION_REQUEST_INT for each seq; client:
MISSION_ITEM_INT; vehicle: MISSION_ACK), download (MISSION_REQUEST_LIST -> MISSION_COUNT,
MISSION_REQUEST_INT -> MISSION_ITEM_INT, client MISSION_ACK), MISSION_CLEAR_ALL,
MISSION_SET_CURRENT -> MISSION_CURRENT, for the three mission types (mission, fence,
rally). PX4's rules kept: at most 500 / 64 / 32 items (SITL's dataman); a count of 0
clears; an item out of sequence is ignored; an upload from a second partner or a
MISSION_COUNT mid-transfer is refused with MAV_MISSION_ERROR; an unsupported command gets
MAV_MISSION_UNSUPPORTED and a frame other than global / global relative (int or float) /
mission gets MAV_MISSION_UNSUPPORTED_FRAME, both ending the transfer; the last item sent
again after the ACK is answered with the ACK again; the item request is repeated after
250 ms without an answer and the transfer dropped after 5 s. PX4's ``opaque_id`` (the plan's
CRC32 in MISSION_ACK, MISSION_COUNT and MISSION_CURRENT) is not sent: the MAVLink dialect of
the pymavlink in use has no such extension field (``crc`` keeps the value). The float messages (MISSION_ITEM,
MISSION_REQUEST) are answered in kind.

Times are the caller's (``tick(t_us)``); messages go out through ``send(msg, link)``.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import common as M

__all__ = ["MissionItem", "MissionProtocol", "MAX_COUNT", "SUPPORTED_COMMANDS", "POSITION_FRAMES",
           "RETRY_US", "TIMEOUT_US"]

#: Items per mission type (PX4 SITL dataman: DM_KEY_WAYPOINTS_OFFBOARD_0_MAX, FENCE, SAFE_POINTS).
MAX_COUNT = {M.MAV_MISSION_TYPE_MISSION: 500, M.MAV_MISSION_TYPE_FENCE: 64, M.MAV_MISSION_TYPE_RALLY: 32}
#: MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT and MAVLINK_MISSION_PROTOCOL_TIMEOUT_DEFAULT (us).
RETRY_US, TIMEOUT_US = 250_000, 5_000_000
#: Frames PX4 parses as a global position (x, y = lat, lon; z = altitude).
POSITION_FRAMES = frozenset((M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT,
                             M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT))
_RELATIVE = frozenset((M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT))
_INT_FRAMES = frozenset((M.MAV_FRAME_GLOBAL_INT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT))

#: Commands parse_mavlink_mission_item accepts (the rest: MAV_MISSION_UNSUPPORTED).
SUPPORTED_COMMANDS = frozenset(getattr(M, n) for n in (
    "MAV_CMD_NAV_WAYPOINT", "MAV_CMD_NAV_LOITER_UNLIM", "MAV_CMD_NAV_LOITER_TIME", "MAV_CMD_NAV_LAND",
    "MAV_CMD_NAV_TAKEOFF", "MAV_CMD_NAV_LOITER_TO_ALT", "MAV_CMD_NAV_ROI", "MAV_CMD_DO_SET_ROI",
    "MAV_CMD_DO_SET_ROI_LOCATION", "MAV_CMD_NAV_VTOL_TAKEOFF", "MAV_CMD_NAV_VTOL_LAND", "MAV_CMD_CONDITION_GATE",
    "MAV_CMD_NAV_FENCE_RETURN_POINT", "MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION",
    "MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION", "MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION",
    "MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION", "MAV_CMD_NAV_RALLY_POINT", "MAV_CMD_DO_JUMP", "MAV_CMD_DO_WINCH",
    "MAV_CMD_DO_GRIPPER", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_DO_SET_HOME", "MAV_CMD_DO_LAND_START",
    "MAV_CMD_DO_TRIGGER_CONTROL", "MAV_CMD_DO_DIGICAM_CONTROL", "MAV_CMD_DO_MOUNT_CONFIGURE",
    "MAV_CMD_DO_MOUNT_CONTROL", "MAV_CMD_IMAGE_START_CAPTURE", "MAV_CMD_IMAGE_STOP_CAPTURE",
    "MAV_CMD_VIDEO_START_CAPTURE", "MAV_CMD_VIDEO_STOP_CAPTURE", "MAV_CMD_DO_CONTROL_VIDEO",
    "MAV_CMD_DO_SET_CAM_TRIGG_DIST", "MAV_CMD_OBLIQUE_SURVEY", "MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL",
    "MAV_CMD_SET_CAMERA_MODE", "MAV_CMD_SET_CAMERA_SOURCE", "MAV_CMD_DO_VTOL_TRANSITION", "MAV_CMD_NAV_DELAY",
    "MAV_CMD_NAV_RETURN_TO_LAUNCH", "MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET", "MAV_CMD_DO_SET_ROI_NONE",
    "MAV_CMD_CONDITION_DELAY", "MAV_CMD_CONDITION_DISTANCE", "MAV_CMD_DO_SET_ACTUATOR") if hasattr(M, n))


@dataclass(frozen=True)
class MissionItem:
    """One stored item, as uploaded (echoed back unchanged on download).

    ``lat`` / ``lon`` (deg) and ``alt`` (m) are the decoded position for position frames;
    ``alt_relative`` says whether ``alt`` is above home (else AMSL).
    """

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: float
    y: float
    z: float
    mission_type: int = 0
    #: Came as MISSION_ITEM_INT (x, y in degE7 whatever the frame, as PX4 reads them), else MISSION_ITEM.
    is_int: bool = True

    @property
    def has_position(self) -> bool:
        return self.frame in POSITION_FRAMES

    @property
    def lat(self) -> float:
        return self.x * 1e-7 if self.is_int else self.x

    @property
    def lon(self) -> float:
        return self.y * 1e-7 if self.is_int else self.y

    @property
    def alt(self) -> float:
        return self.z

    @property
    def alt_relative(self) -> bool:
        return self.frame in _RELATIVE

    def x_int(self) -> int:
        """x as MISSION_ITEM_INT carries it (degE7 for a global frame; a non-finite float x: 0)."""
        return _as_int(self.x, self.frame in POSITION_FRAMES and not self.is_int)

    def y_int(self) -> int:
        return _as_int(self.y, self.frame in POSITION_FRAMES and not self.is_int)


def _as_int(v: float, degrees: bool) -> int:
    if not math.isfinite(v):
        return 0
    return _i32(int(round(v * 1e7)) if degrees else int(v))


def plan_crc32(items) -> int:
    """CRC32 over the items' fields (PX4's opaque mission id: changes whenever the plan does)."""
    crc = 0
    for it in items:
        crc = zlib.crc32(struct.pack("<HBH4f2if", it.seq & 0xFFFF, it.frame & 0xFF, it.command & 0xFFFF,
                                     it.param1, it.param2, it.param3, it.param4, _i32(it.x_int()),
                                     _i32(it.y_int()), it.z), crc)
    return crc


def _i32(v: int) -> int:
    return max(-(2**31), min(2**31 - 1, int(v)))


class MissionProtocol:
    """PX4's mission manager: the three stored plans and the transfer state machine.

    Parameters
    ----------
    mav : pymavlink MAVLink
        Encoder (the vehicle's ids).
    send : callable
        ``send(msg, link)``.
    say : callable
        ``say(severity, text)`` (STATUSTEXT).
    on_change : callable
        ``on_change(mission_type)`` after a plan was replaced or cleared.
    on_set_current : callable
        ``on_set_current(seq)`` after MISSION_SET_CURRENT moved the current item.
    """

    def __init__(self, mav, send: Callable, say: Callable, on_change: Callable, on_set_current: Callable):
        self.mav = mav
        self._send, self._say = send, say
        self._on_change, self._on_set_current = on_change, on_set_current
        self.plans: dict[int, list[MissionItem]] = {t: [] for t in MAX_COUNT}
        self.crc: dict[int, int] = {t: 0 for t in MAX_COUNT}
        self.current_seq = 0
        self.state = "idle"  # idle | getlist | sendlist
        self._partner = (0, 0)
        self._link = None
        self._type = 0
        self._count = 0
        self._seq = 0
        self._rx: list[MissionItem] = []
        self._int_mode = True
        self._last_sent_us = 0
        self._last_recv_us = 0
        self._last_count = -1  # items of the last completed upload (a resent last item is re-acked)
        self.t_us = 0
        self.uploads = 0

    # ------------------------------------------------------------ helpers
    def _ack(self, to, link, result: int, mission_type: int | None = None, opaque: int = 0) -> None:
        mt = self._type if mission_type is None else mission_type
        # opaque_id (the plan's CRC32, which PX4 adds) is a MAVLink extension this pymavlink dialect lacks
        self._send(self.mav.mission_ack_encode(to[0], to[1], result, mt), link)

    def _request(self) -> None:
        s, c = self._partner
        if self._int_mode:
            msg = self.mav.mission_request_int_encode(s, c, self._seq, self._type)
        else:
            msg = self.mav.mission_request_encode(s, c, self._seq, self._type)
        self._send(msg, self._link)
        self._last_sent_us = self.t_us

    def mission_current(self):
        """MISSION_CURRENT as PX4 sends it (total UINT16_MAX without a mission)."""
        n = len(self.plans[0])
        return self.mav.mission_current_encode(self.current_seq, n if n > 0 else 65535, 0, 0)

    def item_reached(self, seq: int):
        return self.mav.mission_item_reached_encode(seq)

    def tick(self, t_us: int) -> None:
        """Retries and the protocol timeout of an upload in progress."""
        self.t_us = t_us
        if self.state == "getlist":
            if t_us - self._last_recv_us > TIMEOUT_US:
                self.state = "idle"
            elif t_us - self._last_sent_us > RETRY_US:
                self._request()
        elif self.state == "sendlist" and t_us - self._last_recv_us > TIMEOUT_US:
            self.state = "idle"

    # ------------------------------------------------------------ messages
    def handle(self, msg, link, t_us: int) -> bool:
        """Act on a mission message; False if ``msg`` is not one."""
        self.t_us = t_us
        fn = getattr(self, "_on_" + msg.get_type(), None)
        if fn is None:
            return False
        if getattr(msg, "target_component", 0) not in (0, 1):
            return True
        fn(msg, link, (msg.get_srcSystem(), msg.get_srcComponent()))
        return True

    def _on_MISSION_COUNT(self, msg, link, src) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        if self.state == "getlist":
            if src != self._partner:
                self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            elif self._seq == 0:  # our first request was lost: ask again
                self._last_recv_us = self.t_us
                self._request()
            else:
                self._say(2, "WPM: REJ. CMD: Busy")
                self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if self.state != "idle" and src != self._partner:
            self._say(2, "WPM: IGN MISSION_COUNT: Busy")
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if mt not in MAX_COUNT:
            self._ack(src, link, M.MAV_MISSION_INVALID, mt)
            return
        self._partner, self._link, self._type = src, link, mt
        if msg.count > MAX_COUNT[mt]:
            self._ack(src, link, M.MAV_MISSION_NO_SPACE, mt)
            self.state = "idle"
            return
        if msg.count == 0:
            self._store(mt, [])
            self._ack(src, link, M.MAV_MISSION_ACCEPTED, mt)
            self.state = "idle"
            return
        self.state = "getlist"
        self._count, self._seq, self._rx = int(msg.count), 0, []
        self._int_mode = True
        self._last_recv_us = self.t_us
        self._request()

    def _on_MISSION_ITEM_INT(self, msg, link, src) -> None:
        self._item(msg, link, src, True)

    def _on_MISSION_ITEM(self, msg, link, src) -> None:
        self._item(msg, link, src, False)

    def _item(self, msg, link, src, is_int: bool) -> None:
        if src != self._partner:
            return
        mt = int(getattr(msg, "mission_type", 0))
        if self.state == "idle":
            if self._last_count > 0 and msg.seq + 1 == self._last_count:
                self._ack(src, link, M.MAV_MISSION_ACCEPTED, mt, self.crc.get(mt, 0))
            else:
                self._say(2, "IGN MISSION_ITEM: No transfer")
                self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if self.state != "getlist":
            self._say(2, "IGN MISSION_ITEM: Busy")
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if mt != self._type:
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        self._last_recv_us = self.t_us
        if msg.seq != self._seq:
            return  # out of sequence: ignored, the request is repeated
        self._int_mode = is_int
        err = self._parse(msg, is_int)
        if err != M.MAV_MISSION_ACCEPTED:
            self._say(2, "IGN MISSION_ITEM: Invalid item")
            self._ack(src, link, err, mt)
            self.state = "idle"
            return
        self._rx.append(MissionItem(int(msg.seq), int(msg.frame), int(msg.command), int(msg.current),
                                    int(msg.autocontinue), float(msg.param1), float(msg.param2), float(msg.param3),
                                    float(msg.param4), float(msg.x), float(msg.y), float(msg.z), mt, is_int))
        self._seq += 1
        if self._seq < self._count:
            self._request()
            return
        self.state = "idle"
        self._last_count = self._count
        self._store(mt, self._rx)
        self.uploads += 1
        self._ack(src, link, M.MAV_MISSION_ACCEPTED, mt, self.crc[mt])

    def _parse(self, msg, is_int: bool) -> int:
        frame = int(msg.frame)
        if frame in _INT_FRAMES and not is_int:
            return M.MAV_MISSION_UNSUPPORTED_FRAME
        if frame in POSITION_FRAMES:
            if msg.command not in SUPPORTED_COMMANDS:
                return M.MAV_MISSION_UNSUPPORTED
            lat = msg.x * 1e-7 if is_int else msg.x
            lon = msg.y * 1e-7 if is_int else msg.y
            if not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90 and abs(lon) <= 180
                    and math.isfinite(msg.z)):
                return M.MAV_MISSION_INVALID
            return M.MAV_MISSION_ACCEPTED
        if frame == M.MAV_FRAME_MISSION:
            return M.MAV_MISSION_ACCEPTED if msg.command in SUPPORTED_COMMANDS else M.MAV_MISSION_UNSUPPORTED
        return M.MAV_MISSION_UNSUPPORTED_FRAME

    def _store(self, mt: int, items) -> None:
        self.plans[mt] = list(items)
        self.crc[mt] = plan_crc32(items) if items else 0
        if mt == M.MAV_MISSION_TYPE_MISSION:
            cur = [it.seq for it in items if it.current]
            self.current_seq = cur[0] if cur else 0
        self._on_change(mt)

    def _on_MISSION_REQUEST_LIST(self, msg, link, src) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        if mt not in MAX_COUNT:
            self._ack(src, link, M.MAV_MISSION_INVALID, mt)
            return
        if self.state == "getlist":
            self._say(2, "WPM: IGN REQUEST LIST: Busy")
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        n = len(self.plans[mt])
        self._partner, self._link, self._type = src, link, mt
        self.state = "sendlist" if n else "idle"
        self._last_recv_us = self.t_us
        self._send(self.mav.mission_count_encode(src[0], src[1], n, mt), link)

    def _on_MISSION_REQUEST_INT(self, msg, link, src) -> None:
        self._send_item(msg, link, src, True)

    def _on_MISSION_REQUEST(self, msg, link, src) -> None:
        self._send_item(msg, link, src, False)

    def _send_item(self, msg, link, src, as_int: bool) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        plan = self.plans.get(mt, [])
        if self.state == "getlist":
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if not 0 <= msg.seq < len(plan):
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        self._last_recv_us = self.t_us
        it = plan[msg.seq]
        current = 1 if (mt == 0 and it.seq == self.current_seq) else 0
        frame = it.frame  # PX4 answers with the frame it was given
        if as_int:
            out = self.mav.mission_item_int_encode(src[0], src[1], it.seq, frame, it.command, current,
                                                   it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                   _i32(it.x_int()), _i32(it.y_int()), it.z, mt)
        else:
            x, y = (it.lat, it.lon) if it.has_position else (it.x, it.y)
            out = self.mav.mission_item_encode(src[0], src[1], it.seq, frame, it.command, current,
                                               it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                               x, y, it.z, mt)
        self._send(out, link)

    def _on_MISSION_ACK(self, msg, link, src) -> None:
        if self.state == "sendlist" and src == self._partner:
            self.state = "idle"
        elif self.state == "getlist" and src == self._partner:
            self.state = "idle"  # the client cancelled its upload

    def _on_MISSION_CLEAR_ALL(self, msg, link, src) -> None:
        mt = int(getattr(msg, "mission_type", 0))
        types = list(MAX_COUNT) if mt == M.MAV_MISSION_TYPE_ALL else [mt]
        if any(t not in MAX_COUNT for t in types):
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        if self.state == "getlist":
            self._ack(src, link, M.MAV_MISSION_ERROR, mt)
            return
        for t in types:
            self._store(t, [])
        self._ack(src, link, M.MAV_MISSION_ACCEPTED, mt)

    def _on_MISSION_SET_CURRENT(self, msg, link, src) -> None:
        self.set_current(int(msg.seq), link)

    def set_current(self, seq: int, link=None) -> bool:
        """Make ``seq`` the current item (MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT)."""
        if not 0 <= seq < len(self.plans[0]):
            self._say(2, "WPM: MISSION_SET_CURRENT seq out of bounds")
            return False
        self.current_seq = seq
        self._on_set_current(seq)
        self._send(self.mission_current(), None)
        return True
