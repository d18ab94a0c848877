"""Tuning of the estimator (not a paper table: the paper used PX4's EKF2 defaults).

The noise figures are what the filter *assumes*; by default they are Table 1's
(:meth:`EstimatorParams.from_sensors`), with floors where Table 1 gives zero.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..params import SensorParams, quantity

__all__ = ["EstimatorParams"]


@dataclass(frozen=True)
class EstimatorParams:
    """How the estimator fuses the sensors.

    Every field has a unit and bounds in its metadata, so the loader of
    :mod:`px4_smc.config` can read it from YAML if a section is added.
    """

    delay_compensation: bool = dataclasses.field(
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
    gps_vel_noise: float = quantity("m/s", gt=0.0, default=0.05, doc="GPS velocity noise per axis")
    estimate_biases: bool = dataclasses.field(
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
