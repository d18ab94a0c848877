"""The estimator: sensor samples in, one :class:`~px4_smc.estimate.StateEstimate` out.

Structure (after PX4's EKF2, which this does not copy; see docs/paper-deviations.md):

1. every IMU sample is integrated at once by the :class:`OutputPredictor`
   (this is what :meth:`Estimator.estimate` returns) and buffered;
2. the :class:`ErrorStateEkf` runs ``horizon`` seconds behind (the GPS delay,
   300 ms for Table 1): it takes the buffered IMU samples as they reach the
   horizon and fuses, in order of measurement time, the magnetometer,
   barometer and GPS samples measured up to that time, so a GPS fix is fused
   against the state of its own time of measurement;
3. the output is the EKF state at its horizon re-propagated through the
   buffered IMU samples (in closed form, from their pre-integrals).

With ``delay_compensation=False`` the horizon is zero and each GPS fix is
fused on arrival as if measured then: the 300 ms old position is taken for the
current one, which is what the comparison test shows to be wrong.

Per IMU sample, steps 1-3 are one compiled call, :func:`estimator_imu` (numba when it
is installed, :mod:`px4_smc.jit`; cached on disk), over the float arrays of the EKF
(:mod:`~px4_smc.estimation.ekf`), the output predictor (:mod:`~px4_smc.estimation.output`)
and the estimator's own (``L``, and one ring of rows per sensor for the samples waiting
for the horizon). :class:`Estimator` keeps the API, the start-up and the rings' growth.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ..estimate import StateEstimate
from ..frames import euler_to_quat, quat_to_euler
from ..model.sensors import (
    BaroSample,
    GpsSample,
    ImuSample,
    MagSample,
    Sample,
    geodetic_to_ned,
)
from ..params import Config, HomeParams, MagneticField, SensorParams
from ..jit import available, compiled, kernel, source_key
from .ekf import X_BA, X_BG, X_P, X_Q, X_T, X_V, ErrorStateEkf, _put, _quat, _vec3, ekf_fuse_baro, ekf_fuse_gps, \
    ekf_fuse_mag, ekf_predict, ekf_reset
from .output import O_COUNT, O_HEAD, S_F, S_T, S_W, OutputPredictor, out_anchor, out_newest, out_pop, out_push, \
    out_reset
from .params import EstimatorParams

__all__ = ["Estimator", "initial_attitude", "estimator_imu", "estimator_start", "ring_push"]

_TOL = 1e-7
#: Samples older than this behind the EKF (s) are dropped instead of fused.
MAX_LATE = 0.5

# L, the estimator's loop state: per queue (mag, baro, gps) its head row and count; the samples
# fused (gps, baro, mag) and dropped; the filtered rates (rad/s) and their time (s, NaN before
# the first); the horizon (s) and the rate cut-off (Hz); the newest output (t, q, v, p) and its
# ZYX Euler angles (rad)
L_MQ, L_BQ, L_GQ = 0, 2, 4
L_FUSED_GPS, L_FUSED_BARO, L_FUSED_MAG, L_DROPPED = 6, 7, 8, 9
L_RATES, L_T_RATES, L_HORIZON, L_CUTOFF, L_OUT, L_EULER = 10, 13, 14, 15, 16, 27
L_SIZE = 30
# queue rows: mag (t, field body, Gauss), baro (t, height m), gps (t fused, position NED m, velocity m/s)
_QUEUE_WIDTH = (4, 2, 7)


@kernel
def ring_push(Q, L, at, row):
    """Append ``row`` (a tuple of Q's width) to the ring ``Q`` whose head and count are ``L[at]``,
    ``L[at + 1]``; False, and nothing done, when it is full."""
    cap, n = Q.shape[0], int(L[at + 1])
    if n >= cap:
        return False
    r = Q[(int(L[at]) + n) % cap]
    for j in range(len(row)):
        r[j] = row[j]
    L[at + 1] = n + 1
    return True


@kernel
def _fuse_up_to(x, P, k, MQ, BQ, GQ, L, t):
    """Fuse the queued samples measured up to ``t`` (s): GPS, then baro, then mag."""
    tmax = t + _TOL
    for qi in range(3):  # 0 gps, 1 baro, 2 mag
        Q = GQ if qi == 0 else (BQ if qi == 1 else MQ)
        at = L_GQ if qi == 0 else (L_BQ if qi == 1 else L_MQ)
        cap = Q.shape[0]
        while L[at + 1] > 0.0:
            r = Q[int(L[at])]
            if r[0] > tmax:
                break
            L[at] = (int(L[at]) + 1) % cap
            L[at + 1] -= 1.0
            age = x[X_T] - r[0]
            if age > MAX_LATE:
                L[L_DROPPED] += 1.0
                continue
            if qi == 0:
                ekf_fuse_gps(x, P, k, _vec3(r, 1), _vec3(r, 4), max(age, 0.0))
                L[L_FUSED_GPS] += 1.0
            elif qi == 1:
                ekf_fuse_baro(x, P, k, r[1])
                L[L_FUSED_BARO] += 1.0
            else:
                ekf_fuse_mag(x, P, k, _vec3(r, 1))
                L[L_FUSED_MAG] += 1.0


@kernel
def estimator_imu(x, P, k, B, O, MQ, BQ, GQ, L, t, w, f):
    """One raw IMU sample ``w`` (rad/s), ``f`` (m/s^2) of time ``t`` (s) through the estimator.

    Pre-integrates it (:func:`~px4_smc.estimation.output.out_push`), steps the EKF over the
    buffered samples that reached the horizon, fusing the queued samples of their times,
    low-passes the bias-corrected rates and writes the newest output to ``L[L_OUT:]``.

    Returns
    -------
    bool
        False, and nothing done, when the output ring ``B`` is full (grow it and call again).
    """
    if not out_push(B, O, t, w, f, _vec3(x, X_BG), _vec3(x, X_BA)):
        return False
    t_h = t - L[L_HORIZON] + _TOL
    while O[O_COUNT] > 0.0 and B[int(O[O_HEAD]), S_T] <= t_h:
        s = B[out_pop(B, O)]
        ts = s[S_T]
        ekf_predict(x, P, k, ts, _vec3(s, S_W), _vec3(s, S_F))
        _fuse_up_to(x, P, k, MQ, BQ, GQ, L, ts)
        out_anchor(O, _quat(x, X_Q), _vec3(x, X_V), _vec3(x, X_P))
    # the rates the controller sees: bias-corrected, first-order low-pass at rate_cutoff
    fc, t0 = L[L_CUTOFF], L[L_T_RATES]
    for j in range(3):
        wj = w[j] - x[X_BG + j]
        if fc <= 0.0 or t0 != t0:
            L[L_RATES + j] = wj
        else:
            a = 1.0 - math.exp(-2.0 * math.pi * fc * max(t - t0, 0.0))
            L[L_RATES + j] += a * (wj - L[L_RATES + j])
    L[L_T_RATES] = t
    _output(B, O, L)
    return True


@kernel
def estimator_start(x, P, k, B, O, L, t, q, v, p, w, f):
    """Start the EKF and the output predictor from ``q`` (w, x, y, z), ``v`` (m/s), ``p`` (m) at
    the raw IMU sample ``w`` (rad/s), ``f`` (m/s^2) of time ``t`` (s)."""
    ekf_reset(x, P, k, t, q, v, p, w, f)
    out_reset(B, O, t, q, v, p, w, f)
    for j in range(3):
        L[L_RATES + j] = w[j] - x[X_BG + j]
    L[L_T_RATES] = t
    _output(B, O, L)


@kernel
def _output(B, O, L):
    """The newest output and its Euler angles into ``L``."""
    out_newest(B, O, L, L_OUT)
    _put(L, L_EULER, quat_to_euler(_quat(L, L_OUT + 1)))


def _imu_entry(key: str):
    def estimator_imu_cached(x, P, k, B, O, MQ, BQ, GQ, L, t, w, f):
        key  # noqa: B018 - the kernels' sources in the cache index: edit one, compile anew
        return estimator_imu(x, P, k, B, O, MQ, BQ, GQ, L, t, w, f)

    return estimator_imu_cached


def _kernel_sources() -> str | None:
    """The key of the cached entry: the sources of every module its kernels live in (None when
    the sources cannot be read, e.g. an install without .py files: then nothing is cached)."""
    from .. import frames, jit
    from . import ekf, output

    try:
        return source_key(frames, jit, ekf, output, sys.modules[__name__])
    except (OSError, TypeError):
        return None


def _compiled_imu():
    if not available():
        return estimator_imu
    key = _kernel_sources()
    if key is None:
        return compiled(estimator_imu)
    return compiled(_imu_entry(key), cache=True)


#: :func:`estimator_imu` compiled (about 8 s the first time), kept on disk; without numba, the kernel itself
_IMU = _compiled_imu()


def initial_attitude(accel, field_body, field_ned) -> tuple[float, float, float]:
    """Roll and pitch from gravity, yaw from the tilt-compensated magnetometer.

    Parameters
    ----------
    accel : array_like, shape (3,)
        Specific force at rest, body FRD (m/s^2).
    field_body : array_like, shape (3,)
        Magnetometer reading, body FRD (Gauss).
    field_ned : array_like, shape (3,)
        The Earth's field, NED (Gauss); its horizontal direction gives the declination.

    Returns
    -------
    tuple of float
        (roll, pitch, yaw) in rad, ZYX.
    """
    fx, fy, fz = (float(c) for c in accel)
    phi = math.atan2(-fy, -fz)
    theta = math.atan2(fx, math.hypot(fy, fz))
    mx, my, mz = (float(c) for c in field_body)
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    # level frame: m_h = Ry(theta) Rx(phi) m_b
    y1 = cf * my - sf * mz
    z1 = sf * my + cf * mz
    x2 = ct * mx + st * z1
    decl = math.atan2(float(field_ned[1]), float(field_ned[0]))
    psi = decl - math.atan2(y1, x2)
    return phi, theta, (psi + math.pi) % (2.0 * math.pi) - math.pi


class Estimator:
    """Attitude, velocity and position from the :mod:`px4_smc.model.sensors` samples.

    Parameters
    ----------
    sensors : SensorParams
        Table 1: the GPS delay (default horizon) and the IMU rate (buffer size);
        also the default noise model (:meth:`EstimatorParams.from_sensors`).
    field : MagneticField
        Table 2: the field the magnetometer is compared with.
    home : HomeParams
        Table 4: the GPS reference, gravity and the start position INIT-N/E/D.
    params : EstimatorParams, optional
        Tuning; default ``EstimatorParams.from_sensors(sensors)``.
    initial_state : numpy.ndarray, shape (12,), optional
        Known initial state (layout of :mod:`px4_smc.model.dynamics`); the filter
        starts from it at the first IMU sample. Without it the filter starts at
        the first IMU sample that follows a magnetometer sample, at rest at
        INIT-N/E/D, levelled by the accelerometer and headed by the magnetometer.

    Notes
    -----
    Feed every sample the :class:`~px4_smc.model.sensors.SensorSuite` returns,
    in the order returned, to :meth:`update`; read :meth:`estimate` when the
    controller runs. Deterministic: the same samples give the same estimates.
    """

    def __init__(self, sensors: SensorParams, field: MagneticField, home: HomeParams,
                 params: EstimatorParams | None = None, initial_state: np.ndarray | None = None):
        self.params = params if params is not None else EstimatorParams.from_sensors(sensors)
        self.home = home
        pr = self.params
        if pr.delay_compensation:
            self.horizon = float(sensors.gps_delay if pr.horizon_delay is None else pr.horizon_delay)
        else:
            self.horizon = 0.0
        self._field_ned = tuple(float(c) for c in field.vector_ned())
        self._ekf = ErrorStateEkf(pr, home.gravity, self._field_ned)
        self._out = OutputPredictor(home.gravity)
        if self.horizon > 0.0:  # the ring holds the samples of one horizon (it grows if not)
            self._out.B = np.zeros((int(math.ceil(self.horizon * sensors.imu_rate)) + 8, self._out.B.shape[1]))
        self._initial_state = None if initial_state is None else np.array(initial_state, dtype=float)
        self._initialised = False
        self._last_mag: MagSample | None = None
        self._queues = [np.zeros((16, w)) for w in _QUEUE_WIDTH]  # mag, baro, gps rings
        L = self._loop = np.zeros(L_SIZE)
        L[L_T_RATES] = math.nan
        L[L_HORIZON], L[L_CUTOFF] = self.horizon, pr.rate_cutoff
        self.dropped = 0

    @classmethod
    def from_config(cls, cfg: Config, params: EstimatorParams | None = None,
                    initial_state: np.ndarray | None = None, **overrides) -> "Estimator":
        """The estimator of a :class:`~px4_smc.params.Config`.

        ``overrides`` go to :meth:`EstimatorParams.from_sensors` when ``params``
        is not given, e.g. ``delay_compensation=False``.
        """
        if params is None:
            params = EstimatorParams.from_sensors(cfg.sensors, **overrides)
        return cls(cfg.sensors, cfg.magnetic_field, cfg.home, params, initial_state)

    # ---- input -------------------------------------------------------------------------

    @property
    def initialised(self) -> bool:
        """True once the filter has started (see the class notes)."""
        return self._initialised

    def update(self, sample: Sample) -> None:
        """Take one sensor sample.

        Parameters
        ----------
        sample : ImuSample, MagSample, BaroSample or GpsSample
            As returned by :meth:`SensorSuite.update`; IMU samples in increasing
            time, the others in increasing time per sensor.
        """
        if isinstance(sample, ImuSample):
            self._on_imu(sample)
        elif isinstance(sample, MagSample):
            self._last_mag = sample
            if self._initialised:
                self._enqueue(0, (sample.t, *sample.field))
        elif isinstance(sample, BaroSample):
            if self._initialised:
                self._enqueue(1, (sample.t, sample.altitude))
        elif isinstance(sample, GpsSample):
            if self._initialised:
                t_fuse = sample.t if self.params.delay_compensation else sample.t_arrival
                h = self.home
                pos = geodetic_to_ned(sample.lat, sample.lon, sample.alt, h.lat, h.lon, h.alt)
                self._enqueue(2, (t_fuse, *pos, *sample.vel_ned))
        else:
            raise TypeError(f"not a sensor sample: {type(sample).__name__}")

    def _enqueue(self, which: int, row) -> None:
        """Append ``row`` to the ring of queue ``which`` (0 mag, 1 baro, 2 gps), growing it when full."""
        Q, L, at = self._queues[which], self._loop, 2 * which
        if not ring_push(Q, L, at, row):  # full: twice the rows, in order from the head
            h = int(L[at])
            Q = self._queues[which] = np.concatenate([Q[h:], Q[:h], np.zeros_like(Q)])
            L[at] = 0.0
            ring_push(Q, L, at, row)

    @property
    def fused(self) -> dict[str, int]:
        """Samples fused so far: ``{"gps": n, "baro": n, "mag": n}``."""
        L = self._loop
        return {"gps": int(L[L_FUSED_GPS]), "baro": int(L[L_FUSED_BARO]), "mag": int(L[L_FUSED_MAG])}

    @property
    def dropped(self) -> int:
        """Samples dropped as more than :data:`MAX_LATE` behind the EKF."""
        return int(self._loop[L_DROPPED])

    @dropped.setter
    def dropped(self, n: int) -> None:
        self._loop[L_DROPPED] = n

    def update_many(self, samples) -> None:
        """:meth:`update` for each sample of a sequence, in order."""
        for s in samples:
            self.update(s)

    def _initialise(self, imu: ImuSample) -> bool:
        if self._initial_state is not None:
            s = self._initial_state
            q = tuple(euler_to_quat(*s[6:9]).tolist())
            v, p = tuple(s[3:6].tolist()), tuple(s[0:3].tolist())
        elif self._last_mag is not None:
            phi, theta, psi = initial_attitude(imu.accel, self._last_mag.field, self._field_ned)
            q = tuple(euler_to_quat(phi, theta, psi).tolist())
            h = self.home
            v, p = (0.0, 0.0, 0.0), (h.init_north, h.init_east, h.init_down)
        else:
            return False
        e, o = self._ekf, self._out
        f3 = lambda c: (float(c[0]), float(c[1]), float(c[2]))  # noqa: E731
        estimator_start(e.x, e.P, e.k, o.B, o.O, self._loop, float(imu.t), tuple(float(c) for c in q), f3(v),
                        f3(p), f3(imu.gyro), f3(imu.accel))  # once: not compiled
        self._initialised = True
        return True

    def _on_imu(self, imu: ImuSample) -> None:
        if not self._initialised:
            self._initialise(imu)
            return
        e, o, (mq, bq, gq) = self._ekf, self._out, self._queues
        w, f = imu.gyro, imu.accel
        args = (float(imu.t), (float(w[0]), float(w[1]), float(w[2])), (float(f[0]), float(f[1]), float(f[2])))
        if not _IMU(e.x, e.P, e.k, o.B, o.O, mq, bq, gq, self._loop, *args):
            o.grow()
            _IMU(e.x, e.P, e.k, o.B, o.O, mq, bq, gq, self._loop, *args)

    # ---- output ------------------------------------------------------------------------

    def estimate(self, t: float | None = None) -> StateEstimate:
        """The current estimate.

        Parameters
        ----------
        t : float, optional
            Time (s) to report; when later than the newest IMU sample the position
            is extrapolated with the estimated velocity. Default: the newest IMU time.

        Returns
        -------
        StateEstimate
            Position (m) and velocity (m/s) NED, ZYX Euler angles (rad), body rates
            (rad/s, bias-corrected, low-passed at ``rate_cutoff``).

        Raises
        ------
        RuntimeError
            Before the filter has started (no IMU sample yet).
        """
        if not self._initialised:
            raise RuntimeError("estimator not initialised: no IMU (and magnetometer) sample yet")
        L = self._loop  # written by the last IMU sample
        t_out = float(L[L_OUT])
        v = L[L_OUT + 5:L_OUT + 8].copy()
        if t is not None and t > t_out:
            p = L[L_OUT + 8:L_OUT + 11] + v * (t - t_out)
            t_out = float(t)
        else:
            p = L[L_OUT + 8:L_OUT + 11].copy()
        return StateEstimate(t=t_out, position=p, velocity=v, euler=L[L_EULER:L_EULER + 3].copy(),
                             rates=L[L_RATES:L_RATES + 3].copy())

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Current attitude (w, x, y, z), body -> NED."""
        return tuple(self._loop[L_OUT + 1:L_OUT + 5].tolist())

    @property
    def horizon_state(self):
        """The EKF at its horizon: ``(t (s), q, v (m/s), p (m))``."""
        e = self._ekf
        return e.t, e.q, np.array(e.v), np.array(e.p)

    @property
    def biases(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Estimated (gyro (rad/s), accelerometer (m/s^2)) biases, body FRD."""
        return self._ekf.bg, self._ekf.ba

    def std(self) -> dict[str, np.ndarray]:
        """1-sigma of the EKF at its horizon: keys ``position`` (m), ``velocity`` (m/s),
        ``attitude`` (rad, NED axes), ``gyro_bias`` (rad/s), ``accel_bias`` (m/s^2)."""
        s = self._ekf.std()
        return {"position": s[0:3], "velocity": s[3:6], "attitude": s[6:9],
                "gyro_bias": s[9:12], "accel_bias": s[12:15]}
