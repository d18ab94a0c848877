"""Force and torque disturbances injected into eq. (1) (section 3.2).

The force disturbance is an acceleration in m/s^2 per NED axis, added to
x-, y-, z-ddot as the ``d`` of eq. (37); the torque disturbance is an angular
acceleration in rad/s^2 per body axis, added to p-, q-, r-dot as the ``d`` of
eq. (41). Both are :class:`~px4_smc.model.profiles.Profile` time profiles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .profiles import Profile

__all__ = ["Disturbances"]


@dataclass(frozen=True)
class Disturbances:
    """Disturbance profiles of one scenario."""

    force: Profile = field(default_factory=Profile,
                           metadata={"unit": "m/s^2", "doc": "acceleration per NED axis"})
    torque: Profile = field(default_factory=Profile,
                            metadata={"unit": "rad/s^2", "doc": "angular acceleration per body axis"})
