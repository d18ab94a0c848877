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
"""

from __future__ import annotations

__all__ = ["dob_estimate", "dob_step", "dob_initial"]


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
