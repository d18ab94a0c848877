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

The arithmetic is written once, as kernels over three float arrays (``x`` the
nominal state, ``P`` the 15 x 15 covariance, ``k`` the constants; layouts
below) that numba compiles when it is installed (:mod:`px4_smc.jit`); the
estimator's per-IMU-sample kernel (:func:`px4_smc.estimation.estimator.estimator_imu`)
calls them inside one compiled call. :class:`ErrorStateEkf` is the readable
API over the same arrays.
"""

from __future__ import annotations


import numpy as np

from ..frames import (
    dcm_apply,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_normalise,
    quat_to_dcm,
    quat_to_euler,
)
from ..jit import compiled, kernel
from .params import EstimatorParams

__all__ = [
    "N_ERR",
    "strapdown",
    "ErrorStateEkf",
    "ekf_arrays",
    "ekf_reset",
    "ekf_predict",
    "ekf_update",
    "ekf_update1",
    "ekf_inject",
    "ekf_fuse_gps",
    "ekf_fuse_baro",
    "ekf_fuse_mag",
]

#: Size of the error state.
N_ERR = 15
# error-state offsets: position, velocity, attitude, gyro bias, accelerometer bias
E_P, E_V, E_TH, E_BG, E_BA = 0, 3, 6, 9, 12

# x, the nominal state: time (s), q (w, x, y, z), v (m/s), p (m), b_g (rad/s), b_a (m/s^2),
# the previous raw IMU sample (rad/s, m/s^2), and the count of rejected innovations
X_T, X_Q, X_V, X_P, X_BG, X_BA, X_PW, X_PF, X_REJ = 0, 1, 5, 8, 11, 14, 17, 20, 23
X_SIZE = 24
# k, the constants: g (m/s^2), the Table 2 field NED (Gauss), the innovation gate (sigma),
# 1 when the biases are estimated, the measurement variances (GPS position m^2, GPS velocity
# (m/s)^2, baro m^2, mag Gauss^2), the per-step process noise (squared std, times dt^2; walk^2,
# times dt) and the initial variance of each error state
K_G, K_M, K_GATE, K_BIAS, K_RGP, K_RGV, K_RBARO, K_RMAG, K_QSQ, K_QLIN, K_INIT = 0, 1, 4, 5, 6, 7, 8, 9, 10, 25, 40
K_RGPV = 55  # the GPS vertical position's variance (m^2)
K_SIZE = 56

for _fn in (dcm_apply, quat_from_rotvec, quat_mul, quat_normalise, quat_to_dcm, quat_conj, quat_to_euler):
    kernel(_fn)  # the frames' tuple helpers the kernels below reach (they stay the same functions)


@kernel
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


# ---- the kernels ----------------------------------------------------------------------


@kernel
def _vec3(a, i):
    return (a[i], a[i + 1], a[i + 2])


@kernel
def _quat(a, i):
    return (a[i], a[i + 1], a[i + 2], a[i + 3])


@kernel
def _put(a, i, vals):
    for j in range(len(vals)):
        a[i + j] = vals[j]


@kernel
def ekf_reset(x, P, k, t, q, v, p, w, f):
    """Start the filter at the IMU sample ``w, f`` of time ``t`` (s) from ``q, v, p``
    (see :meth:`ErrorStateEkf.reset`); the count of rejections is kept."""
    x[X_T] = t
    _put(x, X_Q, quat_normalise(q))
    _put(x, X_V, v)
    _put(x, X_P, p)
    for j in range(6):
        x[X_BG + j] = 0.0
    _put(x, X_PW, w)
    _put(x, X_PF, f)
    P[:, :] = 0.0
    for j in range(N_ERR):
        P[j, j] = k[K_INIT + j]


@kernel
def ekf_predict(x, P, k, t, w, f):
    """Propagate to the IMU sample at ``t`` (s) with its raw rates ``w`` (rad/s) and
    specific force ``f`` (m/s^2), body FRD (tuples of 3 float)."""
    dt = t - x[X_T]
    if dt <= 0.0:
        _put(x, X_PW, w)
        _put(x, X_PF, f)
        return
    bg, ba, pw, pf = _vec3(x, X_BG), _vec3(x, X_BA), _vec3(x, X_PW), _vec3(x, X_PF)
    w0 = (pw[0] - bg[0], pw[1] - bg[1], pw[2] - bg[2])
    w1 = (w[0] - bg[0], w[1] - bg[1], w[2] - bg[2])
    f0 = (pf[0] - ba[0], pf[1] - ba[1], pf[2] - ba[2])
    f1 = (f[0] - ba[0], f[1] - ba[1], f[2] - ba[2])
    q, v, p, af, R = strapdown(_quat(x, X_Q), _vec3(x, X_V), _vec3(x, X_P), w0, w1, f0, f1, dt, k[K_G])
    _put(x, X_Q, q)
    _put(x, X_V, v)
    _put(x, X_P, p)
    x[X_T] = t
    _put(x, X_PW, w)
    _put(x, X_PF, f)
    # P <- F P F^T + Q with F = I + A dt: dp/dv = I dt, d(dv)/d(dtheta) = -[a_f]x dt,
    # d(dv)/d(db_a) = -R dt, d(dtheta)/d(db_g) = -R dt. A is sparse, and the blocks of rows
    # (then columns) 0-2, 3-5, 6-8 read only rows 3-5, 6-8 + 12-14, 9-11 of what they
    # update, so both products are done in place in that order.
    ax, ay, az = af[0] * dt, af[1] * dt, af[2] * dt
    sk = (0.0, az, -ay, -az, 0.0, ax, ay, -ax, 0.0)  # -[a_f dt]x, row-major
    n = N_ERR
    for c in range(n):  # F P, rows
        for i in range(3):
            P[E_P + i, c] += dt * P[E_V + i, c]
        for i in range(3):
            s = P[E_V + i, c]
            for j in range(3):
                s += sk[3 * i + j] * P[E_TH + j, c] - R[3 * i + j] * dt * P[E_BA + j, c]
            P[E_V + i, c] = s
        for i in range(3):
            s = P[E_TH + i, c]
            for j in range(3):
                s -= R[3 * i + j] * dt * P[E_BG + j, c]
            P[E_TH + i, c] = s
    for r in range(n):  # (F P) F^T, columns
        for i in range(3):
            P[r, E_P + i] += dt * P[r, E_V + i]
        for i in range(3):
            s = P[r, E_V + i]
            for j in range(3):
                s += sk[3 * i + j] * P[r, E_TH + j] - R[3 * i + j] * dt * P[r, E_BA + j]
            P[r, E_V + i] = s
        for i in range(3):
            s = P[r, E_TH + i]
            for j in range(3):
                s -= R[3 * i + j] * dt * P[r, E_BG + j]
            P[r, E_TH + i] = s
    for j in range(n):
        P[j, j] += k[K_QSQ + j] * (dt * dt) + k[K_QLIN + j] * dt


@kernel
def ekf_inject(x, P, k, dx):
    """Move an error-state correction ``dx`` (15) into the nominal state (the error resets
    to zero) and re-symmetrise ``P``."""
    for j in range(3):
        x[X_P + j] += dx[E_P + j]
        x[X_V + j] += dx[E_V + j]
    _put(x, X_Q, quat_normalise(quat_mul(quat_from_rotvec(dx[E_TH], dx[E_TH + 1], dx[E_TH + 2]),
                                         _quat(x, X_Q))))
    if k[K_BIAS] != 0.0:
        for j in range(3):
            x[X_BG + j] += dx[E_BG + j]
            x[X_BA + j] += dx[E_BA + j]
    for i in range(N_ERR):
        for j in range(i + 1, N_ERR):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s


@kernel
def _inv_sym(S):
    """Inverse of a 1x1 or 3x3 symmetric positive-definite matrix (closed form)."""
    m = S.shape[0]
    out = np.empty((m, m))
    if m == 1:
        out[0, 0] = 1.0 / S[0, 0]
        return out
    if m != 3:
        raise ValueError("ekf_update: measurements of 1 or 3 components only")
    a, b, c, d, e, f = S[0, 0], S[0, 1], S[0, 2], S[1, 1], S[1, 2], S[2, 2]
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * A + b * B + c * C
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    out[0, 0], out[0, 1], out[0, 2] = A / det, B / det, C / det
    out[1, 0], out[1, 1], out[1, 2] = B / det, D / det, E / det
    out[2, 0], out[2, 1], out[2, 2] = C / det, E / det, F / det
    return out


@kernel
def ekf_update(x, P, k, i0, H, innov, r):
    """Kalman update with a measurement that depends on the error states ``i0 .. i0 + w - 1`` only.

    Parameters
    ----------
    x, P, k : numpy.ndarray
        The filter (module layouts).
    i0 : int
        First error-state index the measurement depends on.
    H : numpy.ndarray, shape (m, w)
        Its Jacobian with respect to those states (m = 1 or 3).
    innov : numpy.ndarray, shape (m,)
        Measurement minus prediction.
    r : float
        Measurement noise variance of each component (unit^2).

    Returns
    -------
    bool
        False when the innovation test rejected it (nothing changed but the count).
    """
    n = N_ERR
    m, w = H.shape
    PHt = np.empty((n, m))
    for a in range(n):
        for b in range(m):
            s = 0.0
            for c in range(w):
                s += P[a, i0 + c] * H[b, c]
            PHt[a, b] = s
    S = np.empty((m, m))
    for a in range(m):
        for b in range(m):
            s = 0.0
            for c in range(w):
                s += H[a, c] * PHt[i0 + c, b]
            S[a, b] = s
        S[a, a] += r
    gate = k[K_GATE]
    if gate > 0.0:
        for a in range(m):
            if innov[a] * innov[a] > gate * gate * S[a, a]:
                x[X_REJ] += 1.0
                return False
    Si = _inv_sym(S)
    K = np.zeros((n, m))
    for a in range(n):
        for b in range(m):
            s = 0.0
            for c in range(m):
                s += PHt[a, c] * Si[c, b]
            K[a, b] = s
    dx = np.zeros(n)
    for a in range(n):
        for b in range(n):
            s = 0.0
            for c in range(m):
                s += K[a, c] * PHt[b, c]
            P[a, b] -= s
        s = 0.0
        for c in range(m):
            s += K[a, c] * innov[c]
        dx[a] = s
    ekf_inject(x, P, k, dx)
    return True


@kernel
def ekf_update1(x, P, k, i, c, innov, r):
    """Scalar update for a measurement ``c * x[i]`` of one error state (see :func:`ekf_update`)."""
    n = N_ERR
    ph = np.empty(n)
    for a in range(n):
        ph[a] = P[a, i] * c
    s = ph[i] * c + r
    gate = k[K_GATE]
    if gate > 0.0 and innov * innov > gate * gate * s:
        x[X_REJ] += 1.0
        return False
    kk = ph / s
    for a in range(n):
        for b in range(n):
            P[a, b] -= kk[a] * ph[b]
    ekf_inject(x, P, k, kk * innov)
    return True


@kernel
def ekf_fuse_gps(x, P, k, pos, vel, age):
    """Fuse a GPS fix: ``pos`` (m) and ``vel`` (m/s) NED, measured ``age`` (s, >= 0) before the
    filter's time (moved to it with the estimated velocity); see :meth:`ErrorStateEkf.fuse_gps`."""
    if k[K_RGPV] == k[K_RGP]:  # one figure on every axis: the three rows at once
        H = np.zeros((3, 6))
        e = np.empty(3)
        for i in range(3):
            H[i, i] = 1.0
            H[i, 3 + i] = -age
            e[i] = pos[i] - (x[X_P + i] - x[X_V + i] * age)
        ekf_update(x, P, k, E_P, H, e, k[K_RGP])
    else:  # the down row with its own variance: one row at a time (independent noise: the same as at once)
        H1 = np.zeros((1, 6))
        e1 = np.empty(1)
        for i in range(3):
            H1[0, :] = 0.0
            H1[0, i], H1[0, 3 + i] = 1.0, -age
            e1[0] = pos[i] - (x[X_P + i] - x[X_V + i] * age)
            ekf_update(x, P, k, E_P, H1, e1, k[K_RGPV] if i == 2 else k[K_RGP])
    e = np.empty(3)
    Hv = np.zeros((3, 3))
    for i in range(3):
        Hv[i, i] = 1.0
        e[i] = vel[i] - x[X_V + i]
    ekf_update(x, P, k, E_V, Hv, e, k[K_RGV])


@kernel
def ekf_fuse_baro(x, P, k, altitude):
    """Fuse a barometric height above home, positive up (m)."""
    ekf_update1(x, P, k, E_P + 2, -1.0, altitude + x[X_P + 2], k[K_RBARO])


@kernel
def ekf_fuse_mag(x, P, k, field_body):
    """Fuse a magnetometer sample, body FRD (Gauss), against the Table 2 field."""
    R = quat_to_dcm(_quat(x, X_Q))
    Rt = (R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8])
    m = _vec3(k, K_M)
    pred = dcm_apply(Rt, m)  # R^T m
    # d(R^T m)/d(dtheta) = R^T [m]x, R_true = Exp(dtheta) R
    sm = (0.0, -m[2], m[1], m[2], 0.0, -m[0], -m[1], m[0], 0.0)
    H = np.empty((3, 3))
    e = np.empty(3)
    for i in range(3):
        for j in range(3):
            H[i, j] = Rt[3 * i] * sm[j] + Rt[3 * i + 1] * sm[3 + j] + Rt[3 * i + 2] * sm[6 + j]
        e[i] = field_body[i] - pred[i]
    ekf_update(x, P, k, E_TH, H, e, k[K_RMAG])


# ---- the compiled entry points of the API ---------------------------------------------------

_PREDICT = compiled(ekf_predict)
_FUSE_GPS = compiled(ekf_fuse_gps)
_FUSE_BARO = compiled(ekf_fuse_baro)
_FUSE_MAG = compiled(ekf_fuse_mag)
_UPDATE = compiled(ekf_update)
_UPDATE1 = compiled(ekf_update1)


def ekf_arrays(params: EstimatorParams, gravity: float, field_ned) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filter's arrays ``(x, P, k)`` (module layouts), not started (:func:`ekf_reset`).

    Parameters
    ----------
    params : EstimatorParams
    gravity : float
        g (m/s^2).
    field_ned : tuple of 3 float
        The Earth's field at home, NED (Gauss), Table 2.
    """
    pr = params
    x = np.zeros(X_SIZE)
    x[X_Q] = 1.0
    x[X_PF + 2] = -float(gravity)
    k = np.zeros(K_SIZE)
    k[K_G] = float(gravity)
    k[K_M:K_M + 3] = [float(c) for c in field_ned]
    k[K_GATE] = pr.innovation_gate
    bias = 1.0 if pr.estimate_biases else 0.0
    k[K_BIAS] = bias
    k[K_RGP], k[K_RGV] = pr.gps_pos_noise ** 2, pr.gps_vel_noise ** 2
    k[K_RGPV] = (pr.gps_hgt_noise if pr.gps_hgt_noise > 0.0 else pr.gps_pos_noise) ** 2
    k[K_RBARO], k[K_RMAG] = pr.baro_noise ** 2, pr.mag_noise ** 2
    # per-step process noise: (std * dt)^2 on velocity/attitude, walk^2 * dt on biases
    k[K_QSQ + E_V:K_QSQ + E_V + 3] = pr.accel_noise ** 2
    k[K_QSQ + E_TH:K_QSQ + E_TH + 3] = pr.gyro_noise ** 2
    k[K_QLIN + E_BG:K_QLIN + E_BG + 3] = bias * pr.gyro_bias_walk ** 2
    k[K_QLIN + E_BA:K_QLIN + E_BA + 3] = bias * pr.accel_bias_walk ** 2
    d = k[K_INIT:K_INIT + N_ERR]
    d[E_P:E_P + 3] = pr.init_pos_std ** 2
    d[E_V:E_V + 3] = pr.init_vel_std ** 2
    d[E_TH:E_TH + 2] = pr.init_tilt_std ** 2
    d[E_TH + 2] = pr.init_yaw_std ** 2
    d[E_BG:E_BG + 3] = bias * pr.gyro_bias_init ** 2
    d[E_BA:E_BA + 3] = bias * pr.accel_bias_init ** 2
    return x, np.zeros((N_ERR, N_ERR)), k


def _f3(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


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

    Attributes
    ----------
    x, P, k : numpy.ndarray
        The arrays the kernels work on (module layouts); ``P`` is the covariance of the error
        state ``[dp, dv, dtheta, db_g, db_a]``.

    Notes
    -----
    Not thread-safe; one instance per vehicle. :meth:`reset` must be called
    before :meth:`predict`.
    """

    def __init__(self, params: EstimatorParams, gravity: float, field_ned):
        self.params, self.g = params, float(gravity)
        self.m_ned = tuple(float(c) for c in field_ned)
        self.x, self.P, self.k = ekf_arrays(params, gravity, field_ned)

    # ---- the nominal state, read from x ---------------------------------------------------

    @property
    def t(self) -> float:
        """Time of the state (s)."""
        return float(self.x[X_T])

    @property
    def q(self) -> tuple[float, float, float, float]:
        """Attitude (w, x, y, z), body -> NED."""
        return tuple(self.x[X_Q:X_Q + 4].tolist())

    @property
    def v(self) -> tuple[float, float, float]:
        """Velocity, NED (m/s)."""
        return tuple(self.x[X_V:X_V + 3].tolist())

    @property
    def p(self) -> tuple[float, float, float]:
        """Position, NED (m)."""
        return tuple(self.x[X_P:X_P + 3].tolist())

    @property
    def bg(self) -> tuple[float, float, float]:
        """Gyro bias, body FRD (rad/s)."""
        return tuple(self.x[X_BG:X_BG + 3].tolist())

    @property
    def ba(self) -> tuple[float, float, float]:
        """Accelerometer bias, body FRD (m/s^2)."""
        return tuple(self.x[X_BA:X_BA + 3].tolist())

    @property
    def rejected(self) -> int:
        """Measurements the innovation gate rejected."""
        return int(self.x[X_REJ])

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
        q4 = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        ekf_reset(self.x, self.P, self.k, float(t), q4, _f3(v), _f3(p), _f3(w), _f3(f))  # once: not compiled

    # ---- prediction --------------------------------------------------------------------

    def predict(self, t: float, w, f) -> None:
        """Propagate to the IMU sample at ``t`` (s) with its rates ``w`` (rad/s) and
        specific force ``f`` (m/s^2), both raw body FRD."""
        _PREDICT(self.x, self.P, self.k, float(t), _f3(w), _f3(f))

    # ---- corrections -------------------------------------------------------------------

    def _update(self, i0: int, H: np.ndarray, innov, r: float) -> bool:
        """:func:`ekf_update` on this filter (the states ``i0 ..`` of ``H``'s width)."""
        return bool(_UPDATE(self.x, self.P, self.k, int(i0), np.ascontiguousarray(H, dtype=float),
                            np.asarray(innov, dtype=float), float(r)))

    def _update1(self, i: int, c: float, innov: float, r: float) -> bool:
        """:func:`ekf_update1` on this filter."""
        return bool(_UPDATE1(self.x, self.P, self.k, int(i), float(c), float(innov), float(r)))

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
        _FUSE_GPS(self.x, self.P, self.k, _f3(pos_ned), _f3(vel_ned), float(age))

    def fuse_baro(self, altitude: float) -> None:
        """Fuse a barometric height above home, positive up (m)."""
        _FUSE_BARO(self.x, self.P, self.k, float(altitude))

    def fuse_mag(self, field_body) -> None:
        """Fuse a magnetometer sample, body FRD (Gauss), against the Table 2 field."""
        _FUSE_MAG(self.x, self.P, self.k, _f3(field_body))

    # ---- read-out ----------------------------------------------------------------------

    def std(self) -> np.ndarray:
        """1-sigma of the error state ``[dp, dv, dtheta, db_g, db_a]`` (m, m/s, rad, rad/s, m/s^2)."""
        return np.sqrt(np.maximum(np.diag(self.P), 0.0))

    def body_rates(self, w) -> tuple[float, float, float]:
        """Bias-corrected body rates (rad/s) of a raw gyro sample ``w``."""
        x = self.x
        return (w[0] - float(x[X_BG]), w[1] - float(x[X_BG + 1]), w[2] - float(x[X_BG + 2]))
