"""The controller interface shared by every law, loop and adapter.

A controller is a pure step function: ``(internal state, estimate, setpoint,
dt) -> (command, next internal state)``. It reads no clock and keeps no hidden
state, so the in-process simulation, PSO, the fake vehicle, the offboard node
and log replay all run the same code and a replay reproduces it exactly.

Two layers, as in the paper's Figure 5 and in PX4:

* a **position law** (outer loop) turns a :class:`Setpoint` into an
  :class:`AttitudeTarget`: desired roll, pitch, yaw and the thrust control
  ``tau_T``; this is what the offboard node streams as SET_ATTITUDE_TARGET;
* an **attitude law** (inner loop) turns an AttitudeTarget into the torque
  controls ``tau_R, tau_P, tau_Y``.

:class:`CascadeController` composes the two into the full law used in-process.
A new law is one new file: a position law (and, if it brings one, an attitude law)
with ``initial_state`` and ``step``, a frozen gains dataclass and a factory
``(gains, vehicle, gravity) -> CascadeController``, made known to gain files,
``simulate`` and the offboard node with :func:`px4_smc.gains.register_controller`
(``tests/example_law.py`` is a worked example). PSO tuning also needs a scalar
kernel for the compiled rollout (:data:`px4_smc.tuning.rollout.CONTROLLER_KERNELS`).

A kernel is the law itself, written once over floats: the law's ``step`` calls it and numba
compiles the same function. What it takes and returns is named with module-level
``collections.namedtuple`` types (:data:`Kinematics` and :data:`Reference` in, e.g.
:data:`px4_smc.control.smc.SmcPositionOut` out, :data:`Tau` from a controller kernel): numba
builds and passes a namedtuple as a plain tuple, at no cost, and a caller reads ``o.des_phi``,
not ``o[0]``.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field
from typing import Any, Generic, Mapping, Protocol, TypeVar

import numpy as np

from ..estimate import StateEstimate
from ..model.mixer import (TAU_MAX, TAU_MIN, TAU_P_HI, TAU_P_LO, TAU_R_HI, TAU_R_LO, TAU_T_HI, TAU_T_LO, TAU_Y_HI,
                           TAU_Y_LO)

__all__ = [
    "Setpoint",
    "AttitudeTarget",
    "Command",
    "Tau",
    "clip_tau",
    "Kinematics",
    "Reference",
    "kinematics_of",
    "reference_of",
    "kinematics_from",
    "reference_from",
    "BodyAttitude",
    "AttitudeReference",
    "body_attitude_of",
    "attitude_reference_of",
    "body_attitude_from",
    "attitude_reference_from",
    "PositionLaw",
    "AttitudeLaw",
    "CascadeController",
    "CascadeState",
    "NonFiniteInput",
    "require_finite",
    "tau_thrust_to_normalized",
    "normalized_to_tau_thrust",
    "sat",
    "limit_tilt",
]

_Z3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Setpoint:
    """A position/yaw reference with its feed-forward derivatives.

    Attributes
    ----------
    position : tuple of float
        des_x, des_y, des_z, NED (m).
    velocity : tuple of float
        Their first derivatives, NED (m/s).
    acceleration : tuple of float
        Their second derivatives, NED (m/s^2).
    yaw, yaw_rate, yaw_accel : float
        des_psi (rad) and its derivatives (rad/s, rad/s^2).
    """

    position: tuple[float, float, float] = _Z3
    velocity: tuple[float, float, float] = _Z3
    acceleration: tuple[float, float, float] = _Z3
    yaw: float = 0.0
    yaw_rate: float = 0.0
    yaw_accel: float = 0.0

    def is_finite(self) -> bool:
        """True when every component is finite."""
        vals = (*self.position, *self.velocity, *self.acceleration, self.yaw, self.yaw_rate, self.yaw_accel)
        return all(math.isfinite(v) for v in vals)


@dataclass(frozen=True)
class AttitudeTarget:
    """What the outer loop asks of the inner loop.

    Attributes
    ----------
    euler : tuple of float
        des_phi, des_theta, des_psi (rad).
    tau_thrust : float
        tau_T in [1, 2] (eq. 5: total thrust = T_max (4 tau_T - 4)).
    euler_rate : tuple of float
        Feed-forward of the Euler-angle rates (rad/s).
    euler_accel : tuple of float
        Feed-forward of the Euler-angle accelerations (rad/s^2).
    """

    euler: tuple[float, float, float]
    tau_thrust: float
    euler_rate: tuple[float, float, float] = _Z3
    euler_accel: tuple[float, float, float] = _Z3

    @property
    def thrust_normalized(self) -> float:
        """The collective as PX4's normalised thrust in [0, 1] (mean motor command)."""
        return tau_thrust_to_normalized(self.tau_thrust)


@dataclass(frozen=True)
class Command:
    """One control step's output.

    Attributes
    ----------
    tau : numpy.ndarray, shape (4,)
        [tau_T, tau_P, tau_R, tau_Y], inside the section 2.1 ranges.
    target : AttitudeTarget
        The outer loop's output (what an offboard node would send).
    outputs : mapping
        Named internal signals for logging: sliding surfaces ``s_x``..,
        observer estimates ``d_x``.. (m/s^2, rad/s^2), gains ``k1p_x``..
    """

    tau: np.ndarray
    target: AttitudeTarget
    outputs: Mapping[str, float] = field(default_factory=dict)


#: The four virtual controls of eq. (4)-(5) in the mixer's order, [tau_T, tau_P, tau_R, tau_Y] (as
#: :attr:`Command.tau`): what a controller kernel of the compiled rollout returns. A namedtuple, so
#: numba passes it as a plain tuple of floats and the loops read ``tau.thrust``, not ``tau[0]``.
Tau = namedtuple("Tau", ("thrust", "pitch", "roll", "yaw"))


def clip_tau(tau_t: float, tau_p: float, tau_r: float, tau_y: float) -> Tau:
    """The clip :class:`CascadeController` applies to the assembled command (the section 2.1 ranges)."""
    return Tau(min(max(tau_t, TAU_T_LO), TAU_T_HI), min(max(tau_p, TAU_P_LO), TAU_P_HI),
               min(max(tau_r, TAU_R_LO), TAU_R_HI), min(max(tau_y, TAU_Y_LO), TAU_Y_HI))


#: The estimate as an outer-loop kernel takes it: position (m) and velocity (m/s), NED, and the ZYX
#: Euler angles (rad); the paper's x, y, z, x-dot, ..., phi, theta, psi.
Kinematics = namedtuple("Kinematics", ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi"))

#: A :class:`Setpoint` as an outer-loop kernel takes it: des_x, des_y, des_z (m), their first (m/s) and
#: second (m/s^2) derivatives, NED. The kernels compute errors as ``est.x - ref.x`` (eq. 6).
Reference = namedtuple("Reference", ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az"))


def kinematics_of(est: StateEstimate) -> Kinematics:
    """A :class:`StateEstimate` as :data:`Kinematics` of floats."""
    p, v, e = est.position, est.velocity, est.euler
    return Kinematics(float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
                      float(e[0]), float(e[1]), float(e[2]))


def reference_of(sp: Setpoint) -> Reference:
    """A :class:`Setpoint`'s position, velocity and acceleration as a :data:`Reference` of floats."""
    p, v, a = sp.position, sp.velocity, sp.acceleration
    return Reference(float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
                     float(a[0]), float(a[1]), float(a[2]))


def kinematics_from(s) -> Kinematics:
    """The :data:`Kinematics` of a state array in the plant's order (x, y, z, vx, vy, vz, phi, theta, psi, ...)."""
    return Kinematics(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8])


def reference_from(row) -> Reference:
    """The :data:`Reference` of a reference-table row (x, y, z, vx, vy, vz, ax, ay, az, yaw, ...)."""
    return Reference(row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8])



#: The estimate as an attitude kernel takes it: the ZYX Euler angles phi, theta, psi (rad) and the
#: body rates p, q, r (rad/s), the paper's eq. (1) attitude state.
BodyAttitude = namedtuple("BodyAttitude", ("phi", "theta", "psi", "p", "q", "r"))

#: An :class:`AttitudeTarget` as an attitude kernel takes it: des_phi, des_theta, des_psi (rad), their
#: rates (rad/s, feed-forward) and accelerations (rad/s^2, the des-ddot of eq. 22, 27, 32). The kernels
#: compute errors as ``est.phi - ref.phi`` (eq. 21).
AttitudeReference = namedtuple("AttitudeReference", ("phi", "theta", "psi", "rate_phi", "rate_theta", "rate_psi",
                                                     "acc_phi", "acc_theta", "acc_psi"))


def body_attitude_of(est: StateEstimate) -> BodyAttitude:
    """A :class:`StateEstimate`'s Euler angles and body rates as a :data:`BodyAttitude` of floats."""
    e, w = est.euler, est.rates
    return BodyAttitude(float(e[0]), float(e[1]), float(e[2]), float(w[0]), float(w[1]), float(w[2]))


def attitude_reference_of(target: AttitudeTarget) -> AttitudeReference:
    """An :class:`AttitudeTarget`'s angles, rates and accelerations as an :data:`AttitudeReference`."""
    d, r, a = target.euler, target.euler_rate, target.euler_accel
    return AttitudeReference(float(d[0]), float(d[1]), float(d[2]), float(r[0]), float(r[1]), float(r[2]),
                             float(a[0]), float(a[1]), float(a[2]))


def body_attitude_from(s) -> BodyAttitude:
    """The :data:`BodyAttitude` of a state array in the plant's order (..., phi, theta, psi, p, q, r)."""
    return BodyAttitude(s[6], s[7], s[8], s[9], s[10], s[11])


def attitude_reference_from(des_phi, des_theta, row) -> AttitudeReference:
    """What a compiled cascade's inner loop is asked: the outer law's des_phi, des_theta (rad) and the
    reference-table row's yaw, yaw rate, yaw acceleration (``row[9:12]``), as the position laws'
    :class:`AttitudeTarget` carries them (no roll/pitch feed-forward)."""
    return AttitudeReference(des_phi, des_theta, row[9], 0.0, 0.0, row[10], 0.0, 0.0, row[11])

S = TypeVar("S")


class NonFiniteInput(ValueError):
    """A law was given a non-finite estimate, setpoint or dt; it refuses to step.

    Refusing (instead of letting NaN through ``min``/``max`` clips, which turn it
    into finite extremes such as zero thrust or 90 deg tilt) leaves the law's
    internal state untouched, so one bad sample cannot poison the observers; the
    caller (the node's supervisor) holds.
    """


def require_finite(est: StateEstimate, sp: Setpoint, dt: float) -> None:
    """Raise :class:`NonFiniteInput` unless ``est``, ``sp`` and ``dt`` are finite (dt > 0)."""
    if not est.is_finite():
        raise NonFiniteInput("state estimate is not finite")
    if not sp.is_finite():
        raise NonFiniteInput("setpoint is not finite")
    if not (math.isfinite(dt) and dt > 0.0):
        raise NonFiniteInput(f"dt must be finite and positive, got {dt!r}")


class PositionLaw(Protocol[S]):
    """Outer loop: Setpoint -> AttitudeTarget."""

    name: str

    def initial_state(self) -> S: ...

    def step(self, state: S, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, S, dict[str, float]]: ...


class AttitudeLaw(Protocol[S]):
    """Inner loop: AttitudeTarget -> [tau_P, tau_R, tau_Y] (clipped to their ranges)."""

    name: str

    def initial_state(self) -> S: ...

    def step(self, state: S, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], S, dict[str, float]]: ...


@dataclass(frozen=True)
class CascadeState:
    """Internal state of a :class:`CascadeController`."""

    outer: Any
    inner: Any


@dataclass(frozen=True)
class CascadeController(Generic[S]):
    """Outer position law + inner attitude law = the full controller of Figure 5."""

    outer: Any
    inner: Any
    name: str = ""

    def initial_state(self) -> CascadeState:
        return CascadeState(self.outer.initial_state(), self.inner.initial_state())

    def step(self, state: CascadeState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[Command, CascadeState]:
        """One control step (dt in s) -> (Command, next state).

        Raises
        ------
        NonFiniteInput
            For a non-finite estimate, setpoint or dt (the state is not advanced).
        """
        require_finite(est, sp, dt)
        target, outer, out1 = self.outer.step(state.outer, est, sp, dt)
        (tau_p, tau_r, tau_y), inner, out2 = self.inner.step(state.inner, est, target, dt)
        tau = np.array([target.tau_thrust, tau_p, tau_r, tau_y])
        tau = np.minimum(np.maximum(tau, TAU_MIN), TAU_MAX)
        return Command(tau=tau, target=target, outputs={**out1, **out2}), CascadeState(outer, inner)


def sat(x: float) -> float:
    """Eq. (11) with the argument already divided by epsilon: clip to [-1, 1]."""
    return -1.0 if x <= -1.0 else (1.0 if x >= 1.0 else x)


def tau_thrust_to_normalized(tau_thrust: float) -> float:
    """tau_T in [1, 2] -> mean motor command in [0, 1] (eq. 5: sum v = 4 tau_T - 4)."""
    return min(1.0, max(0.0, tau_thrust - 1.0))


def normalized_to_tau_thrust(thrust: float) -> float:
    """Mean motor command in [0, 1] -> tau_T in [1, 2]."""
    return 1.0 + min(1.0, max(0.0, thrust))


def limit_tilt(h1: float, h2: float, tilt_max_deg: float) -> tuple[float, float, bool]:
    """The tilt limit of section 2.1, the one tilt guard of the package (laws, PX4's position law, the node).

    A unit thrust axis (the body z axis in NED) tilted by ``tilt`` from the vertical has a
    horizontal part ``(h1, h2)`` of length ``sin(tilt)``. When longer than ``sin(tilt_max)`` it is
    scaled down to that length, its direction kept, so the axis tilts by ``tilt_max`` towards
    where it was asked to (an axis below the horizon must be brought above it first).

    Parameters
    ----------
    h1, h2 : float
        North and east parts of the unit thrust axis (-), e.g. eq. (13)'s u1, u2.
    tilt_max_deg : float
        The limit (deg), in (0, 90).

    Returns
    -------
    tuple
        ``(h1, h2, limited)``: the limited parts (-) and whether they were scaled.
    """
    h = math.hypot(h1, h2)
    h_max = math.sin(math.radians(tilt_max_deg))
    if h > h_max:
        return h1 * h_max / h, h2 * h_max / h, True
    return h1, h2, False


def attitude_from_u(u1: float, u2: float, psi: float, tilt_max_deg: float = 50.0) -> tuple[float, float]:
    """Eq. (13) with the tilt limit of section 2.1: (u1, u2) -> (des_phi, des_theta) (rad).

    ``u1 = sin phi sin psi + cos phi sin theta cos psi`` and
    ``u2 = -sin phi cos psi + cos phi sin theta sin psi`` are the bracketed
    direction factors of eq. (1)'s x and y rows (x-ddot = -(T/m) u1 - ...),
    the horizontal part of the thrust axis: :func:`limit_tilt` scales them
    down to length sin(tilt_max) when longer, and the arcsin arguments are
    clipped to [-1, 1].
    """
    u1, u2, _ = limit_tilt(u1, u2, tilt_max_deg)
    sps, cps = math.sin(psi), math.cos(psi)
    des_phi = math.asin(max(-1.0, min(1.0, u1 * sps - u2 * cps)))
    des_theta = math.asin(max(-1.0, min(1.0, (u1 * cps + u2 * sps) / math.cos(des_phi))))
    return des_phi, des_theta
