"""PX4 flight modes on MAVLink: ``custom_mode`` and ``base_mode`` as PX4 encodes them.

PX4 (``px4_custom_mode.h``) packs its main mode into bits 16-23 of
HEARTBEAT.custom_mode and its sub mode (AUTO only) into bits 24-31. HOLD is
AUTO / LOITER: ``(4 << 16) | (3 << 24) = 50593792``. ``base_mode`` carries
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (1), the mode-group flags PX4 sets for the
nav state (``get_mavlink_mode_state``) and MAV_MODE_FLAG_SAFETY_ARMED (128).
"""

from __future__ import annotations

__all__ = ["MAIN", "AUTO_SUB", "MODES", "custom_mode", "base_mode", "mode_from_custom", "NAV_STATE_OF"]

#: PX4_CUSTOM_MAIN_MODE_*.
MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "ACRO": 5, "OFFBOARD": 6, "STABILIZED": 7}
#: PX4_CUSTOM_SUB_MODE_AUTO_*.
AUTO_SUB = {"READY": 1, "TAKEOFF": 2, "LOITER": 3, "MISSION": 4, "RTL": 5, "LAND": 6}

#: Mode name -> (main, sub). ``HOLD`` is PX4's name for AUTO_LOITER.
MODES = {
    "MANUAL": (1, 0), "ALTCTL": (2, 0), "POSCTL": (3, 0), "ACRO": (5, 0), "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0), "TAKEOFF": (4, 2), "HOLD": (4, 3), "MISSION": (4, 4), "RTL": (4, 5),
    "LAND": (4, 6),
}

#: Mode name -> ``vehicle_status.nav_state`` (for the ULog).
NAV_STATE_OF = {"MANUAL": 0, "ALTCTL": 1, "POSCTL": 2, "MISSION": 3, "HOLD": 4, "RTL": 5, "ACRO": 10,
                "OFFBOARD": 14, "STABILIZED": 15, "TAKEOFF": 17, "LAND": 18}

_CUSTOM = 1
_STABILIZE = 16
_GUIDED = 8
_AUTO = 4
_MANUAL_INPUT = 64
_ARMED = 128


def custom_mode(name: str) -> int:
    """HEARTBEAT.custom_mode of a mode name, e.g. ``custom_mode("HOLD") == 50593792``."""
    main, sub = MODES[name]
    return (main << 16) | (sub << 24)


def mode_from_custom(main: int, sub: int = 0) -> str | None:
    """Mode name of a (main, sub) pair as DO_SET_MODE sends it, or None if unknown.

    An AUTO request with sub mode 0 means LOITER (HOLD), as in PX4.
    """
    main, sub = int(main), int(sub)
    if main != MAIN["AUTO"]:
        sub = 0
    elif sub == 0:
        sub = AUTO_SUB["LOITER"]
    for name, ms in MODES.items():
        if ms == (main, sub):
            return name
    return None


def base_mode(name: str, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 sets it for a multicopter (HOLD disarmed: 29)."""
    flags = _CUSTOM
    if name in ("MANUAL", "ACRO", "STABILIZED"):
        flags |= _MANUAL_INPUT | _STABILIZE
    elif name == "ALTCTL":
        flags |= _MANUAL_INPUT | _STABILIZE
    elif name == "POSCTL":
        flags |= _MANUAL_INPUT | _STABILIZE | _GUIDED
    else:  # AUTO_* and OFFBOARD
        flags |= _AUTO | _STABILIZE | _GUIDED
    return flags | (_ARMED if armed else 0)
