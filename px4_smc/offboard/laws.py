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
from ..control.yaw_reference import shaped_setpoint
from ..frames import tilt_at_yaw
from ..gains import controllers
from ..params import Config, VehicleParams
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
    from ..gains import make_controller

    if controller not in controllers():
        raise ValueError(f"controller: expected one of {', '.join(controllers())}, got {controller!r}")
    vcfg = replace(cfg, vehicle=profile.vehicle)
    if controller in ("smc", "asmc"):  # the adaptive SMC keeps the SMC's section 2.2 conditions
        loaded_gains = replace(loaded_gains, gains=smc_gains_for(loaded_gains.gains, profile.vehicle))
    cascade = make_controller(loaded_gains, vcfg, allow_unstable=allow_unstable)
    return cascade.outer


def build_yaw_reference(controller: str, loaded_gains, cfg: Config, profile: VehicleProfile):
    """The SMC's yaw law on a model of the profile's yaw axis (None for laws without one).

    See :mod:`px4_smc.control.yaw_reference`: the gain file's attitude gains (a4, k7, k8 re-derived
    for the profile's vehicle, as :func:`build_position_law` does for the outer law).
    """
    if controller != "smc":
        return None
    from ..control.smc import SmcAttitudeLaw
    from ..control.yaw_reference import YawReference

    gains = smc_gains_for(loaded_gains.gains, profile.vehicle)
    return YawReference(SmcAttitudeLaw(gains, profile.vehicle), profile.vehicle, cfg.home.gravity)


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


@dataclass(frozen=True)
class OuterAtRateState:
    """Internal state of :class:`OuterAtRate`: the law's state, its held output, the clocks (s)."""

    law: Any
    target: Any = None
    outputs: Any = None
    clock: float = 0.0
    last: float = 0.0
    next_due: float = 0.0


@dataclass(frozen=True)
class OuterAtRate:
    """A position law stepped at ``rate_hz`` (the node's telemetry rate), its AttitudeTarget held between.

    For the in-process simulation: inside a :class:`~px4_smc.control.base.CascadeController`
    stepped at ``simulation.control_rate`` (250 Hz), the outer law runs at the first control
    step at or after each multiple of ``1 / rate_hz`` of the controller's own clock (the sum
    of the ``dt`` it is given), with ``dt`` = the time since its previous step, and the inner
    law runs every step on the held target. That is what the fake vehicle does with the
    node's setpoints: the node steps the law on each 100 Hz telemetry update and the
    vehicle's 250 Hz inner loop applies it at its next step. No law is re-stated: ``law``
    is called as is.

    Parameters
    ----------
    law : PositionLaw
    rate_hz : float
    """

    law: Any
    rate_hz: float
    name: str = ""

    def __post_init__(self):
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise ValueError(f"rate_hz: expected a rate > 0, got {self.rate_hz!r}")
        if not self.name:
            object.__setattr__(self, "name", getattr(self.law, "name", ""))

    def initial_state(self) -> OuterAtRateState:
        return OuterAtRateState(self.law.initial_state())

    def step(self, state: OuterAtRateState, est: StateEstimate, sp: Setpoint, dt: float):
        period = 1.0 / self.rate_hz
        clock = state.clock + dt if state.target is not None else 0.0
        if state.target is not None and clock + 1e-9 < state.next_due:
            return state.target, replace(state, clock=clock), state.outputs
        law_dt = clock - state.last if state.target is not None else dt
        target, inner, outputs = self.law.step(state.law, est, sp, law_dt)
        next_due = (math.floor(clock / period + 1e-6) + 1) * period
        return target, OuterAtRateState(inner, target, outputs, clock, clock, next_due), outputs


@dataclass(frozen=True)
class DelayedOuterState:
    """Internal state of :class:`DelayedOuter`: the law's state and the (estimate, setpoint) pairs seen."""

    law: Any
    seen: tuple = ()


@dataclass(frozen=True)
class DelayedOuter:
    """A position law that sees the vehicle ``steps`` control steps late: a link's round trip.

    Over MAVLink the node's telemetry is one downlink old and its setpoint reaches
    the vehicle one uplink later; in-process, at the control rate, that is the law
    running every step on the estimate (and reference) of ``steps`` steps ago, its
    output applied now (before ``steps`` steps have passed: the first pair). The inner
    law keeps the current state. No law is re-stated: ``law`` is called as is. The
    compiled rollout's ``outer_delay_steps`` is the same model
    (:func:`px4_smc.tuning.rollout.prepare_flight`).
    """

    law: Any
    steps: int
    name: str = ""

    def __post_init__(self):
        if not (isinstance(self.steps, int) and self.steps >= 0):
            raise ValueError(f"steps: expected an integer >= 0, got {self.steps!r}")
        if not self.name:
            object.__setattr__(self, "name", getattr(self.law, "name", ""))

    def initial_state(self) -> DelayedOuterState:
        return DelayedOuterState(self.law.initial_state())

    def step(self, state: DelayedOuterState, est: StateEstimate, sp: Setpoint, dt: float):
        seen = state.seen + ((est, sp),) if len(state.seen) <= self.steps else state.seen[1:] + ((est, sp),)
        old_est, old_sp = seen[0]
        target, inner, outputs = self.law.step(state.law, old_est, old_sp, dt)
        return target, DelayedOuterState(inner, seen), outputs


@dataclass(frozen=True)
class Px4SetpointState:
    """Internal state of :class:`Px4Setpoint`: the law's state and the yaw reference's (None before the first step)."""

    law: Any
    yaw: Any = None


@dataclass(frozen=True)
class Px4Setpoint:
    """A position law's output as the node hands it to PX4, for the in-process simulation.

    The node (a) re-expresses eq. (13)'s tilt at the setpoint's yaw (:func:`~px4_smc.frames.tilt_at_yaw`,
    in :func:`control_step`) and (b) sends the yaw of a :class:`~px4_smc.control.yaw_reference.YawReference`
    instead of the scenario's (``NodeConfig.yaw_law = "controller"``), and (c) no Euler-rate feed-forward
    but the optional yaw rate (``NodeConfig.yaw_feedforward``). ``simulate --inner px4`` flies the
    same two steps with this wrapper, so that in-process and over MAVLink the PX4 attitude loop is given
    the same setpoints. No law is re-stated: ``law`` and ``yaw_reference`` are called as they are.
    """

    law: Any
    yaw_reference: Any = None
    yaw_feedforward: bool = True
    name: str = ""

    def __post_init__(self):
        if not self.name:
            object.__setattr__(self, "name", getattr(self.law, "name", ""))

    def initial_state(self) -> Px4SetpointState:
        return Px4SetpointState(self.law.initial_state())

    def step(self, state: Px4SetpointState, est: StateEstimate, sp: Setpoint, dt: float):
        yr, ys = self.yaw_reference, state.yaw
        psi_now = float(est.euler[2])
        if yr is not None:
            sp, ys = shaped_setpoint(yr, ys, sp, psi_now, dt)
        target, inner, outputs = self.law.step(state.law, est, sp, dt)
        phi, theta, psi = target.euler
        if math.isfinite(psi) and math.isfinite(psi_now):
            phi, theta = tilt_at_yaw(phi, theta, psi_now, psi)
        # SET_ATTITUDE_TARGET carries no Euler-rate feed-forward, only (optionally) the yaw rate
        r_ff = sp.yaw_rate if (yr is not None and self.yaw_feedforward) else 0.0
        target = replace(target, euler=(phi, theta, psi), euler_rate=(0.0, 0.0, r_ff), euler_accel=(0.0, 0.0, 0.0))
        return target, Px4SetpointState(inner, ys), outputs
