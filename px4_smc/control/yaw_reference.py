"""The SMC's yaw law brought to an autopilot that runs its own attitude loop (PX4).

Against PX4 the node cannot apply the paper's yaw torque (eq. 29-33, 36): PX4's attitude
and rate controllers sit between the setpoint and the motors, and a yaw step sent as it is
is PX4's own P-loop response (16-21 % overshoot on SIH and jMAVSim). What the node can send
is a yaw *trajectory* with its rate as feed-forward (SET_ATTITUDE_TARGET ``body_yaw_rate``,
which PX4 adds to its rate setpoint as ``yaw_sp_move_rate``). :class:`YawReference` makes that
trajectory with the SMC yaw law itself: the law (:class:`~px4_smc.control.smc.SmcAttitudeLaw`,
unchanged) flies a level model of the vehicle's yaw axis (the plant's own RK4 step,
:func:`px4_smc.model.dynamics._rk4_kernel`, through the mixer with its tau_Y range), and the
model's yaw and yaw rate are the setpoint. PX4 then tracks a trajectory the SMC shaped; its
yaw-rate loop only corrects the difference. One step is one scalar kernel,
:func:`_yaw_reference_kernel`, which the node runs compiled (:mod:`px4_smc.sim.laws`).

Angles in rad, rates in rad/s, time in s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

from ..frames import wrap_pi
from ..model.dynamics import VP_PMAX, VP_PMIN, _rk4_kernel, pack_vehicle
from ..model.mixer import _mixer_kernel, hover_tau_thrust
from ..params import VehicleParams
from .base import AttitudeReference, BodyAttitude, Setpoint
from .observer import TorqueObservers
from .smc import SmcAttitudeLaw, SmcAttitudeState, _smc_attitude_kernel

__all__ = ["YawReference", "YawReferenceState", "shaped_setpoint", "YAW_MODEL_OUT"]

#: What :func:`_yaw_reference_kernel` returns, in order: the model's yaw (rad, not wrapped) and yaw
#: rate (rad/s) at t + dt, and the yaw law's observers' z_in p, q, r.
YAW_MODEL_OUT = ("psi", "r", "z_p", "z_q", "z_r")


def _yaw_reference_kernel(gk, vp_law, vp, obs, psi, r, psi_d, rate_d, acc_d, dt, tau_thrust):
    """One step of the yaw law flying the level model of the yaw axis, in scalar form.

    ``gk``: :func:`~px4_smc.control.smc.pack_smc_gains`; ``vp_law``: the law's packed vehicle (gravity 0,
    as :class:`~px4_smc.control.smc.SmcAttitudeLaw` packs it); ``vp``: the model's
    (:func:`~px4_smc.model.dynamics.pack_vehicle` with g); ``obs``: the law's
    :data:`~px4_smc.control.observer.TorqueObservers`; angles in rad, rates in rad/s, ``acc_d`` in
    rad/s^2, ``dt`` in s, ``tau_thrust`` the model's hover tau_T (eq. 5). Returns :data:`YAW_MODEL_OUT`.
    Plain floats and tuples, so :class:`YawReference` and the compiled adapter
    (:mod:`px4_smc.sim.laws`) run this same function.
    """
    a = _smc_attitude_kernel(gk, vp_law, obs, BodyAttitude(0.0, 0.0, psi, 0.0, 0.0, r),
                             AttitudeReference(0.0, 0.0, psi_d, 0.0, 0.0, rate_d, 0.0, 0.0, acc_d), dt)
    # only tau_Y: the model is level and hovers (roll and pitch torque 0, tau_T at hover), eq. (4)
    m = _mixer_kernel(tau_thrust, 0.0, 0.0, a.tau_yaw, vp[VP_PMIN], vp[VP_PMAX], True)
    s = _rk4_kernel((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, psi, 0.0, 0.0, r), m, dt, vp,
                    (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return s[8], s[11], a.z_p, a.z_q, a.z_r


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
    rate_lead_s : float
        s. :func:`shaped_setpoint`'s yaw rate is the model's plus this times the model's yaw
        acceleration: PX4's yaw-rate loop is P-only for a feed-forward (MC_YAWRATE_FF 0), so it
        turns a rate error into torque, and the error it needs for the model's acceleration is
        that acceleration / (MC_YAWRATE_P x yaw acceleration per unit of PX4's torque). 0: the
        model's rate alone.
    """

    law: SmcAttitudeLaw
    vehicle: VehicleParams
    gravity: float = 9.81
    rate_lead_s: float = 0.0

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
        gk, vp_law = self.law._packed
        z = state.law
        o = _yaw_reference_kernel(gk, vp_law, self._vp, TorqueObservers(*z.z_in, z.started), state.psi, state.r,
                                  float(psi_d), float(rate_d), float(acc_d), float(dt), self._tau_thrust)
        return self.advanced(state, o)

    def advanced(self, state: YawReferenceState, o) -> tuple[float, float, YawReferenceState]:
        """:meth:`step`'s result from the kernel's output ``o`` (:data:`YAW_MODEL_OUT`): the yaw wrapped,
        and the state kept as it was where the model left the finite numbers."""
        psi, r = wrap_pi(float(o[0])), float(o[1])
        if not (math.isfinite(psi) and math.isfinite(r)):
            return state.psi, state.r, state
        return psi, r, YawReferenceState(psi, r, SmcAttitudeState((float(o[2]), float(o[3]), float(o[4])), True))

    @cached_property
    def _vp(self) -> tuple[float, ...]:
        return pack_vehicle(self.vehicle, self.gravity)

    @cached_property
    def _tau_thrust(self) -> float:
        return hover_tau_thrust(self.vehicle, self.gravity)


def shaped_setpoint(yaw_reference: YawReference, state: YawReferenceState | None, sp: Setpoint, psi_now: float,
                    dt: float) -> tuple[Setpoint, YawReferenceState]:
    """``sp`` with its yaw replaced by the yaw reference's after one step (started at ``psi_now``, rad).

    The one place the node and the in-process PX4 structure (``control.wrappers.Px4Setpoint``) shape a
    setpoint's yaw: yaw = the model's (rad), yaw_rate = its rate plus ``yaw_reference.rate_lead_s`` times
    its acceleration over the step (rad/s; PX4's yaw-rate feed-forward), yaw_accel = 0.
    """
    if state is None:
        state = yaw_reference.initial_state(psi_now)
    r_before = state.r
    psi_m, r_m, state = yaw_reference.step(state, sp.yaw, sp.yaw_rate, sp.yaw_accel, dt)
    lead = yaw_reference.rate_lead_s
    # the model's mean acceleration over the step (0 where the step was refused: r_m == r_before)
    rate = r_m + lead * (r_m - r_before) / dt if (lead > 0.0 and dt > 0.0 and math.isfinite(dt)) else r_m
    return Setpoint(position=sp.position, velocity=sp.velocity, acceleration=sp.acceleration, yaw=psi_m,
                    yaw_rate=rate, yaw_accel=0.0), state
