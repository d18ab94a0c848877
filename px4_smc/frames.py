"""Frame conventions: NED world frame, FRD body frame, ZYX Euler angles.

Everything inside the package uses these, as PX4 does:

* world frame NED: x north, y east, z down (m); "20 m up" is z = -20;
* body frame FRD: x forward, y right, z down;
* Euler angles (phi, theta, psi) = (roll, pitch, yaw) in rad, ZYX order,
  so that R = Rz(psi) Ry(theta) Rx(phi) maps body vectors into NED;
* quaternions are Hamilton, scalar first (w, x, y, z), body -> NED, as PX4's
  ``vehicle_attitude.q`` and MAVLink's ``ATTITUDE_QUATERNION``.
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
    "quat_to_rotation",
]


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
    w, x, y, z = (float(v) for v in q)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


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
