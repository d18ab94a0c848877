"""Frame conventions (NED world frame, FRD body frame, ZYX Euler angles) and the quaternion maths.

Everything inside the package uses these, as PX4 does:

* world frame NED: x north, y east, z down (m); "20 m up" is z = -20;
* body frame FRD: x forward, y right, z down;
* Euler angles (phi, theta, psi) = (roll, pitch, yaw) in rad, ZYX order,
  so that R = Rz(psi) Ry(theta) Rx(phi) maps body vectors into NED;
* quaternions are Hamilton, scalar first (w, x, y, z), body -> NED, as PX4's
  ``vehicle_attitude.q`` and MAVLink's ``ATTITUDE_QUATERNION``.

The package's one quaternion module: the laws (PX4's attitude controller), the estimator's
strapdown and EKF, the node and the log reader use these. The helpers on plain floats and
tuples (``quat_mul`` ... ``quat_between``) are also the scalar kernels the compiled loops
reach (:data:`px4_smc.control.px4_attitude.KERNELS` lists them for numba); rotation matrices
there are 9-tuples, row-major.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "tilt_at_yaw",
    "wrap_pi",
    "rotation_matrix",
    "euler_to_quat",
    "quat_to_euler",
    "quats_to_euler",
    "quat_to_rotation",
    "dcm_to_quat",
    "quat_mul",
    "quat_conj",
    "quat_normalise",
    "quat_canonical",
    "quat_between",
    "quat_from_rotvec",
    "quat_to_dcm",
    "quat_left_matrix",
    "dcm_apply",
    "skew",
]

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


def wrap_pi(angle: float) -> float:
    """Wrap an angle to [-pi, pi).

    Parameters
    ----------
    angle : float
        Angle (rad).

    Returns
    -------
    float
        The same direction as ``angle``, in [-pi, pi) (rad).
    """
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def rotation_matrix(phi: float, theta: float, psi: float) -> np.ndarray:
    """Body (FRD) -> world (NED) rotation matrix of ZYX Euler angles.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw (rad).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        R such that v_ned = R @ v_frd.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
            [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
            [-st, sf * ct, cf * ct],
        ]
    )


def euler_to_quat(phi: float, theta: float, psi: float) -> np.ndarray:
    """ZYX Euler angles -> unit quaternion (w, x, y, z), body -> NED.

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch, yaw (rad).

    Returns
    -------
    numpy.ndarray, shape (4,)
        Quaternion with a non-negative scalar part.
    """
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    q = np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
    return q if q[0] >= 0.0 else -q


def quat_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """Unit quaternion (w, x, y, z) -> ZYX Euler angles.

    Parameters
    ----------
    q : array_like, shape (4,)
        Quaternion, body -> NED; need not be exactly normalised.

    Returns
    -------
    tuple of float
        (phi, theta, psi) in rad; theta in [-pi/2, pi/2], psi in (-pi, pi].
    """
    w, x, y, z = float(q[0]), float(q[1]), float(q[2]), float(q[3])  # indexed: numba compiles it too
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def quats_to_euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles of many unit quaternions (:func:`quat_to_euler` on arrays).

    Parameters
    ----------
    q : ndarray, shape (N, 4)
        Quaternions ``[w, x, y, z]`` (Hamilton, body -> NED, as PX4). They are
        normalised first; zero or non-finite rows give NaN.

    Returns
    -------
    roll, pitch, yaw : ndarray, shape (N,)
        Angles [rad]; roll and yaw in (-pi, pi], pitch in [-pi/2, pi/2].
    """
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    with np.errstate(all="ignore"):
        n = np.linalg.norm(q, axis=1)
        n = np.where(n > 0, n, np.nan)
        w, x, y, z = (q / n[:, None]).T
        roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) -> body -> NED rotation matrix.

    Parameters
    ----------
    q : array_like, shape (4,)
        Quaternion (normalised here).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def dcm_to_quat(R) -> tuple[float, float, float, float]:
    """Rotation matrix (rows of 3, body -> NED) -> unit quaternion (w, x, y, z), Shepperd's branches.

    Parameters
    ----------
    R : sequence of 3 rows of 3 floats
        A proper rotation matrix.

    Returns
    -------
    tuple of float
        The quaternion of the largest of w, x, y, z first computed (no sign convention).
    """
    tr = R[0][0] + R[1][1] + R[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return (0.25 * s, (R[2][1] - R[1][2]) / s, (R[0][2] - R[2][0]) / s, (R[1][0] - R[0][1]) / s)
    if R[0][0] > R[1][1] and R[0][0] > R[2][2]:
        s = math.sqrt(1.0 + R[0][0] - R[1][1] - R[2][2]) * 2
        return ((R[2][1] - R[1][2]) / s, 0.25 * s, (R[0][1] + R[1][0]) / s, (R[0][2] + R[2][0]) / s)
    if R[1][1] > R[2][2]:
        s = math.sqrt(1.0 + R[1][1] - R[0][0] - R[2][2]) * 2
        return ((R[0][2] - R[2][0]) / s, (R[0][1] + R[1][0]) / s, 0.25 * s, (R[1][2] + R[2][1]) / s)
    s = math.sqrt(1.0 + R[2][2] - R[0][0] - R[1][1]) * 2
    return ((R[1][0] - R[0][1]) / s, (R[0][2] + R[2][0]) / s, (R[1][2] + R[2][1]) / s, 0.25 * s)


def tilt_at_yaw(phi: float, theta: float, psi_from: float, psi_to: float) -> tuple[float, float]:
    """Roll and pitch that point the body z axis where ``(phi, theta, psi_from)`` points it, at yaw ``psi_to``.

    Eq. (13) gives the tilt for the vehicle's present yaw; an attitude setpoint carries the desired
    yaw. PX4's attitude controller aligns the thrust axis of the quaternion it is sent first and
    turns the yaw after (``AttitudeControl``, reduced attitude), so the quaternion must carry the
    thrust direction eq. (13) asked for: during a yaw step R(phi, theta, psi_d) would otherwise
    point it (psi_d - psi) away and push x and y. ZYX Euler, rad; the tilt's size is unchanged.
    """
    if psi_from == psi_to:
        return phi, theta
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    # body z axis (third column of R) in NED, then seen from a frame yawed by psi_to
    d = psi_from - psi_to
    cd, sd = math.cos(d), math.sin(d)
    bx, by, bz = cf * st, -sf, cf * ct  # at yaw 0
    bx, by = cd * bx - sd * by, sd * bx + cd * by
    return math.asin(max(-1.0, min(1.0, -by))), math.atan2(bx, bz)


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a * b`` (rotation b first, then a)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_conj(q: Quat) -> Quat:
    """Conjugate (the inverse of a unit quaternion)."""
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalise(q: Quat) -> Quat:
    """Unit quaternion with a non-negative scalar part."""
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if w < 0.0:
        n = -n
    return (w / n, x / n, y / n, z / n)


def quat_canonical(q: Quat) -> Quat:
    """The same rotation with a non-negative scalar part (PX4 ``Quatf::canonical``), not renormalised."""
    w, x, y, z = q
    return (w, x, y, z) if w >= 0.0 else (-w, -x, -y, -z)


def quat_between(u: Vec3, v: Vec3) -> Quat:
    """Shortest rotation taking unit vector u to unit vector v (PX4 ``Quatf(src, dst)``)."""
    u0, u1, u2 = u
    v0, v1, v2 = v
    cx = u1 * v2 - u2 * v1
    cy = u2 * v0 - u0 * v2
    cz = u0 * v1 - u1 * v0
    d = u0 * v0 + u1 * v1 + u2 * v2
    if d < -1.0 + 1e-6:  # opposite: rotate 180 deg about an axis orthogonal to u
        if abs(u0) < abs(u2):
            qw, qx, qy, qz = 0.0, 0.0, u2, -u1
        else:
            qw, qx, qy, qz = 0.0, u1, -u0, 0.0
    else:
        qw, qx, qy, qz = d + math.sqrt(d * d + cx * cx + cy * cy + cz * cz), cx, cy, cz
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return (qw / n, qx / n, qy / n, qz / n)


def quat_from_rotvec(rx: float, ry: float, rz: float) -> Quat:
    """Exponential map: rotation vector (rad) -> unit quaternion."""
    a = math.sqrt(rx * rx + ry * ry + rz * rz)
    if a < 1e-9:
        return quat_normalise((1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz))
    s = math.sin(0.5 * a) / a
    return (math.cos(0.5 * a), rx * s, ry * s, rz * s)


def quat_to_dcm(q: Quat) -> tuple[float, ...]:
    """Body -> NED rotation matrix of a unit quaternion, row-major 9-tuple."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


def dcm_apply(R: tuple[float, ...], v: Vec3) -> Vec3:
    """``R @ v`` for a row-major 9-tuple R."""
    x, y, z = v
    return (R[0] * x + R[1] * y + R[2] * z,
            R[3] * x + R[4] * y + R[5] * z,
            R[6] * x + R[7] * y + R[8] * z)


def quat_left_matrix(q: Quat) -> np.ndarray:
    """4x4 matrix L with ``L @ p == quat_mul(q, p)`` for any quaternion p."""
    w, x, y, z = q
    return np.array([[w, -x, -y, -z],
                     [x, w, -z, y],
                     [y, z, w, -x],
                     [z, -y, x, w]])


def skew(v) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    x, y, z = (float(c) for c in v)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
