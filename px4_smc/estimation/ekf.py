"""The error-state EKF that runs at the fusion time horizon.

Nominal state: attitude quaternion q (body FRD -> NED), velocity v and position
p (NED, m/s and m), gyro bias b_g (rad/s) and accelerometer bias b_a (m/s^2).
Error state (15): ``[dp, dv, dtheta, db_g, db_a]`` with the attitude error
``dtheta`` in the NED frame, ``R_true = Exp(dtheta) R``, as EKF2 since 2022.

Prediction is strapdown integration of the IMU samples (trapezoidal between
consecutive samples); the accelerometer is an input, not a measurement, so a
manoeuvre does not bias the attitude. Corrections are sequential scalar Kalman
updates: GPS position and velocity, barometric height, and the three axes of
the magnetometer against the Table 2 field (which the filter knows; EKF2
estimates it). Tilt is observed through the GPS velocity and the
magnetometer's vertical component, heading through the magnetometer.
"""

from __future__ import annotations

import numpy as np

from ..frames import (
    dcm_apply,
    quat_from_rotvec,
    quat_mul,
    quat_normalise,
    quat_to_dcm,
    skew,
)
from .params import EstimatorParams

__all__ = ["N_ERR", "strapdown", "ErrorStateEkf"]

#: Size of the error state.
N_ERR = 15
_P, _V, _TH, _BG, _BA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15)
_PV = slice(0, 6)
_EYE3 = np.eye(3)


def strapdown(q, v, p, w0, w1, f0, f1, dt: float, gravity: float):
    """One strapdown step between two IMU samples (trapezoidal rule).

    Parameters
    ----------
    q : tuple of 4 float
        Attitude at the first sample (w, x, y, z), body -> NED.
    v, p : tuple of 3 float
        Velocity (m/s) and position (m), NED, at the first sample.
    w0, w1 : tuple of 3 float
        Bias-corrected body rates at the two samples (rad/s).
    f0, f1 : tuple of 3 float
        Bias-corrected specific force at the two samples, body (m/s^2).
    dt : float
        Time between the samples (s).
    gravity : float
        g (m/s^2), positive down.

    Returns
    -------
    q1, v1, p1 : tuple
        State at the second sample.
    a_f : tuple of 3 float
        Mean specific force over the step, NED (m/s^2).
    R1 : tuple of 9 float
        Rotation matrix of ``q1`` (row-major).
    """
    h = 0.5 * dt
    dq = quat_from_rotvec((w0[0] + w1[0]) * h, (w0[1] + w1[1]) * h, (w0[2] + w1[2]) * h)
    q1 = quat_normalise(quat_mul(q, dq))
    R0, R1 = quat_to_dcm(q), quat_to_dcm(q1)
    a0, a1 = dcm_apply(R0, f0), dcm_apply(R1, f1)
    af = (0.5 * (a0[0] + a1[0]), 0.5 * (a0[1] + a1[1]), 0.5 * (a0[2] + a1[2]))
    ax, ay, az = af[0], af[1], af[2] + gravity
    v1 = (v[0] + ax * dt, v[1] + ay * dt, v[2] + az * dt)
    p1 = (p[0] + (v[0] + 0.5 * ax * dt) * dt,
          p[1] + (v[1] + 0.5 * ay * dt) * dt,
          p[2] + (v[2] + 0.5 * az * dt) * dt)
    return q1, v1, p1, af, R1


class ErrorStateEkf:
    """Error-state EKF of attitude, velocity, position and IMU biases.

    Parameters
    ----------
    params : EstimatorParams
        Noise model and initial uncertainty.
    gravity : float
        g (m/s^2).
    field_ned : tuple of 3 float
        The Earth's field at home, NED (Gauss), Table 2.

    Notes
    -----
    Not thread-safe; one instance per vehicle. :meth:`reset` must be called
    before :meth:`predict`.
    """

    def __init__(self, params: EstimatorParams, gravity: float, field_ned):
        self.params, self.g = params, float(gravity)
        self.m_ned = tuple(float(c) for c in field_ned)
        self._skew_m = skew(self.m_ned)
        self.t = 0.0
        self.q = (1.0, 0.0, 0.0, 0.0)
        self.v = (0.0, 0.0, 0.0)
        self.p = (0.0, 0.0, 0.0)
        self.bg = (0.0, 0.0, 0.0)
        self.ba = (0.0, 0.0, 0.0)
        self.P = np.zeros((N_ERR, N_ERR))
        self._prev_w = (0.0, 0.0, 0.0)
        self._prev_f = (0.0, 0.0, -self.g)
        self._F = np.eye(N_ERR)
        blk = lambda r0, c0: [(r0 + i) * N_ERR + c0 + j for i in range(3) for j in range(3)]
        self._f_idx = np.array([0 * N_ERR + 3, 1 * N_ERR + 4, 2 * N_ERR + 5]
                               + blk(3, 6) + blk(3, 12) + blk(6, 9))
        pr = params
        bias = 1.0 if pr.estimate_biases else 0.0
        # per-step process noise: (std * dt)^2 on velocity/attitude, walk^2 * dt on biases
        self._q_sq = np.zeros(N_ERR)
        self._q_sq[_V] = pr.accel_noise ** 2
        self._q_sq[_TH] = pr.gyro_noise ** 2
        self._q_lin = np.zeros(N_ERR)
        self._q_lin[_BG] = bias * pr.gyro_bias_walk ** 2
        self._q_lin[_BA] = bias * pr.accel_bias_walk ** 2
        self.rejected = 0

    # ---- set-up ------------------------------------------------------------------------

    def reset(self, t: float, q, v, p, w, f) -> None:
        """Start the filter.

        Parameters
        ----------
        t : float
            Time of the state (s): that of the IMU sample ``w, f``.
        q : tuple of 4 float
            Attitude (w, x, y, z), body -> NED.
        v, p : tuple of 3 float
            Velocity (m/s) and position (m), NED.
        w, f : tuple of 3 float
            The raw IMU sample at ``t`` (rad/s, m/s^2), the start of the next step.
        """
        pr = self.params
        self.t = float(t)
        self.q = quat_normalise(tuple(float(c) for c in q))
        self.v = tuple(float(c) for c in v)
        self.p = tuple(float(c) for c in p)
        self.bg = self.ba = (0.0, 0.0, 0.0)
        self._prev_w, self._prev_f = tuple(w), tuple(f)
        bias = 1.0 if pr.estimate_biases else 0.0
        d = np.zeros(N_ERR)
        d[_P] = pr.init_pos_std ** 2
        d[_V] = pr.init_vel_std ** 2
        d[6:8] = pr.init_tilt_std ** 2
        d[8] = pr.init_yaw_std ** 2
        d[_BG] = bias * pr.gyro_bias_init ** 2
        d[_BA] = bias * pr.accel_bias_init ** 2
        self.P = np.diag(d)

    # ---- prediction --------------------------------------------------------------------

    def predict(self, t: float, w, f) -> None:
        """Propagate to the IMU sample at ``t`` (s) with its rates ``w`` (rad/s) and
        specific force ``f`` (m/s^2), both raw body FRD."""
        dt = t - self.t
        if dt <= 0.0:
            self._prev_w, self._prev_f = tuple(w), tuple(f)
            return
        bg, ba = self.bg, self.ba
        w0 = (self._prev_w[0] - bg[0], self._prev_w[1] - bg[1], self._prev_w[2] - bg[2])
        w1 = (w[0] - bg[0], w[1] - bg[1], w[2] - bg[2])
        f0 = (self._prev_f[0] - ba[0], self._prev_f[1] - ba[1], self._prev_f[2] - ba[2])
        f1 = (f[0] - ba[0], f[1] - ba[1], f[2] - ba[2])
        self.q, self.v, self.p, af, R = strapdown(self.q, self.v, self.p, w0, w1, f0, f1, dt, self.g)
        self.t, self._prev_w, self._prev_f = float(t), tuple(w), tuple(f)

        ax, ay, az = af[0] * dt, af[1] * dt, af[2] * dt
        r = [-c * dt for c in R]
        # F = I + A dt: dp/dv = I dt, d(dv)/d(dtheta) = -[a_f]x dt, d(dv)/d(db_a) = -R dt,
        # d(dtheta)/d(db_g) = -R dt (written with one indexed store)
        self._F.flat[self._f_idx] = [dt, dt, dt, 0.0, az, -ay, -az, 0.0, ax, ay, -ax, 0.0, *r, *r]
        F = self._F
        P = F @ self.P @ F.T
        P.flat[::N_ERR + 1] += self._q_sq * (dt * dt) + self._q_lin * dt
        self.P = P

    # ---- corrections -------------------------------------------------------------------

    def _update(self, sl: slice, H: np.ndarray, innov, r: float) -> bool:
        """Kalman update with a measurement that depends on the states ``sl`` only.

        Parameters
        ----------
        sl : slice
            The error-state indices the measurement depends on.
        H : numpy.ndarray, shape (m, len(sl))
            Its Jacobian with respect to those states.
        innov : sequence of m float
            Measurement minus prediction.
        r : float
            Measurement noise variance of each component (unit^2).

        Returns
        -------
        bool
            False when the innovation test rejected it (nothing changed).
        """
        P = self.P
        PHt = P[:, sl] @ H.T
        S = H @ PHt[sl]
        m = S.shape[0]
        S.flat[::m + 1] += r
        e = np.asarray(innov, dtype=float)
        gate = self.params.innovation_gate
        if gate > 0.0 and np.any(e * e > gate * gate * np.diag(S)):
            self.rejected += 1
            return False
        K = PHt @ _inv_sym(S)
        P -= K @ PHt.T
        self._inject(K @ e)
        return True

    def _update1(self, i: int, c: float, innov: float, r: float) -> bool:
        """Scalar update for a measurement ``c * x[i]`` (one state)."""
        P = self.P
        ph = P[:, i] * c
        s = ph[i] * c + r
        gate = self.params.innovation_gate
        if gate > 0.0 and innov * innov > gate * gate * s:
            self.rejected += 1
            return False
        k = ph / s
        P -= k[:, None] * ph
        self._inject(k * innov)
        return True

    def _inject(self, dx: np.ndarray) -> None:
        """Move an error-state correction into the nominal state (the error resets to zero)."""
        d = dx.tolist()
        self.p = (self.p[0] + d[0], self.p[1] + d[1], self.p[2] + d[2])
        self.v = (self.v[0] + d[3], self.v[1] + d[4], self.v[2] + d[5])
        self.q = quat_normalise(quat_mul(quat_from_rotvec(d[6], d[7], d[8]), self.q))
        if self.params.estimate_biases:
            self.bg = (self.bg[0] + d[9], self.bg[1] + d[10], self.bg[2] + d[11])
            self.ba = (self.ba[0] + d[12], self.ba[1] + d[13], self.ba[2] + d[14])
        P = self.P
        self.P = 0.5 * (P + P.T)

    def fuse_gps(self, pos_ned, vel_ned, age: float) -> None:
        """Fuse a GPS fix measured ``age`` seconds before the filter's time.

        Parameters
        ----------
        pos_ned : tuple of 3 float
            Position from the fix, local NED (m).
        vel_ned : tuple of 3 float
            Velocity from the fix, NED (m/s).
        age : float
            ``self.t - t_measurement`` (s), small and >= 0 on the delayed horizon
            (the fix is moved to the filter's time with the estimated velocity).
        """
        pr = self.params
        p, v = self.p, self.v
        innov = [pos_ned[i] - (p[i] - v[i] * age) for i in range(3)]
        self._update(_PV, np.hstack((_EYE3, -age * _EYE3)), innov, pr.gps_pos_noise ** 2)
        v = self.v
        self._update(_V, _EYE3, [vel_ned[i] - v[i] for i in range(3)], pr.gps_vel_noise ** 2)

    def fuse_baro(self, altitude: float) -> None:
        """Fuse a barometric height above home, positive up (m)."""
        self._update1(2, -1.0, altitude + self.p[2], self.params.baro_noise ** 2)

    def fuse_mag(self, field_body) -> None:
        """Fuse a magnetometer sample, body FRD (Gauss), against the Table 2 field."""
        R = quat_to_dcm(self.q)
        Rt = (R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8])
        pred = dcm_apply(Rt, self.m_ned)  # R^T m
        Hth = np.array(Rt).reshape(3, 3) @ self._skew_m  # d(R^T m)/d(dtheta), R_true = Exp(dtheta) R
        innov = [float(field_body[i]) - pred[i] for i in range(3)]
        self._update(_TH, Hth, innov, self.params.mag_noise ** 2)

    # ---- read-out ----------------------------------------------------------------------

    def std(self) -> np.ndarray:
        """1-sigma of the error state ``[dp, dv, dtheta, db_g, db_a]`` (m, m/s, rad, rad/s, m/s^2)."""
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))

    def body_rates(self, w) -> tuple[float, float, float]:
        """Bias-corrected body rates (rad/s) of a raw gyro sample ``w``."""
        return (w[0] - self.bg[0], w[1] - self.bg[1], w[2] - self.bg[2])



def _inv_sym(S: np.ndarray) -> np.ndarray:
    """Inverse of a small symmetric positive-definite matrix (3x3 in closed form)."""
    if S.shape[0] != 3:
        return np.linalg.inv(S)
    (a, b, c), (_, d, e), (_, _, f) = S.tolist()
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * A + b * B + c * C
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    return np.array(((A, B, C), (B, D, E), (C, E, F))) / det
