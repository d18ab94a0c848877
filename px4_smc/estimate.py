"""What every controller consumes: one :class:`StateEstimate`.

The in-process simulation makes it from the true state (``estimator: truth``,
the paper's Simulink stage) or from the sensor chain and estimator
(``estimator: ekf``, the PX4 stage); the offboard node makes it from MAVLink
telemetry; log replay from a ULog.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frames import euler_to_quat

__all__ = ["StateEstimate", "estimate_from_state"]


@dataclass(frozen=True)
class StateEstimate:
    """The vehicle's state as a controller sees it.

    Attributes
    ----------
    t : float
        Time of validity (s), on the vehicle's clock.
    position : numpy.ndarray, shape (3,)
        NED position (m).
    velocity : numpy.ndarray, shape (3,)
        NED velocity (m/s).
    euler : numpy.ndarray, shape (3,)
        Roll, pitch, yaw (rad), ZYX.
    rates : numpy.ndarray, shape (3,)
        Body rates p, q, r (rad/s), FRD.
    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    rates: np.ndarray

    @property
    def quaternion(self) -> np.ndarray:
        """Attitude as a unit quaternion (w, x, y, z), body -> NED."""
        return euler_to_quat(*self.euler)

    def is_finite(self) -> bool:
        """True when every component is finite."""
        return bool(
            np.isfinite(self.t)
            and np.all(np.isfinite(self.position))
            and np.all(np.isfinite(self.velocity))
            and np.all(np.isfinite(self.euler))
            and np.all(np.isfinite(self.rates))
        )


def estimate_from_state(t: float, state: np.ndarray) -> StateEstimate:
    """The true state of :mod:`px4_smc.model.dynamics` as a StateEstimate (no noise)."""
    s = np.asarray(state, dtype=float)
    return StateEstimate(t=float(t), position=s[0:3].copy(), velocity=s[3:6].copy(),
                         euler=s[6:9].copy(), rates=s[9:12].copy())
