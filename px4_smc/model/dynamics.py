"""Eq. (1)-(2): the 6-DOF rigid body, NED world frame, FRD body frame.

The state is a float array of 12:

====  ==========  ========================================
idx   symbol      meaning
====  ==========  ========================================
0-2   x, y, z     position, NED (m)
3-5   vx, vy, vz  velocity, NED (m/s)
6-8   phi..psi    roll, pitch, yaw, ZYX Euler (rad)
9-11  p, q, r     body rates, FRD (rad/s)
====  ==========  ========================================

Drag acts on the air-relative velocity ``v - v_wind`` (eq. 2 with wind), so a
steady wind pushes the vehicle. The force disturbance (m/s^2, NED) and torque
disturbance (rad/s^2, body) are added as the ``d`` of eq. (37) and (41).

This is the readable reference path; any fast path is tested against it.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import VehicleParams
from .mixer import _forces_kernel

__all__ = [
    "STATE_SIZE",
    "POS",
    "VEL",
    "ATT",
    "RATES",
    "initial_state",
    "state_derivative",
    "rk4_step",
    "pack_vehicle",
    "DIVERGENCE_LIMIT",
]

STATE_SIZE = 12
#: A flight is stopped as diverged when the vehicle is farther than this (m, |x| + |y| + |z|)
#: from the origin, or its state stops being finite (``simulate`` and the fast rollout alike).
DIVERGENCE_LIMIT = 1000.0
POS, VEL, ATT, RATES = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
_ZERO3 = (0.0, 0.0, 0.0)


def initial_state(position=_ZERO3, yaw: float = 0.0) -> np.ndarray:
    """A state at rest, level, at ``position`` (NED, m) with heading ``yaw`` (rad)."""
    s = np.zeros(STATE_SIZE)
    s[POS] = position
    s[8] = yaw
    return s


def pack_vehicle(params: VehicleParams, gravity: float) -> tuple[float, ...]:
    """Table 5 and g as the plain tuple the scalar kernels take.

    Order: (m, l, Jx, Jy, Jz, K1, K2, Tmax, Qmax, Pmin, Pmax, g); the ``VP_*``
    constants index it.
    """
    p = params
    return (float(p.mass), float(p.arm_length), float(p.Jx), float(p.Jy), float(p.Jz), float(p.K1),
            float(p.K2), float(p.T_max), float(p.Q_max), float(p.pwm_min), float(p.pwm_max), float(gravity))


VP_M, VP_L, VP_JX, VP_JY, VP_JZ, VP_K1, VP_K2, VP_TMAX, VP_QMAX, VP_PMIN, VP_PMAX, VP_G = range(12)


def _eq1_kernel(s, motors, vp, env):
    """Eq. (1) in scalar form: the 12 derivatives as a tuple.

    Plain data only, so the very same function runs in Python (the readable
    API below) and jit-compiled in the fast rollout (:mod:`px4_smc.tuning.rollout`).

    Parameters
    ----------
    s : sequence of 12 floats
        The state (module docstring).
    motors : sequence of 4 floats
        v_1..v_4 (eq. 3).
    vp : sequence of 12 floats
        :func:`pack_vehicle`.
    env : sequence of 9 floats
        wind NED (m/s), force disturbance NED (m/s^2), torque disturbance body (rad/s^2).
    """
    vx, vy, vz = s[3], s[4], s[5]
    phi, theta, psi = s[6], s[7], s[8]
    p, q, r = s[9], s[10], s[11]
    m, K1, K2 = vp[VP_M], vp[VP_K1], vp[VP_K2]
    Jx, Jy, Jz = vp[VP_JX], vp[VP_JY], vp[VP_JZ]
    thrust, L, M, N = _forces_kernel(motors[0], motors[1], motors[2], motors[3],
                                     vp[VP_TMAX], vp[VP_QMAX], vp[VP_L])
    gravity = vp[VP_G]

    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    ux, uy, uz = vx - env[0], vy - env[1], vz - env[2]  # air-relative velocity, eq. (2)

    ax = -((sf * sp + cf * st * cp) * thrust + K1 * ux * abs(ux)) / m + env[3]
    ay = -((-sf * cp + cf * st * sp) * thrust + K1 * uy * abs(uy)) / m + env[4]
    az = -((cf * ct) * thrust + K1 * uz * abs(uz)) / m + gravity + env[5]
    pd = (L - q * r * (Jz - Jy) - K2 * p * abs(p)) / Jx + env[6]
    qd = (M - p * r * (Jx - Jz) - K2 * q * abs(q)) / Jy + env[7]
    rd = (N - p * q * (Jy - Jx) - K2 * r * abs(r)) / Jz + env[8]
    tt = st / ct
    phid = p + q * tt * sf + r * tt * cf
    thetad = q * cf - r * sf
    psid = (q * sf + r * cf) / ct
    return (vx, vy, vz, ax, ay, az, phid, thetad, psid, pd, qd, rd)


def _axpy12(s, h, k):
    """s + h k for 12-vectors, as a tuple (the RK4 stages)."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9], s[10] + h * k[10], s[11] + h * k[11])


def _rk4_kernel(s, motors, dt, vp, env):
    """One classical RK4 step of eq. (1) in scalar form -> the next state as a 12-tuple."""
    h = 0.5 * dt
    k1 = _eq1_kernel(s, motors, vp, env)
    k2 = _eq1_kernel(_axpy12(s, h, k1), motors, vp, env)
    k3 = _eq1_kernel(_axpy12(s, h, k2), motors, vp, env)
    k4 = _eq1_kernel(_axpy12(s, dt, k3), motors, vp, env)
    w = dt / 6.0
    return (s[0] + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            s[1] + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            s[2] + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            s[3] + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            s[4] + w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            s[5] + w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            s[6] + w * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            s[7] + w * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
            s[8] + w * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]),
            s[9] + w * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9]),
            s[10] + w * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10]),
            s[11] + w * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11]))


def _env(wind, force_dist, torque_dist) -> tuple[float, ...]:
    return (float(wind[0]), float(wind[1]), float(wind[2]), float(force_dist[0]), float(force_dist[1]),
            float(force_dist[2]), float(torque_dist[0]), float(torque_dist[1]), float(torque_dist[2]))


def state_derivative(
    state: np.ndarray,
    motors: np.ndarray,
    params: VehicleParams,
    gravity: float,
    wind=_ZERO3,
    force_dist=_ZERO3,
    torque_dist=_ZERO3,
) -> np.ndarray:
    """Eq. (1): time derivative of the state.

    Parameters
    ----------
    state : numpy.ndarray, shape (12,)
        See the module docstring for the layout and units.
    motors : array_like, shape (4,)
        Normalised motor commands v_1..v_4 in [0, 1] (eq. 3).
    params : VehicleParams
        Table 5.
    gravity : float
        g (m/s^2), positive down.
    wind : array_like, shape (3,)
        Wind velocity, NED (m/s).
    force_dist : array_like, shape (3,)
        Force disturbance as acceleration, NED (m/s^2).
    torque_dist : array_like, shape (3,)
        Torque disturbance as angular acceleration, body (rad/s^2).

    Returns
    -------
    numpy.ndarray, shape (12,)
    """
    s = [float(v) for v in state]
    v = [float(x) for x in motors]
    return np.array(_eq1_kernel(s, v, pack_vehicle(params, gravity), _env(wind, force_dist, torque_dist)))


def rk4_step(
    state: np.ndarray,
    motors: np.ndarray,
    dt: float,
    params: VehicleParams,
    gravity: float,
    wind=_ZERO3,
    force_dist=_ZERO3,
    torque_dist=_ZERO3,
) -> np.ndarray:
    """One classical RK4 step of eq. (1), inputs held over the step.

    Parameters
    ----------
    state : numpy.ndarray, shape (12,)
    motors : array_like, shape (4,)
        Held constant over the step (zero-order hold, as a PWM output is).
    dt : float
        Step (s); 1e-3 for the default 1 kHz.
    params, gravity, wind, force_dist, torque_dist
        As :func:`state_derivative`, held over the step.

    Returns
    -------
    numpy.ndarray, shape (12,)
        The state at t + dt.
    """
    s = [float(v) for v in state]
    v = [float(x) for x in motors]
    return np.array(_rk4_kernel(s, v, float(dt), pack_vehicle(params, gravity),
                                _env(wind, force_dist, torque_dist)))
