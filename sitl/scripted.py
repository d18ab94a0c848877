"""A scripted flight of the vehicle core without a link: the flight the fake vehicle's tests and
``scripts/compare_flights.py`` fly to compare its two physics paths and two checkouts.

Arm in OFFBOARD, attitude setpoints (a climb, then a tilt with a yaw step, then the other way), a force
and torque disturbance half-way, frames that do not line up with the control period, then PX4's own
position control in AUTO.LOITER. MAVLink frames are packed and decoded as a ground station's would be.
"""

from __future__ import annotations

from typing import Callable

from pymavlink.dialects.v20 import common as M

from px4_smc.frames import euler_to_quat

__all__ = ["scripted_flight"]


def scripted_flight(core, on_frame: Callable, *, frames: int = 300, loiter_frames: int = 100) -> None:
    """Fly the script on ``core`` (a :class:`sitl.core.VehicleCore`), calling ``on_frame(core)`` after each frame.

    Parameters
    ----------
    core : VehicleCore
    on_frame : callable
        Called after every frame of the attitude part and of the loiter (10 ms frames there).
    frames : int
        Frames of the attitude part, in thirds: climb, tilt and yaw +0.5 rad, tilt back and yaw -0.3 rad.
    loiter_frames : int
        10 ms frames in AUTO.LOITER after it.
    """
    mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
    dec = M.MAVLink(None)

    def send(msg):
        core.handle(dec.decode(bytearray(msg.pack(mav))), "onboard")

    def att(roll, pitch, yaw, thrust):
        q = [float(c) for c in euler_to_quat(roll, pitch, yaw)]
        send(mav.set_attitude_target_encode(core.time_boot_ms, 1, 1, 7, q, 0, 0, 0, thrust))

    send(mav.command_long_encode(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))  # OFFBOARD
    att(0, 0, 0, 0.3)
    core.advance(20)
    send(mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))  # arm
    if not core.armed:
        raise RuntimeError("scripted flight: the vehicle did not arm")
    third = frames // 3
    for i in range(frames):
        if i < third:
            att(0.0, 0.0, 0.0, core.hover + 0.08)
        elif i < 2 * third:
            att(0.05, -0.04, 0.5, core.hover + 0.01)
        else:
            att(-0.03, 0.02, -0.3, core.hover)
        if i == frames // 2:
            core.set_disturbance(force=(0.3, -0.2, 0.1), torque=(0.2, 0.0, -0.1))
        core.advance(7 if i % 3 else 13)  # frames that do not line up with the control period
        on_frame(core)
    send(mav.command_long_encode(1, 1, 176, 0, 1, 4, 3, 0, 0, 0, 0))  # AUTO.LOITER: PX4 position control
    for _ in range(loiter_frames):
        core.advance(10)
        on_frame(core)
