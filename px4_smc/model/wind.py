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

__all__ = ["WindModel", "gust_step", "gust_table"]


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
    """Advance the Gauss-Markov gust by ``dt`` (s), exactly discretised (for a run of open length,
    such as the fake vehicle's; a flight of known length tabulates it with :func:`gust_table`,
    which gives the same gusts bit for bit from the same ``rng``).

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


def _gust_recursion(a: float, kick: np.ndarray, out: np.ndarray) -> None:
    """``out[k] = a out[k-1] + kick[k-1]`` in place (row 0 left as it is); numba-compilable."""
    for k in range(1, out.shape[0]):
        for i in range(3):
            out[k, i] = a * out[k - 1, i] + kick[k - 1, i]


def gust_table(model: WindModel, n: int, dt: float, rng: np.random.Generator,
               recursion=_gust_recursion) -> np.ndarray:
    """The Gauss-Markov gust over ``n`` physics steps of ``dt`` (s), exactly discretised.

    Row ``k`` is the gust during step ``k``: row 0 is zero, and each next row is
    ``a g + sqrt(1 - a^2) dev n`` with ``a = exp(-dt / gust_time_constant)`` and ``n``
    standard normal, three draws of ``rng`` per step in order (the stationary std is
    the Table 3 deviation): :func:`gust_step` repeated, bit for bit (tested). It depends only on
    time and ``rng``, never on the vehicle, so :func:`px4_smc.simulate.simulate` and the compiled
    rollout tabulate the same gust.

    Parameters
    ----------
    model : WindModel
    n : int
        Physics steps.
    dt : float
        Physics step (s).
    rng : numpy.random.Generator
        Consumed only when the model has a gust: ``3 (n - 1)`` standard normals.
    recursion : callable, optional
        :func:`_gust_recursion` or the same function compiled (the rollout passes it so).

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Gust, NED (m/s).
    """
    out = np.zeros((max(0, n), 3))
    if n <= 1 or not model.has_gust:
        return out
    a = math.exp(-dt / model.params.gust_time_constant)
    kick = rng.standard_normal((n - 1, 3)) * (math.sqrt(1.0 - a * a) * model.deviation)
    recursion(a, kick, out)
    return out
