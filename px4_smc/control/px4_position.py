"""PX4's multicopter position/velocity cascade, as a pure outer loop (stock PX4 baseline).

``mc_pos_control``'s ``PositionControl`` with PX4's default MPC_* parameters:

1. position P: ``vel_sp = vel_ff + MPC_XY_P (pos_sp - pos)`` (``MPC_Z_P`` for z),
   limited to ``MPC_XY_VEL_MAX``, ``MPC_Z_VEL_MAX_UP`` / ``MPC_Z_VEL_MAX_DN``;
2. velocity PID in acceleration units: ``acc_sp = acc_ff + P (vel_sp - vel) + I int - D vel_dot``
   (``MPC_XY_VEL_P_ACC`` / ``_I_ACC`` / ``_D_ACC``, ``MPC_Z_VEL_*_ACC``);
3. acceleration -> thrust vector with the hover thrust ``MPC_THR_HOVER``
   (``thrust_z = acc_z * hover / g - hover``), tilt limited to ``MPC_TILTMAX_AIR``,
   collective between ``MPC_THR_MIN`` and ``MPC_THR_MAX``;
4. thrust vector + yaw -> attitude setpoint (PX4 ``thrustToAttitude``).

Any position, velocity or acceleration component may be NaN (not controlled),
as in PX4's ``trajectory_setpoint``; the :class:`Setpoint` path of the
:class:`~px4_smc.control.base.PositionLaw` protocol fills all of them.
The output thrust is PX4's normalised collective in [0, 1], i.e. ``tau_T - 1``
of eq. (5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..estimate import StateEstimate
from ..frames import dcm_to_quat, quat_to_euler
from .base import AttitudeTarget, Setpoint, limit_tilt, normalized_to_tau_thrust

__all__ = ["Px4PositionParams", "Px4PositionState", "Px4PositionLaw", "Px4Trajectory"]


@dataclass(frozen=True)
class Px4PositionParams:
    """PX4's default position-controller parameters (PX4 main, 2024-2025).

    Attributes
    ----------
    MPC_XY_P, MPC_Z_P : float
        Position gains (1/s): 0.95, 1.0.
    MPC_XY_VEL_P_ACC, MPC_XY_VEL_I_ACC, MPC_XY_VEL_D_ACC : float
        Horizontal velocity PID (1/s, 1/s^2, -): 1.8, 0.4, 0.2.
    MPC_Z_VEL_P_ACC, MPC_Z_VEL_I_ACC, MPC_Z_VEL_D_ACC : float
        Vertical velocity PID: 4.0, 2.0, 0.0.
    MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_UP, MPC_Z_VEL_MAX_DN : float
        Velocity limits (m/s): 12, 3, 1.5.
    MPC_TILTMAX_AIR : float
        Tilt limit (deg): 45.
    MPC_THR_HOVER, MPC_THR_MIN, MPC_THR_MAX : float
        Hover, minimum and maximum collective (normalised): 0.5, 0.12, 1.0.
        The fake vehicle sets MPC_THR_HOVER to the vehicle's true hover thrust,
        which PX4's hover-thrust estimator would learn.
    gravity : float
        g (m/s^2).
    """

    MPC_XY_P: float = 0.95
    MPC_Z_P: float = 1.0
    MPC_XY_VEL_P_ACC: float = 1.8
    MPC_XY_VEL_I_ACC: float = 0.4
    MPC_XY_VEL_D_ACC: float = 0.2
    MPC_Z_VEL_P_ACC: float = 4.0
    MPC_Z_VEL_I_ACC: float = 2.0
    MPC_Z_VEL_D_ACC: float = 0.0
    MPC_XY_VEL_MAX: float = 12.0
    MPC_Z_VEL_MAX_UP: float = 3.0
    MPC_Z_VEL_MAX_DN: float = 1.5
    MPC_TILTMAX_AIR: float = 45.0
    MPC_THR_HOVER: float = 0.5
    MPC_THR_MIN: float = 0.12
    MPC_THR_MAX: float = 1.0
    gravity: float = 9.81


@dataclass(frozen=True)
class Px4PositionState:
    """Velocity integrator (m/s^2, NED) and the previous velocity (m/s) for the D term."""

    vel_int: tuple[float, float, float] = (0.0, 0.0, 0.0)
    prev_vel: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Px4Trajectory:
    """A PX4 ``trajectory_setpoint``: NaN components are not controlled.

    Attributes
    ----------
    position, velocity, acceleration : tuple of float
        NED (m, m/s, m/s^2).
    yaw : float
        rad (NaN: hold the current yaw).
    yawspeed : float
        rad/s (NaN: 0).
    """

    position: tuple[float, float, float]
    velocity: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    acceleration: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    yaw: float = math.nan
    yawspeed: float = math.nan

    @classmethod
    def from_setpoint(cls, sp: Setpoint) -> "Px4Trajectory":
        """A full :class:`Setpoint` (position + feed-forward)."""
        return cls(sp.position, sp.velocity, sp.acceleration, sp.yaw, sp.yaw_rate)


def _nz(x: float) -> float:
    return 0.0 if math.isnan(x) else x


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


@dataclass(frozen=True)
class Px4PositionLaw:
    """PX4 position/velocity cascade: Setpoint or Px4Trajectory -> AttitudeTarget."""

    params: Px4PositionParams = Px4PositionParams()
    name: str = "px4-position"

    def initial_state(self) -> Px4PositionState:
        return Px4PositionState()

    def step(self, state: Px4PositionState, est: StateEstimate, sp, dt: float,
             ) -> tuple[AttitudeTarget, Px4PositionState, dict[str, float]]:
        """One step (dt in s) -> (AttitudeTarget, next state, logged signals).

        ``sp`` is a :class:`Setpoint` or a :class:`Px4Trajectory`.
        """
        P = self.params
        traj = sp if isinstance(sp, Px4Trajectory) else Px4Trajectory.from_setpoint(sp)
        pos = [float(c) for c in est.position]
        vel = [float(c) for c in est.velocity]
        kp = (P.MPC_XY_P, P.MPC_XY_P, P.MPC_Z_P)
        vel_sp = [0.0, 0.0, 0.0]
        for i in range(3):
            ff = _nz(traj.velocity[i])
            if math.isnan(traj.position[i]):
                vel_sp[i] = ff if not math.isnan(traj.velocity[i]) else 0.0
            else:
                vel_sp[i] = ff + kp[i] * (traj.position[i] - pos[i])
        vxy = math.hypot(vel_sp[0], vel_sp[1])
        if vxy > P.MPC_XY_VEL_MAX:
            vel_sp[0] *= P.MPC_XY_VEL_MAX / vxy
            vel_sp[1] *= P.MPC_XY_VEL_MAX / vxy
        vel_sp[2] = _clip(vel_sp[2], -P.MPC_Z_VEL_MAX_UP, P.MPC_Z_VEL_MAX_DN)

        prev = state.prev_vel if state.prev_vel is not None else tuple(vel)
        kpa = (P.MPC_XY_VEL_P_ACC, P.MPC_XY_VEL_P_ACC, P.MPC_Z_VEL_P_ACC)
        kia = (P.MPC_XY_VEL_I_ACC, P.MPC_XY_VEL_I_ACC, P.MPC_Z_VEL_I_ACC)
        kda = (P.MPC_XY_VEL_D_ACC, P.MPC_XY_VEL_D_ACC, P.MPC_Z_VEL_D_ACC)
        vint = list(state.vel_int)
        acc_sp = [0.0, 0.0, 0.0]
        err = [0.0, 0.0, 0.0]
        for i in range(3):
            err[i] = vel_sp[i] - vel[i]
            vdot = (vel[i] - prev[i]) / dt if dt > 0 else 0.0
            acc_sp[i] = _nz(traj.acceleration[i]) + kpa[i] * err[i] + vint[i] - kda[i] * vdot

        # acceleration -> thrust (PositionControl::_accelerationControl)
        g, hover = P.gravity, P.MPC_THR_HOVER
        bz = (-acc_sp[0], -acc_sp[1], g)
        n = math.sqrt(bz[0] ** 2 + bz[1] ** 2 + bz[2] ** 2)
        bz = [c / n for c in bz]
        bz0, bz1, limited = limit_tilt(bz[0], bz[1], P.MPC_TILTMAX_AIR)  # bz[2] = g / n > 0: never below
        if limited:
            bz = [bz0, bz1, math.cos(math.radians(P.MPC_TILTMAX_AIR))]
        thrust_ned_z = acc_sp[2] * (hover / g) - hover
        collective = thrust_ned_z / bz[2]  # negative (up)
        collective = _clip(collective, -P.MPC_THR_MAX, -P.MPC_THR_MIN)
        thr = [bz[0] * collective, bz[1] * collective, bz[2] * collective]
        thr_mag = -collective

        # integrator with PX4's anti-windup on z (stop when the collective saturates
        # in the direction of the error) and a horizontal limit
        for i in range(3):
            sat_z = (i == 2 and ((collective <= -P.MPC_THR_MAX + 1e-9 and err[2] < 0)
                                 or (collective >= -P.MPC_THR_MIN - 1e-9 and err[2] > 0)))
            if not sat_z:
                vint[i] += kia[i] * err[i] * dt
        vint[2] = _clip(vint[2], -g, g)

        yaw = traj.yaw if not math.isnan(traj.yaw) else float(est.euler[2])
        q = _thrust_to_attitude(thr, yaw)
        phi, theta, psi = quat_to_euler(q)
        target = AttitudeTarget((phi, theta, psi), normalized_to_tau_thrust(thr_mag),
                                euler_rate=(0.0, 0.0, _nz(traj.yawspeed)))
        out = {"vel_sp_x": vel_sp[0], "vel_sp_y": vel_sp[1], "vel_sp_z": vel_sp[2],
               "acc_sp_x": acc_sp[0], "acc_sp_y": acc_sp[1], "acc_sp_z": acc_sp[2],
               "thrust": thr_mag}
        return target, Px4PositionState((vint[0], vint[1], vint[2]), tuple(vel)), out


def _thrust_to_attitude(thr, yaw: float):
    """PX4 ``ControlMath::bodyzToAttitude``: body z = -thrust direction, with yaw (rad)."""
    n = math.sqrt(thr[0] ** 2 + thr[1] ** 2 + thr[2] ** 2)
    if n < 1e-6:
        bz = (0.0, 0.0, 1.0)
    else:
        bz = (-thr[0] / n, -thr[1] / n, -thr[2] / n)
    y_c = (-math.sin(yaw), math.cos(yaw), 0.0)
    bx = (y_c[1] * bz[2] - y_c[2] * bz[1], y_c[2] * bz[0] - y_c[0] * bz[2], y_c[0] * bz[1] - y_c[1] * bz[0])
    if bz[2] < 0.0:
        bx = tuple(-c for c in bx)
    nx = math.sqrt(sum(c * c for c in bx))
    if nx < 1e-6:
        bx = (1.0, 0.0, 0.0)
    else:
        bx = tuple(c / nx for c in bx)
    by = (bz[1] * bx[2] - bz[2] * bx[1], bz[2] * bx[0] - bz[0] * bx[2], bz[0] * bx[1] - bz[1] * bx[0])
    return dcm_to_quat(((bx[0], by[0], bz[0]), (bx[1], by[1], bz[1]), (bx[2], by[2], bz[2])))
