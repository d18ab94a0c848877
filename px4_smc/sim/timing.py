"""The rates of a closed loop, written once: physics step, control period, step counts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Timing", "control_ratio"]


def control_ratio(physics_rate: float, control_rate: float) -> int:
    """Physics steps per control step: ``physics_rate / control_rate`` rounded, at least 1."""
    return max(1, int(round(physics_rate / control_rate)))


@dataclass(frozen=True)
class Timing:
    """The clock of one closed loop.

    Attributes
    ----------
    dt : float
        Physics step (s): ``1 / physics_rate``, or the fake vehicle's whole microseconds.
    ratio : int
        Physics steps per control step (the control period is ``ratio * dt``).
    n_phys : int
        Physics steps of the flight (0 for a run of open length, the fake vehicle's).
    dt_us : int
        The physics step in whole microseconds (the fake vehicle's clock counts them).
    """

    dt: float
    ratio: int
    n_phys: int = 0
    dt_us: int = 0

    @classmethod
    def from_config(cls, sim: Any, duration: float = 0.0) -> "Timing":
        """The clock of ``simulate`` and the rollouts: ``dt = 1 / physics_rate``, ``duration`` (s) in steps.

        Parameters
        ----------
        sim : SimulationParams
            ``physics_rate`` and ``control_rate`` (Hz).
        duration : float
            Flight length (s).
        """
        dt = 1.0 / sim.physics_rate
        return cls(dt, control_ratio(sim.physics_rate, sim.control_rate), int(round(duration / dt)),
                   int(round(1e6 / sim.physics_rate)))

    @classmethod
    def microseconds(cls, sim: Any) -> "Timing":
        """The fake vehicle's clock: the physics step rounded to whole microseconds, no end.

        Its timestamps (MAVLink's ``time_usec``) are ``k * dt_us``, so ``dt`` is ``dt_us * 1e-6``.
        """
        dt_us = int(round(1e6 / sim.physics_rate))
        return cls(dt_us * 1e-6, control_ratio(sim.physics_rate, sim.control_rate), 0, dt_us)

    @property
    def dt_ctrl(self) -> float:
        """The control period (s): ``ratio`` physics steps."""
        return self.ratio * self.dt

    @property
    def n_ctrl(self) -> int:
        """Control steps of the flight: one at every ``ratio``-th physics step from step 0."""
        return (self.n_phys + self.ratio - 1) // self.ratio

    def is_control_step(self, k: int) -> bool:
        """True when physics step ``k`` starts with a control step."""
        return k % self.ratio == 0

    def next_control_step(self, k: int) -> int:
        """The first control step after physics step ``k``."""
        return (k // self.ratio + 1) * self.ratio
