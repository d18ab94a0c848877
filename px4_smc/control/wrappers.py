"""Pure wrappers around a position law: how the node's link and PX4 see it, for the in-process loop.

:class:`OuterAtRate` steps the law at the node's telemetry rate and holds its output,
:class:`DelayedOuter` lets it see the vehicle a link's round trip late, and
:class:`Px4Setpoint` hands its output to PX4's attitude loop as the offboard node does
(tilt at the setpoint's yaw, the yaw reference). Each is itself a position law
(``initial_state()`` / ``step(state, est, sp, dt)``) and calls the wrapped law as it is:
``simulate --outer-rate / --outer-delay / --inner px4`` and ``--airframe`` fly them, and the
compiled rollout's ``outer_delay_steps`` and outer rate are the same models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from ..estimate import StateEstimate
from ..frames import tilt_at_yaw
from .base import Setpoint
from .yaw_reference import shaped_setpoint

__all__ = ["OuterAtRate", "OuterAtRateState", "DelayedOuter", "DelayedOuterState", "Px4Setpoint",
           "Px4SetpointState"]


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
    in :func:`px4_smc.offboard.laws.control_step`) and (b) sends the yaw of a :class:`~px4_smc.control.yaw_reference.YawReference`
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
