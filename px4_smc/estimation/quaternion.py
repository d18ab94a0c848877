"""Small quaternion and rotation helpers on plain floats (fast for one vehicle).

Conventions of :mod:`px4_smc.frames`: Hamilton quaternions, scalar first
``(w, x, y, z)``, rotating body FRD vectors into NED. Rotation matrices are
returned as 9-tuples, row-major.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "quat_mul",
    "quat_conj",
    "quat_normalise",
    "quat_from_rotvec",
    "quat_to_dcm",
    "quat_left_matrix",
    "dcm_apply",
    "skew",
]

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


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
