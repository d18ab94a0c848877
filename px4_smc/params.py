"""The paper's parameter tables as frozen dataclasses (no I/O here).

Each field carries its unit and the bounds the loader (:mod:`px4_smc.config`)
enforces, in ``field(metadata=...)``; the YAML files in ``configs/`` hold the
values, each with the table it comes from.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field
from typing import Any, Literal

__all__ = ["EstimatorParams", 
    "quantity",
    "VehicleParams",
    "SensorParams",
    "MagneticField",
    "WindParams",
    "HomeParams",
    "SimulationParams",
    "Config",
]


def quantity(
    unit: str,
    *,
    ge: float | None = None,
    gt: float | None = None,
    le: float | None = None,
    default: Any = MISSING,
    doc: str = "",
) -> Any:
    """A dataclass field with its unit and the bounds the loader checks.

    Parameters
    ----------
    unit : str
        Unit of the value, e.g. ``"kg"``; ``"-"`` for dimensionless.
    ge, gt, le : float, optional
        Inclusive lower, exclusive lower and inclusive upper bound.
    default : optional
        Default value; without one the key is required in YAML.
    doc : str
        What the value is (shown by ``px4-smc config show``).
    """
    meta = {"unit": unit, "ge": ge, "gt": gt, "le": le, "doc": doc}
    if default is MISSING:
        return field(metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class VehicleParams:
    """Table 5: the quadrotor of eq. (1)-(5)."""

    mass: float = quantity("kg", gt=0.0, doc="m, vehicle mass")
    arm_length: float = quantity("m", gt=0.0, doc="l, centre to propeller")
    Jx: float = quantity("kg m^2", gt=0.0, doc="roll moment of inertia")
    Jy: float = quantity("kg m^2", gt=0.0, doc="pitch moment of inertia")
    Jz: float = quantity("kg m^2", gt=0.0, doc="yaw moment of inertia")
    K1: float = quantity("N/(m/s)^2", ge=0.0, doc="translational drag, F = -K1 v|v|")
    K2: float = quantity("N m/(rad/s)^2", ge=0.0, doc="rotational drag, M = -K2 w|w|")
    T_max: float = quantity("N", gt=0.0, doc="full thrust of one motor")
    Q_max: float = quantity("N m", gt=0.0, doc="anti-torque of one motor at full thrust")
    pwm_max: float = quantity("us", gt=0.0, doc="PWM at full thrust")
    pwm_min: float = quantity("us", ge=0.0, doc="PWM at zero thrust")

    def __post_init__(self) -> None:
        if not self.pwm_max > self.pwm_min:
            raise ValueError("pwm_max: expected a value greater than pwm_min")


@dataclass(frozen=True)
class SensorParams:
    """Table 1: sensor noise and GPS timing, plus rates and options beyond the paper."""

    gps_interval: float = quantity("s", gt=0.0, doc="GPS_I, time between GPS samples")
    gps_delay: float = quantity("s", ge=0.0, doc="GPS_D, age of a GPS sample when it arrives")
    gps_start: float = quantity("s", ge=0.0, doc="GPS_S, time of the first fix")
    accel_noise: float = quantity("m/s^2", ge=0.0, doc="ACC_N, white-noise std per axis")
    gyro_noise: float = quantity("rad/s", ge=0.0, doc="GYO_N, white-noise std per axis")
    mag_noise: float = quantity("Gauss", ge=0.0, doc="MAG_N, white-noise std per axis")
    baro_noise: float = quantity("m", ge=0.0, doc="PRS_N, pressure-altitude noise std")
    gps_pos_noise: float = quantity("m", ge=0.0, default=0.0,
                                    doc="GPS position noise std (not in Table 1)")
    gps_vel_noise: float = quantity("m/s", ge=0.0, default=0.0,
                                    doc="GPS velocity noise std (not in Table 1)")
    imu_rate: float = quantity("Hz", gt=0.0, default=250.0, doc="IMU rate (and the magnetometer's, mag_rate 0)")
    mag_rate: float = quantity("Hz", ge=0.0, default=0.0,
                               doc="magnetometer rate, sampled with the IMU sample due then; 0: every IMU sample")
    baro_rate: float = quantity("Hz", gt=0.0, default=50.0, doc="barometer rate")
    accel_bias: float = quantity("m/s^2", ge=0.0, default=0.0,
                                 doc="std of a constant accelerometer bias drawn at start")
    gyro_bias: float = quantity("rad/s", ge=0.0, default=0.0,
                                doc="std of a constant gyro bias drawn at start")
    gyro_bias_walk: float = quantity("rad/s/sqrt(s)", ge=0.0, default=0.0,
                                     doc="gyro bias random walk")
    accel_bias_walk: float = quantity("m/s^2/sqrt(s)", ge=0.0, default=0.0,
                                      doc="accelerometer bias random walk")
    # Per-axis shape of the white noise (beyond the paper, whose noise is the same on every axis):
    # axis i's std is the scalar above times factor i, so scaling the scalar (a campaign's noise
    # factor, the fake vehicle's SIM_*_N parameters) scales every axis. Body FRD for the IMU and the
    # magnetometer, NED for the GPS. PX4 SIH's simulators differ per axis (configs/px4_sensors/sih.yaml).
    accel_noise_axes: tuple[float, float, float] = quantity(
        "-", ge=0.0, default=(1.0, 1.0, 1.0), doc="accelerometer noise factor per body axis (x, y, z)")
    gyro_noise_axes: tuple[float, float, float] = quantity(
        "-", ge=0.0, default=(1.0, 1.0, 1.0), doc="gyro noise factor per body axis (x, y, z)")
    mag_noise_axes: tuple[float, float, float] = quantity(
        "-", ge=0.0, default=(1.0, 1.0, 1.0), doc="magnetometer noise factor per body axis (x, y, z)")
    gps_pos_noise_axes: tuple[float, float, float] = quantity(
        "-", ge=0.0, default=(1.0, 1.0, 1.0), doc="GPS position noise factor per axis (N, E, D)")
    gps_vel_noise_axes: tuple[float, float, float] = quantity(
        "-", ge=0.0, default=(1.0, 1.0, 1.0), doc="GPS velocity noise factor per axis (N, E, D)")

    @property
    def isotropic(self) -> bool:
        """True when every noise is the same on each axis (all ``*_axes`` factors 1)."""
        return all(getattr(self, f"{n}_noise_axes") == (1.0, 1.0, 1.0)
                   for n in ("accel", "gyro", "mag", "gps_pos", "gps_vel"))


@dataclass(frozen=True)
class MagneticField:
    """Table 2: the Earth's field at home, NED components."""

    north: float = quantity("Gauss", doc="N component")
    east: float = quantity("Gauss", doc="E component")
    down: float = quantity("Gauss", doc="D component")
    inclination: float = quantity("deg", ge=-90.0, le=90.0, doc="Incl, dip below horizontal")
    declination: float = quantity("deg", ge=-180.0, le=180.0, doc="Decl, east of true north")
    horizontal_intensity: float = quantity("Oe", ge=0.0, doc="H-Magn")
    total_intensity: float = quantity("Gauss", ge=0.0, doc="T-Magn")

    def vector_ned(self) -> tuple[float, float, float]:
        """The field as an NED vector (Gauss), from its N/E/D components."""
        return (self.north, self.east, self.down)


@dataclass(frozen=True)
class WindParams:
    """Table 3: the steady wind and its random deviation, NED (m/s)."""

    north: float = quantity("m/s", doc="N-SET")
    east: float = quantity("m/s", doc="E-SET")
    down: float = quantity("m/s", doc="D-SET")
    north_dev: float = quantity("m/s", ge=0.0, doc="N-DEV, std of the gust")
    east_dev: float = quantity("m/s", ge=0.0, doc="E-DEV, std of the gust")
    down_dev: float = quantity("m/s", ge=0.0, doc="D-DEV, std of the gust")
    gust_time_constant: float = quantity("s", gt=0.0, default=1.0,
                                         doc="correlation time of the gust (not in Table 3)")


@dataclass(frozen=True)
class HomeParams:
    """Table 4: home position and gravity."""

    lat: float = quantity("deg", ge=-90.0, le=90.0, doc="LAT")
    lon: float = quantity("deg", ge=-180.0, le=180.0, doc="LON")
    alt: float = quantity("m", doc="ALT, above mean sea level")
    init_north: float = quantity("m", doc="INIT-N, start position")
    init_east: float = quantity("m", doc="INIT-E, start position")
    init_down: float = quantity("m", doc="INIT-D, start position")
    gravity: float = quantity("m/s^2", gt=0.0, doc="Grav")


@dataclass(frozen=True)
class SimulationParams:
    """How the in-process simulation runs (not a paper table)."""

    physics_rate: float = quantity("Hz", gt=0.0, default=1000.0, doc="RK4 step rate")
    control_rate: float = quantity("Hz", gt=0.0, default=250.0, doc="controller rate")
    estimator: Literal["truth", "ekf"] = field(
        default="truth", metadata={"unit": "-", "doc": "what the controller sees"})
    seed: int = field(default=0, metadata={"unit": "-", "ge": 0, "doc": "noise seed"})
    noise: bool = field(default=True, metadata={"unit": "-", "doc": "sensor noise on"})


@dataclass(frozen=True)
class Config:
    """The resolved configuration: one section per table, plus the simulation.

    ``vehicle`` is what the laws believe (Table 5 by default: their model, from which section 2.2
    derives the dependent gains); :attr:`plant` is what flies, ``vehicle`` with
    ``plant_overrides`` (``--set plant.mass=1.0``: a vehicle 25 % heavier than the law thinks).
    """

    vehicle: VehicleParams
    sensors: SensorParams
    magnetic_field: MagneticField
    wind: WindParams
    home: HomeParams
    simulation: SimulationParams = field(default_factory=SimulationParams)
    plant_overrides: tuple[tuple[str, float], ...] = ()

    @property
    def plant(self) -> VehicleParams:
        """The vehicle that flies: ``vehicle`` with ``plant_overrides`` applied."""
        if not self.plant_overrides:
            return self.vehicle
        from dataclasses import replace

        return replace(self.vehicle, **dict(self.plant_overrides))


def is_finite_number(value: object) -> bool:
    """True for an int or float (not bool) that is finite."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


# --------------------------------------------------------------------------- the estimator's tuning
# (not a paper table: the paper used PX4's EKF2 defaults). Here, beside SensorParams, so that the model's
# PX4 sensor files (model.px4_airframe) validate it without importing the estimator; px4_smc.estimation.params
# re-exports it.


@dataclass(frozen=True)
class EstimatorParams:
    """How the estimator fuses the sensors.

    Every field has a unit and bounds in its metadata, so the loader of
    :mod:`px4_smc.config` can read it from YAML if a section is added.
    """

    delay_compensation: bool = field(
        default=True, metadata={"unit": "-", "doc": "fuse each sample at its time of measurement "
                                "(delayed horizon); false: fuse GPS as if measured on arrival"})
    horizon_delay: float | None = quantity(
        "s", ge=0.0, default=None,
        doc="fusion horizon behind the newest IMU sample; None: the GPS delay of Table 1")
    accel_noise: float = quantity("m/s^2", gt=0.0, default=0.05, doc="accelerometer noise per sample")
    gyro_noise: float = quantity("rad/s", gt=0.0, default=0.01, doc="gyro noise per sample")
    mag_noise: float = quantity("Gauss", gt=0.0, default=0.005, doc="magnetometer noise per axis")
    baro_noise: float = quantity("m", gt=0.0, default=0.1, doc="barometer altitude noise")
    gps_pos_noise: float = quantity("m", gt=0.0, default=0.1, doc="GPS position noise per axis")
    gps_hgt_noise: float = quantity("m", ge=0.0, default=0.0,
                                    doc="GPS vertical position noise (EKF2: max(epv, 1.5 EKF2_GPS_P_NOISE)); "
                                        "0: gps_pos_noise")
    gps_vel_noise: float = quantity("m/s", gt=0.0, default=0.05, doc="GPS velocity noise per axis")
    estimate_biases: bool = field(
        default=True, metadata={"unit": "-", "doc": "estimate gyro and accelerometer biases"})
    gyro_bias_init: float = quantity("rad/s", ge=0.0, default=0.003, doc="initial gyro bias std")
    accel_bias_init: float = quantity("m/s^2", ge=0.0, default=0.03, doc="initial accel bias std")
    gyro_bias_walk: float = quantity("rad/s/sqrt(s)", ge=0.0, default=1e-5, doc="gyro bias random walk")
    accel_bias_walk: float = quantity("m/s^2/sqrt(s)", ge=0.0, default=1e-4,
                                      doc="accelerometer bias random walk")
    init_pos_std: float = quantity("m", gt=0.0, default=0.1, doc="initial position std")
    init_vel_std: float = quantity("m/s", gt=0.0, default=0.1, doc="initial velocity std")
    init_tilt_std: float = quantity("rad", gt=0.0, default=math.radians(1.0), doc="initial roll/pitch std")
    init_yaw_std: float = quantity("rad", gt=0.0, default=math.radians(3.0), doc="initial yaw std")
    rate_cutoff: float = quantity("Hz", ge=0.0, default=30.0,
                                  doc="first-order low-pass on the output rates (0: off)")
    innovation_gate: float = quantity("-", ge=0.0, default=0.0,
                                      doc="reject innovations beyond this many sigma (0: off)")
    output_tau_pos: float = quantity(
        "s", ge=0.0, default=0.0,
        doc="the reported position integrates the reported velocity and is pulled to the filter's "
            "position with this time constant, as EKF2's output predictor (EKF2_TAU_POS); 0: the "
            "filter's position as it is (each fix's correction at once)")
    output_tau_vel: float = quantity(
        "s", ge=0.0, default=0.0,
        doc="> 0: EKF2's output predictor instead (EstimationChain, Ekf2Output): the reported velocity and "
            "position integrate the IMU and are pulled to the filter's by a PD+I with this (EKF2_TAU_VEL) and "
            "output_tau_pos (EKF2_TAU_POS) as time constants, at every 10 ms filter update")

    @classmethod
    def from_sensors(cls, sensors: SensorParams, **overrides) -> "EstimatorParams":
        """The filter's noise model taken from Table 1.

        Parameters
        ----------
        sensors : SensorParams
            Table 1; zero figures (GPS noise, biases) keep this class's defaults
            as floors, since a Kalman filter cannot trust a measurement infinitely.
        **overrides
            Any field, e.g. ``delay_compensation=False``.

        Returns
        -------
        EstimatorParams
        """
        d = cls()
        kw = dict(
            accel_noise=max(sensors.accel_noise, 1e-3),
            gyro_noise=max(sensors.gyro_noise, 1e-4),
            mag_noise=max(sensors.mag_noise, 1e-4),
            baro_noise=max(sensors.baro_noise, 1e-3),
            gps_pos_noise=max(sensors.gps_pos_noise, d.gps_pos_noise),
            gps_vel_noise=max(sensors.gps_vel_noise, d.gps_vel_noise),
            gyro_bias_init=max(sensors.gyro_bias, d.gyro_bias_init),
            accel_bias_init=max(sensors.accel_bias, d.accel_bias_init),
            gyro_bias_walk=max(sensors.gyro_bias_walk, d.gyro_bias_walk),
            accel_bias_walk=max(sensors.accel_bias_walk, d.accel_bias_walk),
        )
        kw.update(overrides)
        return cls(**kw)
