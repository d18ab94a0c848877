"""Offboard setpoints as PX4's mavlink_receiver reads them: SET_ATTITUDE_TARGET and
SET_POSITION_TARGET_LOCAL_NED, their type_mask bits, and what is refused.

Each decoder returns the setpoint the vehicle then flies, ``(kind, value)`` with kind
``"attitude"`` (a :class:`QuatTarget`), ``"rates"`` (``((p, q, r) rad/s, thrust 0..1)``) or
``"position"`` (a :class:`~px4_smc.control.px4_position.Px4Trajectory`), or None for a message
that sets nothing: a non-finite or non-normalisable quaternion, a NaN rate or thrust, a position
or feed-forward beyond any flight (the previous setpoint stays).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from px4_smc.control.base import AttitudeTarget
from px4_smc.control.px4_position import Px4Trajectory
from px4_smc.frames import quat_to_euler

__all__ = ["QuatTarget", "decode_attitude_target", "decode_position_target", "RATE_MAX"]

#: Attitude-target type_mask bits as PX4's mavlink_receiver reads them.
_ATT_IGN_ROLL_RATE, _ATT_IGN_PITCH_RATE, _ATT_IGN_YAW_RATE = 1, 2, 4
_ATT_THRUST_BODY_SET, _ATT_IGN_THROTTLE, _ATT_IGN_ATTITUDE = 32, 64, 128
#: Position-target type_mask bits.
_POS_IGN = (1, 2, 4)
_VEL_IGN = (8, 16, 32)
_ACC_IGN = (64, 128, 256)
_YAW_IGN, _YAWRATE_IGN = 1024, 2048
#: Body-rate setpoints are clipped to this (rad/s; PX4's MC_*RATE_MAX are 220-200 deg/s, below it).
RATE_MAX = 10.0
#: Largest position (m) and velocity / acceleration (m/s, m/s^2) a position setpoint may carry.
_POS_MAX, _VEL_ACC_MAX = 1e5, 1e3


@dataclass(frozen=True)
class QuatTarget(AttitudeTarget):
    """An AttitudeTarget that also carries the setpoint quaternion (w, x, y, z) as received."""

    quaternion: tuple[float, float, float, float] | None = None


def decode_attitude_target(msg, last_thrust: float) -> tuple[str, Any] | None:
    """The setpoint of a SET_ATTITUDE_TARGET, or None.

    Parameters
    ----------
    msg : MAVLink_set_attitude_target_message
    last_thrust : float
        The collective thrust (0..1) to keep when the message ignores its throttle.
    """
    m = msg.type_mask
    if not m & _ATT_IGN_THROTTLE:
        if m & _ATT_THRUST_BODY_SET:
            tb = getattr(msg, "thrust_body", (0.0, 0.0, 0.0))
            thrust = -float(tb[2])
        else:
            thrust = float(msg.thrust)
    else:
        thrust = last_thrust
    if not math.isfinite(thrust):
        return None
    thrust = min(1.0, max(0.0, thrust))
    if not m & _ATT_IGN_ATTITUDE:
        q0, q1, q2, q3 = (float(c) for c in msg.q)
        n = math.sqrt(sum((q0 * q0, q1 * q1, q2 * q2, q3 * q3)))
        if not (math.isfinite(n) and n > 0.5):
            return None
        q = (q0 / n, q1 / n, q2 / n, q3 / n)
        yaw_rate = 0.0 if m & _ATT_IGN_YAW_RATE else float(msg.body_yaw_rate)
        if not math.isfinite(yaw_rate):  # a NaN yaw-rate feed-forward made the inner loop's torques NaN
            return None
        yaw_rate = min(RATE_MAX, max(-RATE_MAX, yaw_rate))
        sp = QuatTarget(quat_to_euler(np.array(q)), 1.0 + thrust, euler_rate=(0.0, 0.0, yaw_rate), quaternion=q)
        return ("attitude", sp)
    if not (m & (_ATT_IGN_ROLL_RATE | _ATT_IGN_PITCH_RATE | _ATT_IGN_YAW_RATE)):
        rates = (float(msg.body_roll_rate), float(msg.body_pitch_rate), float(msg.body_yaw_rate))
        if all(math.isfinite(r) for r in rates):
            rates = tuple(min(RATE_MAX, max(-RATE_MAX, r)) for r in rates)
            return ("rates", (rates, thrust))
    return None


def decode_position_target(msg) -> tuple[str, Px4Trajectory] | None:
    """The setpoint of a SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED only), or None.

    NaN means "not set" (PX4's convention); inf or an absurd magnitude is refused (an inf position
    or a 3e38 m/s feed-forward made the position loop NaN).
    """
    if msg.coordinate_frame not in (mavlink.MAV_FRAME_LOCAL_NED,):
        return None
    m = msg.type_mask
    pos = tuple(math.nan if m & b else float(v) for b, v in zip(_POS_IGN, (msg.x, msg.y, msg.z)))
    vel = tuple(math.nan if m & b else float(v) for b, v in zip(_VEL_IGN, (msg.vx, msg.vy, msg.vz)))
    acc = tuple(math.nan if m & b else float(v) for b, v in zip(_ACC_IGN, (msg.afx, msg.afy, msg.afz)))
    if all(math.isnan(c) for c in pos + vel + acc):
        return None
    yaw = math.nan if m & _YAW_IGN else float(msg.yaw)
    yawspeed = math.nan if m & _YAWRATE_IGN else float(msg.yaw_rate)
    lims = (_POS_MAX,) * 3 + (_VEL_ACC_MAX,) * 6 + (_POS_MAX, RATE_MAX)
    if not all(c != c or abs(c) <= lim for c, lim in zip((*pos, *vel, *acc, yaw, yawspeed), lims)):
        return None
    return ("position", Px4Trajectory(pos, vel, acc, yaw, yawspeed))
