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
"""

from __future__ import annotations

import math
from collections import deque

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
from .ekf import ErrorStateEkf
from .output import OutputPredictor
from .params import EstimatorParams

__all__ = ["Estimator", "initial_attitude"]

_TOL = 1e-7
#: Samples older than this behind the EKF (s) are dropped instead of fused.
MAX_LATE = 0.5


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
        self._initial_state = None if initial_state is None else np.array(initial_state, dtype=float)
        self._initialised = False
        self._last_mag: MagSample | None = None
        self._mag: deque[MagSample] = deque()
        self._baro: deque[BaroSample] = deque()
        self._gps: deque[tuple[float, GpsSample]] = deque()
        self._rates = (0.0, 0.0, 0.0)
        self._t_rates: float | None = None
        self.fused = {"gps": 0, "baro": 0, "mag": 0}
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
                self._mag.append(sample)
        elif isinstance(sample, BaroSample):
            if self._initialised:
                self._baro.append(sample)
        elif isinstance(sample, GpsSample):
            if self._initialised:
                t_fuse = sample.t if self.params.delay_compensation else sample.t_arrival
                self._gps.append((t_fuse, sample))
        else:
            raise TypeError(f"not a sensor sample: {type(sample).__name__}")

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
        self._ekf.reset(imu.t, q, v, p, imu.gyro, imu.accel)
        self._out.reset(imu.t, q, v, p, imu)
        self._initialised = True
        self._rates = self._ekf.body_rates(imu.gyro)
        self._t_rates = imu.t
        return True

    def _on_imu(self, imu: ImuSample) -> None:
        if not self._initialised:
            self._initialise(imu)
            return
        ekf, out = self._ekf, self._out
        out.push(imu, ekf.bg, ekf.ba)
        t_h = imu.t - self.horizon + _TOL
        while out.count and out.head_time() <= t_h:
            t, s = out.pop()
            ekf.predict(t, s.gyro, s.accel)
            self._fuse_up_to(t)
            out.anchor(ekf.q, ekf.v, ekf.p)
        self._filter_rates(imu)

    def _fuse_up_to(self, t: float) -> None:
        ekf, tmax = self._ekf, t + _TOL
        gps, baro, mag = self._gps, self._baro, self._mag
        while gps and gps[0][0] <= tmax:
            t_m, s = gps.popleft()
            age = ekf.t - t_m
            if age > MAX_LATE:
                self.dropped += 1
                continue
            h = self.home
            pos = geodetic_to_ned(s.lat, s.lon, s.alt, h.lat, h.lon, h.alt)
            ekf.fuse_gps(pos, s.vel_ned, max(age, 0.0))
            self.fused["gps"] += 1
        while baro and baro[0].t <= tmax:
            s = baro.popleft()
            if ekf.t - s.t > MAX_LATE:
                self.dropped += 1
                continue
            ekf.fuse_baro(s.altitude)
            self.fused["baro"] += 1
        while mag and mag[0].t <= tmax:
            s = mag.popleft()
            if ekf.t - s.t > MAX_LATE:
                self.dropped += 1
                continue
            ekf.fuse_mag(s.field)
            self.fused["mag"] += 1

    def _filter_rates(self, imu: ImuSample) -> None:
        w = self._ekf.body_rates(imu.gyro)
        fc = self.params.rate_cutoff
        if fc <= 0.0 or self._t_rates is None:
            self._rates = w
        else:
            dt = max(imu.t - self._t_rates, 0.0)
            a = 1.0 - math.exp(-2.0 * math.pi * fc * dt)
            r = self._rates
            self._rates = (r[0] + a * (w[0] - r[0]), r[1] + a * (w[1] - r[1]), r[2] + a * (w[2] - r[2]))
        self._t_rates = imu.t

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
        t_out, q, v, p = self._out.newest()
        if t is not None and t > t_out:
            dt = t - t_out
            p = (p[0] + v[0] * dt, p[1] + v[1] * dt, p[2] + v[2] * dt)
            t_out = float(t)
        return StateEstimate(t=t_out, position=np.array(p), velocity=np.array(v),
                             euler=np.array(quat_to_euler(q)), rates=np.array(self._rates))

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        """Current attitude (w, x, y, z), body -> NED."""
        return self._out.newest()[1]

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
