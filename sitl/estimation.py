"""The seam between the fake vehicle and whatever estimates its state.

``make_estimator(cfg, seed, initial_state)`` returns an object with
``step(t, state_prev, state, motors, env)`` (after each physics step) and
``estimate(t) -> StateEstimate``, the interface of
``px4_smc.estimation.make_estimation_chain``. With
``simulation.estimator: ekf`` and ``px4_smc.estimation`` importable, that chain
is used; otherwise (``truth``, or the chain not there yet) the true state is
passed through, optionally with white noise (``SIM_EST_NOISE``-style std, off by
default), which is what the paper's Simulink stage sees.
"""

from __future__ import annotations

import numpy as np

from px4_smc.estimate import StateEstimate, estimate_from_state

__all__ = ["TruthEstimator", "make_estimator"]


class TruthEstimator:
    """The true state as the estimate, plus optional seeded white noise.

    Parameters
    ----------
    initial_state : numpy.ndarray, shape (12,)
    noise_std : tuple of float
        Std of the noise on position (m), velocity (m/s), angles (rad), rates (rad/s).
    seed : int
    """

    name = "truth"

    def __init__(self, initial_state: np.ndarray, noise_std=(0.0, 0.0, 0.0, 0.0), seed: int = 0):
        self._state = np.array(initial_state, dtype=float)
        self._std = tuple(float(s) for s in noise_std)
        self._noisy = any(s > 0 for s in self._std)
        self._rng = np.random.default_rng(seed)

    def step(self, t: float, state_prev: np.ndarray, state: np.ndarray, motors, env) -> None:
        """Remember the state after a physics step (t in s)."""
        self._state = state

    def estimate(self, t: float) -> StateEstimate:
        """The estimate at time ``t`` (s)."""
        if not self._noisy:
            return estimate_from_state(t, self._state)
        s = self._state.copy()
        n = self._rng.standard_normal(12)
        for i, std in enumerate(self._std):
            s[3 * i:3 * i + 3] += std * n[3 * i:3 * i + 3]
        return estimate_from_state(t, s)


def make_estimator(cfg, seed: int, initial_state: np.ndarray):
    """The estimator the configuration asks for (see the module docstring)."""
    if cfg.simulation.estimator == "ekf":
        try:
            from px4_smc.estimation import make_estimation_chain  # type: ignore[attr-defined]
        except ImportError:
            return TruthEstimator(initial_state, seed=seed)
        return make_estimation_chain(cfg, seed=seed, initial_state=initial_state)
    return TruthEstimator(initial_state, seed=seed)
