"""When wind and disturbances are evaluated: the environment of a flight, one row per physics step.

A row is ``(wind N, E, D (m/s), force disturbance N, E, D (m/s^2), torque disturbance about the body
axes (rad/s^2))``, the ``env`` every plant kernel takes. :func:`environment_table` is evaluated at
every physics step ``k`` at ``t = k dt``: the config's steady wind (Table 3 SET) plus the scenario's
wind profile plus the Gauss-Markov gust (Table 3 DEV, :func:`px4_smc.model.wind.gust_table`, drawn from
the flight's seed), and the scenario's force and torque profiles. It depends on time alone, never on
the vehicle, so ``simulate`` and the compiled rollouts (which share it across particles) fly the same
environment.

:data:`ENV_EVALUATED` is the one policy every loop follows. The fake vehicle, a run of open length
whose environment also changes by command (``SIM_WIND_*``, ``SIM_DIST_*`` parameters, the control
API) and whose scenario clock starts with the offboard stream, cannot tabulate it ahead: it evaluates
the same terms at every physics step as it goes (``sitl.core.VehicleCore._update_env``; at the
control step alone while nothing in it changes from step to step, the same numbers). An airframe's
linear drag depends on the state, not on time alone: every loop that flies an airframe
(``simulate --airframe``, its rollout, the fake vehicle) takes it at a control step and holds it over
the control period.
"""

from __future__ import annotations

import functools
import math
from bisect import bisect_right
from typing import Any, Sequence

import numpy as np

from ..model import wind as _wind
from ..model.wind import WindModel
from . import kernels as _kernels

__all__ = ["ENV_EVALUATED", "environment_table", "scenario_table", "SteadySpans"]

#: When each term of the environment is evaluated, in every closed loop (``simulate``, the rollouts, the
#: fake vehicle): the wind (steady, profile, gust) and the force and torque disturbances at every
#: physics step; an airframe's linear drag at every control step, held over the control period.
ENV_EVALUATED = {"wind": "physics step", "disturbances": "physics step", "airframe drag": "control step"}


def environment_table(scenario: Any, wind_params: Any, n_phys: int, dt: float,
                      rng: np.random.Generator | None = None, compiled_gust: bool = True) -> np.ndarray:
    """The environment of a flight at its physics steps: (n_phys, 9), or (1, 9) when it is constant.

    Parameters
    ----------
    scenario : Scenario
        Its wind profile and force / torque disturbances.
    wind_params : WindParams
        Table 3 (steady wind and gust deviations).
    n_phys : int
        Physics steps.
    dt : float
        Physics step (s).
    rng : numpy.random.Generator, optional
        The gust's draws (3 per step after the first); needed when ``wind_params`` has a deviation.
    compiled_gust : bool
        Run the gust recursion compiled (the same numbers; the rollouts' default) or as Python.

    Returns
    -------
    numpy.ndarray
        Read-only when it is the scenario's own table (shared by every flight of the scenario).
    """
    model = WindModel(wind_params, scenario.wind)
    if model.has_gust and rng is None:
        raise ValueError("environment: a wind with a Table 3 deviation (gust) needs a seeded generator")
    env_tab = scenario_table(scenario, n_phys, dt)
    steady = model.steady
    if np.any(steady) or model.has_gust:
        env_tab = env_tab.copy()
        env_tab[:, 0:3] += steady
        if model.has_gust:
            rec = _kernels.GUST_RECURSION if compiled_gust else _wind._gust_recursion
            gust = _wind.gust_table(model, n_phys, dt, rng, rec)
            env_tab = np.repeat(env_tab, n_phys, axis=0) if env_tab.shape[0] == 1 else env_tab
            env_tab[:, 0:3] += gust
    return env_tab


@functools.lru_cache(maxsize=16)
def scenario_table(scenario: Any, n_phys: int, dt: float) -> np.ndarray:
    """The scenario's wind profile and force / torque disturbances per physics step, (n_phys, 9),
    or (1, 9) zeros when it has none (read-only); the config's steady wind and gust come on top."""
    disturbed = not scenario.disturbances.force.is_zero or not scenario.disturbances.torque.is_zero
    if _profile_is_zero(scenario.wind) and not disturbed:
        env_tab = np.zeros((1, 9))
    else:
        env_tab = np.zeros((n_phys, 9))
        for k in range(n_phys):
            tk = k * dt
            env_tab[k, 0:3] = scenario.wind.at(tk)
            if disturbed:
                env_tab[k, 3:6] = scenario.disturbances.force.at(tk)
                env_tab[k, 6:9] = scenario.disturbances.torque.at(tk)
    env_tab.flags.writeable = False
    return env_tab


class SteadySpans:
    """Where a set of profiles (a scenario's wind, force and torque) holds one value, for a loop that
    evaluates them as it goes (the fake vehicle) and can then evaluate them once for a run of steps.

    The profiles' edges (:meth:`px4_smc.model.profiles.Ramp.edges`) cut time into spans ``[e_i, e_i+1)``
    in which every term is linear; a span is steady when no term changes across it
    (:meth:`~px4_smc.model.profiles.Profile.steady_over`). Built once per scenario; a query is a bisection.
    """

    def __init__(self, profiles: Sequence[Any]):
        edges = sorted({e for p in profiles for term in p.terms for e in term.edges()})
        bounds = [-math.inf, *edges, math.inf]
        self._starts, self._ends = bounds[:-1], bounds[1:]
        self._steady = [all(p.steady_over(a, b) for p in profiles) for a, b in zip(self._starts, self._ends)]

    def covers(self, t_a: float, t_b: float) -> bool:
        """True when every profile takes one value at every time of ``[t_a, t_b]`` (s, ``t_a <= t_b``):
        both lie in one steady span (its end excluded, where a step may come on)."""
        i = bisect_right(self._starts, t_a) - 1
        return self._steady[i] and t_b < self._ends[i]


def _profile_is_zero(profile: Any) -> bool:
    z = getattr(profile, "is_zero", None)
    if z is not None:
        return bool(z)
    return not np.any(profile.at(0.0))
