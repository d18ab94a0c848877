"""PX4's MAVLink conventions the node relies on (pure: constants and encoders).

* Flight modes: ``HEARTBEAT.custom_mode`` and ``MAV_CMD_DO_SET_MODE`` carry
  PX4's ``px4_custom_mode`` union: main mode in bits 16-23, sub mode in bits
  24-31 (``src/modules/commander/px4_custom_mode.h``). DO_SET_MODE takes
  param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = main, param3 = sub.
* SET_ATTITUDE_TARGET: ``q`` (w, x, y, z) from NED to body FRD, ``thrust``
  normalised collective in [0, 1]; type_mask bits 0-2 ignore the body rates.
* SET_POSITION_TARGET_LOCAL_NED: MAV_FRAME_LOCAL_NED, position + velocity
  (feed-forward) + yaw; acceleration and yaw rate ignored.
"""

from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

__all__ = [
    "MAIN_MANUAL", "MAIN_ALTCTL", "MAIN_POSCTL", "MAIN_AUTO", "MAIN_ACRO", "MAIN_OFFBOARD",
    "SUB_AUTO_TAKEOFF", "SUB_AUTO_LOITER", "SUB_AUTO_MISSION", "SUB_AUTO_RTL", "SUB_AUTO_LAND",
    "MODE_OFFBOARD", "MODE_HOLD", "MODE_LAND",
    "custom_mode", "split_custom_mode", "mode_name", "nav_state", "is_armed",
    "ATTITUDE_TYPE_MASK", "ATTITUDE_TYPE_MASK_YAW_RATE", "POSITION_TYPE_MASK", "param_id", "param_value",
]

MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_AUTO, MAIN_ACRO, MAIN_OFFBOARD = 1, 2, 3, 4, 5, 6
SUB_AUTO_READY, SUB_AUTO_TAKEOFF, SUB_AUTO_LOITER, SUB_AUTO_MISSION, SUB_AUTO_RTL, SUB_AUTO_LAND = 1, 2, 3, 4, 5, 6

#: (main, sub) pairs of the modes the node commands.
MODE_OFFBOARD = (MAIN_OFFBOARD, 0)
MODE_HOLD = (MAIN_AUTO, SUB_AUTO_LOITER)
MODE_LAND = (MAIN_AUTO, SUB_AUTO_LAND)

_NAMES = {(MAIN_MANUAL, 0): "MANUAL", (MAIN_ALTCTL, 0): "ALTCTL", (MAIN_POSCTL, 0): "POSCTL",
          (MAIN_ACRO, 0): "ACRO", (MAIN_OFFBOARD, 0): "OFFBOARD",
          (MAIN_AUTO, SUB_AUTO_READY): "AUTO.READY", (MAIN_AUTO, SUB_AUTO_TAKEOFF): "AUTO.TAKEOFF",
          (MAIN_AUTO, SUB_AUTO_LOITER): "AUTO.LOITER", (MAIN_AUTO, SUB_AUTO_MISSION): "AUTO.MISSION",
          (MAIN_AUTO, SUB_AUTO_RTL): "AUTO.RTL", (MAIN_AUTO, SUB_AUTO_LAND): "AUTO.LAND"}

#: (main, sub) -> ``vehicle_status.nav_state`` (PX4 NAVIGATION_STATE_*), for the node's ULog.
_NAV_STATES = {(MAIN_MANUAL, 0): 0, (MAIN_ALTCTL, 0): 1, (MAIN_POSCTL, 0): 2, (MAIN_AUTO, SUB_AUTO_MISSION): 3,
               (MAIN_AUTO, SUB_AUTO_LOITER): 4, (MAIN_AUTO, SUB_AUTO_RTL): 5, (MAIN_ACRO, 0): 10,
               (MAIN_OFFBOARD, 0): 14, (7, 0): 15, (MAIN_AUTO, SUB_AUTO_TAKEOFF): 17, (MAIN_AUTO, SUB_AUTO_LAND): 18}
#: For a (main, sub) PX4 has no nav_state for: not one of PX4's values (the reader names it UNKNOWN(31)).
NAV_STATE_UNKNOWN = 31

#: Ignore body roll, pitch and yaw rate: attitude quaternion + thrust only.
ATTITUDE_TYPE_MASK = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                      | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                      | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
#: The same with the body yaw rate taken: PX4 reads it as ``yaw_sp_move_rate``, a yaw-rate
#: feed-forward added to its attitude loop's rate setpoint (roll and pitch rates still ignored,
#: so PX4 stays in attitude mode).
ATTITUDE_TYPE_MASK_YAW_RATE = ATTITUDE_TYPE_MASK & ~mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE

#: Use x, y, z, vx, vy, vz and yaw; ignore acceleration and yaw rate.
POSITION_TYPE_MASK = (mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)


def custom_mode(main: int, sub: int = 0) -> int:
    """PX4 (main, sub) -> HEARTBEAT.custom_mode."""
    return (main << 16) | (sub << 24)


def split_custom_mode(value: int) -> tuple[int, int]:
    """HEARTBEAT.custom_mode -> PX4 (main, sub); sub is 0 outside AUTO."""
    main = (value >> 16) & 0xFF
    sub = (value >> 24) & 0xFF
    return (main, sub if main == MAIN_AUTO else 0)


def mode_name(value: int) -> str:
    """A readable name of a HEARTBEAT.custom_mode."""
    ms = split_custom_mode(value)
    return _NAMES.get(ms, f"main{ms[0]}.sub{ms[1]}")


def nav_state(value: int) -> int:
    """HEARTBEAT.custom_mode -> PX4's ``vehicle_status.nav_state`` (:data:`NAV_STATE_UNKNOWN` if none)."""
    return _NAV_STATES.get(split_custom_mode(value), NAV_STATE_UNKNOWN)


def is_armed(heartbeat) -> bool:
    """HEARTBEAT base_mode has MAV_MODE_FLAG_SAFETY_ARMED."""
    return bool(heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def param_id(name: str) -> bytes:
    """A parameter name as PARAM_* ``param_id`` (at most 16 bytes)."""
    raw = name.encode("ascii")
    if len(raw) > 16:
        raise ValueError(f"parameter name longer than 16 characters: {name!r}")
    return raw


def param_value(msg) -> float:
    """PARAM_VALUE -> its value; PX4 sends integers bytewise in the float field."""
    if msg.param_type in (mavlink.MAV_PARAM_TYPE_INT32, mavlink.MAV_PARAM_TYPE_UINT32,
                          mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_UINT16,
                          mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8):
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return float(msg.param_value)
