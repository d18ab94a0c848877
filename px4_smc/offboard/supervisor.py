"""The safety supervisor: the last pure function between a control law and the link.

Nothing leaves the node that has not passed :func:`supervise_attitude` (or
:func:`supervise_position`): whatever the law returns (NaN, inf, a 170 deg
roll, thrust 7), what is sent is a finite unit quaternion whose tilt is at
most the configured limit and a thrust inside ``[thrust_min, thrust_max]``
(a sub-range of [0, 1]). Every correction is reported in ``flags`` so the
node can log it.

Angles in rad unless a name ends in ``_deg``; positions NED in m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..control.base import attitude_from_u
from ..frames import euler_to_quat

__all__ = [
    "SafetyLimits",
    "SafeAttitude",
    "SafePosition",
    "supervise_attitude",
    "supervise_position",
    "inside_geofence",
    "tilt_of",
    "FLAG_NONFINITE_ANGLE",
    "FLAG_NONFINITE_THRUST",
    "FLAG_TILT_LIMITED",
    "FLAG_THRUST_CLIPPED",
    "FLAG_GEOFENCE_CLIPPED",
    "FLAG_ON_GROUND",
]

FLAG_NONFINITE_ANGLE = 1
FLAG_NONFINITE_THRUST = 2
FLAG_TILT_LIMITED = 4
FLAG_THRUST_CLIPPED = 8
FLAG_GEOFENCE_CLIPPED = 16
#: Not a correction: the step ran in the node's ground phase (before liftoff: level attitude, the law
#: from its initial state; :func:`px4_smc.offboard.laws.control_step`).
FLAG_ON_GROUND = 32


@dataclass(frozen=True)
class SafetyLimits:
    """What the node may ask of the vehicle.

    Attributes
    ----------
    tilt_max_deg : float
        Largest tilt of the body z axis from the vertical (deg), in (0, 90).
    thrust_min, thrust_max : float
        Normalised thrust bounds, 0 <= min <= max <= 1.
    geofence_min, geofence_max : tuple of float
        NED box (m) the vehicle must stay in; leaving it triggers the failsafe.
    telemetry_timeout_s : float
        Wall-clock silence of the vehicle's telemetry after which the node
        stops sending attitude and commands the failsafe mode (s).
    failsafe_action : str
        ``hold`` (PX4 AUTO.LOITER) or ``land`` (AUTO.LAND).
    """

    tilt_max_deg: float = 50.0
    thrust_min: float = 0.0
    thrust_max: float = 1.0
    geofence_min: tuple[float, float, float] = (-50.0, -50.0, -60.0)
    geofence_max: tuple[float, float, float] = (50.0, 50.0, 1.0)
    telemetry_timeout_s: float = 0.5
    failsafe_action: str = "hold"

    def __post_init__(self) -> None:
        if not 0.0 < self.tilt_max_deg < 90.0:
            raise ValueError(f"tilt_max_deg: expected a value in (0, 90), got {self.tilt_max_deg!r}")
        if not 0.0 <= self.thrust_min <= self.thrust_max <= 1.0:
            raise ValueError("thrust_min/thrust_max: expected 0 <= min <= max <= 1")
        if not all(a < b for a, b in zip(self.geofence_min, self.geofence_max)):
            raise ValueError("geofence: expected geofence_min < geofence_max on every axis")
        if not self.telemetry_timeout_s > 0.0:
            raise ValueError("telemetry_timeout_s: expected a value > 0")
        if self.failsafe_action not in ("hold", "land"):
            raise ValueError("failsafe_action: expected hold or land")


@dataclass(frozen=True)
class SafeAttitude:
    """A SET_ATTITUDE_TARGET that may be sent.

    Attributes
    ----------
    q : tuple of float
        Unit quaternion (w, x, y, z), NED -> body FRD as MAVLink defines it
        (the same numbers as body -> NED rotation of :func:`euler_to_quat`).
    thrust : float
        Normalised collective thrust in [thrust_min, thrust_max].
    euler : tuple of float
        The roll, pitch, yaw (rad) that ``q`` encodes.
    flags : int
        Bitwise OR of the ``FLAG_*`` corrections applied.
    """

    q: tuple[float, float, float, float]
    thrust: float
    euler: tuple[float, float, float]
    flags: int = 0


@dataclass(frozen=True)
class SafePosition:
    """A SET_POSITION_TARGET_LOCAL_NED that may be sent (NED m, m/s, rad)."""

    position: tuple[float, float, float]
    velocity: tuple[float, float, float]
    yaw: float
    flags: int = 0


def tilt_of(phi: float, theta: float) -> float:
    """Angle between body z and the vertical for ZYX roll ``phi``, pitch ``theta`` (rad)."""
    c = math.cos(phi) * math.cos(theta)
    return math.acos(max(-1.0, min(1.0, c)))


#: Tilt (rad) by which a setpoint may exceed the limit through rounding alone (the supervisor's contract:
#: tilt <= tilt_max + TILT_TOL).
TILT_TOL = 1e-9


def _limit_tilt(phi: float, theta: float, tilt_max_deg: float) -> tuple[float, float, bool]:
    """(phi, theta) (rad) with the tilt at most ``tilt_max_deg``, by the laws' own limit (section 2.1)."""
    tilt_max = math.radians(tilt_max_deg)
    phi = math.remainder(phi, math.tau)
    theta = math.remainder(theta, math.tau)
    # a law already at the limit (eq. 13 scales to exactly tilt_max) differs from it by rounding only:
    # within TILT_TOL it is passed on untouched and not counted as a correction
    if tilt_of(phi, theta) <= tilt_max + TILT_TOL and abs(phi) <= tilt_max and abs(theta) <= tilt_max:
        return phi, theta, False
    # clamp each angle first: removes the upside-down branch (cos phi cos theta < 0, thrust axis up)
    phi = max(-tilt_max, min(tilt_max, phi))
    theta = max(-tilt_max, min(tilt_max, theta))
    if tilt_of(phi, theta) <= tilt_max:
        return phi, theta, True
    # then the one tilt guard (control.base.limit_tilt inside eq. 13): the thrust axis at yaw 0,
    # (cos phi sin theta, -sin phi, cos phi cos theta), tilted back to tilt_max in its own direction
    phi, theta = attitude_from_u(math.cos(phi) * math.sin(theta), -math.sin(phi), 0.0, tilt_max_deg)
    return phi, theta, True


def supervise_attitude(phi: float, theta: float, psi: float, thrust: float, limits: SafetyLimits,
                       *, fallback_yaw: float = 0.0, fallback_thrust: float = 0.0) -> SafeAttitude:
    """Make an attitude/thrust demand safe to send.

    Parameters
    ----------
    phi, theta, psi : float
        Demanded roll, pitch, yaw (rad); any float, NaN and inf included.
    thrust : float
        Demanded normalised thrust; any float.
    limits : SafetyLimits
    fallback_yaw : float
        Yaw (rad) used when ``psi`` is not finite (the vehicle's current yaw).
    fallback_thrust : float
        Thrust used when ``thrust`` is not finite (clipped like any other).

    Returns
    -------
    SafeAttitude
        Non-finite roll or pitch -> level; tilt scaled down to the limit;
        thrust clipped. Always finite, always a unit quaternion.
    """
    flags = 0
    if not (math.isfinite(phi) and math.isfinite(theta)):
        phi = theta = 0.0
        flags |= FLAG_NONFINITE_ANGLE
    if not math.isfinite(psi):
        psi = fallback_yaw if math.isfinite(fallback_yaw) else 0.0
        flags |= FLAG_NONFINITE_ANGLE
    psi = math.remainder(psi, math.tau)
    phi, theta, limited = _limit_tilt(phi, theta, limits.tilt_max_deg)
    if limited:
        flags |= FLAG_TILT_LIMITED
    if not math.isfinite(thrust):
        thrust = fallback_thrust if math.isfinite(fallback_thrust) else limits.thrust_min
        flags |= FLAG_NONFINITE_THRUST
    if thrust < limits.thrust_min or thrust > limits.thrust_max:
        # a law at exactly its own limit (u = 1 at tau_T = 2) differs from it by rounding only: not a correction
        if not (limits.thrust_min - TILT_TOL <= thrust <= limits.thrust_max + TILT_TOL):
            flags |= FLAG_THRUST_CLIPPED
        thrust = min(limits.thrust_max, max(limits.thrust_min, thrust))
    w, x, y, z = (float(v) for v in euler_to_quat(phi, theta, psi))
    n = math.sqrt(w * w + x * x + y * y + z * z)
    return SafeAttitude((w / n, x / n, y / n, z / n), float(thrust), (phi, theta, psi), flags)


def inside_geofence(position, limits: SafetyLimits) -> bool:
    """True when the NED position (m) is finite and inside the geofence box."""
    return all(math.isfinite(p) and lo <= p <= hi
               for p, lo, hi in zip(position, limits.geofence_min, limits.geofence_max))


def supervise_position(position, velocity, yaw: float, limits: SafetyLimits,
                       *, fallback_position=(0.0, 0.0, 0.0), fallback_yaw: float = 0.0) -> SafePosition:
    """Make a position setpoint safe: finite, inside the geofence box, finite velocity and yaw.

    Parameters
    ----------
    position, velocity : sequence of 3 float
        NED (m, m/s); any floats.
    yaw : float
        rad.
    fallback_position : sequence of 3 float
        Used for non-finite components (the vehicle's current position).
    """
    flags = 0
    pos = []
    for p, fb, lo, hi in zip(position, fallback_position, limits.geofence_min, limits.geofence_max):
        if not math.isfinite(p):
            p = fb if math.isfinite(fb) else 0.5 * (lo + hi)
            flags |= FLAG_NONFINITE_ANGLE
        if p < lo or p > hi:
            p = min(hi, max(lo, p))
            flags |= FLAG_GEOFENCE_CLIPPED
        pos.append(float(p))
    vel = []
    for v in velocity:
        if not math.isfinite(v):
            v = 0.0
            flags |= FLAG_NONFINITE_ANGLE
        vel.append(float(v))
    if not math.isfinite(yaw):
        yaw = fallback_yaw if math.isfinite(fallback_yaw) else 0.0
        flags |= FLAG_NONFINITE_ANGLE
    return SafePosition((pos[0], pos[1], pos[2]), (vel[0], vel[1], vel[2]), math.remainder(yaw, math.tau), flags)
