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
from ..control.smc import SmcAttitudeLaw
from ..control.yaw_reference import YawReference
from ..estimate import StateEstimate
from ..frames import tilt_at_yaw
from ..gains import controllers, make_controller
from ..params import Config, VehicleParams
from ..sim.laws import compiled_yaw_reference
from .profile import VehicleProfile, force_to_thrust, smc_gains_for, tau_to_force
from .supervisor import FLAG_ON_GROUND, SafeAttitude, SafetyLimits, supervise_attitude

__all__ = ["StepResult", "build_position_law", "build_yaw_reference", "control_step", "Px4Setpoint",
           "Px4SetpointState",
           "OuterAtRate", "OuterAtRateState", "DelayedOuter", "DelayedOuterState"]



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
    controller : {"smc", "pid-position", "pid-rate", "asmc"}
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
    For the SMC and the ASMC the gains fixed by the section 2.2 equalities (k2, k4, k6, k8)
    are re-derived for the profile's vehicle (a no-op for Table 5).
    """
    if controller not in controllers():
        raise ValueError(f"controller: expected one of {', '.join(controllers())}, got {controller!r}")
    vcfg = replace(cfg, vehicle=profile.vehicle)
    if controller in ("smc", "asmc"):  # the adaptive SMC keeps the SMC's section 2.2 conditions
        loaded_gains = replace(loaded_gains, gains=smc_gains_for(loaded_gains.gains, profile.vehicle))
    cascade = make_controller(loaded_gains, vcfg, allow_unstable=allow_unstable)
    return cascade.outer


#: The laws whose yaw setpoint to PX4 the SMC yaw law shapes (the sliding-mode laws; the PIDs send the
#: scenario's yaw to PX4's yaw loop).
YAW_REFERENCE_LAWS = ("smc", "asmc")


def build_yaw_reference(controller: str, loaded_gains, cfg: Config, profile: VehicleProfile):
    """The SMC's yaw law on a model of the profile's yaw axis (None for laws without one).

    See :mod:`px4_smc.control.yaw_reference`: the gain file's attitude gains (a4, k7, k8 re-derived
    for the profile's vehicle, as :func:`build_position_law` does for the outer law). The adaptive SMC
    gets the SMC's yaw law on its file's a4, k7 (k7 its adapted gain's ceiling), not its adaptive one: the
    model is noise-free and exact, so there is nothing for the adaptation to adapt to, and on jmavsim_iris
    its adapted k7 settled the 90 deg yaw step no faster than 2.84 s over a4 2-4, k7 0.1-0.4 against the
    SMC law's 2.42 s (docs/adaptive-smc.md, "Through PX4").

    The profile says how PX4 follows it (docs/paper-deviations.md): ``yaw_authority`` scales the
    model's rotor yaw torque (Q_max), so that the law's +-0.1 tau_Y range spans the yaw acceleration
    PX4's allocator has rather than the paper's; k8 is re-derived for that model (a4 = 4 Q_max k8 / Jz),
    so the reaching rate k7 / k8 and the clip scale together. ``yaw_rate_lead_s`` becomes the
    reference's ``rate_lead_s``. The defaults (1, 0) fly the profile's own vehicle and send its rate.
    """
    if controller not in YAW_REFERENCE_LAWS:
        return None
    model = replace(profile.vehicle, Q_max=profile.vehicle.Q_max * profile.yaw_authority)
    gains = smc_gains_for(loaded_gains.gains, model)
    # stepped at every control step of the node: on the compiled kernel (the same numbers)
    return compiled_yaw_reference(YawReference(SmcAttitudeLaw(gains, model), model, cfg.home.gravity,
                                               rate_lead_s=profile.yaw_rate_lead_s))


_isfinite = math.isfinite


def _inputs_finite(est: StateEstimate, sp: Setpoint, dt: float) -> bool:
    """What :func:`~px4_smc.control.base.require_finite` checks, on plain floats (a few us, not 20).

    A sum of finite floats is finite unless it overflows (|x| ~ 1e308: absurd either way);
    any inf or NaN makes it non-finite. False sends the caller to ``require_finite`` for
    its error message.
    """
    try:
        total = (sum(est.position.tolist()) + sum(est.velocity.tolist()) + sum(est.euler.tolist())
                 + sum(est.rates.tolist()) + sum(sp.position) + sum(sp.velocity) + sum(sp.acceleration)
                 + sp.yaw + sp.yaw_rate + sp.yaw_accel + est.t)
    except (AttributeError, TypeError):
        return False
    return _isfinite(total) and _isfinite(dt) and dt > 0.0


def control_step(law, state, est: StateEstimate, sp: Setpoint, dt: float, *, vehicle: VehicleParams,
                 full_thrust: float, limits: SafetyLimits, on_ground: bool = False) -> StepResult:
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
    on_ground : bool
        The vehicle has not lifted off yet (the node's ground phase): the law is stepped
        from its initial state, so that no observer or integrator winds up against the
        ground's reaction (the z observer reads the ground as a disturbance of up to g), and
        the attitude sent is level with the law's yaw and thrust (``FLAG_ON_GROUND``): a tilt
        on the ground, at the low thrust a vehicle that looks above its reference is given,
        tips it over (PX4 SIH, "Attitude failure (pitch)").

    Returns
    -------
    StepResult
    """
    if on_ground:
        state = law.initial_state()
    hover_u = vehicle.mass * 9.81 / full_thrust
    try:
        if not _inputs_finite(est, sp, dt):
            require_finite(est, sp, dt)  # raises NonFiniteInput naming what is not finite
        target, nstate, outputs = law.step(state, est, sp, dt)
    except (ValueError, ArithmeticError):  # the law refuses: hold level at hover thrust, state untouched
        yaw = float(est.euler[2]) if math.isfinite(float(est.euler[2])) else 0.0
        att = supervise_attitude(0.0, 0.0, yaw, hover_u, limits, fallback_yaw=0.0, fallback_thrust=hover_u)
        return StepResult(att, state, {"refused": 1.0}, math.nan, hover_u)
    force = tau_to_force(target.tau_thrust, vehicle)
    u = force_to_thrust(force, full_thrust)
    psi_now = float(est.euler[2])
    phi, theta, psi = target.euler
    if on_ground:
        phi = theta = 0.0
    elif math.isfinite(psi) and math.isfinite(psi_now):
        # eq. (13)'s tilt is for the present yaw; the setpoint carries the desired one
        phi, theta = tilt_at_yaw(phi, theta, psi_now, psi)
    att = supervise_attitude(phi, theta, psi, u, limits, fallback_yaw=psi_now,
                             fallback_thrust=hover_u if math.isfinite(hover_u) else 0.0)
    if on_ground:
        att = replace(att, flags=att.flags | FLAG_ON_GROUND)
    return StepResult(att, nstate, outputs, float(target.tau_thrust), float(u))
