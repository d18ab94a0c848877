"""The two PID baselines of section 2.1 (Figures 2 and 3, Tables 8 and 9).

* :class:`PidPositionLaw` — Figure 2, "PID-position-only": x, y, z PIDs on the
  position errors give a desired acceleration; x and y become des_phi,
  des_theta through eq. (13) (tilt limited to 50 deg), z becomes tau_T around
  the hover thrust.
* :class:`PidRateLaw` — Figure 3, "PID-rate": x, y, z PIDs on the position
  errors give a velocity setpoint (limited to 20 m/s in XY, 10 m/s in Z),
  vx, vy, vz PIDs on the velocity errors give the desired acceleration, which
  becomes attitude and thrust as above.
* :class:`PidAttitudeLaw` — the roll, pitch, yaw PIDs of both baselines: Euler
  angle errors -> tau_R, tau_P, tau_Y.

The paper does not give the units of its gains. Here (see
docs/paper-deviations.md, "PID baselines"):

* x, y, z (Table 8) and vx, vy, vz (Table 9) PIDs output an acceleration in
  m/s^2: kp in m/s^2 per m (or per m/s), kd in m/s^2 per m/s (per m/s^2);
* x, y, z of Table 9 output a velocity setpoint in m/s: kp in 1/s, kd in -;
* roll, pitch, yaw PIDs act on rad errors and output virtual controls of
  eq. (4)-(5): kp per rad, kd per rad/s, ki per rad s.

Errors are ``e = desired - measured`` (the usual PID sign; the SMC uses the
opposite). Every PID differentiates the *measurement*, so a setpoint step
gives no derivative kick; where the estimate carries the derivative (velocity
for position, gyro rates for attitude) it is used directly, otherwise (the
velocity loop of PID-rate) the measurement is differenced and low-passed.

All step functions use scalar float math only (``math``, no numpy), so the
same arithmetic can be compiled (numba) for the PSO fast path; the PID
element's arithmetic is the plain-float function :func:`pid_update`.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Sequence

from ..estimate import StateEstimate
from ..frames import wrap_pi
from ..model.dynamics import VP_G, VP_M, VP_TMAX, pack_vehicle
from ..params import VehicleParams, quantity
from .base import (AttitudeTarget, CascadeController, Setpoint, attitude_from_u, attitude_reference_from,
                   attitude_reference_of, body_attitude_from, body_attitude_of, clip_tau, kinematics_from,
                   kinematics_of, reference_from, reference_of)

__all__ = [
    "Pid",
    "PidState",
    "PidAxis",
    "PidAttitudeOut",
    "PidPositionOut",
    "PidRateOut",
    "pid_update",
    "lowpass_alpha",
    "pid_step",
    "PidPositionGains",
    "PidRateGains",
    "PID_POSITION_GAIN_NAMES",
    "PID_RATE_GAIN_NAMES",
    "PidAttitudeState",
    "PidAttitudeLaw",
    "PidPositionState",
    "PidPositionLaw",
    "PidRateState",
    "PidRateLaw",
    "pid_position_controller",
    "pid_rate_controller",
    "pack_pid_gains",
]

SQRT2 = math.sqrt(2.0)

#: The 1/(cos phi cos theta) of the thrust feed-forward is guarded at this tilt.
COS_GUARD = math.cos(math.radians(80.0))

#: Section 2.1 ranges of tau_P, tau_R (+-) and tau_Y (+-).
TAU_PR_MAX = 0.05
TAU_Y_MAX = 0.1


# --------------------------------------------------------------------------- the PID element


@dataclass(frozen=True)
class Pid:
    """Gains and output limits of one PID.

    ``u = kp e + ki integral(e) + kd (rate_ff - d(measurement)/dt)``, clipped
    to ``[u_min, u_max]``.

    Attributes
    ----------
    kp, ki, kd : float
        Proportional, integral, derivative gains (output units per error unit,
        per error unit s, per error unit / s).
    u_min, u_max : float
        Output limits; the integrator stops while the output saturates.
    d_cutoff_hz : float
        First-order low-pass on the derivative (Hz); 0 = unfiltered.
    """

    kp: float
    ki: float
    kd: float
    u_min: float = -math.inf
    u_max: float = math.inf
    d_cutoff_hz: float = 0.0


@dataclass(frozen=True)
class PidState:
    """Internal state of one PID.

    Attributes
    ----------
    integral : float
        ``ki * integral(e dt)``, in output units (so a gain change does not jump it).
    last : float
        Previous measurement (only used when the derivative is differenced).
    d : float
        The (filtered) derivative term's input, ``rate_ff - measurement rate``.
    started : bool
        False until the first step.
    """

    integral: float = 0.0
    last: float = 0.0
    d: float = 0.0
    started: bool = False


#: One PID's state as the laws hold it and the scalar kernels take and return it (the fields of
#: :class:`PidState`): a namedtuple, which numba passes as a plain tuple, so a kernel reads
#: ``pid_x.integral``, not ``s[0]``.
PidAxis = namedtuple("PidAxis", ("integral", "last", "d", "started"))
_PID_START = PidAxis(0.0, 0.0, 0.0, False)


def lowpass_alpha(dt: float, cutoff_hz: float) -> float:
    """Smoothing factor of a first-order low-pass: y += alpha (x - y); 1 when off."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt / (dt + rc)


def pid_update(kp: float, ki: float, kd: float, u_min: float, u_max: float,
               integral: float, e: float, d: float, dt: float) -> tuple[float, float]:
    """One PID update in plain floats -> (u, next integral).

    Parameters
    ----------
    kp, ki, kd, u_min, u_max : float
        As :class:`Pid`.
    integral : float
        ``ki * integral(e)`` so far.
    e : float
        Error, desired - measured.
    d : float
        Derivative input ``rate_ff - measurement rate`` (already filtered).
    dt : float
        Time step (s).

    Anti-windup by conditional integration: the error is not integrated when
    the output is saturated and integrating would push it further in.
    """
    candidate = integral + ki * e * dt  # forward accumulation: this step's error counts now
    candidate = min(u_max, max(u_min, candidate))  # the integral alone never exceeds the range
    u = kp * e + candidate + kd * d
    if (u > u_max and ki * e > 0.0) or (u < u_min and ki * e < 0.0):
        candidate = integral  # saturated and winding further: hold the integral
        u = kp * e + candidate + kd * d
    return min(u_max, max(u_min, u)), candidate


def pid_step(pid: Pid, state: PidState, e: float, dt: float, measurement: float = 0.0,
             rate: float | None = None, rate_ff: float = 0.0) -> tuple[float, PidState]:
    """One step of a PID with derivative on measurement.

    Parameters
    ----------
    pid : Pid
    state : PidState
    e : float
        Error, desired - measured (wrapped by the caller for angles).
    dt : float
        Time since the previous step (s).
    measurement : float
        The measured value; differenced for the derivative when ``rate`` is None
        (the first step then has a zero derivative).
    rate : float, optional
        The measurement's derivative when it is measured (velocity, gyro).
    rate_ff : float
        Feed-forward of the setpoint's derivative (from a trajectory, 0 for a
        step), so that ``d = rate_ff - rate``.

    Returns
    -------
    (u, PidState)
    """
    has_rate = rate is not None
    u, integral, d = _pid_axis(pid.kp, pid.ki, pid.kd, pid.u_min, pid.u_max, pid.d_cutoff_hz,
                               state.integral, state.last, state.d, state.started,
                               e, dt, measurement, rate if has_rate else 0.0, has_rate, rate_ff)
    return u, PidState(integral=integral, last=measurement, d=d, started=True)


def _pid_axis(kp, ki, kd, u_min, u_max, cutoff_hz, integral, last, d_prev, started,
              e, dt, measurement, rate, has_rate, rate_ff):
    """:func:`pid_step` in plain floats -> (u, next integral, next filtered derivative input).

    The scalar form that :func:`pid_step` and the laws' kernels below call, so the
    compiled fast rollout (:mod:`px4_smc.tuning.rollout`) runs this same function.
    ``has_rate`` False: ``rate`` is ignored and the measurement is differenced
    against ``last``. The next ``last`` is ``measurement``.
    """
    if not has_rate:
        rate = (measurement - last) / dt if started and dt > 0.0 else 0.0
    d_raw = rate_ff - rate
    if started:
        d = d_prev + lowpass_alpha(dt, cutoff_hz) * (d_raw - d_prev)
    else:
        d = d_raw
    u, integral = pid_update(kp, ki, kd, u_min, u_max, integral, e, d, dt)
    return u, integral, d


# --------------------------------------------------------------------------- gains


def _g(unit: str, doc: str):
    return quantity(unit, ge=0.0, doc=doc)


@dataclass(frozen=True)
class _GainVector:
    """``to_vector`` / ``from_vector`` over the free gains, for PSO particles."""

    def to_vector(self) -> tuple[float, ...]:
        """The free gains (kp_*, ki_*, kd_*) in :attr:`free_names` order."""
        return tuple(float(getattr(self, n)) for n in self.free_names())

    @classmethod
    def free_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls) if f.name[:3] in ("kp_", "ki_", "kd_"))

    def from_vector(self, vec: Sequence[float]):
        """A copy with the free gains replaced by ``vec`` (limits kept)."""
        names = self.free_names()
        if len(vec) != len(names):
            raise ValueError(f"vec: expected {len(names)} gains ({', '.join(names)}), got {len(vec)}")
        return replace(self, **{n: float(v) for n, v in zip(names, vec)})


@dataclass(frozen=True)
class PidPositionGains(_GainVector):
    """Table 8: the PID-position-only controller (Figure 2)."""

    kp_x: float = _g("1/s^2", "x: desired acceleration (m/s^2) per m of error")
    ki_x: float = _g("1/s^3", "x: per m s")
    kd_x: float = _g("1/s", "x: per m/s")
    kp_y: float = _g("1/s^2", "y: desired acceleration (m/s^2) per m of error")
    ki_y: float = _g("1/s^3", "y: per m s")
    kd_y: float = _g("1/s", "y: per m/s")
    kp_z: float = _g("1/s^2", "z: desired acceleration (m/s^2) per m of error")
    ki_z: float = _g("1/s^3", "z: per m s")
    kd_z: float = _g("1/s", "z: per m/s")
    kp_yaw: float = _g("1/rad", "yaw: tau_Y per rad")
    ki_yaw: float = _g("1/(rad s)", "yaw: tau_Y per rad s")
    kd_yaw: float = _g("s/rad", "yaw: tau_Y per rad/s")
    kp_pitch: float = _g("1/rad", "pitch: tau_P per rad (sign of eq. 5 applied in the law)")
    ki_pitch: float = _g("1/(rad s)", "pitch: per rad s")
    kd_pitch: float = _g("s/rad", "pitch: per rad/s")
    kp_roll: float = _g("1/rad", "roll: tau_R per rad (sign of eq. 5 applied in the law)")
    ki_roll: float = _g("1/(rad s)", "roll: per rad s")
    kd_roll: float = _g("s/rad", "roll: per rad/s")
    tilt_max_deg: float = quantity("deg", gt=0.0, le=80.0, default=50.0, doc="tilt limit (section 2.1)")


@dataclass(frozen=True)
class PidRateGains(_GainVector):
    """Table 9: the PID-rate controller (Figure 3)."""

    kp_x: float = _g("1/s", "x: velocity setpoint (m/s) per m of error")
    ki_x: float = _g("1/s^2", "x: per m s")
    kd_x: float = _g("-", "x: per m/s")
    kp_y: float = _g("1/s", "y: velocity setpoint (m/s) per m of error")
    ki_y: float = _g("1/s^2", "y: per m s")
    kd_y: float = _g("-", "y: per m/s")
    kp_z: float = _g("1/s", "z: velocity setpoint (m/s) per m of error")
    ki_z: float = _g("1/s^2", "z: per m s")
    kd_z: float = _g("-", "z: per m/s")
    kp_vx: float = _g("1/s", "vx: desired acceleration (m/s^2) per m/s of error")
    ki_vx: float = _g("1/s^2", "vx: per m")
    kd_vx: float = _g("-", "vx: per m/s^2")
    kp_vy: float = _g("1/s", "vy: desired acceleration (m/s^2) per m/s of error")
    ki_vy: float = _g("1/s^2", "vy: per m")
    kd_vy: float = _g("-", "vy: per m/s^2")
    kp_vz: float = _g("1/s", "vz: desired acceleration (m/s^2) per m/s of error")
    ki_vz: float = _g("1/s^2", "vz: per m")
    kd_vz: float = _g("-", "vz: per m/s^2")
    kp_yaw: float = _g("1/rad", "yaw: tau_Y per rad")
    ki_yaw: float = _g("1/(rad s)", "yaw: tau_Y per rad s")
    kd_yaw: float = _g("s/rad", "yaw: tau_Y per rad/s")
    kp_pitch: float = _g("1/rad", "pitch: tau_P per rad (sign of eq. 5 applied in the law)")
    ki_pitch: float = _g("1/(rad s)", "pitch: per rad s")
    kd_pitch: float = _g("s/rad", "pitch: per rad/s")
    kp_roll: float = _g("1/rad", "roll: tau_R per rad (sign of eq. 5 applied in the law)")
    ki_roll: float = _g("1/(rad s)", "roll: per rad s")
    kd_roll: float = _g("s/rad", "roll: per rad/s")
    tilt_max_deg: float = quantity("deg", gt=0.0, le=80.0, default=50.0, doc="tilt limit (section 2.1)")
    vel_max_xy: float = quantity("m/s", gt=0.0, default=20.0, doc="horizontal speed limit (section 2.1)")
    vel_max_z: float = quantity("m/s", gt=0.0, default=10.0, doc="vertical speed limit (section 2.1)")
    vel_d_cutoff_hz: float = quantity("Hz", ge=0.0, default=5.0,
                                      doc="low-pass of the differenced velocity (PX4 MPC_VELD_LP); 0 = off")


#: The free gains a PSO particle maps to, in vector order.
PID_POSITION_GAIN_NAMES = PidPositionGains.free_names()
PID_RATE_GAIN_NAMES = PidRateGains.free_names()

#: Field order of the packed gain tuples the scalar kernels take (:func:`pack_pid_gains`).
_PP_FIELDS = tuple(f.name for f in fields(PidPositionGains))
_PR_FIELDS = tuple(f.name for f in fields(PidRateGains))
PP_TILT = _PP_FIELDS.index("tilt_max_deg")
PR_TILT, PR_VXY, PR_VZ, PR_FC = (_PR_FIELDS.index(n) for n in
                                 ("tilt_max_deg", "vel_max_xy", "vel_max_z", "vel_d_cutoff_hz"))
#: Index of each PID's kp (followed by its ki, kd) in the packed tuples.
PP_KX, PP_KY, PP_KZ = (_PP_FIELDS.index(n) for n in ("kp_x", "kp_y", "kp_z"))
PR_KX, PR_KY, PR_KZ, PR_KVX, PR_KVY, PR_KVZ = (_PR_FIELDS.index(n) for n in
                                               ("kp_x", "kp_y", "kp_z", "kp_vx", "kp_vy", "kp_vz"))
PP_ATT = (_PP_FIELDS.index("kp_roll"), _PP_FIELDS.index("kp_pitch"), _PP_FIELDS.index("kp_yaw"))
PR_ATT = (_PR_FIELDS.index("kp_roll"), _PR_FIELDS.index("kp_pitch"), _PR_FIELDS.index("kp_yaw"))

#: One PID's gains and limits as the scalar kernels take them (the fields of :class:`Pid`).
PidParams = namedtuple("PidParams", ("kp", "ki", "kd", "u_min", "u_max", "d_cutoff_hz"))
#: The roll, pitch, yaw PIDs' :data:`PidParams`, as :func:`_pid_attitude_kernel` takes them.
PidAttitudeParams = namedtuple("PidAttitudeParams", ("roll", "pitch", "yaw"))


def pack_pid_gains(g: PidPositionGains | PidRateGains) -> tuple[float, ...]:
    """The gains as the plain tuple of floats the scalar kernels take (dataclass field order)."""
    return tuple(float(getattr(g, f.name)) for f in fields(g))


def _pid_params(gk, i, u_min, u_max, cutoff_hz):
    """The :data:`PidParams` of the PID whose kp is ``gk[i]`` (ki, kd follow it) in a packed gain tuple."""
    return PidParams(gk[i], gk[i + 1], gk[i + 2], u_min, u_max, cutoff_hz)


def _attitude_params(gk, i_roll, i_pitch, i_yaw):
    """The roll, pitch, yaw PIDs from a packed gain tuple (section 2.1's ranges as their limits)."""
    return PidAttitudeParams(_pid_params(gk, i_roll, -TAU_PR_MAX, TAU_PR_MAX, 0.0),
                             _pid_params(gk, i_pitch, -TAU_PR_MAX, TAU_PR_MAX, 0.0),
                             _pid_params(gk, i_yaw, -TAU_Y_MAX, TAU_Y_MAX, 0.0))


def _pid_run(g, st, e, dt, measurement, rate, has_rate, rate_ff):
    """One PID (:data:`PidParams` ``g``, :data:`PidAxis` ``st``) on error ``e`` -> (u, next PidAxis).

    :func:`_pid_axis` on named gains and state; the next ``last`` is ``measurement``.
    """
    u, integral, d = _pid_axis(g.kp, g.ki, g.kd, g.u_min, g.u_max, g.d_cutoff_hz, st.integral, st.last, st.d,
                               st.started, e, dt, measurement, rate, has_rate, rate_ff)
    return u, PidAxis(integral, measurement, d, True)


# --------------------------------------------------------------------------- inner loop


@dataclass(frozen=True)
class PidAttitudeState:
    """Internal state of the attitude PIDs."""

    roll: PidAxis = _PID_START
    pitch: PidAxis = _PID_START
    yaw: PidAxis = _PID_START


def euler_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """Euler-angle rates from body rates, the last three rows of eq. (1)."""
    sf, cf = math.sin(phi), math.cos(phi)
    ct = max(math.cos(theta), COS_GUARD)
    tt = math.sin(theta) / ct
    return p + q * tt * sf + r * tt * cf, q * cf - r * sf, (q * sf + r * cf) / ct


@dataclass(frozen=True)
class PidAttitudeLaw:
    """Roll, pitch, yaw PIDs: Euler-angle errors (rad) -> tau_R, tau_P, tau_Y.

    Each PID outputs the virtual control that *increases* its angle; eq. (5)
    gives p-dot = -2 sqrt2 l Tmax tau_R / Jx and q-dot = -2 sqrt2 l Tmax tau_P / Jy
    but r-dot = +4 Qmax tau_Y / Jz, so tau_R and tau_P are the negated outputs.
    The derivative acts on the measured Euler-angle rates (from the gyro).
    """

    roll: Pid
    pitch: Pid
    yaw: Pid
    name: str = "pid"

    @classmethod
    def from_gains(cls, g: PidPositionGains | PidRateGains, name: str = "pid") -> "PidAttitudeLaw":
        a = _attitude_params(pack_pid_gains(g), *(PP_ATT if isinstance(g, PidPositionGains) else PR_ATT))
        return cls(roll=Pid(*a.roll), pitch=Pid(*a.pitch), yaw=Pid(*a.yaw), name=name)

    @cached_property
    def _params(self) -> PidAttitudeParams:
        return PidAttitudeParams(*(PidParams(float(pid.kp), float(pid.ki), float(pid.kd), float(pid.u_min),
                                             float(pid.u_max), float(pid.d_cutoff_hz))
                                   for pid in (self.roll, self.pitch, self.yaw)))

    def initial_state(self) -> PidAttitudeState:
        return PidAttitudeState()

    def step(self, state: PidAttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], PidAttitudeState, dict[str, float]]:
        """One inner-loop step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        o = _pid_attitude_kernel(self._params, state.roll, state.pitch, state.yaw, body_attitude_of(est),
                                 attitude_reference_of(target), float(dt))
        outputs = {"i_roll": o.roll.integral, "i_pitch": o.pitch.integral, "i_yaw": o.yaw.integral}
        return ((o.tau_pitch, o.tau_roll, o.tau_yaw),
                PidAttitudeState(o.roll, o.pitch, o.yaw), outputs)


#: One step of the attitude PIDs, as :func:`_pid_attitude_kernel` returns it: the torques (eq. 5's
#: signs applied) and each PID's next :data:`PidAxis`.
PidAttitudeOut = namedtuple("PidAttitudeOut", ("tau_pitch", "tau_roll", "tau_yaw", "roll", "pitch", "yaw"))


def _pid_attitude_kernel(att, roll, pitch, yaw, est, ref, dt):
    """The attitude PIDs in scalar form (:class:`PidAttitudeLaw` and the fast rollout run this).

    ``att``: :data:`PidAttitudeParams`; ``roll``, ``pitch``, ``yaw``: the PIDs' :data:`PidAxis`;
    ``est``: :data:`~px4_smc.control.base.BodyAttitude`; ``ref``:
    :data:`~px4_smc.control.base.AttitudeReference`, whose rates are fed forward (its
    accelerations are not used); ``dt`` in s.

    Returns
    -------
    PidAttitudeOut
        tau_pitch, tau_roll, tau_yaw and the roll, pitch, yaw PIDs at the next step.
    """
    phi, theta, psi = est.phi, est.theta, est.psi
    phid, thetad, psid = euler_rates(phi, theta, est.p, est.q, est.r)
    u_roll, roll = _pid_run(att.roll, roll, ref.phi - phi, dt, phi, phid, True, ref.rate_phi)
    u_pitch, pitch = _pid_run(att.pitch, pitch, ref.theta - theta, dt, theta, thetad, True, ref.rate_theta)
    u_yaw, yaw = _pid_run(att.yaw, yaw, wrap_pi(ref.psi - psi), dt, psi, psid, True, ref.rate_psi)
    tau_r = -u_roll  # eq. (5): positive tau_R rolls negatively
    tau_p = -u_pitch  # eq. (5): positive tau_P pitches negatively
    tau_y = u_yaw  # eq. (5): positive tau_Y yaws positively
    return PidAttitudeOut(tau_p, tau_r, tau_y, roll, pitch, yaw)


# --------------------------------------------------------------------------- outer loops


def thrust_and_attitude(a_x: float, a_y: float, a_z: float, phi: float, theta: float, psi: float,
                        mass: float, t_max: float, gravity: float, tilt_max_deg: float,
                        ) -> tuple[float, float, float]:
    """Desired NED acceleration -> (tau_T, des_phi, des_theta).

    tau_T from eq. (1)'s z row and eq. (5), drag neglected:
    ``tau_T = 1 + m (g - a_z) / (4 Tmax cos phi cos theta)``, which is the hover
    feed-forward ``1 + m g / (4 Tmax cos phi cos theta)`` when a_z = 0; clipped to [1, 2].
    des_phi, des_theta from eq. (1)'s x, y rows, ``x-ddot = -(T/m) u1``, and eq. (13)
    (:func:`~px4_smc.control.base.attitude_from_u`), with the thrust T just commanded.
    """
    cc = max(math.cos(phi) * math.cos(theta), COS_GUARD)
    tau_t = 1.0 + mass * (gravity - a_z) / (4.0 * t_max * cc)
    tau_t = min(2.0, max(1.0, tau_t))
    thrust = t_max * (4.0 * tau_t - 4.0)  # eq. (5)
    thrust = max(thrust, 0.05 * 4.0 * t_max)  # as the SMC: u = -m a / T divides by T
    u1 = -mass * a_x / thrust
    u2 = -mass * a_y / thrust
    des_phi, des_theta = attitude_from_u(u1, u2, psi, tilt_max_deg)
    return tau_t, des_phi, des_theta


def _acc_limits_f(mass, t_max, gravity, tilt_max_deg):
    """PID output limits (m/s^2): |a_xy| <= g tan(tilt); a_z in [g - 4 Tmax / m, g] (level, tau_T in [1, 2])."""
    a_xy = gravity * math.tan(math.radians(tilt_max_deg))
    return a_xy, gravity - 4.0 * t_max / mass, gravity


@dataclass(frozen=True)
class PidPositionState:
    """Internal state of PID-position: the x, y, z PIDs."""

    x: PidAxis = _PID_START
    y: PidAxis = _PID_START
    z: PidAxis = _PID_START


@dataclass(frozen=True)
class PidPositionLaw:
    """Figure 2: position errors -> desired acceleration -> des_phi, des_theta, tau_T."""

    gains: PidPositionGains
    vehicle: VehicleParams
    gravity: float
    name: str = "pid-position"

    def initial_state(self) -> PidPositionState:
        return PidPositionState()

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return pack_pid_gains(self.gains), pack_vehicle(self.vehicle, self.gravity)

    def step(self, state: PidPositionState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, PidPositionState, dict[str, float]]:
        """One outer-loop step -> (AttitudeTarget, next state, logged signals)."""
        gk, vp = self._packed
        o = _pid_position_kernel(gk, vp, state.x, state.y, state.z, kinematics_of(est), reference_of(sp), float(dt))
        target = AttitudeTarget(euler=(o.des_phi, o.des_theta, sp.yaw), tau_thrust=o.tau_thrust,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        outputs = {"a_x": o.a_x, "a_y": o.a_y, "a_z": o.a_z,
                   "i_x": o.x.integral, "i_y": o.y.integral, "i_z": o.z.integral}
        return target, PidPositionState(o.x, o.y, o.z), outputs


#: One step of Figure 2's outer loop, as :func:`_pid_position_kernel` returns it: tau_T and eq. (13)'s
#: attitude, the desired acceleration (m/s^2, NED) they come from, and the x, y, z PIDs' next :data:`PidAxis`.
PidPositionOut = namedtuple("PidPositionOut", ("tau_thrust", "des_phi", "des_theta", "a_x", "a_y", "a_z",
                                               "x", "y", "z"))


def _pid_position_kernel(gk, vp, pid_x, pid_y, pid_z, est, ref, dt):
    """Figure 2's outer loop in scalar form (:class:`PidPositionLaw` and the fast rollout run this).

    ``gk`` = :func:`pack_pid_gains` of :class:`PidPositionGains`, ``vp`` =
    :func:`px4_smc.model.dynamics.pack_vehicle`; ``pid_x``, ``pid_y``, ``pid_z``: the
    PIDs' :data:`PidAxis`; ``est``: :data:`~px4_smc.control.base.Kinematics`, ``ref``:
    :data:`~px4_smc.control.base.Reference`; ``dt`` in s.

    Returns
    -------
    PidPositionOut
    """
    m, t_max, gravity = vp[VP_M], vp[VP_TMAX], vp[VP_G]
    tilt = gk[PP_TILT]
    a_xy, az_min, az_max = _acc_limits_f(m, t_max, gravity, tilt)
    # position PIDs, derivative on the measured velocity -> desired acceleration (m/s^2, NED)
    a_x, pid_x = _pid_run(_pid_params(gk, PP_KX, -a_xy, a_xy, 0.0), pid_x, ref.x - est.x, dt, est.x, est.vx,
                          True, ref.vx)
    a_y, pid_y = _pid_run(_pid_params(gk, PP_KY, -a_xy, a_xy, 0.0), pid_y, ref.y - est.y, dt, est.y, est.vy,
                          True, ref.vy)
    a_z, pid_z = _pid_run(_pid_params(gk, PP_KZ, az_min, az_max, 0.0), pid_z, ref.z - est.z, dt, est.z, est.vz,
                          True, ref.vz)
    a_x += ref.ax  # trajectory feed-forward (zero for steps)
    a_y += ref.ay
    a_z += ref.az
    tau_t, des_phi, des_theta = thrust_and_attitude(a_x, a_y, a_z, est.phi, est.theta, est.psi, m, t_max, gravity,
                                                    tilt)
    return PidPositionOut(tau_t, des_phi, des_theta, a_x, a_y, a_z, pid_x, pid_y, pid_z)


@dataclass(frozen=True)
class PidRateState:
    """Internal state of PID-rate: the x, y, z position PIDs and the vx, vy, vz velocity PIDs."""

    x: PidAxis = _PID_START
    y: PidAxis = _PID_START
    z: PidAxis = _PID_START
    vx: PidAxis = _PID_START
    vy: PidAxis = _PID_START
    vz: PidAxis = _PID_START


@dataclass(frozen=True)
class PidRateLaw:
    """Figure 3: position errors -> velocity setpoint (limited) -> velocity errors -> acceleration."""

    gains: PidRateGains
    vehicle: VehicleParams
    gravity: float
    name: str = "pid-rate"

    def initial_state(self) -> PidRateState:
        return PidRateState()

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return pack_pid_gains(self.gains), pack_vehicle(self.vehicle, self.gravity)

    def step(self, state: PidRateState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, PidRateState, dict[str, float]]:
        """One outer-loop step -> (AttitudeTarget, next state, logged signals)."""
        gk, vp = self._packed
        o = _pid_rate_kernel(gk, vp, state.x, state.y, state.z, state.vx, state.vy, state.vz,
                             kinematics_of(est), reference_of(sp), float(dt))
        target = AttitudeTarget(euler=(o.des_phi, o.des_theta, sp.yaw), tau_thrust=o.tau_thrust,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        outputs = {"vsp_x": o.vsp_x, "vsp_y": o.vsp_y, "vsp_z": o.vsp_z, "a_x": o.a_x, "a_y": o.a_y, "a_z": o.a_z,
                   "i_vx": o.vx.integral, "i_vy": o.vy.integral, "i_vz": o.vz.integral, "i_z": o.z.integral}
        return target, PidRateState(o.x, o.y, o.z, o.vx, o.vy, o.vz), outputs


#: One step of Figure 3's outer loop, as :func:`_pid_rate_kernel` returns it: tau_T and eq. (13)'s
#: attitude, the limited velocity setpoint (m/s) and desired acceleration (m/s^2, NED), and the
#: x, y, z, vx, vy, vz PIDs' next :data:`PidAxis`.
PidRateOut = namedtuple("PidRateOut", ("tau_thrust", "des_phi", "des_theta", "vsp_x", "vsp_y", "vsp_z",
                                       "a_x", "a_y", "a_z", "x", "y", "z", "vx", "vy", "vz"))


def _pid_rate_kernel(gk, vp, pid_x, pid_y, pid_z, pid_vx, pid_vy, pid_vz, est, ref, dt):
    """Figure 3's outer loop in scalar form (:class:`PidRateLaw` and the fast rollout run this).

    ``gk`` = :func:`pack_pid_gains` of :class:`PidRateGains`; ``pid_*``: the position
    and velocity PIDs' :data:`PidAxis`; ``est``, ``ref`` as :func:`_pid_position_kernel`.

    Returns
    -------
    PidRateOut
    """
    m, t_max, gravity = vp[VP_M], vp[VP_TMAX], vp[VP_G]
    tilt, v_xy, v_z, fc = gk[PR_TILT], gk[PR_VXY], gk[PR_VZ], gk[PR_FC]
    a_xy, az_min, az_max = _acc_limits_f(m, t_max, gravity, tilt)
    # position PIDs -> velocity setpoint (m/s, NED), plus the trajectory's velocity
    vs_x, pid_x = _pid_run(_pid_params(gk, PR_KX, -v_xy, v_xy, 0.0), pid_x, ref.x - est.x, dt, est.x, est.vx,
                           True, ref.vx)
    vs_y, pid_y = _pid_run(_pid_params(gk, PR_KY, -v_xy, v_xy, 0.0), pid_y, ref.y - est.y, dt, est.y, est.vy,
                           True, ref.vy)
    vs_z, pid_z = _pid_run(_pid_params(gk, PR_KZ, -v_z, v_z, 0.0), pid_z, ref.z - est.z, dt, est.z, est.vz,
                           True, ref.vz)
    vs_x += ref.vx
    vs_y += ref.vy
    vs_z += ref.vz
    # section 2.1 limits: horizontal speed (norm) 20 m/s, vertical 10 m/s
    h = math.hypot(vs_x, vs_y)
    if h > v_xy:
        vs_x, vs_y = vs_x * v_xy / h, vs_y * v_xy / h
    vs_z = min(v_z, max(-v_z, vs_z))
    # velocity PIDs, derivative on the differenced (low-passed) measured velocity -> m/s^2
    vx, vy, vz = est.vx, est.vy, est.vz
    a_x, pid_vx = _pid_run(_pid_params(gk, PR_KVX, -a_xy, a_xy, fc), pid_vx, vs_x - vx, dt, vx, 0.0, False, 0.0)
    a_y, pid_vy = _pid_run(_pid_params(gk, PR_KVY, -a_xy, a_xy, fc), pid_vy, vs_y - vy, dt, vy, 0.0, False, 0.0)
    a_z, pid_vz = _pid_run(_pid_params(gk, PR_KVZ, az_min, az_max, fc), pid_vz, vs_z - vz, dt, vz, 0.0, False, 0.0)
    a_x += ref.ax  # trajectory feed-forward (zero for steps)
    a_y += ref.ay
    a_z += ref.az
    tau_t, des_phi, des_theta = thrust_and_attitude(a_x, a_y, a_z, est.phi, est.theta, est.psi, m, t_max, gravity,
                                                    tilt)
    return PidRateOut(tau_t, des_phi, des_theta, vs_x, vs_y, vs_z, a_x, a_y, a_z,
                      pid_x, pid_y, pid_z, pid_vx, pid_vy, pid_vz)


# The compiled rollout keeps a controller's state in one float array ``cs``: each PID's
# (integral, last, d) at the offsets below, and one started flag per loop (outer, inner).
PP_CS_X, PP_CS_Y, PP_CS_Z, PP_CS_OUTER_STARTED = 0, 3, 6, 9
PP_CS_ROLL, PP_CS_PITCH, PP_CS_YAW, PP_CS_INNER_STARTED = 10, 13, 16, 19
PP_CS_SIZE = 20
PR_CS_X, PR_CS_Y, PR_CS_Z, PR_CS_VX, PR_CS_VY, PR_CS_VZ, PR_CS_OUTER_STARTED = 0, 3, 6, 9, 12, 15, 18
PR_CS_ROLL, PR_CS_PITCH, PR_CS_YAW, PR_CS_INNER_STARTED = 19, 22, 25, 28
PR_CS_SIZE = 29
assert (PP_CS_PITCH, PP_CS_YAW, PP_CS_INNER_STARTED) == (PP_CS_ROLL + 3, PP_CS_ROLL + 6, PP_CS_ROLL + 9)
assert (PR_CS_PITCH, PR_CS_YAW, PR_CS_INNER_STARTED) == (PR_CS_ROLL + 3, PR_CS_ROLL + 6, PR_CS_ROLL + 9)


def _load_axis(cs, at, started):
    """The :data:`PidAxis` stored at ``cs[at:at + 3]``."""
    return PidAxis(cs[at], cs[at + 1], cs[at + 2], started)


def _store_axis(cs, at, a):
    """Store a :data:`PidAxis` at ``cs[at:at + 3]`` (its started flag is the loop's)."""
    cs[at], cs[at + 1], cs[at + 2] = a.integral, a.last, a.d


def _pid_attitude_step(gk, att, cs, at, est, des_phi, des_theta, sp, dt):
    """The attitude PIDs of a compiled PID cascade (both figures' inner loop), state in place.

    ``att``: the roll, pitch, yaw gains' indices in ``gk`` (``PP_ATT`` / ``PR_ATT``); ``cs[at:at + 10]``:
    the roll, pitch, yaw PIDs and the inner loop's started flag (``P*_CS_ROLL`` .. ``P*_CS_INNER_STARTED``);
    ``est`` the 12-state, ``sp`` the reference row (its yaw, yaw rate). Returns the
    :data:`PidAttitudeOut`.
    """
    si = cs[at + 9] != 0.0
    a = _pid_attitude_kernel(_attitude_params(gk, att[0], att[1], att[2]),
                             _load_axis(cs, at, si), _load_axis(cs, at + 3, si),
                             _load_axis(cs, at + 6, si), body_attitude_from(est),
                             attitude_reference_from(des_phi, des_theta, sp), dt)
    _store_axis(cs, at, a.roll)
    _store_axis(cs, at + 3, a.pitch)
    _store_axis(cs, at + 6, a.yaw)
    cs[at + 9] = 1.0
    return a


def _pid_position_controller_kernel(gk, vp, cs, eo, sp, est, dt):
    """Figure 2 in scalar form for the compiled rollout: outer kernel then attitude kernel.

    ``cs`` (``PP_CS_SIZE`` floats, updated in place, layout ``PP_CS_*``): the x, y, z PIDs, started,
    then roll, pitch, yaw, started; ``eo`` / ``sp`` the 12-state and reference
    (x, y, z, vx, vy, vz, ax, ay, az, yaw, yaw_rate, yaw_accel) the outer law sees,
    ``est`` the 12-state the attitude law sees (as :func:`px4_smc.control.smc._smc_kernel`).
    Returns the clipped :class:`~px4_smc.control.base.Tau`, as :class:`~px4_smc.control.base.CascadeController`.
    """
    so = cs[PP_CS_OUTER_STARTED] != 0.0
    o = _pid_position_kernel(gk, vp, _load_axis(cs, PP_CS_X, so), _load_axis(cs, PP_CS_Y, so),
                             _load_axis(cs, PP_CS_Z, so), kinematics_from(eo), reference_from(sp), dt)
    a = _pid_attitude_step(gk, PP_ATT, cs, PP_CS_ROLL, est, o.des_phi, o.des_theta, sp, dt)
    _store_axis(cs, PP_CS_X, o.x)
    _store_axis(cs, PP_CS_Y, o.y)
    _store_axis(cs, PP_CS_Z, o.z)
    cs[PP_CS_OUTER_STARTED] = 1.0
    return clip_tau(o.tau_thrust, a.tau_pitch, a.tau_roll, a.tau_yaw)


def _pid_rate_controller_kernel(gk, vp, cs, eo, sp, est, dt):
    """Figure 3 in scalar form for the compiled rollout (as :func:`_pid_position_controller_kernel`).

    ``cs`` (``PR_CS_SIZE`` floats, layout ``PR_CS_*``): the x, y, z, vx, vy, vz PIDs, started, then
    roll, pitch, yaw, started.
    """
    so = cs[PR_CS_OUTER_STARTED] != 0.0
    o = _pid_rate_kernel(gk, vp, _load_axis(cs, PR_CS_X, so), _load_axis(cs, PR_CS_Y, so),
                         _load_axis(cs, PR_CS_Z, so), _load_axis(cs, PR_CS_VX, so), _load_axis(cs, PR_CS_VY, so),
                         _load_axis(cs, PR_CS_VZ, so), kinematics_from(eo), reference_from(sp), dt)
    a = _pid_attitude_step(gk, PR_ATT, cs, PR_CS_ROLL, est, o.des_phi, o.des_theta, sp, dt)
    _store_axis(cs, PR_CS_X, o.x)
    _store_axis(cs, PR_CS_Y, o.y)
    _store_axis(cs, PR_CS_Z, o.z)
    _store_axis(cs, PR_CS_VX, o.vx)
    _store_axis(cs, PR_CS_VY, o.vy)
    _store_axis(cs, PR_CS_VZ, o.vz)
    cs[PR_CS_OUTER_STARTED] = 1.0
    return clip_tau(o.tau_thrust, a.tau_pitch, a.tau_roll, a.tau_yaw)


# --------------------------------------------------------------------------- factories


def pid_position_controller(gains: PidPositionGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """Figure 2: PID-position-only (outer) + attitude PIDs (inner)."""
    return CascadeController(PidPositionLaw(gains, vehicle, gravity),
                             PidAttitudeLaw.from_gains(gains, "pid-position"), name="pid-position")


def pid_rate_controller(gains: PidRateGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """Figure 3: PID-rate (outer, position -> velocity -> acceleration) + attitude PIDs (inner)."""
    return CascadeController(PidRateLaw(gains, vehicle, gravity),
                             PidAttitudeLaw.from_gains(gains, "pid-rate"), name="pid-rate")
