"""Eq. (3)-(5): the quad-X mixer, PX4 motor numbering.

PX4 quad X (FRD body, seen from above): motor 1 front right (CCW), 2 rear
left (CCW), 3 front left (CW), 4 rear right (CW). Virtual controls
``tau = [tau_T, tau_P, tau_R, tau_Y]`` (thrust, pitch, roll, yaw) become PWM
through eq. (4), PWM becomes the normalised motor command ``v`` in [0, 1], and
eq. (3) gives each motor's thrust ``T_i = T_max v_i`` and anti-torque
``Q_i = Q_max v_i``.

Eq. (4) is read as ``v = (1000 M tau - P_min) / (P_max - P_min)`` (the
printed bracket puts the division on P_min only; see docs/paper-deviations.md).
"""

from __future__ import annotations

import math

import numpy as np

from ..params import VehicleParams

__all__ = [
    "MIX",
    "PWM_PER_TAU",
    "TAU_MIN",
    "TAU_MAX",
    "TAU_T_LO", "TAU_P_LO", "TAU_R_LO", "TAU_Y_LO",
    "TAU_T_HI", "TAU_P_HI", "TAU_R_HI", "TAU_Y_HI",
    "clip_virtual",
    "pwm_from_virtual",
    "motors_from_virtual",
    "virtual_from_motors",
    "forces_from_motors",
    "hover_tau_thrust",
]

#: Eq. (4): rows are motors 1-4, columns tau_T, tau_P, tau_R, tau_Y.
MIX = np.array(
    [
        [1.0, -1.0, 1.0, 1.0],
        [1.0, 1.0, -1.0, 1.0],
        [1.0, -1.0, -1.0, -1.0],
        [1.0, 1.0, 1.0, -1.0],
    ]
)
#: Eq. (4)'s factor (1000): PWM (us) per unit of virtual control.
PWM_PER_TAU = 1000.0
#: Section 2.1 ranges of [tau_T, tau_P, tau_R, tau_Y].
TAU_MIN = np.array([1.0, -0.05, -0.05, -0.1])
TAU_MAX = np.array([2.0, 0.05, 0.05, 0.1])
# the same ranges as plain floats, for the scalar kernels (public: the laws clip to them)
TAU_T_LO, TAU_P_LO, TAU_R_LO, TAU_Y_LO = (float(x) for x in TAU_MIN)
TAU_T_HI, TAU_P_HI, TAU_R_HI, TAU_Y_HI = (float(x) for x in TAU_MAX)


def clip_virtual(tau: np.ndarray) -> np.ndarray:
    """Clip ``[tau_T, tau_P, tau_R, tau_Y]`` to the section 2.1 ranges."""
    return np.minimum(np.maximum(tau, TAU_MIN), TAU_MAX)


def pwm_from_virtual(tau: np.ndarray) -> np.ndarray:
    """Eq. (4), first half: PWM (us) of motors 1-4 from the virtual controls."""
    return PWM_PER_TAU * (MIX @ np.asarray(tau, dtype=float))


def _mixer_kernel(tau_t: float, tau_p: float, tau_r: float, tau_y: float,
                  pwm_min: float, pwm_max: float, clip: bool) -> tuple[float, float, float, float]:
    """Eq. (4) in scalar form: virtual controls -> normalised motor commands (v1, v2, v3, v4).

    Plain floats in and out so the same function runs in Python and compiled
    (the fast rollout of :mod:`px4_smc.tuning.rollout` jit-compiles it).
    """
    if clip:  # section 2.1 ranges
        tau_t = min(max(tau_t, TAU_T_LO), TAU_T_HI)
        tau_p = min(max(tau_p, TAU_P_LO), TAU_P_HI)
        tau_r = min(max(tau_r, TAU_R_LO), TAU_R_HI)
        tau_y = min(max(tau_y, TAU_Y_LO), TAU_Y_HI)
    # rows of MIX: PWM_i = 1000 (M tau)_i
    pwm1 = PWM_PER_TAU * (tau_t - tau_p + tau_r + tau_y)
    pwm2 = PWM_PER_TAU * (tau_t + tau_p - tau_r + tau_y)
    pwm3 = PWM_PER_TAU * (tau_t - tau_p - tau_r - tau_y)
    pwm4 = PWM_PER_TAU * (tau_t + tau_p + tau_r - tau_y)
    span = pwm_max - pwm_min
    v1 = (pwm1 - pwm_min) / span
    v2 = (pwm2 - pwm_min) / span
    v3 = (pwm3 - pwm_min) / span
    v4 = (pwm4 - pwm_min) / span
    if clip:
        # attitude before thrust, as PX4's mixer desaturates: a motor past a limit shifts all four
        # by the excess (the collective gives way, the torques stay) while the spread fits in [0, 1]
        hi = max(max(v1, v2), max(v3, v4))
        lo = min(min(v1, v2), min(v3, v4))
        shift = 0.0
        if hi > 1.0 and lo > 0.0:
            shift = -min(hi - 1.0, lo)
        elif lo < 0.0 and hi < 1.0:
            shift = min(-lo, 1.0 - hi)
        v1 = min(max(v1 + shift, 0.0), 1.0)
        v2 = min(max(v2 + shift, 0.0), 1.0)
        v3 = min(max(v3 + shift, 0.0), 1.0)
        v4 = min(max(v4 + shift, 0.0), 1.0)
    return v1, v2, v3, v4


def motors_from_virtual(tau: np.ndarray, params: VehicleParams, clip: bool = True) -> np.ndarray:
    """Eq. (4): virtual controls -> normalised motor commands v_1..v_4.

    Parameters
    ----------
    tau : array_like, shape (4,)
        [tau_T, tau_P, tau_R, tau_Y] (-).
    params : VehicleParams
        For P_min and P_max (us).
    clip : bool
        Clip tau to its ranges and v to [0, 1] (the physical mixer does).

    Returns
    -------
    numpy.ndarray, shape (4,)
        v in [0, 1] when ``clip``.
    """
    t_t, t_p, t_r, t_y = (float(x) for x in np.asarray(tau, dtype=float))
    return np.array(_mixer_kernel(t_t, t_p, t_r, t_y, float(params.pwm_min), float(params.pwm_max), bool(clip)))


def virtual_from_motors(v: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Inverse of eq. (4): motor commands -> [tau_T, tau_P, tau_R, tau_Y].

    Eq. (5) for P_min = 1000, P_max = 2000; in general with the scale
    ``(P_max - P_min) / 1000``.
    """
    v = np.asarray(v, dtype=float)
    pwm = v * (params.pwm_max - params.pwm_min) + params.pwm_min
    return np.linalg.solve(MIX, pwm / PWM_PER_TAU)


def _forces_kernel(v1: float, v2: float, v3: float, v4: float, t_max: float, q_max: float,
                   arm_length: float) -> tuple[float, float, float, float]:
    """Eq. (1) and (3) in scalar form: (thrust, L, M, N) from the motor commands."""
    T1, T2, T3, T4 = t_max * v1, t_max * v2, t_max * v3, t_max * v4  # eq. (3)
    Q1, Q2, Q3, Q4 = q_max * v1, q_max * v2, q_max * v3, q_max * v4
    arm = math.sqrt(2.0) / 2.0 * arm_length
    thrust = T1 + T2 + T3 + T4
    L = arm * (T2 + T3 - T1 - T4)
    M = arm * (T1 + T3 - T2 - T4)
    N = Q1 + Q2 - Q3 - Q4
    return thrust, L, M, N


def forces_from_motors(v: np.ndarray, params: VehicleParams) -> tuple[float, float, float, float]:
    """Eq. (1) and (3): motor commands -> total thrust and body torques.

    Parameters
    ----------
    v : array_like, shape (4,)
        Normalised motor commands (-).
    params : VehicleParams

    Returns
    -------
    tuple of float
        (thrust (N) along -z_body, L, M, N body torques (N m), FRD).
    """
    v1, v2, v3, v4 = (float(x) for x in v)
    return _forces_kernel(v1, v2, v3, v4, float(params.T_max), float(params.Q_max), float(params.arm_length))


def hover_tau_thrust(params: VehicleParams, gravity: float) -> float:
    """tau_T that holds a level vehicle: 1 + m g / (4 T_max) (eq. 5 with T = m g)."""
    return 1.0 + params.mass * gravity / (4.0 * params.T_max)
