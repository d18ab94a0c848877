"""The readable closed loop: the clock, the zero-order hold, the environment and the divergence policy.

:func:`run` is the loop of :func:`px4_smc.simulate.simulate`; the compiled rollouts of
:mod:`px4_smc.tuning` are the same loop written over the same kernels for numba (their control
step inlined: ``tests/test_fast_rollout.py`` holds them to it), and the fake vehicle steps through
:func:`px4_smc.sim.step.advance_held` / :func:`~px4_smc.sim.step.reference_step` between its events.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .step import Plant, is_diverged
from .timing import Timing

__all__ = ["run", "Control", "AfterStep"]

#: ``control(j, t, state, env) -> (motors, held)`` at control step ``j`` (time ``t``, s): the motor
#: commands to hold until the next control step and ``None`` or ``(force, torque)`` to add to the
#: environment's disturbances over the same period (an airframe's linear drag, m/s^2 and rad/s^2).
Control = Callable[[int, float, np.ndarray, np.ndarray], tuple[np.ndarray, Any]]
#: ``after_step(t, prev, state, motors, (wind, force, torque))`` after each physics step ending at ``t``.
AfterStep = Callable[[float, np.ndarray, np.ndarray, np.ndarray, tuple], None]


def run(timing: Timing, x0: np.ndarray, plant: Plant, env_tab: np.ndarray, control: Control,
        after_step: AfterStep | None = None) -> tuple[int, bool]:
    """Fly ``timing.n_phys`` physics steps from ``x0``.

    At physics step ``k`` (time ``k dt``) the environment is row ``k`` of ``env_tab`` (row 0 when it
    has one row); at every ``timing.ratio``-th step ``control`` runs first and its motors are held
    (zero-order hold) over the control period; then ``plant`` steps and ``after_step`` sees the step.
    The flight stops after the first physics step whose state has diverged
    (:func:`px4_smc.sim.step.diverged`).

    Parameters
    ----------
    timing : Timing
    x0 : numpy.ndarray, shape (12,)
    plant : Plant
    env_tab : numpy.ndarray, shape (n_phys, 9) or (1, 9)
        :func:`px4_smc.sim.env.environment_table`.
    control : Control
    after_step : AfterStep, optional

    Returns
    -------
    (int, bool)
        Control steps run and whether the flight diverged.
    """
    dt, ratio = timing.dt, timing.ratio
    env_const = env_tab.shape[0] == 1
    state = x0
    motors = np.zeros(4)
    held = None
    j = 0
    for k in range(timing.n_phys):
        t = k * dt
        row = env_tab[0] if env_const else env_tab[k]
        if k % ratio == 0:
            motors, held = control(j, t, state, row)
            j += 1
        if held is None:
            env = row
        else:
            env = row.copy()
            env[3:6] += held[0]
            env[6:9] += held[1]
        prev = state
        state = plant.step(state, motors, dt, env)
        if after_step is not None:
            after_step(t + dt, prev, state, motors, (env[0:3], env[3:6], env[6:9]))
        if is_diverged(state):
            return j, True
    return j, False
