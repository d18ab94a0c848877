"""A flat ground at z = 0 (NED), so a vehicle can sit, take off and land.

Eq. (1) has no ground; the paper's flights start at z = 0 with the controller
already holding it there. The simulators (in-process and fake vehicle) apply
this contact after each integration step so that a vehicle with less than
hover thrust rests on the ground instead of falling through it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["apply_ground", "on_ground", "in_contact", "settle"]


def on_ground(state: np.ndarray, ground_z: float = 0.0, tol: float = 1e-6) -> bool:
    """True when the vehicle is at (or below) the ground height ``ground_z`` (m, NED)."""
    return bool(state[2] >= ground_z - tol)


def apply_ground(state: np.ndarray, ground_z: float = 0.0) -> np.ndarray:
    """Resolve ground contact: a vehicle below ``ground_z`` rests on it.

    Below ground and moving down, the vehicle is put back on the ground with no
    velocity, level, with no body rates (an inelastic landing with friction).
    Moving up (taking off), it is left alone.

    Parameters
    ----------
    state : numpy.ndarray, shape (12,)
        See :mod:`px4_smc.model.dynamics`.
    ground_z : float
        Ground height, NED (m).

    Returns
    -------
    numpy.ndarray
        ``state`` itself when airborne, a corrected copy otherwise.
    """
    if not in_contact(state, ground_z):
        return state
    s = state.copy()
    settle(s, ground_z)
    return s


def in_contact(state: np.ndarray, ground_z: float = 0.0) -> bool:
    """True when the vehicle is at or below ``ground_z`` (m, NED) and not moving up: it rests there."""
    return not (state[2] < ground_z or state[5] < 0.0)


def settle(state: np.ndarray, ground_z: float = 0.0) -> None:
    """Put a vehicle in contact on the ground, in place: on ``ground_z``, at rest, level, no body rates
    (:func:`apply_ground`'s correction; the compiled plant step applies it without a copy)."""
    state[2] = ground_z
    state[3:6] = 0.0
    state[6:8] = 0.0
    state[9:12] = 0.0
