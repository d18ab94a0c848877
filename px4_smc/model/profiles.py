"""Time profiles of 3-vectors: constants, steps, ramps, pulses and their sums.

Wind (section 3.2.2) and the force and torque disturbances (sections 3.2.1,
3.2.3) are all written as a :class:`Profile`: a sum of :class:`Ramp` terms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..params import quantity

__all__ = ["Ramp", "Profile"]


@dataclass(frozen=True)
class Ramp:
    """One term: 0 before ``t0``, rising linearly to ``value`` over ``rise`` seconds.

    ``rise = 0`` is a step; a term that starts at 0 s with ``rise = 0`` is a
    constant. With a finite ``until`` the term falls back to 0 from ``until``
    over the same ``rise`` (a pulse).
    """

    t0: float = quantity("s", doc="start of the rise")
    value: tuple[float, float, float] = quantity("unit of the profile", doc="final value")
    rise: float = quantity("s", ge=0.0, default=0.0, doc="rise (and fall) duration; 0 = step")
    until: float | None = quantity("s", default=None, doc="start of the fall back to 0; none = never")

    def __post_init__(self) -> None:
        if self.until is not None and not self.until >= self.t0 + self.rise:
            raise ValueError("until: expected a time >= t0 + rise")

    def edges(self) -> tuple[float, ...]:
        """The times (s) where the term starts and ends its rise (and its fall): linear between them."""
        up = (self.t0, self.t0 + self.rise)
        return up if self.until is None else up + (self.until, self.until + self.rise)

    def fraction(self, t: float) -> float:
        """How much of ``value`` is on at time ``t`` (s), in [0, 1]."""
        up = _edge(t - self.t0, self.rise)
        if self.until is None:
            return up
        return up - _edge(t - self.until, self.rise)


def _edge(dt: float, rise: float) -> float:
    if dt < 0.0:
        return 0.0
    if rise <= 0.0 or dt >= rise:
        return 1.0
    return dt / rise


@dataclass(frozen=True)
class Profile:
    """A sum of :class:`Ramp` terms; ``Profile()`` is zero for all time."""

    terms: tuple[Ramp, ...] = field(default=(), metadata={"unit": "-", "doc": "summed terms"})

    def at(self, t: float) -> np.ndarray:
        """The profile's 3-vector at time ``t`` (s)."""
        out = np.zeros(3)
        for term in self.terms:
            f = term.fraction(t)
            if f:
                out += f * np.asarray(term.value)
        return out

    def steady_over(self, t_a: float, t_b: float) -> bool:
        """True when :meth:`at` returns one value, bit for bit, at every time of ``[t_a, t_b]`` (s).

        Each term's fraction is linear between its edges (start and end of the rise and of the
        fall) and flat outside them; it is the same over the interval when no edge lies inside it
        and it is the same at both ends. A caller that steps through time can then evaluate the
        profile once for the interval (the fake vehicle, between two of its events).
        """
        for term in self.terms:
            if term.fraction(t_a) != term.fraction(t_b):
                return False
            if any(t_a < e < t_b for e in term.edges()):
                return False
        return True

    @property
    def is_zero(self) -> bool:
        """True when no term is non-zero."""
        return all(not any(term.value) for term in self.terms)

    def change_times(self) -> list[float]:
        """Times (s) where the profile's slope changes, sorted; for event-aware tests."""
        ts = set()
        for term in self.terms:
            ts.update((term.t0, term.t0 + term.rise))
            if term.until is not None and math.isfinite(term.until):
                ts.update((term.until, term.until + term.rise))
        return sorted(ts)
