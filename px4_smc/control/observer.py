"""Eq. (37)-(43): the disturbance observer, one per axis.

For an axis whose model is ``x_ddot = f(x, u) + d`` (eq. 37 for x, eq. 41 for
pitch rate), the observer is

    d_ob     = z_in + k_ob * x_dot                       (eq. 38, as eq. 39 analyses it)
    z_in_dot = -k_ob * d_ob - k_ob * f(x, u)

so that d_ob_dot = k_ob (d - d_ob): a first-order lag of time constant
1 / k_ob on the true disturbance (eq. 39). Eq. (38) prints ``d_ob_dot``
on the left of the first line; eq. (39) needs ``d_ob`` (see
docs/paper-deviations.md). ``z_in`` is integrated with forward Euler at the
controller's dt; ``f`` is evaluated with the controls actually applied.

For the translational axes ``x_dot`` is the NED velocity and ``f`` the model
acceleration of eq. (1) without ``d``; for the rotational axes ``x_dot`` is the
body rate p, q or r and ``f`` the model angular acceleration.

A law's three observers travel as one named tuple, :data:`ForceObservers` (x, y, z of eq. 37-40)
or :data:`TorqueObservers` (p, q, r of eq. 41-43), which the compiled kernels take as well
(numba passes a namedtuple as a plain tuple).
"""

from __future__ import annotations

from collections import namedtuple

__all__ = ["dob_estimate", "dob_step", "dob_initial", "ForceObservers", "TorqueObservers",
           "force_observers_from", "torque_observers_from"]

#: The outer loop's x, y, z force observers (eq. 37-40): their z_in (m/s^2, NED) and whether they have
#: run; before the first step each starts at d_ob = 0 for the velocity it then sees (:func:`dob_initial`).
ForceObservers = namedtuple("ForceObservers", ("z_x", "z_y", "z_z", "started"))

#: The inner loop's roll, pitch, yaw torque observers (eq. 41-43): their z_in (rad/s^2, body p, q, r)
#: and whether they have run.
TorqueObservers = namedtuple("TorqueObservers", ("z_p", "z_q", "z_r", "started"))


def force_observers_from(cs, at: int) -> ForceObservers:
    """The :data:`ForceObservers` a compiled loop keeps in a float array: z_in x, y, z at
    ``cs[at:at + 3]``, then the started flag (1.0 / 0.0)."""
    return ForceObservers(cs[at], cs[at + 1], cs[at + 2], cs[at + 3] != 0.0)


def torque_observers_from(cs, at: int) -> TorqueObservers:
    """The :data:`TorqueObservers` at ``cs[at:at + 4]``, laid out as :func:`force_observers_from`."""
    return TorqueObservers(cs[at], cs[at + 1], cs[at + 2], cs[at + 3] != 0.0)


def dob_estimate(z_in: float, rate: float, k_ob: float) -> float:
    """Eq. (38), first line: d_ob = z_in + k_ob * x_dot.

    Parameters
    ----------
    z_in : float
        The observer's internal variable (axis unit / s^2, e.g. m/s^2).
    rate : float
        Measured velocity of the axis (m/s or rad/s).
    k_ob : float
        Observer gain (1/s).

    Returns
    -------
    float
        Disturbance estimate d_ob (m/s^2 or rad/s^2).
    """
    return z_in + k_ob * rate


def dob_step(z_in: float, rate: float, f_model: float, k_ob: float, dt: float) -> tuple[float, float]:
    """Advance one observer by ``dt``.

    Parameters
    ----------
    z_in : float
        Internal variable now.
    rate : float
        Measured velocity of the axis now (m/s or rad/s).
    f_model : float
        Model acceleration of the axis without the disturbance, with the
        controls applied over the coming step (m/s^2 or rad/s^2).
    k_ob : float
        Observer gain (1/s).
    dt : float
        Step (s).

    Returns
    -------
    (float, float)
        (d_ob now, z_in at t + dt).
    """
    d_ob = z_in + k_ob * rate
    return d_ob, z_in + dt * (-k_ob * d_ob - k_ob * f_model)  # eq. (38), second line


def dob_initial(rate: float, k_ob: float, d0: float = 0.0) -> float:
    """The z_in that makes the observer start at estimate ``d0`` for velocity ``rate``."""
    return d0 - k_ob * rate
