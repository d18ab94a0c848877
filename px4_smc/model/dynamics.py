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
from .mixer import forces_from_motors

__all__ = [
    "STATE_SIZE",
    "POS",
    "VEL",
    "ATT",
    "RATES",
    "initial_state",
    "state_derivative",
    "rk4_step",
]

STATE_SIZE = 12
POS, VEL, ATT, RATES = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
_ZERO3 = (0.0, 0.0, 0.0)


def initial_state(position=_ZERO3, yaw: float = 0.0) -> np.ndarray:
    """A state at rest, level, at ``position`` (NED, m) with heading ``yaw`` (rad)."""
    s = np.zeros(STATE_SIZE)
    s[POS] = position
    s[8] = yaw
    return s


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
    _, _, _, vx, vy, vz, phi, theta, psi, p, q, r = (float(v) for v in state)
    m, K1, K2 = params.mass, params.K1, params.K2
    Jx, Jy, Jz = params.Jx, params.Jy, params.Jz
    thrust, L, M, N = forces_from_motors(motors, params)

    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(psi), math.cos(psi)
    ux, uy, uz = vx - wind[0], vy - wind[1], vz - wind[2]  # air-relative velocity

    ax = -((sf * sp + cf * st * cp) * thrust + K1 * ux * abs(ux)) / m + force_dist[0]
    ay = -((-sf * cp + cf * st * sp) * thrust + K1 * uy * abs(uy)) / m + force_dist[1]
    az = -((cf * ct) * thrust + K1 * uz * abs(uz)) / m + gravity + force_dist[2]
    pd = (L - q * r * (Jz - Jy) - K2 * p * abs(p)) / Jx + torque_dist[0]
    qd = (M - p * r * (Jx - Jz) - K2 * q * abs(q)) / Jy + torque_dist[1]
    rd = (N - p * q * (Jy - Jx) - K2 * r * abs(r)) / Jz + torque_dist[2]
    tt = st / ct
    phid = p + q * tt * sf + r * tt * cf
    thetad = q * cf - r * sf
    psid = (q * sf + r * cf) / ct
    return np.array([vx, vy, vz, ax, ay, az, phid, thetad, psid, pd, qd, rd])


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
    args = (motors, params, gravity, wind, force_dist, torque_dist)
    k1 = state_derivative(state, *args)
    k2 = state_derivative(state + 0.5 * dt * k1, *args)
    k3 = state_derivative(state + 0.5 * dt * k2, *args)
    k4 = state_derivative(state + dt * k3, *args)
    return state + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
