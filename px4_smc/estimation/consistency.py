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

from dataclasses import dataclass, fields

import numpy as np

from ..params import quantity

__all__ = ["VelocityBlend", "VelocityBlendState", "blend_velocity", "PositionErrorModel", "PositionErrorState",
           "correct_position"]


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


# --------------------------------------------------------------------------- EKF2's position error


@dataclass(frozen=True)
class PositionErrorModel:
    """EKF2's position error as second-order responses to its own velocity.

    PX4's EKF2 fuses each GNSS sample at its arrival time less ``EKF2_GPS_DELAY``; when the
    receiver is later than that (jMAVSim's GPS is 200 ms late, EKF2 assumes 110 ms) the fused
    position is an older one than EKF2 believes: while the vehicle moves EKF2's position falls
    behind it, and after the stop it catches up, overshoots and settles through EKF2's own filter
    dynamics. On jMAVSim's logs (:func:`px4_smc.logs.estimate_error.fit_position_error`) the true
    position is EKF2's plus ``gain_s`` times a second-order low-pass (``wn_rad_s``, ``zeta``) of
    EKF2's velocity, plus a slower second term (``slow_*``, 0: none) for the tail::

        y'' = wn^2 (v - y) - 2 zeta wn y'   (one y per term)     p_vehicle = p_ekf + sum(gain y)

    Attributes
    ----------
    gain_s, wn_rad_s, zeta : float
        The main term: s (0 turns the model off), rad/s, damping ratio.
    slow_gain_s, slow_wn_rad_s, slow_zeta : float
        The second term (s, may be negative; rad/s; damping ratio).
    down_gain_s, down_wn_rad_s, down_zeta : float
        One term of the same form on down, on EKF2's down velocity (s, 0: none; rad/s; damping ratio):
        on jMAVSim the same GNSS mismatch puts EKF2's altitude up to 1 m behind a 13 m/s climb.
    """

    gain_s: float = quantity("s", ge=0.0, le=1.0, default=0.0,
                             doc="EKF2's position error per unit of the low-passed velocity; 0: off")
    wn_rad_s: float = quantity("rad/s", ge=0.1, le=100.0, default=3.0, doc="natural frequency of the low-pass")
    zeta: float = quantity("-", ge=0.05, le=5.0, default=0.6, doc="damping ratio of the low-pass")
    slow_gain_s: float = quantity("s", ge=-1.0, le=1.0, default=0.0, doc="the second term's gain (0: none)")
    slow_wn_rad_s: float = quantity("rad/s", ge=0.1, le=100.0, default=0.5, doc="its natural frequency")
    slow_zeta: float = quantity("-", ge=0.05, le=5.0, default=0.3, doc="its damping ratio")
    down_gain_s: float = quantity("s", ge=0.0, le=1.0, default=0.0,
                                  doc="the vertical term's gain, on EKF2's down velocity (0: none)")
    down_wn_rad_s: float = quantity("rad/s", ge=0.1, le=100.0, default=2.0, doc="its natural frequency")
    down_zeta: float = quantity("-", ge=0.05, le=5.0, default=1.0, doc="its damping ratio")

    def __post_init__(self):
        for f in fields(self):  # the bounds the YAML loader checks, for models built in code too
            v, lo, hi = getattr(self, f.name), f.metadata["ge"], f.metadata["le"]
            if not (np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{f.name} must be {lo} to {hi} (is {v})")

    @property
    def terms(self) -> tuple[tuple[float, float, float], ...]:
        """(gain, wn, zeta) of each term."""
        return ((self.gain_s, self.wn_rad_s, self.zeta), (self.slow_gain_s, self.slow_wn_rad_s, self.slow_zeta))

    @property
    def active(self) -> bool:
        """The model adds anything (a horizontal or a vertical gain)."""
        return self.gain_s > 0.0 or self.down_gain_s > 0.0


@dataclass(frozen=True)
class PositionErrorState:
    """Each term's low-pass per horizontal axis: y (m/s), y' (m/s^2); the last sample's time (s)."""

    y: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 0.0))
    yd: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 0.0))
    t: float | None = None
    y_down: float = 0.0  # the vertical term's low-pass (m/s) and its rate (m/s^2)
    yd_down: float = 0.0


def correct_position(model: PositionErrorModel, state: PositionErrorState, t: float, position, velocity):
    """One sample: the estimate's position with EKF2's modelled error added back (north and east; down too
    when the model has a vertical term).

    Parameters
    ----------
    model : PositionErrorModel
    state : PositionErrorState
        From the previous call (``PositionErrorState()`` at the start).
    t : float
        The sample's time (s); a sample not newer than the last leaves the state as it is.
    position, velocity : array_like, shape (3,)
        The estimate's NED position (m) and velocity (m/s).

    Returns
    -------
    position : numpy.ndarray, shape (3,)
        ``position + sum(gain y)`` on north and east, ``+ down_gain y_down`` on down (m).
    state : PositionErrorState
    """
    p = np.array(position, dtype=float)
    ys = [list(y) for y in state.y]
    yds = [list(yd) for yd in state.yd]
    step = state.t is not None and t > state.t
    for j, (gain, wn, z) in enumerate(model.terms):
        y, yd = ys[j], yds[j]
        if step:
            dt = t - state.t
            for i in range(2):  # semi-implicit Euler, as the fit on the logs
                ydd = wn * wn * (float(velocity[i]) - y[i]) - 2.0 * z * wn * yd[i]
                yd[i] += dt * ydd
                y[i] += dt * yd[i]
        p[0] += gain * y[0]
        p[1] += gain * y[1]
    y_dn, yd_dn = state.y_down, state.yd_down
    if model.down_gain_s > 0.0:
        if step:
            wn, z = model.down_wn_rad_s, model.down_zeta
            yd_dn += (t - state.t) * (wn * wn * (float(velocity[2]) - y_dn) - 2.0 * z * wn * yd_dn)
            y_dn += (t - state.t) * yd_dn
        p[2] += model.down_gain_s * y_dn
    if state.t is not None and not step:
        return p, state
    return p, PositionErrorState(tuple((y[0], y[1]) for y in ys), tuple((yd[0], yd[1]) for yd in yds), float(t),
                                 y_dn, yd_dn)
