"""Sensors + estimator as one object the simulation loops step (``estimator: ekf``).

The interface the in-process loop (:func:`px4_smc.simulate.simulate`) and the
fake vehicle (``sitl``) call::

    chain = make_estimation_chain(cfg, seed=seed, initial_state=state)
    ...
    # after each physics step from t - dt to t:
    chain.step(t, state_prev, state, motors, (wind, force_dist, torque_dist))
    # when the controller runs:
    est = chain.estimate(t)
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace

import numpy as np

from ..estimate import StateEstimate, estimate_from_state
from ..frames import dcm_apply, quat_to_dcm
from ..jit import available, compiled, kernel, source_key
from ..model.dynamics import _env, _eq1_kernel, pack_vehicle, state_derivative
from ..model.mixer import _forces_kernel
from ..model.sensors import TIME_TOL, BaroSample, GpsSample, ImuSample, MagSample, SensorSuite
from ..params import Config
from .estimator import Estimator
from .params import EstimatorParams

__all__ = ["EstimationChain", "make_estimation_chain", "Ekf2Output", "EKF2_PREDICT_S"]

_ZERO3 = (0.0, 0.0, 0.0)
#: s between EKF2's filter updates, where its output predictor applies its corrections (EKF2_PREDICT_US 10 ms).
EKF2_PREDICT_S = 0.01


class Ekf2Output:
    """EKF2's output predictor on the filter's estimate (``ekf2/EKF/output_predictor/output_predictor.cpp``).

    EKF2 reports an output state of its own: a strapdown of every IMU sample, pulled towards the filter
    at each filter update (every ``dt_correct`` s) by a PD+I of the velocity and of the position errors,
    ``dv = e_v g_v + (sum e_v) g_v^2 / 10`` with ``g_v = dt / tau_vel`` (EKF2_TAU_VEL) and likewise for the
    position (EKF2_TAU_POS), so a correction of the filter reaches the reported state over about the time
    constant instead of in one sample. With a consistent filter (the estimate the integral of the IMU)
    every error is zero and the output is the filter's.

    Parameters
    ----------
    tau_vel, tau_pos : float
        Time constants (s); 0 takes the filter's velocity (position) at every update.
    gravity : float
        m/s^2, down.
    dt_correct : float
        s between corrections.
    """

    def __init__(self, tau_vel: float, tau_pos: float, gravity: float, dt_correct: float = EKF2_PREDICT_S):
        self.tau_vel, self.tau_pos, self.g, self.dt_correct = float(tau_vel), float(tau_pos), float(gravity), dt_correct
        self.t: float | None = None  # the output's time (s); None before the first sample
        self.t_correct = 0.0
        self.p, self.v = np.zeros(3), np.zeros(3)  # the output, NED (m, m/s)
        self.i_v, self.i_p = np.zeros(3), np.zeros(3)  # the errors' sums (the PD+I's integral)

    def imu(self, imu: ImuSample, q, accel_bias, est: StateEstimate) -> None:
        """Propagate with one IMU sample (attitude ``q`` (w, x, y, z) and the accelerometer bias, m/s^2, the
        filter's), then correct towards ``est`` (the filter's estimate at the sample) when an update is due."""
        t = imu.t
        if self.t is None:
            self.t = self.t_correct = t
            self.p, self.v = np.array(est.position, dtype=float), np.array(est.velocity, dtype=float)
            return
        dt = t - self.t
        if dt <= 0.0:
            return
        self.t = t
        f = (imu.accel[0] - accel_bias[0], imu.accel[1] - accel_bias[1], imu.accel[2] - accel_bias[2])
        a = np.array(dcm_apply(quat_to_dcm(tuple(q)), f)) + (0.0, 0.0, self.g)  # NED acceleration
        v_new = self.v + a * dt
        self.p = self.p + 0.5 * (self.v + v_new) * dt  # trapezoidal, as EKF2's
        self.v = v_new
        dtc = t - self.t_correct
        if dtc < self.dt_correct - TIME_TOL:
            return
        self.t_correct = t
        g_v = dtc / max(self.tau_vel, dtc)
        g_p = dtc / max(self.tau_pos, dtc)
        e_v = np.asarray(est.velocity, dtype=float) - self.v
        e_p = np.asarray(est.position, dtype=float) - self.p
        self.i_v += e_v
        self.i_p += e_p
        self.v = self.v + e_v * g_v + self.i_v * (g_v * g_v * 0.1)
        self.p = self.p + e_p * g_p + self.i_p * (g_p * g_p * 0.1)


_EQ1: list = []  # eq. (1) compiled, for the accelerometer (made on first use: about 1 s, then from numba's cache)


def _eq1_entry(key: str):
    def accel_eq1_cached(s, m, vp, env):
        key  # noqa: B018 - the kernels' sources in the cache index: edit one, compile anew
        return _eq1_kernel(s, m, vp, env)

    return accel_eq1_cached


def _accel_kernel():
    """Eq. (1) (:func:`~px4_smc.model.dynamics._eq1_kernel`) compiled; the same numbers as
    :func:`~px4_smc.model.dynamics.state_derivative`, at a seventh of its cost.

    Kept on disk (numba's ``cache``) under a key of the kernels' sources, as the estimator's
    entry (:mod:`px4_smc.estimation.estimator`): compiled anew in every process it cost about
    1.2 s of each ``fly --estimator ekf`` (a fifth of the lockstep flight's wall time).
    """
    if not _EQ1:
        kernel(_forces_kernel)
        kernel(_eq1_kernel)
        from .. import jit
        from ..model import dynamics, mixer

        try:
            key = source_key(dynamics, mixer, jit, sys.modules[__name__])
        except (OSError, TypeError):  # no sources to key the cache on: compile, do not cache
            key = None
        if key is None:
            _EQ1.append(compiled(lambda s, m, vp, env: _eq1_kernel(s, m, vp, env)))
        else:
            _EQ1.append(compiled(_eq1_entry(key), cache=True))
    return _EQ1[0]
_KIND = {ImuSample: "imu", MagSample: "mag", BaroSample: "baro", GpsSample: "gps"}


class EstimationChain:
    """The sensors of Tables 1-2 feeding the :class:`Estimator`.

    Parameters
    ----------
    cfg : Config
        Tables 1, 2, 4 and 5, and ``simulation.seed`` / ``simulation.noise``.
    seed : int, optional
        Sensor noise seed; default ``cfg.simulation.seed``.
    initial_state : numpy.ndarray, shape (12,), optional
        The true initial state: the estimator starts from it (see :class:`Estimator`),
        and :meth:`estimate` returns it until the first IMU sample.
    params : EstimatorParams, optional
        Default ``EstimatorParams.from_sensors(cfg.sensors, **overrides)``.
    noise : bool, optional
        Sensor noise on; default ``cfg.simulation.noise``.
    ground_z : float or None
        Height of the ground of :mod:`px4_smc.model.ground` (m, NED): a vehicle
        resting on it (at ``ground_z``, pressed down) has zero acceleration, so
        its accelerometer reads the ground's reaction (-g level) rather than the
        free fall that eq. (1) alone would give. None: no ground.
    **overrides
        Fields of :class:`EstimatorParams`, e.g. ``delay_compensation=False``.

    Attributes
    ----------
    suite : SensorSuite
    estimator : Estimator
    latest : dict
        The newest sample of each kind (``"imu"``, ``"mag"``, ``"baro"``, ``"gps"``),
        for telemetry (HIGHRES_IMU, SCALED_PRESSURE, GPS_RAW_INT) consistent with
        what the estimator fused.
    """

    def __init__(self, cfg: Config, seed: int | None = None, initial_state: np.ndarray | None = None,
                 params: EstimatorParams | None = None, noise: bool | None = None,
                 ground_z: float | None = 0.0, **overrides):
        self.cfg = cfg
        self.suite = SensorSuite.from_config(cfg, seed=seed, noise=noise)
        if params is None:
            params = EstimatorParams.from_sensors(cfg.sensors, **overrides)
        self.estimator = Estimator(cfg.sensors, cfg.magnetic_field, cfg.home, params, initial_state)
        self._tau_pos = float(params.output_tau_pos)
        self._pos_out: np.ndarray | None = None  # the output position filter's state (output_tau_pos)
        self._pos_out_t = 0.0
        self._vel_out = np.zeros(3)
        # EKF2's output predictor (output_tau_vel > 0), in place of the position filter
        self._ekf2_out = (Ekf2Output(params.output_tau_vel, self._tau_pos, cfg.home.gravity)
                          if params.output_tau_vel > 0.0 else None)
        self._initial = None if initial_state is None else np.array(initial_state, dtype=float)
        self._vehicle, self._g = cfg.plant, cfg.home.gravity  # the IMU measures the vehicle that flies
        self._vp = pack_vehicle(cfg.plant, cfg.home.gravity)
        self._eq1 = _accel_kernel() if available() else None
        self._ground_z = ground_z
        self.latest: dict[str, object] = {}

    def step(self, t: float, state_prev: np.ndarray, state: np.ndarray, motors, env=None) -> None:
        """Sample the sensors at ``t`` and feed the estimator.

        Parameters
        ----------
        t : float
            Time (s) at the end of the physics step.
        state_prev : numpy.ndarray, shape (12,)
            True state at the start of the step (unused; part of the loops' interface).
        state : numpy.ndarray, shape (12,)
            True state at ``t`` (after ground contact).
        motors : array_like, shape (4,)
            Motor commands held over the step (-); the accelerometer reads the
            acceleration they give at ``state``.
        env : tuple, optional
            ``(wind (m/s NED), force disturbance (m/s^2 NED), torque disturbance
            (rad/s^2 body))`` over the step; default none.
        """
        suite = self.suite
        if t + TIME_TOL < suite.next_time:
            return
        wind, fd, td = env if env is not None else (_ZERO3, _ZERO3, _ZERO3)

        def state_dot():
            if self._eq1 is not None:
                d = list(self._eq1(np.ascontiguousarray(state, dtype=np.float64),
                                   np.ascontiguousarray(motors, dtype=np.float64), self._vp, _env(wind, fd, td)))
            else:
                d = state_derivative(state, motors, self._vehicle, self._g, wind, fd, td)
            gz = self._ground_z
            if gz is not None and state[2] >= gz - 1e-6 and d[5] > 0.0 and state[5] >= 0.0:
                d[3], d[4], d[5] = 0.0, 0.0, 0.0  # resting on the ground: its reaction cancels the net force
            return d

        est, latest = self.estimator, self.latest
        imu = None
        for smp in suite.update(t, state, state_dot):
            latest[_KIND[type(smp)]] = smp
            est.update(smp)
            if type(smp) is ImuSample:
                imu = smp
        if imu is None:
            return
        if self._ekf2_out is not None:
            if est.initialised:
                self._ekf2_out.imu(imu, est.quaternion, est.biases[1], est.estimate())
        elif self._tau_pos > 0.0 and est.initialised:
            self._filter_position()

    def _filter_position(self) -> None:
        """One step of the output position filter (``output_tau_pos``), at the newest IMU sample.

        EKF2 reports an output state that integrates its own velocity and is pulled towards the
        filter's with EKF2_TAU_POS, so a GNSS correction reaches the reported position over about
        that time instead of in one sample. Here: the position integrates the reported velocity
        (trapezoidal) and is pulled towards the filter's reported position, exactly discretised.
        A consistent pair (p the integral of v) passes unchanged.
        """
        e = self.estimator.estimate()
        v, p = e.velocity, e.position
        if self._pos_out is None:
            self._pos_out, self._pos_out_t, self._vel_out = p.copy(), e.t, v.copy()
            return
        dt = e.t - self._pos_out_t
        if dt <= 0.0:
            return
        pred = self._pos_out + 0.5 * (self._vel_out + v) * dt
        a = 1.0 - math.exp(-dt / self._tau_pos)
        self._pos_out = pred + a * (p - pred)
        self._pos_out_t, self._vel_out = e.t, v.copy()

    def estimate(self, t: float) -> StateEstimate:
        """What the controller sees at ``t`` (s).

        Before the first IMU sample: the initial state (or the Table 4 start at rest,
        level, when none was given).
        """
        est = self.estimator
        if est.initialised:
            out = est.estimate(t)
            o = self._ekf2_out
            if o is not None and o.t is not None:
                # EKF2's output state, brought to the reported time with its velocity
                return replace(out, position=o.p + o.v * (out.t - o.t), velocity=o.v.copy())
            if self._pos_out is not None:
                # the filtered position, brought to the reported time with the reported velocity
                out = replace(out, position=self._pos_out + out.velocity * (out.t - self._pos_out_t))
            return out
        if self._initial is not None:
            return estimate_from_state(t, self._initial)
        h = self.cfg.home
        s = np.zeros(12)
        s[0:3] = (h.init_north, h.init_east, h.init_down)
        return estimate_from_state(t, s)


def make_estimation_chain(cfg: Config, seed: int | None = None, initial_state: np.ndarray | None = None,
                          **kwargs) -> EstimationChain:
    """The sensors + estimator of ``estimator: ekf`` (see :class:`EstimationChain`)."""
    return EstimationChain(cfg, seed=seed, initial_state=initial_state, **kwargs)
