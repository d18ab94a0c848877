"""One physics step of the plant and the divergence policy, as jit-able kernels and their entry points.

:func:`plant_step` is what every loop does between two instants: one classical RK4 step of
eq. (1) (:func:`px4_smc.model.dynamics._rk4_kernel`) with the motors and the environment held,
then the ground contact (:func:`px4_smc.model.ground.apply_ground`). :func:`diverged` is the one
divergence policy: a state that is not finite, or a vehicle farther than
:data:`~px4_smc.model.dynamics.DIVERGENCE_LIMIT` (m, ``|x| + |y| + |z|``) from the origin, ends the
flight. Both are registered jit-able (:mod:`px4_smc.sim.kernels`) and called by the compiled loops;
:class:`Plant`, :func:`advance_held` and :func:`reference_step` are the entry points of the Python loops
(``simulate`` and the fake vehicle).

The limit is the policy's parameter: a flight of known length (``simulate``, the rollouts) that has
gone 1 km from where it started has failed, and is stopped there (``diverged=True``, the rows up to
the last control step kept). The fake vehicle, a run of open length that may fly a mission or start
1 km up (``sitl.calibration``), uses no distance limit (``math.inf``): only a state that is not finite
has diverged; it then resets the plant to rest where it was last finite, disarms and says so
(``sitl.core``).
"""

from __future__ import annotations

import math
import sys
from typing import Any, Callable

import numpy as np

from ..jit import kernel
from ..model import dynamics as _dyn
from ..model import ground as _ground
from . import kernels as _kernels

__all__ = ["DIVERGENCE_LIMIT", "plant_step", "diverged", "is_diverged", "Plant", "advance_held", "reference_step"]

DIVERGENCE_LIMIT = _dyn.DIVERGENCE_LIMIT

_rk4 = _dyn._rk4_kernel
_ground_fn = _ground.apply_ground
_in_contact, _settle = _ground.in_contact, _ground.settle


@kernel(inline=True)
def plant_step(state, motors, dt, vp, env):
    """One physics step in place: ``state`` <- apply_ground(RK4 of eq. (1) over ``dt`` s).

    Parameters
    ----------
    state : numpy.ndarray, shape (12,)
        See :mod:`px4_smc.model.dynamics`; updated in place.
    motors : array_like, shape (4,)
        Normalised motor commands, held over the step (zero-order hold).
    dt : float
        Physics step (s).
    vp : tuple or numpy.ndarray, shape (12,)
        :func:`~px4_smc.model.dynamics.pack_vehicle` of the plant.
    env : array_like, shape (9,)
        Wind (m/s NED), force (m/s^2 NED) and torque (rad/s^2 body) disturbance, held over the step.
    """
    nxt = _rk4(state, motors, dt, vp, env)
    for i in range(12):
        state[i] = nxt[i]
    if _in_contact(state, 0.0):  # apply_ground, in place (no copy in the air)
        _settle(state, 0.0)


@kernel(inline=True)
def diverged(state, limit):
    """The divergence policy: True when ``state`` is not finite or ``|x| + |y| + |z| >= limit`` (m)."""
    for i in range(12):
        if not math.isfinite(state[i]):
            return True
    return not (abs(state[0]) + abs(state[1]) + abs(state[2]) < limit)


def is_diverged(state: np.ndarray, limit: float = DIVERGENCE_LIMIT) -> bool:
    """:func:`diverged` (for the Python loops), at :data:`DIVERGENCE_LIMIT` unless told."""
    return bool(diverged(state, limit))


def _make_advance(key: str) -> Callable[..., Any]:
    def advance_held(state, prev, motors, dt, vp, env_tab, n, limit):
        key  # noqa: B018 - the kernels' sources, for numba's cache index (px4_smc.sim.kernels.entry)
        env_const = env_tab.shape[0] == 1
        for i in range(n):
            for j in range(12):
                prev[j] = state[j]
            plant_step(state, motors, dt, vp, env_tab[0] if env_const else env_tab[i])
            if diverged(state, limit):
                return i + 1, True
        return n, False

    return advance_held


def _make_step(key: str) -> Callable[..., Any]:
    def step(state, motors, dt, vp, env):
        key  # noqa: B018 - see _make_advance
        out = state.copy()
        plant_step(out, motors, dt, vp, env)
        return out

    return step


_ENTRIES: dict[str, Callable[..., Any]] = {}


def _entry(name: str) -> Callable[..., Any]:
    f = _ENTRIES.get(name)
    if f is None:
        f = _ENTRIES[name] = _kernels.entry({"advance": _make_advance, "step": _make_step}[name],
                                            sys.modules[__name__])
    return f


def advance_held(state: np.ndarray, prev: np.ndarray, motors: np.ndarray, dt: float, vp: np.ndarray,
                 env: np.ndarray, n: int, limit: float = DIVERGENCE_LIMIT) -> tuple[int, bool]:
    """``n`` physics steps with the motors held (compiled when numba is there), the environment of each
    step its row of ``env`` (as :func:`px4_smc.sim.loop.run` reads ``env_tab``).

    Parameters
    ----------
    state : numpy.ndarray, shape (12,)
        Updated in place.
    prev : numpy.ndarray, shape (12,)
        Receives the state before the last step taken.
    motors : numpy.ndarray, shape (4,)
    dt : float
        Physics step (s).
    vp : numpy.ndarray, shape (12,)
        :func:`~px4_smc.model.dynamics.pack_vehicle`.
    env : numpy.ndarray, shape (9,), (1, 9) or (n, 9)
        Wind (m/s NED), force (m/s^2 NED) and torque (rad/s^2 body) disturbance: one row for every
        step, or a row per step.
    n : int
        Steps.
    limit : float
        The divergence limit (m).

    Returns
    -------
    (int, bool)
        Steps taken and whether the last one diverged (:func:`diverged`): the steps stop at the first
        diverged state, which ``state`` then holds (``prev`` the last one before it).
    """
    env_tab = env.reshape(1, 9) if env.ndim == 1 else env
    rows = env_tab.shape[0]
    if rows != 1 and rows != n:
        raise ValueError(f"advance_held: env has {rows} rows for {n} steps")
    taken, div = _entry("advance")(state, prev, motors, float(dt), vp, env_tab, int(n), float(limit))
    return int(taken), bool(div)


def reference_step(state: np.ndarray, motors: np.ndarray, dt: float, vehicle: Any, gravity: float,
                   wind: Any, force_dist: Any, torque_dist: Any) -> np.ndarray:
    """:func:`plant_step` through the readable API (:func:`~px4_smc.model.dynamics.rk4_step`,
    :func:`~px4_smc.model.ground.apply_ground`): the next state, a new array."""
    return _ground_fn(_dyn.rk4_step(state, motors, dt, vehicle, gravity, wind, force_dist, torque_dist))


class Plant:
    """The plant of a Python loop: ``step(state, motors, dt, env) -> next state`` (ground included).

    Parameters
    ----------
    vehicle : VehicleParams
        What flies (``cfg.plant``, or an airframe's vehicle), not the law's model.
    gravity : float
        g (m/s^2).
    compiled : bool, optional
        Step with the compiled :func:`plant_step` (the very kernel :func:`reference_step` runs, the same
        numbers bit for bit, about a quarter of ``simulate``'s time saved). None (default): when numba
        is available; False: the readable :func:`reference_step`.
    """

    def __init__(self, vehicle: Any, gravity: float, compiled: bool | None = None):
        if compiled and not _kernels.available():
            raise ValueError("compiled_plant: numba is not available")
        self.vehicle, self.gravity = vehicle, float(gravity)
        self.compiled = _kernels.available() if compiled is None else bool(compiled)
        self._vp = np.array(_dyn.pack_vehicle(vehicle, gravity))
        self._step = _entry("step") if self.compiled else None

    def step(self, state: np.ndarray, motors: np.ndarray, dt: float, env: np.ndarray) -> np.ndarray:
        """The state one physics step of ``dt`` (s) later; ``env`` = (wind, force, torque disturbance), (9,)."""
        if self._step is not None:
            return self._step(np.ascontiguousarray(state, dtype=np.float64),
                              np.ascontiguousarray(motors, dtype=np.float64), float(dt), self._vp,
                              np.ascontiguousarray(env, dtype=np.float64))
        return reference_step(state, motors, dt, self.vehicle, self.gravity, env[0:3], env[3:6], env[6:9])
