"""The seam between the fake vehicle and whatever estimates its state.

``make_estimator(cfg, seed, initial_state)`` returns an object with
``step(t, state_prev, state, motors, env)`` (after each physics step) and
``estimate(t) -> StateEstimate``, the interface of
``px4_smc.estimation.make_estimation_chain``, plus its ``suite`` (the sensors)
and ``latest`` (the newest sample of each kind). With
``simulation.estimator: ekf`` that chain is used; with ``truth`` the true state
is passed through, optionally with white noise (``SIM_EST_NOISE``-style std, off
by default), which is what the paper's Simulink stage sees.

Either way there is one sensor suite, sampled by the chain's own code
(:meth:`px4_smc.estimation.EstimationChain.step`): with ``ekf`` its samples are
fused, with ``truth`` they only feed the telemetry (HIGHRES_IMU, SCALED_PRESSURE,
GPS_RAW_INT) and the log, so those always carry what the vehicle's sensors read.
"""

from __future__ import annotations

import numpy as np

from px4_smc.estimate import StateEstimate, estimate_from_state
from px4_smc.estimation import EstimationChain, make_estimation_chain
from px4_smc.estimation.consistency import PositionErrorModel, PositionErrorState, correct_position

__all__ = ["TruthEstimator", "SensorsOnly", "Ekf2PositionError", "make_estimator"]


class _NoFusion:
    """An estimator that fuses nothing (the samples are for telemetry only)."""

    def update(self, sample) -> None:
        pass


class SensorsOnly(EstimationChain):
    """The estimation chain's sensors (same sampling code, same ground reaction), nothing fused."""

    def __init__(self, cfg, seed=None, initial_state=None):
        super().__init__(cfg, seed=seed, initial_state=initial_state)
        self.estimator = _NoFusion()


class TruthEstimator:
    """The true state as the estimate, plus optional seeded white noise.

    Parameters
    ----------
    initial_state : numpy.ndarray, shape (12,)
    noise_std : tuple of float
        Std of the noise on position (m), velocity (m/s), angles (rad), rates (rad/s).
    seed : int
    cfg : Config, optional
        When given, the sensors of Tables 1-2 are sampled (:class:`SensorsOnly`) for
        telemetry; ``latest`` holds their newest samples.
    """

    name = "truth"

    def __init__(self, initial_state: np.ndarray, noise_std=(0.0, 0.0, 0.0, 0.0), seed: int = 0, cfg=None):
        self._state = np.array(initial_state, dtype=float)
        self._std = tuple(float(s) for s in noise_std)
        self._noisy = any(s > 0 for s in self._std)
        self._rng = np.random.default_rng(seed)
        self._sensors = SensorsOnly(cfg, seed=seed, initial_state=initial_state) if cfg is not None else None
        self.latest: dict = self._sensors.latest if self._sensors is not None else {}
        #: Sample the sensors (the vehicle turns it off while nothing reads the samples).
        self.sample_sensors = True

    @property
    def suite(self):
        """The sensor suite (None without ``cfg``)."""
        return self._sensors.suite if self._sensors is not None else _NEVER

    @suite.setter
    def suite(self, value) -> None:
        if self._sensors is not None:
            self._sensors.suite = value

    @property
    def next_sample_time(self) -> float:
        """When :meth:`step` next samples a sensor (s; inf while ``sample_sensors`` is off)."""
        return self.suite.next_time if self.sample_sensors else _NEVER.next_time

    def step(self, t: float, state_prev: np.ndarray, state: np.ndarray, motors, env) -> None:
        """Remember the state after a physics step (t in s); sample the sensors when due (and on)."""
        self._state = state
        if self._sensors is not None and self.sample_sensors:
            self._sensors.step(t, state_prev, state, motors, env)

    def estimate(self, t: float) -> StateEstimate:
        """The estimate at time ``t`` (s)."""
        if not self._noisy:
            return estimate_from_state(t, self._state)
        s = self._state.copy()
        n = self._rng.standard_normal(12)
        for i, std in enumerate(self._std):
            s[3 * i:3 * i + 3] += std * n[3 * i:3 * i + 3]
        return estimate_from_state(t, s)


class Ekf2PositionError:
    """PX4 EKF2's horizontal position error on jMAVSim, put into an estimate (what PX4 would report).

    PX4's ground truth showed EKF2's position trailing the vehicle through a manoeuvre (jMAVSim's GPS
    is 200 ms late where EKF2_GPS_DELAY says 110 ms): true = EKF2 + sum of gain x L(v), fitted on
    nine SITL flights (:func:`px4_smc.logs.estimate_error.fit_position_error`, the jmavsim_iris vehicle
    profile's ``ekf_position_error``). This takes the same model the other way: the reported north
    and east are the estimate's less the modelled error, computed by the node's own
    :func:`~px4_smc.estimation.consistency.correct_position` on the reported velocity, so a node that
    adds the model back sees the estimate as it was.

    Parameters
    ----------
    model : PositionErrorModel
    """

    def __init__(self, model: PositionErrorModel):
        self.model = model
        self._state = PositionErrorState()

    def apply(self, est: StateEstimate) -> StateEstimate:
        """``est`` with the modelled error taken off north and east (m); the state steps at ``est.t``."""
        p = np.asarray(est.position, dtype=float)
        corrected, self._state = correct_position(self.model, self._state, est.t, p, est.velocity)
        return StateEstimate(t=est.t, position=p - (corrected - p), velocity=est.velocity, euler=est.euler,
                             rates=est.rates)


class _Never:
    next_time = float("inf")


_NEVER = _Never()


def make_estimator(cfg, seed: int, initial_state: np.ndarray, overrides=None):
    """The estimator the configuration asks for (see the module docstring).

    ``overrides``: :class:`~px4_smc.estimation.params.EstimatorParams` fields for the EKF (an
    airframe's ``estimator_overrides``: what PX4's EKF2 assumes); ignored by the truth estimator.
    """
    if cfg.simulation.estimator == "ekf":
        return make_estimation_chain(cfg, seed=seed, initial_state=initial_state, **(overrides or {}))
    return TruthEstimator(initial_state, seed=seed, cfg=cfg)
