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
from dataclasses import dataclass, fields, replace
from typing import Sequence

from ..estimate import StateEstimate
from ..frames import wrap_pi
from ..params import VehicleParams, quantity
from .base import AttitudeTarget, CascadeController, Setpoint, attitude_from_u

__all__ = [
    "Pid",
    "PidState",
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
    if rate is None:
        rate = (measurement - state.last) / dt if state.started and dt > 0.0 else 0.0
    d_raw = rate_ff - rate
    if state.started:
        d = state.d + lowpass_alpha(dt, pid.d_cutoff_hz) * (d_raw - state.d)
    else:
        d = d_raw
    u, integral = pid_update(pid.kp, pid.ki, pid.kd, pid.u_min, pid.u_max, state.integral, e, d, dt)
    return u, PidState(integral=integral, last=measurement, d=d, started=True)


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


# --------------------------------------------------------------------------- inner loop


@dataclass(frozen=True)
class PidAttitudeState:
    """Internal state of the attitude PIDs."""

    roll: PidState = PidState()
    pitch: PidState = PidState()
    yaw: PidState = PidState()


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
        return cls(
            roll=Pid(g.kp_roll, g.ki_roll, g.kd_roll, -TAU_PR_MAX, TAU_PR_MAX),
            pitch=Pid(g.kp_pitch, g.ki_pitch, g.kd_pitch, -TAU_PR_MAX, TAU_PR_MAX),
            yaw=Pid(g.kp_yaw, g.ki_yaw, g.kd_yaw, -TAU_Y_MAX, TAU_Y_MAX),
            name=name,
        )

    def initial_state(self) -> PidAttitudeState:
        return PidAttitudeState()

    def step(self, state: PidAttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], PidAttitudeState, dict[str, float]]:
        """One inner-loop step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        phi, theta, psi = float(est.euler[0]), float(est.euler[1]), float(est.euler[2])
        p, q, r = float(est.rates[0]), float(est.rates[1]), float(est.rates[2])
        phid, thetad, psid = euler_rates(phi, theta, p, q, r)
        des_phi, des_theta, des_psi = target.euler
        ff_phi, ff_theta, ff_psi = target.euler_rate

        u_roll, s_roll = pid_step(self.roll, state.roll, des_phi - phi, dt, phi, phid, ff_phi)
        u_pitch, s_pitch = pid_step(self.pitch, state.pitch, des_theta - theta, dt, theta, thetad, ff_theta)
        u_yaw, s_yaw = pid_step(self.yaw, state.yaw, wrap_pi(des_psi - psi), dt, psi, psid, ff_psi)

        tau_r = -u_roll  # eq. (5): positive tau_R rolls negatively
        tau_p = -u_pitch  # eq. (5): positive tau_P pitches negatively
        tau_y = u_yaw  # eq. (5): positive tau_Y yaws positively
        outputs = {"i_roll": s_roll.integral, "i_pitch": s_pitch.integral, "i_yaw": s_yaw.integral}
        return (tau_p, tau_r, tau_y), PidAttitudeState(s_roll, s_pitch, s_yaw), outputs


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


def _acc_limits(vehicle: VehicleParams, gravity: float, tilt_max_deg: float) -> tuple[float, float, float]:
    """PID output limits (m/s^2): |a_xy| <= g tan(tilt); a_z in [g - 4 Tmax / m, g] (level, tau_T in [1, 2])."""
    a_xy = gravity * math.tan(math.radians(tilt_max_deg))
    return a_xy, gravity - 4.0 * vehicle.T_max / vehicle.mass, gravity


@dataclass(frozen=True)
class PidPositionState:
    """Internal state of PID-position: the x, y, z PIDs."""

    x: PidState = PidState()
    y: PidState = PidState()
    z: PidState = PidState()


@dataclass(frozen=True)
class PidPositionLaw:
    """Figure 2: position errors -> desired acceleration -> des_phi, des_theta, tau_T."""

    gains: PidPositionGains
    vehicle: VehicleParams
    gravity: float
    name: str = "pid-position"

    @property
    def pids(self) -> tuple[Pid, Pid, Pid]:
        g = self.gains
        a_xy, az_min, az_max = _acc_limits(self.vehicle, self.gravity, g.tilt_max_deg)
        return (Pid(g.kp_x, g.ki_x, g.kd_x, -a_xy, a_xy),
                Pid(g.kp_y, g.ki_y, g.kd_y, -a_xy, a_xy),
                Pid(g.kp_z, g.ki_z, g.kd_z, az_min, az_max))

    def initial_state(self) -> PidPositionState:
        return PidPositionState()

    def step(self, state: PidPositionState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, PidPositionState, dict[str, float]]:
        """One outer-loop step -> (AttitudeTarget, next state, logged signals)."""
        v = self.vehicle
        x, y, z = float(est.position[0]), float(est.position[1]), float(est.position[2])
        vx, vy, vz = float(est.velocity[0]), float(est.velocity[1]), float(est.velocity[2])
        phi, theta, psi = float(est.euler[0]), float(est.euler[1]), float(est.euler[2])
        pid_x, pid_y, pid_z = self.pids

        # position PIDs, derivative on the measured velocity -> desired acceleration (m/s^2, NED)
        a_x, s_x = pid_step(pid_x, state.x, sp.position[0] - x, dt, x, vx, sp.velocity[0])
        a_y, s_y = pid_step(pid_y, state.y, sp.position[1] - y, dt, y, vy, sp.velocity[1])
        a_z, s_z = pid_step(pid_z, state.z, sp.position[2] - z, dt, z, vz, sp.velocity[2])
        a_x += sp.acceleration[0]  # trajectory feed-forward (zero for steps)
        a_y += sp.acceleration[1]
        a_z += sp.acceleration[2]

        tau_t, des_phi, des_theta = thrust_and_attitude(
            a_x, a_y, a_z, phi, theta, psi, v.mass, v.T_max, self.gravity, self.gains.tilt_max_deg)
        target = AttitudeTarget(euler=(des_phi, des_theta, sp.yaw), tau_thrust=tau_t,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        outputs = {"a_x": a_x, "a_y": a_y, "a_z": a_z,
                   "i_x": s_x.integral, "i_y": s_y.integral, "i_z": s_z.integral}
        return target, PidPositionState(s_x, s_y, s_z), outputs


@dataclass(frozen=True)
class PidRateState:
    """Internal state of PID-rate: the x, y, z position PIDs and the vx, vy, vz velocity PIDs."""

    x: PidState = PidState()
    y: PidState = PidState()
    z: PidState = PidState()
    vx: PidState = PidState()
    vy: PidState = PidState()
    vz: PidState = PidState()


@dataclass(frozen=True)
class PidRateLaw:
    """Figure 3: position errors -> velocity setpoint (limited) -> velocity errors -> acceleration."""

    gains: PidRateGains
    vehicle: VehicleParams
    gravity: float
    name: str = "pid-rate"

    @property
    def pids(self) -> tuple[Pid, Pid, Pid, Pid, Pid, Pid]:
        g = self.gains
        a_xy, az_min, az_max = _acc_limits(self.vehicle, self.gravity, g.tilt_max_deg)
        fc = g.vel_d_cutoff_hz
        return (Pid(g.kp_x, g.ki_x, g.kd_x, -g.vel_max_xy, g.vel_max_xy),
                Pid(g.kp_y, g.ki_y, g.kd_y, -g.vel_max_xy, g.vel_max_xy),
                Pid(g.kp_z, g.ki_z, g.kd_z, -g.vel_max_z, g.vel_max_z),
                Pid(g.kp_vx, g.ki_vx, g.kd_vx, -a_xy, a_xy, fc),
                Pid(g.kp_vy, g.ki_vy, g.kd_vy, -a_xy, a_xy, fc),
                Pid(g.kp_vz, g.ki_vz, g.kd_vz, az_min, az_max, fc))

    def initial_state(self) -> PidRateState:
        return PidRateState()

    def step(self, state: PidRateState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, PidRateState, dict[str, float]]:
        """One outer-loop step -> (AttitudeTarget, next state, logged signals)."""
        g, v = self.gains, self.vehicle
        x, y, z = float(est.position[0]), float(est.position[1]), float(est.position[2])
        vx, vy, vz = float(est.velocity[0]), float(est.velocity[1]), float(est.velocity[2])
        phi, theta, psi = float(est.euler[0]), float(est.euler[1]), float(est.euler[2])
        pid_x, pid_y, pid_z, pid_vx, pid_vy, pid_vz = self.pids

        # position PIDs -> velocity setpoint (m/s, NED), plus the trajectory's velocity
        vs_x, s_x = pid_step(pid_x, state.x, sp.position[0] - x, dt, x, vx, sp.velocity[0])
        vs_y, s_y = pid_step(pid_y, state.y, sp.position[1] - y, dt, y, vy, sp.velocity[1])
        vs_z, s_z = pid_step(pid_z, state.z, sp.position[2] - z, dt, z, vz, sp.velocity[2])
        vs_x += sp.velocity[0]
        vs_y += sp.velocity[1]
        vs_z += sp.velocity[2]
        # section 2.1 limits: horizontal speed (norm) 20 m/s, vertical 10 m/s
        h = math.hypot(vs_x, vs_y)
        if h > g.vel_max_xy:
            vs_x, vs_y = vs_x * g.vel_max_xy / h, vs_y * g.vel_max_xy / h
        vs_z = min(g.vel_max_z, max(-g.vel_max_z, vs_z))

        # velocity PIDs, derivative on the differenced (low-passed) measured velocity -> m/s^2
        a_x, s_vx = pid_step(pid_vx, state.vx, vs_x - vx, dt, vx)
        a_y, s_vy = pid_step(pid_vy, state.vy, vs_y - vy, dt, vy)
        a_z, s_vz = pid_step(pid_vz, state.vz, vs_z - vz, dt, vz)
        a_x += sp.acceleration[0]  # trajectory feed-forward (zero for steps)
        a_y += sp.acceleration[1]
        a_z += sp.acceleration[2]

        tau_t, des_phi, des_theta = thrust_and_attitude(
            a_x, a_y, a_z, phi, theta, psi, v.mass, v.T_max, self.gravity, g.tilt_max_deg)
        target = AttitudeTarget(euler=(des_phi, des_theta, sp.yaw), tau_thrust=tau_t,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        outputs = {"vsp_x": vs_x, "vsp_y": vs_y, "vsp_z": vs_z, "a_x": a_x, "a_y": a_y, "a_z": a_z,
                   "i_vx": s_vx.integral, "i_vy": s_vy.integral, "i_vz": s_vz.integral, "i_z": s_z.integral}
        return target, PidRateState(s_x, s_y, s_z, s_vx, s_vy, s_vz), outputs


# --------------------------------------------------------------------------- factories


def pid_position_controller(gains: PidPositionGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """Figure 2: PID-position-only (outer) + attitude PIDs (inner)."""
    return CascadeController(PidPositionLaw(gains, vehicle, gravity),
                             PidAttitudeLaw.from_gains(gains, "pid-position"), name="pid-position")


def pid_rate_controller(gains: PidRateGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """Figure 3: PID-rate (outer, position -> velocity -> acceleration) + attitude PIDs (inner)."""
    return CascadeController(PidRateLaw(gains, vehicle, gravity),
                             PidAttitudeLaw.from_gains(gains, "pid-rate"), name="pid-rate")
