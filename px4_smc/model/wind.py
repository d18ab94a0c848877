"""Wind: Table 3's steady wind and random deviation, plus a scenario profile.

The wind enters eq. (1) through the air-relative velocity: drag acts on
v - v_wind, so a steady wind blows the vehicle along (section 3.2.2).

The deviation of Table 3 is modelled as a first-order Gauss-Markov gust per
axis with standard deviation ``*_dev`` and correlation time
``gust_time_constant`` (the paper does not say how jMAVSim draws it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import WindParams
from .profiles import Profile

__all__ = ["WindModel", "gust_step"]


@dataclass(frozen=True)
class WindModel:
    """Steady wind + gust + time profile, NED (m/s)."""

    params: WindParams
    profile: Profile = field(default_factory=Profile)

    @property
    def steady(self) -> np.ndarray:
        """Table 3 SET values, NED (m/s)."""
        p = self.params
        return np.array([p.north, p.east, p.down])

    @property
    def deviation(self) -> np.ndarray:
        """Table 3 DEV values, NED (m/s)."""
        p = self.params
        return np.array([p.north_dev, p.east_dev, p.down_dev])

    @property
    def has_gust(self) -> bool:
        """True when any deviation is non-zero."""
        return bool(np.any(self.deviation > 0.0))

    def at(self, t: float, gust: np.ndarray | None = None) -> np.ndarray:
        """Wind velocity at time ``t`` (s), NED (m/s), with the current gust state."""
        w = self.steady + self.profile.at(t)
        return w if gust is None else w + gust


def gust_step(gust: np.ndarray, dt: float, model: WindModel, rng: np.random.Generator) -> np.ndarray:
    """Advance the Gauss-Markov gust by ``dt`` (s), exactly discretised.

    Parameters
    ----------
    gust : numpy.ndarray, shape (3,)
        Current gust, NED (m/s).
    dt : float
        Step (s).
    model : WindModel
    rng : numpy.random.Generator

    Returns
    -------
    numpy.ndarray, shape (3,)
        Next gust; stationary std is the Table 3 deviation.
    """
    a = math.exp(-dt / model.params.gust_time_constant)
    return a * gust + math.sqrt(1.0 - a * a) * model.deviation * rng.standard_normal(3)
