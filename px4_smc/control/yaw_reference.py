"""The SMC's yaw law brought to an autopilot that runs its own attitude loop (PX4).

Against PX4 the node cannot apply the paper's yaw torque (eq. 29-33, 36): PX4's attitude
and rate controllers sit between the setpoint and the motors, and a yaw step sent as it is
is PX4's own P-loop response (16-21 % overshoot on SIH and jMAVSim). What the node can send
is a yaw *trajectory* with its rate as feed-forward (SET_ATTITUDE_TARGET ``body_yaw_rate``,
which PX4 adds to its rate setpoint as ``yaw_sp_move_rate``). :class:`YawReference` makes that
trajectory with the SMC yaw law itself: the law (:class:`~px4_smc.control.smc.SmcAttitudeLaw`,
unchanged) flies a level model of the vehicle's yaw axis (the plant's own RK4,
:func:`px4_smc.model.dynamics.rk4_step`, through the mixer with its tau_Y range), and the
model's yaw and yaw rate are the setpoint. PX4 then tracks a trajectory the SMC shaped; its
yaw-rate loop only corrects the difference.

Angles in rad, rates in rad/s, time in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..estimate import StateEstimate
from ..frames import wrap_pi
from ..model.dynamics import initial_state, rk4_step
from ..model.mixer import hover_tau_thrust, motors_from_virtual
from ..params import VehicleParams
from .base import AttitudeTarget, Setpoint
from .smc import SmcAttitudeLaw

__all__ = ["YawReference", "YawReferenceState", "shaped_setpoint"]


@dataclass(frozen=True)
class YawReferenceState:
    """The model's yaw (rad, wrapped) and yaw rate (rad/s), and the yaw law's own state."""

    psi: float
    r: float
    law: Any


@dataclass(frozen=True)
class YawReference:
    """The SMC yaw law flying a level model of the vehicle's yaw axis.

    Parameters
    ----------
    law : SmcAttitudeLaw
        The gain file's attitude law (its a4, k7, k8, epsilon and the yaw observer), for
        ``vehicle``.
    vehicle : VehicleParams
        The model flown (the node's vehicle profile).
    gravity : float
        m/s^2 (the model hovers at its hover thrust; only its yaw axis is used).
    """

    law: SmcAttitudeLaw
    vehicle: VehicleParams
    gravity: float = 9.81

    def initial_state(self, psi: float) -> YawReferenceState:
        """At rest at yaw ``psi`` (the vehicle's yaw when the scenario starts)."""
        return YawReferenceState(float(psi), 0.0, self.law.initial_state())

    def step(self, state: YawReferenceState, psi_d: float, rate_d: float, acc_d: float,
             dt: float) -> tuple[float, float, YawReferenceState]:
        """Advance the model by ``dt`` towards ``psi_d`` (with its rate and acceleration feed-forward).

        Returns
        -------
        (float, float, YawReferenceState)
            The model's yaw and yaw rate at the end of the step, and the next state.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            return state.psi, state.r, state
        est = StateEstimate(t=0.0, position=np.zeros(3), velocity=np.zeros(3),
                            euler=np.array([0.0, 0.0, state.psi]), rates=np.array([0.0, 0.0, state.r]))
        target = AttitudeTarget((0.0, 0.0, float(psi_d)), 1.0, (0.0, 0.0, float(rate_d)), (0.0, 0.0, float(acc_d)))
        (_, _, tau_y), law_state, _ = self.law.step(state.law, est, target, dt)
        tau = (hover_tau_thrust(self.vehicle, self.gravity), 0.0, 0.0, tau_y)
        s = initial_state(yaw=state.psi)
        s[11] = state.r
        s = rk4_step(s, motors_from_virtual(np.array(tau), self.vehicle), dt, self.vehicle, self.gravity)
        psi, r = wrap_pi(float(s[8])), float(s[11])
        if not (math.isfinite(psi) and math.isfinite(r)):
            return state.psi, state.r, state
        return psi, r, YawReferenceState(psi, r, law_state)


def shaped_setpoint(yaw_reference: YawReference, state: YawReferenceState | None, sp: Setpoint, psi_now: float,
                    dt: float) -> tuple[Setpoint, YawReferenceState]:
    """``sp`` with its yaw replaced by the yaw reference's after one step (started at ``psi_now``, rad).

    The one place the node and the in-process PX4 structure (``control.wrappers.Px4Setpoint``) shape a
    setpoint's yaw: yaw = the model's (rad), yaw_rate = its rate (rad/s), yaw_accel = 0.
    """
    if state is None:
        state = yaw_reference.initial_state(psi_now)
    psi_m, r_m, state = yaw_reference.step(state, sp.yaw, sp.yaw_rate, sp.yaw_accel, dt)
    return Setpoint(position=sp.position, velocity=sp.velocity, acceleration=sp.acceleration, yaw=psi_m,
                    yaw_rate=r_m, yaw_accel=0.0), state
