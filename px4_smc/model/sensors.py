"""Tables 1-2: the sensors the estimator sees (IMU, magnetometer, barometer, GPS).

Every sensor samples the true state of :mod:`px4_smc.model.dynamics` and adds
seeded noise; the same seed gives the same samples, bit for bit. Values are in
PX4's units so the fake vehicle can send them as MAVLink messages:

=============  =====================================  ============================
sample         content                                MAVLink
=============  =====================================  ============================
ImuSample      specific force (m/s^2), rates (rad/s)  HIGHRES_IMU xacc.., xgyro..
MagSample      field, body FRD (Gauss)                HIGHRES_IMU xmag..
BaroSample     altitude above home (m), hPa, degC     SCALED_PRESSURE, HIGHRES_IMU
GpsSample      lat/lon (deg, degE7), alt (m, mm),     GPS_RAW_INT, HIL_GPS
               NED velocity (m/s, cm/s)
=============  =====================================  ============================

Timing (Table 1 and the rates of :class:`~px4_smc.params.SensorParams`):

* IMU and magnetometer at ``imu_rate`` (250 Hz, as jMAVSim), samples at
  ``k / imu_rate`` (the magnetometer at ``mag_rate`` instead when it is set, e.g. PX4 SIH's
  50 Hz: with the first IMU sample at or after each ``k / mag_rate``); barometer at ``baro_rate``
  (50 Hz), samples at ``k / baro_rate``;
* GPS measured at ``gps_start + k * gps_interval`` (10 ms, then every 50 ms)
  and delivered ``gps_delay`` (300 ms) later; a :class:`GpsSample` carries both
  times.

A sample is taken at the first call of :meth:`SensorSuite.update` whose time
reaches its nominal time, and is stamped with that call's time (the time the
truth was sampled). With the 1 kHz physics step every nominal time of Table 1
falls on a step.

Noise: white Gaussian noise with the Table 1 standard deviations on every axis,
times the per-axis factors ``*_noise_axes`` (1 in Table 1; PX4 SIH's differ per axis)
(the barometer's on the pressure altitude; the pressure is computed from the
noisy altitude through the standard atmosphere). Beyond the paper: a constant
bias drawn at start and a bias random walk for the accelerometer and the gyro,
and GPS position / velocity noise (all zero in ``configs/sensors.yaml``).
Each sensor draws from its own stream (``numpy.random.SeedSequence(seed).spawn``),
so changing one sensor's rate does not change another's noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Union

import numpy as np

from ..jit import kernel
from ..params import Config, HomeParams, MagneticField, SensorParams

__all__ = [
    "EARTH_RADIUS",
    "ImuSample",
    "MagSample",
    "BaroSample",
    "GpsSample",
    "Sample",
    "SensorSuite",
    "specific_force_body",
    "ned_to_body",
    "ned_to_geodetic",
    "geodetic_to_ned",
    "pressure_from_altitude",
    "altitude_from_pressure",
    "temperature_from_altitude",
]

#: PX4's ``CONSTANTS_RADIUS_OF_EARTH`` (m), the sphere of its map projection.
EARTH_RADIUS = 6371000.0
#: Standard atmosphere (ISA, troposphere): sea-level pressure (hPa), temperature (K),
#: lapse rate (K/m) and the exponent g M / (R L).
ISA_P0_HPA = 1013.25
ISA_T0_K = 288.15
ISA_LAPSE = 0.0065
ISA_EXPONENT = 5.255877
#: Time tolerance (s) when comparing a call's time with a nominal sample time,
#: so that ``t = i * dt`` rounding never skips or doubles a sample.
TIME_TOL = 1e-7


# --------------------------------------------------------------------------------------
# samples
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One accelerometer + gyroscope sample.

    Attributes
    ----------
    t : float
        Time of measurement (s); the sample arrives at once.
    accel : tuple of float
        Specific force (acceleration minus gravity), body FRD (m/s^2); a level
        vehicle at rest reads (0, 0, -g).
    gyro : tuple of float
        Body rates p, q, r, FRD (rad/s).
    """

    t: float
    accel: tuple[float, float, float]
    gyro: tuple[float, float, float]

    @property
    def t_arrival(self) -> float:
        """Time the sample reaches the estimator (s): ``t``."""
        return self.t


@dataclass(frozen=True, slots=True)
class MagSample:
    """One magnetometer sample.

    Attributes
    ----------
    t : float
        Time of measurement (s); the sample arrives at once.
    field : tuple of float
        Earth's field (Table 2) in body FRD axes (Gauss).
    """

    t: float
    field: tuple[float, float, float]

    @property
    def t_arrival(self) -> float:
        """Time the sample reaches the estimator (s): ``t``."""
        return self.t


@dataclass(frozen=True, slots=True)
class BaroSample:
    """One barometer sample.

    Attributes
    ----------
    t : float
        Time of measurement (s); the sample arrives at once.
    altitude : float
        Pressure altitude above home, positive up (m), with the Table 1 noise.
    pressure : float
        Static pressure (hPa) of the standard atmosphere at ``home.alt + altitude``
        (SCALED_PRESSURE.press_abs, HIGHRES_IMU.abs_pressure).
    temperature : float
        Standard-atmosphere temperature at that altitude (degC).
    """

    t: float
    altitude: float
    pressure: float
    temperature: float

    @property
    def t_arrival(self) -> float:
        """Time the sample reaches the estimator (s): ``t``."""
        return self.t

    @property
    def temperature_cdeg(self) -> int:
        """Temperature in cdegC (SCALED_PRESSURE.temperature)."""
        return int(round(self.temperature * 100.0))


@dataclass(frozen=True, slots=True)
class GpsSample:
    """One GPS fix, delivered ``gps_delay`` after it was measured.

    Attributes
    ----------
    t : float
        Time of measurement (s): the position and velocity are the vehicle's at ``t``.
    t_arrival : float
        Time the fix reaches the estimator (s): ``t + gps_delay``.
    lat, lon : float
        Latitude and longitude (deg), WGS-84 angles on PX4's spherical map projection.
    alt : float
        Altitude above mean sea level (m).
    vel_ned : tuple of float
        Velocity, NED (m/s).
    fix_type : int
        3 (3D fix), as GPS_RAW_INT.fix_type.
    satellites : int
        Satellites visible (a constant 10).
    """

    t: float
    t_arrival: float
    lat: float
    lon: float
    alt: float
    vel_ned: tuple[float, float, float]
    fix_type: int = 3
    satellites: int = 10

    @property
    def lat_e7(self) -> int:
        """Latitude (degE7), GPS_RAW_INT.lat."""
        return int(round(self.lat * 1e7))

    @property
    def lon_e7(self) -> int:
        """Longitude (degE7), GPS_RAW_INT.lon."""
        return int(round(self.lon * 1e7))

    @property
    def alt_mm(self) -> int:
        """Altitude AMSL (mm), GPS_RAW_INT.alt."""
        return int(round(self.alt * 1000.0))

    @property
    def vel_ned_cm_s(self) -> tuple[int, int, int]:
        """Velocity NED (cm/s), HIL_GPS.vn, ve, vd."""
        return tuple(int(round(v * 100.0)) for v in self.vel_ned)  # type: ignore[return-value]

    @property
    def ground_speed_cm_s(self) -> int:
        """Horizontal speed (cm/s), GPS_RAW_INT.vel."""
        return int(round(math.hypot(self.vel_ned[0], self.vel_ned[1]) * 100.0))

    @property
    def course_cdeg(self) -> int:
        """Course over ground, 0..35999 (cdeg), GPS_RAW_INT.cog."""
        cog = math.degrees(math.atan2(self.vel_ned[1], self.vel_ned[0])) % 360.0
        return int(round(cog * 100.0)) % 36000


Sample = Union[ImuSample, MagSample, BaroSample, GpsSample]


# --------------------------------------------------------------------------------------
# pure measurement functions
# --------------------------------------------------------------------------------------


@kernel
def ned_to_body(phi: float, theta: float, psi: float,
                vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """Rotate an NED vector into the body FRD frame: ``R(phi, theta, psi)^T v``.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw, ZYX (rad).
    vx, vy, vz : float
        The vector in NED (any unit).

    Returns
    -------
    tuple of float
        The vector in FRD (same unit).
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    # columns of R = rows of R^T (see px4_smc.frames.rotation_matrix)
    bx = ct * cp * vx + ct * sp * vy - st * vz
    by = (sf * st * cp - cf * sp) * vx + (sf * st * sp + cf * cp) * vy + sf * ct * vz
    bz = (cf * st * cp + sf * sp) * vx + (cf * st * sp - sf * cp) * vy + cf * ct * vz
    return bx, by, bz


def specific_force_body(euler, accel_ned, gravity: float) -> tuple[float, float, float]:
    """What an ideal accelerometer reads: ``R^T (a - g e_down)``.

    Parameters
    ----------
    euler : array_like, shape (3,)
        Roll, pitch, yaw (rad).
    accel_ned : array_like, shape (3,)
        Acceleration, NED (m/s^2): ``state_derivative(...)[3:6]``.
    gravity : float
        g (m/s^2), positive down.

    Returns
    -------
    tuple of float
        Specific force, body FRD (m/s^2); (0, 0, -g) level at rest.
    """
    return ned_to_body(float(euler[0]), float(euler[1]), float(euler[2]),
                       float(accel_ned[0]), float(accel_ned[1]), float(accel_ned[2]) - gravity)


@kernel
def ned_to_geodetic(north: float, east: float, down: float,
                    lat0: float, lon0: float, alt0: float) -> tuple[float, float, float]:
    """Local NED -> latitude, longitude, altitude, as PX4's ``MapProjection::reproject``.

    Azimuthal equidistant projection on a sphere of radius :data:`EARTH_RADIUS`
    about the reference (home); the altitude is ``alt0 - down``.

    Parameters
    ----------
    north, east, down : float
        Position relative to the reference, NED (m).
    lat0, lon0 : float
        Reference latitude and longitude (deg).
    alt0 : float
        Reference altitude AMSL (m).

    Returns
    -------
    tuple of float
        (lat (deg), lon (deg), alt AMSL (m)).
    """
    la0, lo0 = math.radians(lat0), math.radians(lon0)
    xr, yr = north / EARTH_RADIUS, east / EARTH_RADIUS
    c = math.hypot(xr, yr)
    if c > 0.0:
        sin_c, cos_c = math.sin(c), math.cos(c)
        sl0, cl0 = math.sin(la0), math.cos(la0)
        lat = math.asin(cos_c * sl0 + xr * sin_c * cl0 / c)
        lon = lo0 + math.atan2(yr * sin_c, c * cl0 * cos_c - xr * sl0 * sin_c)
    else:
        lat, lon = la0, lo0
    return math.degrees(lat), math.degrees(lon), alt0 - down


@kernel
def geodetic_to_ned(lat: float, lon: float, alt: float,
                    lat0: float, lon0: float, alt0: float) -> tuple[float, float, float]:
    """Latitude, longitude, altitude -> local NED, as PX4's ``MapProjection::project``.

    The inverse of :func:`ned_to_geodetic`.

    Parameters
    ----------
    lat, lon : float
        Position (deg).
    alt : float
        Altitude AMSL (m).
    lat0, lon0 : float
        Reference (home) latitude and longitude (deg).
    alt0 : float
        Reference altitude AMSL (m).

    Returns
    -------
    tuple of float
        (north, east, down) relative to the reference (m).
    """
    la, lo = math.radians(lat), math.radians(lon)
    la0, lo0 = math.radians(lat0), math.radians(lon0)
    sl, cl = math.sin(la), math.cos(la)
    sl0, cl0 = math.sin(la0), math.cos(la0)
    cdl = math.cos(lo - lo0)
    arg = max(-1.0, min(1.0, sl0 * sl + cl0 * cl * cdl))
    c = math.acos(arg)
    k = c / math.sin(c) if abs(c) > 1e-12 else 1.0
    north = k * (cl0 * sl - sl0 * cl * cdl) * EARTH_RADIUS
    east = k * cl * math.sin(lo - lo0) * EARTH_RADIUS
    return north, east, alt0 - alt


def pressure_from_altitude(alt_amsl: float) -> float:
    """Standard-atmosphere static pressure (hPa) at an altitude AMSL (m); 0 above the formula's ceiling
    (44.3 km, where a negative base ** 5.26 would be a complex number)."""
    return ISA_P0_HPA * max(0.0, 1.0 - ISA_LAPSE * alt_amsl / ISA_T0_K) ** ISA_EXPONENT


def altitude_from_pressure(pressure_hpa: float) -> float:
    """Standard-atmosphere altitude AMSL (m) of a static pressure (hPa); inverse of
    :func:`pressure_from_altitude`."""
    return ISA_T0_K / ISA_LAPSE * (1.0 - (max(0.0, pressure_hpa) / ISA_P0_HPA) ** (1.0 / ISA_EXPONENT))


def temperature_from_altitude(alt_amsl: float) -> float:
    """Standard-atmosphere temperature (degC) at an altitude AMSL (m)."""
    return ISA_T0_K - ISA_LAPSE * alt_amsl - 273.15


# --------------------------------------------------------------------------------------
# noise
# --------------------------------------------------------------------------------------


@kernel
def imu_reading(phi, theta, psi, a_ned, rates, g, s_acc, s_gyr, na, ng, ba, bg):
    """What the IMU reads: specific force (m/s^2) and rates (rad/s), body FRD.

    ``a_ned`` the NED acceleration (m/s^2), ``rates`` the true body rates (rad/s), ``g``
    (m/s^2); white noise ``s_acc * na`` and ``s_gyr * ng`` (std times standard normals, skipped
    when the std is 0) and the biases ``ba``, ``bg`` added.
    """
    fx, fy, fz = ned_to_body(phi, theta, psi, a_ned[0], a_ned[1], a_ned[2] - g)
    p, q, r = rates[0], rates[1], rates[2]
    if s_acc > 0.0:
        fx, fy, fz = fx + s_acc * na[0], fy + s_acc * na[1], fz + s_acc * na[2]
    if s_gyr > 0.0:
        p, q, r = p + s_gyr * ng[0], q + s_gyr * ng[1], r + s_gyr * ng[2]
    return (fx + ba[0], fy + ba[1], fz + ba[2]), (p + bg[0], q + bg[1], r + bg[2])


@kernel
def bias_walk(b, sigma, n):
    """A random-walk step of a bias: ``b + sigma * n`` (sigma = walk * sqrt(dt))."""
    return (b[0] + sigma * n[0], b[1] + sigma * n[1], b[2] + sigma * n[2])


@kernel
def mag_reading(phi, theta, psi, m_ned, s_mag, n):
    """What the magnetometer reads (Gauss, body FRD): the field ``m_ned`` rotated, plus ``s_mag * n``."""
    mx, my, mz = ned_to_body(phi, theta, psi, m_ned[0], m_ned[1], m_ned[2])
    if s_mag > 0.0:
        mx, my, mz = mx + s_mag * n[0], my + s_mag * n[1], mz + s_mag * n[2]
    return mx, my, mz


@kernel
def schedule_advance(offset, period, k, t):
    """The index of the first nominal time ``offset + k * period`` after ``t`` (s), from ``k``
    (missed samples are skipped)."""
    k1 = k + 1
    if offset + k1 * period <= t + TIME_TOL:
        k1 = int(math.floor((t + TIME_TOL - offset) / period)) + 1
    return k1


class _Normals:
    """Standard normal numbers from one Generator, drawn in blocks (cheap per call)."""

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 3 * 1024):
        self._rng, self._block = rng, block
        self._buf: list[float] = []
        self._i = 0

    def take(self, n: int) -> list[float]:
        """The next ``n`` standard normal numbers."""
        i = self._i
        if i + n > len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            i = 0
        self._i = i + n
        return self._buf[i:i + n]


class _Schedule:
    """Nominal sample times ``offset + k * period``; :meth:`due` fires once per time."""

    __slots__ = ("offset", "period", "k", "next")

    def __init__(self, offset: float, period: float):
        self.offset, self.period, self.k = offset, period, 0
        self.next = offset

    def advance(self, t: float) -> None:
        """Move past every nominal time at or before ``t`` (missed samples are skipped)."""
        k = self.k = schedule_advance(self.offset, self.period, self.k, t)
        self.next = self.offset + k * self.period


# --------------------------------------------------------------------------------------
# the suite
# --------------------------------------------------------------------------------------

StateDot = Union[np.ndarray, Callable[[], np.ndarray]]
_EMPTY: tuple = ()
_ZERO3 = (0.0, 0.0, 0.0)
_ONE3 = (1.0, 1.0, 1.0)


def _scaled(n, f) -> tuple[float, float, float]:
    """Standard normals ``n`` times the per-axis noise factors ``f`` (SensorParams.*_noise_axes)."""
    return (n[0] * f[0], n[1] * f[1], n[2] * f[2])


class SensorSuite:
    """The vehicle's sensors (Tables 1-2), sampled from the true state.

    Parameters
    ----------
    sensors : SensorParams
        Table 1 plus rates and the options beyond the paper.
    field : MagneticField
        Table 2 (its N/E/D components are used).
    home : HomeParams
        Table 4: the GPS reference (lat, lon, alt) and gravity.
    seed : int
        Noise seed (>= 0).
    noise : bool
        False: ideal sensors (no noise, no bias, no random walk); timing unchanged.

    Notes
    -----
    Call :meth:`update` once per physics step, at the start of the step, with
    the state and its derivative at that time (RK4's ``k1``, i.e. with the
    motor command held from ``t`` on). It returns the samples that arrive at
    ``t``. Between sample times it costs one comparison; :attr:`next_time`
    tells a caller when the next sample is due, so it can skip the call or
    avoid computing ``state_dot`` (which may also be passed as a zero-argument
    callable, evaluated only when the accelerometer samples).
    """

    def __init__(self, sensors: SensorParams, field: MagneticField, home: HomeParams,
                 seed: int = 0, noise: bool = True):
        self.params, self.field, self.home = sensors, field, home
        self.noise = bool(noise)
        self._g = home.gravity
        self._m_ned = tuple(float(v) for v in field.vector_ned())
        streams = np.random.SeedSequence(int(seed)).spawn(5)
        self._n_acc, self._n_gyr, self._n_mag, self._n_baro, self._n_gps = (
            _Normals(np.random.default_rng(s)) for s in streams)
        on = 1.0 if self.noise else 0.0
        p = sensors
        self._s_acc, self._s_gyr = on * p.accel_noise, on * p.gyro_noise
        self._s_mag, self._s_baro = on * p.mag_noise, on * p.baro_noise
        self._s_gps_p, self._s_gps_v = on * p.gps_pos_noise, on * p.gps_vel_noise
        self._w_acc, self._w_gyr = on * p.accel_bias_walk, on * p.gyro_bias_walk
        self._b_acc = tuple(on * p.accel_bias * n for n in self._n_acc.take(3))
        self._b_gyr = tuple(on * p.gyro_bias * n for n in self._n_gyr.take(3))
        # per-axis noise factors (SensorParams.*_noise_axes); None where all are 1, so the isotropic
        # sensors of Table 1 draw and add exactly as before
        def axes(f):
            f = tuple(float(v) for v in f)
            return None if f == (1.0, 1.0, 1.0) else f
        self._x_acc, self._x_gyr, self._x_mag = axes(p.accel_noise_axes), axes(p.gyro_noise_axes), axes(p.mag_noise_axes)
        self._x_gps_p, self._x_gps_v = axes(p.gps_pos_noise_axes), axes(p.gps_vel_noise_axes)
        self._imu = _Schedule(0.0, 1.0 / p.imu_rate)
        # the magnetometer's own schedule, or None: a sample with every IMU sample
        self._mag = _Schedule(0.0, 1.0 / p.mag_rate) if p.mag_rate > 0.0 else None
        self._baro = _Schedule(0.0, 1.0 / p.baro_rate)
        self._gps = _Schedule(p.gps_start, p.gps_interval)
        self._gps_pending: list[GpsSample] = []
        self._t_imu_last: float | None = None
        self._next = 0.0
        self._refresh_next()

    @classmethod
    def from_config(cls, cfg: Config, seed: int | None = None,
                    noise: bool | None = None) -> "SensorSuite":
        """The suite of a :class:`~px4_smc.params.Config`.

        Parameters
        ----------
        cfg : Config
            Uses ``sensors``, ``magnetic_field``, ``home``, and ``simulation.seed``
            and ``simulation.noise`` unless given here.
        seed : int, optional
        noise : bool, optional
        """
        return cls(cfg.sensors, cfg.magnetic_field, cfg.home,
                   seed=cfg.simulation.seed if seed is None else seed,
                   noise=cfg.simulation.noise if noise is None else noise)

    # ---- state -------------------------------------------------------------------------

    @property
    def next_time(self) -> float:
        """Earliest time (s) at which :meth:`update` will return a sample."""
        return self._next

    @property
    def accel_bias(self) -> tuple[float, float, float]:
        """Current accelerometer bias, body FRD (m/s^2)."""
        return tuple(self._b_acc)  # type: ignore[return-value]

    @property
    def gyro_bias(self) -> tuple[float, float, float]:
        """Current gyroscope bias, body FRD (rad/s)."""
        return tuple(self._b_gyr)  # type: ignore[return-value]

    def _refresh_next(self) -> None:
        nxt = min(self._imu.next, self._baro.next, self._gps.next)
        if self._gps_pending:
            nxt = min(nxt, self._gps_pending[0].t_arrival)
        self._next = nxt

    # ---- sampling ----------------------------------------------------------------------

    def update(self, t: float, state: np.ndarray, state_dot: StateDot) -> tuple[Sample, ...] | list[Sample]:
        """Sample the sensors that are due at ``t``.

        Parameters
        ----------
        t : float
            Time (s), non-decreasing from call to call.
        state : numpy.ndarray, shape (12,)
            True state at ``t`` (layout of :mod:`px4_smc.model.dynamics`).
        state_dot : numpy.ndarray, shape (12,), or callable
            Its time derivative at ``t`` (``state_dot[3:6]`` is the NED
            acceleration, m/s^2), or a zero-argument callable returning it.

        Returns
        -------
        sequence of Sample
            The samples arriving at ``t``: GPS fixes (measured ``gps_delay``
            earlier), then barometer, magnetometer and, last, the IMU sample,
            so an estimator stepping on the IMU has seen the others of the
            same instant. Empty (a shared empty tuple) when nothing is due.
        """
        if t + TIME_TOL < self._next:
            return _EMPTY
        out: list[Sample] = []
        imu_due = t + TIME_TOL >= self._imu.next
        if t + TIME_TOL >= self._gps.next:
            self._gps_pending.append(self._sample_gps(t, state))
            self._gps.advance(t)
        pend = self._gps_pending
        while pend and t + TIME_TOL >= pend[0].t_arrival:
            out.append(pend.pop(0))
        if t + TIME_TOL >= self._baro.next:
            out.append(self._sample_baro(t, state))
            self._baro.advance(t)
        if imu_due:
            phi, theta, psi = float(state[6]), float(state[7]), float(state[8])
            mag = self._mag
            if mag is None:
                out.append(self._sample_mag(t, phi, theta, psi))
            elif t + TIME_TOL >= mag.next:
                out.append(self._sample_mag(t, phi, theta, psi))
                mag.advance(t)
            sd = state_dot() if callable(state_dot) else state_dot
            out.append(self._sample_imu(t, state, sd, phi, theta, psi))
            self._imu.advance(t)
        self._refresh_next()
        return out

    def _sample_imu(self, t, state, sd, phi, theta, psi) -> ImuSample:
        if self._t_imu_last is not None and (self._w_acc > 0.0 or self._w_gyr > 0.0):
            dt = max(t - self._t_imu_last, 0.0)
            sa, sg = self._w_acc * math.sqrt(dt), self._w_gyr * math.sqrt(dt)
            na, ng = self._n_acc.take(3), self._n_gyr.take(3)
            self._b_acc, self._b_gyr = bias_walk(self._b_acc, sa, na), bias_walk(self._b_gyr, sg, ng)
        self._t_imu_last = t
        s, w = self._s_acc, self._s_gyr
        na = self._n_acc.take(3) if s > 0.0 else _ZERO3
        ng = self._n_gyr.take(3) if w > 0.0 else _ZERO3
        if self._x_acc is not None:
            na = _scaled(na, self._x_acc)
        if self._x_gyr is not None:
            ng = _scaled(ng, self._x_gyr)
        f, r = imu_reading(phi, theta, psi, (float(sd[3]), float(sd[4]), float(sd[5])),
                           (float(state[9]), float(state[10]), float(state[11])), self._g, s, w, na, ng,
                           self._b_acc, self._b_gyr)
        return ImuSample(t, f, r)

    def _sample_mag(self, t, phi, theta, psi) -> MagSample:
        s = self._s_mag
        n = self._n_mag.take(3) if s > 0.0 else _ZERO3
        if self._x_mag is not None:
            n = _scaled(n, self._x_mag)
        return MagSample(t, mag_reading(phi, theta, psi, self._m_ned, s, n))

    def _sample_baro(self, t, state) -> BaroSample:
        h = -float(state[2])
        if self._s_baro > 0.0:
            h += self._s_baro * self._n_baro.take(1)[0]
        amsl = self.home.alt + h
        return BaroSample(t, h, pressure_from_altitude(amsl), temperature_from_altitude(amsl))

    def _sample_gps(self, t, state) -> GpsSample:
        n, e, d = float(state[0]), float(state[1]), float(state[2])
        vn, ve, vd = float(state[3]), float(state[4]), float(state[5])
        sp, sv = self._s_gps_p, self._s_gps_v
        if sp > 0.0 or sv > 0.0:
            z = self._n_gps.take(6)
            fp, fv = self._x_gps_p or _ONE3, self._x_gps_v or _ONE3
            n, e, d = n + sp * fp[0] * z[0], e + sp * fp[1] * z[1], d + sp * fp[2] * z[2]
            vn, ve, vd = vn + sv * fv[0] * z[3], ve + sv * fv[1] * z[4], vd + sv * fv[2] * z[5]
        h = self.home
        lat, lon, alt = ned_to_geodetic(n, e, d, h.lat, h.lon, h.alt)
        return GpsSample(t, t + self.params.gps_delay, lat, lon, alt, (vn, ve, vd))
