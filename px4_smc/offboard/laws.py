"""The node's control step: an imported position law + thrust model + supervisor (pure).

No control law is written here: the SMC is :class:`px4_smc.control.smc.SmcPositionLaw`
(x, y, z with their force observers, eq. 6-18 and 37-40), the PID baselines are the
outer part of their :class:`~px4_smc.control.base.CascadeController`. This module
only builds them for a vehicle profile and wraps one step with the thrust model
and the safety supervisor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from ..control.base import Setpoint, require_finite
from ..estimate import StateEstimate
from ..params import Config, VehicleParams
from .profile import VehicleProfile, force_to_thrust, smc_gains_for, tau_to_force
from .supervisor import SafeAttitude, SafetyLimits, supervise_attitude

__all__ = ["ATTITUDE_CONTROLLERS", "NODE_CONTROLLERS", "StepResult", "build_position_law", "control_step"]

#: Controllers whose outer loop runs in the node and streams SET_ATTITUDE_TARGET.
ATTITUDE_CONTROLLERS = ("smc", "pid-position", "pid-rate")
#: Everything ``px4-smc fly --controller`` accepts (px4-position: PX4's own position loop).
NODE_CONTROLLERS = (*ATTITUDE_CONTROLLERS, "px4-position")


@dataclass(frozen=True)
class StepResult:
    """One control step of the node.

    Attributes
    ----------
    attitude : SafeAttitude
        What is sent (supervised).
    state : object
        The law's next internal state.
    outputs : dict
        The law's logged signals (s-surfaces ``s_x..``, observers ``d_x..`` in m/s^2).
    tau_thrust : float
        The law's tau_T before the thrust model (eq. 5 units).
    thrust_raw : float
        Normalised thrust before the supervisor clipped it.
    """

    attitude: SafeAttitude
    state: Any
    outputs: dict
    tau_thrust: float
    thrust_raw: float


def build_position_law(controller: str, loaded_gains, cfg: Config, profile: VehicleProfile,
                       *, allow_unstable: bool = False):
    """The outer loop of ``controller`` for the profile's vehicle.

    Parameters
    ----------
    controller : {"smc", "pid-position", "pid-rate"}
    loaded_gains : px4_smc.gains.LoadedGains
    cfg : Config
        Gravity comes from ``cfg.home``; the vehicle is replaced by the profile's.
    profile : VehicleProfile

    Returns
    -------
    object
        A :class:`~px4_smc.control.base.PositionLaw`.

    Notes
    -----
    For the SMC the gains fixed by the section 2.2 equalities (k2, k4, k6, k8)
    are re-derived for the profile's vehicle (a no-op for Table 5).
    """
    from ..gains import make_controller

    if controller not in ATTITUDE_CONTROLLERS:
        raise ValueError(f"controller: expected one of {', '.join(ATTITUDE_CONTROLLERS)}, got {controller!r}")
    vcfg = replace(cfg, vehicle=profile.vehicle)
    if controller == "smc":
        loaded_gains = replace(loaded_gains, gains=smc_gains_for(loaded_gains.gains, profile.vehicle))
    cascade = make_controller(loaded_gains, vcfg, allow_unstable=allow_unstable)
    return cascade.outer


def control_step(law, state, est: StateEstimate, sp: Setpoint, dt: float, *, vehicle: VehicleParams,
                 full_thrust: float, limits: SafetyLimits) -> StepResult:
    """Run the outer law once and turn its AttitudeTarget into a safe SET_ATTITUDE_TARGET.

    Parameters
    ----------
    law : PositionLaw
    state : object
        The law's internal state.
    est : StateEstimate
        From the vehicle's telemetry.
    sp : Setpoint
        The scenario's reference at the vehicle's time.
    dt : float
        Vehicle time since the previous step (s).
    vehicle : VehicleParams
        The model the law was built with (for tau_T -> force, eq. 5).
    full_thrust : float
        N at normalised thrust 1 (the profile's thrust model).
    limits : SafetyLimits

    Returns
    -------
    StepResult
    """
    hover_u = vehicle.mass * 9.81 / full_thrust
    try:
        require_finite(est, sp, dt)
        target, nstate, outputs = law.step(state, est, sp, dt)
    except (ValueError, ArithmeticError):  # the law refuses: hold level at hover thrust, state untouched
        yaw = float(est.euler[2]) if math.isfinite(float(est.euler[2])) else 0.0
        att = supervise_attitude(0.0, 0.0, yaw, hover_u, limits, fallback_yaw=0.0, fallback_thrust=hover_u)
        return StepResult(att, state, {"refused": 1.0}, math.nan, hover_u)
    force = tau_to_force(target.tau_thrust, vehicle)
    u = force_to_thrust(force, full_thrust)
    psi_now = float(est.euler[2])
    phi, theta, psi = target.euler
    att = supervise_attitude(phi, theta, psi, u, limits, fallback_yaw=psi_now,
                             fallback_thrust=hover_u if math.isfinite(hover_u) else 0.0)
    return StepResult(att, nstate, outputs, float(target.tau_thrust), float(u))
