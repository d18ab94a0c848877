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

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from px4_smc.estimate import StateEstimate, estimate_from_state
from px4_smc.estimation import EstimationChain, make_estimation_chain
from px4_smc.estimation.consistency import PositionErrorModel, PositionErrorState, correct_position

__all__ = ["TruthEstimator", "SensorsOnly", "Ekf2PositionError", "Ekf2ErrorEmulation", "Ekf2Error",
           "load_ekf2_emulation", "make_estimator"]


class _NoFusion:
    """An estimator that fuses nothing (the samples are for telemetry only)."""

    initialised = False  # never starts: the chain's output stages stay idle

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


@dataclass(frozen=True)
class Ekf2ErrorEmulation:
    """PX4 EKF2's error as a response to the vehicle's true motion, fitted on PX4 SITL logs against the
    ground truth (:func:`px4_smc.logs.estimate_error.fit_truth_driven_error`).

    Attributes
    ----------
    position : PositionErrorModel
        True less EKF2's position = sum gain x L(v_true) on north and east, ``down_*`` on down (m; the
        model's form, driven by the true velocity).
    vel_gain_s, vel_wn_rad_s, vel_zeta : float
        True less EKF2's north and east velocity = ``vel_gain_s`` x d/dt L(v_true; wn, zeta) (s, rad/s, -):
        EKF2's velocity trails a manoeuvre as its position does.
    """

    position: PositionErrorModel
    vel_gain_s: float = 0.0
    vel_wn_rad_s: float = 1.0
    vel_zeta: float = 0.8

    @property
    def active(self) -> bool:
        """Anything is emulated."""
        return self.position.active or self.vel_gain_s != 0.0


#: The fake vehicle's EKF2 emulations, one file per PX4 airframe name.
EKF2_EMULATION_DIR = Path(__file__).resolve().parent.parent / "configs" / "px4_ekf2"


def load_ekf2_emulation(airframe_name: str) -> Ekf2ErrorEmulation | None:
    """The airframe's ``configs/px4_ekf2/<name>.yaml`` (None when there is none)."""
    import yaml

    path = EKF2_EMULATION_DIR / f"{airframe_name}.yaml"
    if not path.is_file():
        return None
    raw = yaml.safe_load(path.read_text()) or {}
    try:
        vel = raw.get("velocity", {}) or {}
        return Ekf2ErrorEmulation(PositionErrorModel(**raw["position"]), float(vel.get("gain_s", 0.0)),
                                  float(vel.get("wn_rad_s", 1.0)), float(vel.get("zeta", 0.8)))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from None


class Ekf2Error:
    """What PX4's EKF2 would report for the fake vehicle's true state (:class:`Ekf2ErrorEmulation`).

    Unlike :class:`Ekf2PositionError` (the node's model inverted on the reported velocity, so the node's
    correction undoes it exactly) this is driven by the true velocity and also puts EKF2's velocity error
    into the report: the node's correction, a model on EKF2's velocity, then leaves the residual it
    leaves on PX4.

    Parameters
    ----------
    model : Ekf2ErrorEmulation
    """

    def __init__(self, model: Ekf2ErrorEmulation):
        self.model = model
        self._vel_filter = PositionErrorModel(1.0, model.vel_wn_rad_s, model.vel_zeta)
        self._pos_state = PositionErrorState()
        self._vel_state = PositionErrorState()

    def apply(self, est: StateEstimate) -> StateEstimate:
        """``est`` (the true state) with EKF2's modelled position and velocity error in it (m, m/s)."""
        v = np.asarray(est.velocity, dtype=float)
        zero = np.zeros(3)
        err, self._pos_state = correct_position(self.model.position, self._pos_state, est.t, zero, v)
        _, self._vel_state = correct_position(self._vel_filter, self._vel_state, est.t, zero, v)
        rate = self._vel_state.yd[0]  # d/dt of the low-passed true velocity, north and east (m/s^2)
        vel = v.copy()
        vel[0] -= self.model.vel_gain_s * rate[0]
        vel[1] -= self.model.vel_gain_s * rate[1]
        return StateEstimate(t=est.t, position=np.asarray(est.position, dtype=float) - err, velocity=vel,
                             euler=est.euler, rates=est.rates)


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
