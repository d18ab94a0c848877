"""PX4's multicopter attitude P + rate PID, as a pure inner loop (stock PX4 baseline).

This is ``mc_att_control`` (``AttitudeControl``: quaternion error with the
yaw weighting of ``MC_YAW_WEIGHT``) followed by ``mc_rate_control``
(``RateControl``: P on the rate error, I with PX4's integrator attenuation
and limit, D on the measured angular acceleration, FF on the rate setpoint),
with PX4's default parameters. It implements the
:class:`~px4_smc.control.base.AttitudeLaw` protocol, so the in-process
simulation, the fake vehicle (``--inner px4``) and a replay run the same code.

The law is written as scalar kernels (:func:`_px4_attitude_kernel`,
:func:`_px4_rate_sp_kernel`, :func:`_px4_rate_pid_kernel`: floats, tuples and the
namedtuple :data:`Px4RateState` in, namedtuples out, as :mod:`px4_smc.control.smc`),
so the fake vehicle's compiled path (``sitl.physics``) and the rollout jit-compile these
very functions; :class:`Px4AttitudeLaw` is the readable API around them.

PX4 produces a normalised torque ``u`` in [-1, 1] per axis; the paper's mixer
takes the virtual controls ``tau_R, tau_P, tau_Y`` (eq. 4-5). With eq. (5)'s
signs a positive ``tau_R`` gives a negative p-dot and a positive ``tau_P`` a
negative q-dot, while a positive ``tau_Y`` gives a positive r-dot, so::

    tau_R = -torque_scale * u_roll
    tau_P = -torque_scale * u_pitch
    tau_Y = +torque_scale * u_yaw

``torque_scale = 0.5`` is what PX4's control allocation does on a symmetric
quad X (a unit roll torque drives the motors +-0.5). The result is clipped to
the section 2.1 ranges (+-0.05, +-0.1), far below what PX4 would allow: the
paper's vehicle has little torque authority, which this law respects.

A PX4 airframe (:mod:`px4_smc.model.px4_airframe`, ``paper_limits = 0``) takes
PX4's own normalised torque ``u`` instead (clipped to [-1, 1], the integrator
held at that saturation) and allocates it with PX4's control-allocation matrix
for the airframe's rotor geometry; ``MC_YAW_TQ_CUTOFF`` low-passes the yaw
torque as PX4's ``mc_rate_control`` does (first order; identified on the
SITL logs, docs/px4-sitl.md).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, fields, replace

from ..estimate import StateEstimate
from ..frames import euler_to_quat, quat_between, quat_canonical, quat_conj, quat_mul
from ..model.mixer import TAU_P_HI, TAU_P_LO, TAU_R_HI, TAU_R_LO, TAU_Y_HI, TAU_Y_LO
from .base import AttitudeTarget

__all__ = ["Px4AttitudeParams", "Px4AttitudeState", "Px4AttitudeLaw", "Px4RateState", "Px4RatePidOut",
           "Px4AttitudeOut",
           "pack_px4_attitude_params",
           "airframe_attitude_params", "PX4_ATT_PARAM_NAMES"]


@dataclass(frozen=True)
class Px4AttitudeParams:
    """PX4's default attitude and rate-controller parameters (PX4 main, 2024-2025).

    Attributes
    ----------
    MC_ROLL_P, MC_PITCH_P, MC_YAW_P : float
        Attitude P gains (1/s): 6.5, 6.5, 2.8.
    MC_YAW_WEIGHT : float
        Yaw weight of the attitude error (-): 0.4.
    MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, MC_YAWRATE_MAX : float
        Rate setpoint limits (deg/s): 220, 220, 200.
    MC_ROLLRATE_P/I/D/FF/K, MC_PITCHRATE_*, MC_YAWRATE_* : float
        Rate PID (normalised torque per rad/s, per rad, per rad/s^2): roll and
        pitch P 0.15, I 0.2, D 0.003; yaw P 0.2, I 0.1, D 0; FF 0; K 1.
    MC_RR_INT_LIM, MC_PR_INT_LIM, MC_YR_INT_LIM : float
        Integrator limits (normalised torque): 0.3, 0.3, 0.3.
    torque_scale : float
        Normalised torque -> virtual control (see the module docstring).
    MC_YAW_TQ_CUTOFF : float
        Cutoff (Hz) of PX4's first-order low-pass on the yaw torque; 0 = off.
        PX4's default is 2 Hz; 0 here keeps the paper-plant emulation as it was
        (its yaw torque is clipped to the paper's range instead); an airframe
        file sets PX4's value.
    paper_limits : float
        1: torques clipped to the paper's section 2.1 ranges (the paper's plant);
        0: PX4's normalised torque in [-1, 1] (a PX4 airframe's allocation follows).
    """

    MC_ROLL_P: float = 6.5
    MC_PITCH_P: float = 6.5
    MC_YAW_P: float = 2.8
    MC_YAW_WEIGHT: float = 0.4
    MC_ROLLRATE_MAX: float = 220.0
    MC_PITCHRATE_MAX: float = 220.0
    MC_YAWRATE_MAX: float = 200.0
    MC_ROLLRATE_P: float = 0.15
    MC_ROLLRATE_I: float = 0.2
    MC_ROLLRATE_D: float = 0.003
    MC_ROLLRATE_FF: float = 0.0
    MC_ROLLRATE_K: float = 1.0
    MC_PITCHRATE_P: float = 0.15
    MC_PITCHRATE_I: float = 0.2
    MC_PITCHRATE_D: float = 0.003
    MC_PITCHRATE_FF: float = 0.0
    MC_PITCHRATE_K: float = 1.0
    MC_YAWRATE_P: float = 0.2
    MC_YAWRATE_I: float = 0.1
    MC_YAWRATE_D: float = 0.0
    MC_YAWRATE_FF: float = 0.0
    MC_YAWRATE_K: float = 1.0
    MC_RR_INT_LIM: float = 0.3
    MC_PR_INT_LIM: float = 0.3
    MC_YR_INT_LIM: float = 0.3
    torque_scale: float = 0.5
    MC_YAW_TQ_CUTOFF: float = 0.0
    paper_limits: float = 1.0


@dataclass(frozen=True)
class Px4AttitudeState:
    """Rate integrators (normalised torque), the previous body rates (rad/s), the filtered yaw torque,
    and the allocator's saturation per axis (+1 / -1: the last torque was not achieved upwards /
    downwards; 0: achieved), which the caller sets after allocating (PX4's control_allocator_status)."""

    integral: tuple[float, float, float] = (0.0, 0.0, 0.0)
    prev_rates: tuple[float, float, float] | None = None
    yaw_torque: float = 0.0
    saturation: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def kernel_state(self, rates: tuple[float, float, float]) -> "Px4RateState":
        """This state as the kernels take it; ``rates`` (rad/s) stand for the previous rates on the first step."""
        pp, pq, pr = self.prev_rates if self.prev_rates is not None else rates
        i0, i1, i2 = self.integral
        s0, s1, s2 = self.saturation
        return Px4RateState(i0, i1, i2, pp, pq, pr, self.yaw_torque, s0, s1, s2)


#: :class:`Px4AttitudeState` as :func:`_px4_rate_pid_kernel` and :func:`_px4_attitude_kernel` take it: the
#: rate integrators (normalised torque), the previous body rates (rad/s, for the D term on the measured
#: acceleration), the yaw-torque filter's state and the allocator's saturation per axis (+1 / 0 / -1).
Px4RateState = namedtuple("Px4RateState", ("i_roll", "i_pitch", "i_yaw", "prev_p", "prev_q", "prev_r",
                                           "yaw_torque", "sat_roll", "sat_pitch", "sat_yaw"))


PX4_ATT_PARAM_NAMES = tuple(f.name for f in fields(Px4AttitudeParams))
(A_ROLL_P, A_PITCH_P, A_YAW_P, A_YAW_WEIGHT, A_ROLLRATE_MAX, A_PITCHRATE_MAX, A_YAWRATE_MAX,
 A_RR_P, A_RR_I, A_RR_D, A_RR_FF, A_RR_K, A_PR_P, A_PR_I, A_PR_D, A_PR_FF, A_PR_K,
 A_YR_P, A_YR_I, A_YR_D, A_YR_FF, A_YR_K, A_RR_ILIM, A_PR_ILIM, A_YR_ILIM, A_TORQUE_SCALE,
 A_YAW_TQ_CUTOFF, A_PAPER_LIMITS) = range(len(PX4_ATT_PARAM_NAMES))

#: PX4 RateControl attenuates the integration for rate errors near 400 deg/s.
_I_ATTEN_RATE = math.radians(400.0)


def airframe_attitude_params(airframe) -> Px4AttitudeParams:
    """PX4's attitude and rate-controller parameters of a PX4 airframe (its logged ``px4`` parameters,
    :class:`~px4_smc.model.px4_airframe.Px4Airframe`), ``paper_limits`` off."""
    names = {f.name for f in fields(Px4AttitudeParams)}
    vals = {k: float(v) for k, v in airframe.px4.items() if k in names}
    return replace(Px4AttitudeParams(), **vals, paper_limits=0.0)


def pack_px4_attitude_params(p: Px4AttitudeParams) -> tuple[float, ...]:
    """The parameters as the plain tuple the scalar kernels take (order of the fields; ``A_*`` index it)."""
    return tuple(float(getattr(p, n)) for n in PX4_ATT_PARAM_NAMES)


def _dcm_z(w, x, y, z):
    """Third column of the rotation body -> NED (the body z axis in NED), in PX4's ``Dcmf`` arithmetic."""
    return (2 * (w * y + x * z), 2 * (y * z - w * x), w * w - x * x - y * y + z * z)


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _px4_rate_sp_kernel(pk, q, qd):
    """PX4 ``AttitudeControl::update`` in scalar form: attitude ``q``, setpoint ``qd`` (quaternions
    body -> NED, (w, x, y, z) tuples) -> body rate setpoint (rad/s)."""
    r = quat_between(_dcm_z(q[0], q[1], q[2], q[3]), _dcm_z(qd[0], qd[1], qd[2], qd[3]))
    if abs(r[1]) > 1.0 - 1e-5 or abs(r[2]) > 1.0 - 1e-5:
        r = qd  # 180 deg tilt error: use the full setpoint
    else:
        r = quat_mul(r, q)
    m = quat_canonical(quat_mul(quat_conj(r), qd))
    w0 = _clip(m[0], -1.0, 1.0)
    w3 = _clip(m[3], -1.0, 1.0)
    yw = pk[A_YAW_WEIGHT]
    d2 = quat_mul(r, (math.cos(yw * math.acos(w0)), 0.0, 0.0, math.sin(yw * math.asin(w3))))
    e = quat_canonical(quat_mul(quat_conj(q), d2))
    # PX4: the yaw gain is divided by the yaw weight so that it is MC_YAW_P overall
    gy = pk[A_YAW_P] / yw if yw > 0 else 0.0
    return (2.0 * e[1] * pk[A_ROLL_P], 2.0 * e[2] * pk[A_PITCH_P], 2.0 * e[3] * gy)


def _rate_axis(kp, ki, kd, kff, kk, ilim, sat_lim, rs, rate, prev, integral, sat, dt):
    """One axis of PX4 ``RateControl::update`` -> (u, next integral).

    ``sat`` is the allocator's saturation of this axis (PX4 ``setSaturationStatus``): +1 stops
    the integration upwards, -1 downwards.
    """
    err = rs - rate
    accel = (rate - prev) / dt if dt > 0 else 0.0
    out = kk * (kp * err + integral - kd * accel + kff * rs)
    u = _clip(out, -1.0, 1.0)
    # PX4 RateControl: attenuate the integration for large errors (> 400 deg/s)
    i_factor = max(0.0, 1.0 - (err / _I_ATTEN_RATE) ** 2)
    # anti-windup: stop integrating towards the saturation of the paper's tau range
    if abs(out) >= sat_lim and err * out > 0:
        i_factor = 0.0
    e_i = err
    if sat > 0.0 and e_i > 0.0:
        e_i = 0.0
    elif sat < 0.0 and e_i < 0.0:
        e_i = 0.0
    return u, _clip(integral + i_factor * ki * e_i * dt, -ilim, ilim)


#: One step of PX4's rate PID, as :func:`_px4_rate_pid_kernel` returns it: the normalised torques
#: (PX4's ``u``), the integrators at t + dt and the yaw-torque filter's state. A namedtuple: numba
#: passes it as a plain tuple.
Px4RatePidOut = namedtuple("Px4RatePidOut", ("u_roll", "u_pitch", "u_yaw", "i_roll", "i_pitch", "i_yaw",
                                             "yaw_torque"))

#: One step of the attitude P + rate PID, as :func:`_px4_attitude_kernel` returns it: the virtual
#: controls of eq. (5) (tau_P, tau_R, tau_Y), the integrators at t + dt, the body-rate setpoint
#: (rad/s), PX4's normalised torques and the yaw-torque filter's state.
Px4AttitudeOut = namedtuple("Px4AttitudeOut", ("tau_pitch", "tau_roll", "tau_yaw", "i_roll", "i_pitch", "i_yaw",
                                               "rate_sp_p", "rate_sp_q", "rate_sp_r", "u_roll", "u_pitch", "u_yaw",
                                               "yaw_torque"))


def _px4_rate_pid_kernel(pk, rates, rate_sp, st, dt):
    """PX4's rate PID in scalar form -> :data:`Px4RatePidOut`.

    ``rates``: the measured body rates (p, q, r), ``rate_sp`` their setpoints (rad/s); ``st``: the
    :data:`Px4RateState` (its ``yaw_torque`` is the state of the ``MC_YAW_TQ_CUTOFF`` low-pass,
    unused when 0); ``dt`` in s.
    """
    if pk[A_PAPER_LIMITS] != 0.0:
        s = pk[A_TORQUE_SCALE]
        lr, lp, ly = TAU_R_HI / s, TAU_P_HI / s, TAU_Y_HI / s
    else:  # a PX4 airframe: PX4's normalised torque saturates at +-1
        lr, lp, ly = 1.0, 1.0, 1.0
    u0, i0 = _rate_axis(pk[A_RR_P], pk[A_RR_I], pk[A_RR_D], pk[A_RR_FF], pk[A_RR_K], pk[A_RR_ILIM],
                        lr, rate_sp[0], rates[0], st.prev_p, st.i_roll, st.sat_roll, dt)
    u1, i1 = _rate_axis(pk[A_PR_P], pk[A_PR_I], pk[A_PR_D], pk[A_PR_FF], pk[A_PR_K], pk[A_PR_ILIM],
                        lp, rate_sp[1], rates[1], st.prev_q, st.i_pitch, st.sat_pitch, dt)
    u2, i2 = _rate_axis(pk[A_YR_P], pk[A_YR_I], pk[A_YR_D], pk[A_YR_FF], pk[A_YR_K], pk[A_YR_ILIM],
                        ly, rate_sp[2], rates[2], st.prev_r, st.i_yaw, st.sat_yaw, dt)
    yf = st.yaw_torque
    fc = pk[A_YAW_TQ_CUTOFF]
    if fc > 0.0 and dt > 0.0:  # PX4 mc_rate_control: first-order low-pass of the yaw torque
        yf += dt / (dt + 1.0 / (2.0 * math.pi * fc)) * (u2 - yf)
        u2 = _clip(yf, -1.0, 1.0)
    else:
        yf = u2
    return Px4RatePidOut(u0, u1, u2, i0, i1, i2, yf)


def _px4_attitude_kernel(pk, q, rates, qd, yaw_ff, st, dt):
    """Attitude P + rate PID in scalar form (``pk`` = :func:`pack_px4_attitude_params`).

    ``q``, ``qd``: the attitude and its setpoint (quaternions, (w, x, y, z) tuples); ``rates``: the
    body rates (p, q, r) (rad/s); ``yaw_ff``: the yaw-rate feed-forward (rad/s); ``st``: the
    :data:`Px4RateState`; ``dt`` in s. Floats and tuples in, a namedtuple out, so
    :class:`Px4AttitudeLaw`, the fake vehicle's compiled path and the rollout run this same function.

    Returns
    -------
    Px4AttitudeOut
        With ``paper_limits = 0`` tau is ``u`` scaled by ``torque_scale`` without the paper's clip;
        the airframe's allocation takes ``u``.
    """
    rs0, rs1, rs2 = _px4_rate_sp_kernel(pk, q, qd)
    # yaw-rate feed-forward, in the body frame (PX4 adds it along the body z seen from NED)
    if yaw_ff != 0.0:
        qw, qx, qy, qz = q
        # NED z axis in body coordinates: R^T e_z = third row of R
        rs0 += 2 * (qx * qz - qw * qy) * yaw_ff
        rs1 += 2 * (qy * qz + qw * qx) * yaw_ff
        rs2 += (qw * qw - qx * qx - qy * qy + qz * qz) * yaw_ff
    l0 = math.radians(pk[A_ROLLRATE_MAX])
    l1 = math.radians(pk[A_PITCHRATE_MAX])
    l2 = math.radians(pk[A_YAWRATE_MAX])
    rs0 = _clip(rs0, -l0, l0)
    rs1 = _clip(rs1, -l1, l1)
    rs2 = _clip(rs2, -l2, l2)
    o = _px4_rate_pid_kernel(pk, rates, (rs0, rs1, rs2), st, dt)
    s = pk[A_TORQUE_SCALE]
    # the module docstring: eq. (5)'s signs, a unit PX4 torque is torque_scale of a virtual control
    tau_r, tau_p, tau_y = -s * o.u_roll, -s * o.u_pitch, s * o.u_yaw
    if pk[A_PAPER_LIMITS] != 0.0:
        tau_r = _clip(tau_r, TAU_R_LO, TAU_R_HI)
        tau_p = _clip(tau_p, TAU_P_LO, TAU_P_HI)
        tau_y = _clip(tau_y, TAU_Y_LO, TAU_Y_HI)
    return Px4AttitudeOut(tau_p, tau_r, tau_y, o.i_roll, o.i_pitch, o.i_yaw, rs0, rs1, rs2,
                          o.u_roll, o.u_pitch, o.u_yaw, o.yaw_torque)


@dataclass(frozen=True)
class Px4AttitudeLaw:
    """PX4 attitude P + rate PID: AttitudeTarget -> (tau_P, tau_R, tau_Y).

    Parameters
    ----------
    params : Px4AttitudeParams
        PX4 parameters (defaults: PX4's).
    name : str
        ``"px4"``.

    Notes
    -----
    The attitude setpoint is ``target.euler`` (ZYX, rad), or ``target.quaternion``
    when a caller passes a target carrying one (the fake vehicle does, from
    SET_ATTITUDE_TARGET). ``target.euler_rate[2]`` is fed forward as the yaw
    rate (PX4's ``yaw_sp_move_rate``). ``dt`` (s) is the controller period.
    """

    params: Px4AttitudeParams = Px4AttitudeParams()
    name: str = "px4"

    @property
    def packed(self) -> tuple[float, ...]:
        """:func:`pack_px4_attitude_params` of ``params`` (computed once)."""
        pk = self.__dict__.get("_packed")
        if pk is None:
            pk = pack_px4_attitude_params(self.params)
            object.__setattr__(self, "_packed", pk)
        return pk

    def initial_state(self) -> Px4AttitudeState:
        return Px4AttitudeState()

    def rate_setpoint(self, est: StateEstimate, q_sp) -> tuple[float, float, float]:
        """PX4 ``AttitudeControl::update``: attitude error -> body rate setpoint (rad/s)."""
        return _px4_rate_sp_kernel(self.packed, tuple(float(c) for c in est.quaternion),
                                   tuple(float(c) for c in q_sp))

    def step(self, state: Px4AttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], Px4AttitudeState, dict[str, float]]:
        """One attitude + rate step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        q_sp = getattr(target, "quaternion", None)
        if q_sp is None:
            q_sp = euler_to_quat(*target.euler)
        rates = tuple(float(c) for c in est.rates)
        a = _px4_attitude_kernel(self.packed, tuple(float(c) for c in est.quaternion), rates,
                                 tuple(float(c) for c in q_sp), float(target.euler_rate[2]),
                                 state.kernel_state(rates), float(dt))
        out = {"rate_sp_p": a.rate_sp_p, "rate_sp_q": a.rate_sp_q, "rate_sp_r": a.rate_sp_r,
               "u_roll": a.u_roll, "u_pitch": a.u_pitch, "u_yaw": a.u_yaw}
        return ((a.tau_pitch, a.tau_roll, a.tau_yaw),
                Px4AttitudeState((a.i_roll, a.i_pitch, a.i_yaw), rates, a.yaw_torque), out)

    def _rate_pid(self, state: Px4AttitudeState, est: StateEstimate, rs, dt: float):
        """The rate PID alone (body-rate setpoints) -> ([u_roll, u_pitch, u_yaw], next state)."""
        rates = tuple(float(c) for c in est.rates)
        o = _px4_rate_pid_kernel(self.packed, rates, (float(rs[0]), float(rs[1]), float(rs[2])),
                                 state.kernel_state(rates), float(dt))
        return [o.u_roll, o.u_pitch, o.u_yaw], Px4AttitudeState((o.i_roll, o.i_pitch, o.i_yaw), rates,
                                                                 o.yaw_torque)


#: Every scalar function of this law, with the quaternion helpers of :mod:`px4_smc.frames` it calls, for a
#: caller that compiles them (``sitl.physics``, the rollout).
KERNELS = (quat_mul, quat_conj, quat_canonical, quat_between, _dcm_z, _clip, _px4_rate_sp_kernel, _rate_axis,
           _px4_rate_pid_kernel, _px4_attitude_kernel)
