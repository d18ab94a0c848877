"""A velocity that agrees with the position it comes with.

PX4's EKF2 does not hand out a position and a velocity that integrate into each
other: its output predictor pulls position and velocity towards the delayed EKF
state with separate complementary filters (EKF2_TAU_POS, EKF2_TAU_VEL), and a GNSS
delay that differs from ``EKF2_GPS_DELAY`` (jMAVSim's GPS is 200 ms late, EKF2
assumes 110 ms) leaves the velocity biased after every manoeuvre. On jMAVSim after
the paper's 4 m x step the estimate said "closing at 0.1 m/s" for two seconds
while its own position stood 0.12 m short; a sliding surface s = a1 e + e_dot
(eq. 6) then sits at s = 0 and waits for a motion that never comes.

:func:`blend_velocity` keeps the reported velocity's fast content and takes its
slow content from the position's own rate of change (a first-order complementary
filter)::

    b_k = b_{k-1} + (dt / (tau + dt)) (clip((p_k - p_{k-1}) / dt - (v_k + v_{k-1}) / 2) - b_{k-1})
    v_blend = v_k + b_k

so a persistent offset between v and dp/dt is removed within ``tau`` while the
noise of differentiating the position is filtered by the same time constant
(the trapezoid (v_k + v_{k-1}) / 2 makes the comparison exact under constant
acceleration, so a consistent pair gives no bias while the vehicle accelerates). A
position reset (EKF2 jumps its output when a GNSS fix is re-acquired) would read
as a huge dp/dt for one sample; the difference is clipped to ``max_bias`` first.
When position and velocity agree (the in-process plant, the fake vehicle without
its EKF), the bias stays at the discretisation error of dp/dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["VelocityBlend", "VelocityBlendState", "blend_velocity"]


@dataclass(frozen=True)
class VelocityBlend:
    """Parameters of :func:`blend_velocity`.

    Attributes
    ----------
    tau_s : float
        Time constant of the bias filter (s). Offsets slower than this are taken from dp/dt.
    max_bias : float
        Largest |dp/dt - v| one sample may contribute (m/s); larger is a position reset.
    """

    tau_s: float = 0.5
    max_bias: float = 1.0

    def __post_init__(self):
        if not (self.tau_s > 0.0 and np.isfinite(self.tau_s)):
            raise ValueError(f"tau_s must be a positive number of seconds (is {self.tau_s})")
        if not (self.max_bias > 0.0 and np.isfinite(self.max_bias)):
            raise ValueError(f"max_bias must be a positive speed in m/s (is {self.max_bias})")


@dataclass(frozen=True)
class VelocityBlendState:
    """The filter's memory: the last position [m], velocity [m/s], their time [s] and the bias [m/s]."""

    position: tuple[float, float, float] | None = None
    velocity: tuple[float, float, float] | None = None
    t: float | None = None
    bias: tuple[float, float, float] = (0.0, 0.0, 0.0)


def blend_velocity(params: VelocityBlend, state: VelocityBlendState, t: float, position, velocity):
    """One sample of the complementary filter.

    Parameters
    ----------
    params : VelocityBlend
    state : VelocityBlendState
        From the previous call (``VelocityBlendState()`` at the start).
    t : float
        The sample's time (s); samples not newer than the last are passed through unfiltered.
    position, velocity : array_like, shape (3,)
        The estimate's NED position (m) and velocity (m/s).

    Returns
    -------
    velocity : numpy.ndarray, shape (3,)
        ``velocity + bias`` (m/s).
    state : VelocityBlendState
    """
    p = np.asarray(position, dtype=float)
    v = np.asarray(velocity, dtype=float)
    b = np.asarray(state.bias, dtype=float)
    if state.t is not None and t > state.t:
        dt = t - state.t
        rate = (p - np.asarray(state.position, dtype=float)) / dt
        miss = np.clip(rate - 0.5 * (v + np.asarray(state.velocity, dtype=float)), -params.max_bias, params.max_bias)
        b = b + dt / (params.tau_s + dt) * (miss - b)
    elif state.t is not None:
        return v + b, state
    return v + b, VelocityBlendState(position=tuple(p.tolist()), velocity=tuple(v.tolist()), t=float(t),
                                     bias=tuple(b.tolist()))
