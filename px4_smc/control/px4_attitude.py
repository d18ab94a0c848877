"""PX4's multicopter attitude P + rate PID, as a pure inner loop (stock PX4 baseline).

This is ``mc_att_control`` (``AttitudeControl``: quaternion error with the
yaw weighting of ``MC_YAW_WEIGHT``) followed by ``mc_rate_control``
(``RateControl``: P on the rate error, I with PX4's integrator attenuation
and limit, D on the measured angular acceleration, FF on the rate setpoint),
with PX4's default parameters. It implements the
:class:`~px4_smc.control.base.AttitudeLaw` protocol, so the in-process
simulation, the fake vehicle (``--inner px4``) and a replay run the same code.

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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..estimate import StateEstimate
from ..frames import euler_to_quat
from ..model.mixer import TAU_MAX, TAU_MIN
from .base import AttitudeTarget

__all__ = ["Px4AttitudeParams", "Px4AttitudeState", "Px4AttitudeLaw", "quat_mul", "quat_conj"]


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


@dataclass(frozen=True)
class Px4AttitudeState:
    """Rate integrators (normalised torque) and the previous body rates (rad/s)."""

    integral: tuple[float, float, float] = (0.0, 0.0, 0.0)
    prev_rates: tuple[float, float, float] | None = None


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a * b of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_conj(q) -> tuple[float, float, float, float]:
    """Conjugate (= inverse of a unit quaternion)."""
    return (q[0], -q[1], -q[2], -q[3])


def _dcm_z(q) -> tuple[float, float, float]:
    """Third column of the rotation body -> NED (the body z axis in NED)."""
    w, x, y, z = q
    return (2 * (w * y + x * z), 2 * (y * z - w * x), w * w - x * x - y * y + z * z)


def _quat_between(u, v) -> tuple[float, float, float, float]:
    """Shortest rotation taking unit vector u to unit vector v (PX4 ``Quatf(src, dst)``)."""
    cx = u[1] * v[2] - u[2] * v[1]
    cy = u[2] * v[0] - u[0] * v[2]
    cz = u[0] * v[1] - u[1] * v[0]
    d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    if d < -1.0 + 1e-6:  # opposite: rotate 180 deg about an axis orthogonal to u
        if abs(u[0]) < abs(u[2]):
            q = (0.0, 0.0, u[2], -u[1])
        else:
            q = (0.0, u[1], -u[0], 0.0)
    else:
        q = (d + math.sqrt(d * d + cx * cx + cy * cy + cz * cz), cx, cy, cz)
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q)  # type: ignore[return-value]


def _canonical(q):
    return q if q[0] >= 0.0 else tuple(-c for c in q)


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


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

    def initial_state(self) -> Px4AttitudeState:
        return Px4AttitudeState()

    def rate_setpoint(self, est: StateEstimate, q_sp) -> tuple[float, float, float]:
        """PX4 ``AttitudeControl::update``: attitude error -> body rate setpoint (rad/s)."""
        P = self.params
        q = tuple(float(c) for c in est.quaternion)
        qd = tuple(float(c) for c in q_sp)
        e_z = _dcm_z(q)
        e_z_d = _dcm_z(qd)
        qd_red = _quat_between(e_z, e_z_d)
        if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
            qd_red = qd  # 180 deg tilt error: use the full setpoint
        else:
            qd_red = quat_mul(qd_red, q)
        q_mix = _canonical(quat_mul(quat_conj(qd_red), qd))
        w0 = _clip(q_mix[0], -1.0, 1.0)
        w3 = _clip(q_mix[3], -1.0, 1.0)
        yw = P.MC_YAW_WEIGHT
        qd = quat_mul(qd_red, (math.cos(yw * math.acos(w0)), 0.0, 0.0, math.sin(yw * math.asin(w3))))
        qe = _canonical(quat_mul(quat_conj(q), qd))
        # PX4: the yaw gain is divided by the yaw weight so that it is MC_YAW_P overall
        gains = (P.MC_ROLL_P, P.MC_PITCH_P, P.MC_YAW_P / yw if yw > 0 else 0.0)
        rs = [2.0 * qe[i + 1] * gains[i] for i in range(3)]
        return (rs[0], rs[1], rs[2])

    def step(self, state: Px4AttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], Px4AttitudeState, dict[str, float]]:
        """One attitude + rate step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        P = self.params
        q_sp = getattr(target, "quaternion", None)
        if q_sp is None:
            q_sp = euler_to_quat(*target.euler)
        rs = list(self.rate_setpoint(est, q_sp))
        # yaw-rate feed-forward, in the body frame (PX4 adds it along the body z seen from NED)
        yaw_ff = target.euler_rate[2]
        if yaw_ff:
            q = est.quaternion
            w, x, y, z = (float(c) for c in q)
            # NED z axis in body coordinates: R^T e_z = third row of R
            ez_b = (2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z)
            for i in range(3):
                rs[i] += ez_b[i] * yaw_ff
        lim = (math.radians(P.MC_ROLLRATE_MAX), math.radians(P.MC_PITCHRATE_MAX), math.radians(P.MC_YAWRATE_MAX))
        rs = [_clip(rs[i], -lim[i], lim[i]) for i in range(3)]
        u, integral = self._rate_pid(state, est, rs, dt)
        s = P.torque_scale
        tau_r = _clip(-s * u[0], TAU_MIN[2], TAU_MAX[2])
        tau_p = _clip(-s * u[1], TAU_MIN[1], TAU_MAX[1])
        tau_y = _clip(s * u[2], TAU_MIN[3], TAU_MAX[3])
        rates = tuple(float(c) for c in est.rates)
        out = {"rate_sp_p": rs[0], "rate_sp_q": rs[1], "rate_sp_r": rs[2],
               "u_roll": u[0], "u_pitch": u[1], "u_yaw": u[2]}
        return (tau_p, tau_r, tau_y), Px4AttitudeState(integral, rates), out

    def _rate_pid(self, state: Px4AttitudeState, est: StateEstimate, rs, dt: float):
        P = self.params
        gains = ((P.MC_ROLLRATE_P, P.MC_ROLLRATE_I, P.MC_ROLLRATE_D, P.MC_ROLLRATE_FF, P.MC_ROLLRATE_K,
                  P.MC_RR_INT_LIM),
                 (P.MC_PITCHRATE_P, P.MC_PITCHRATE_I, P.MC_PITCHRATE_D, P.MC_PITCHRATE_FF, P.MC_PITCHRATE_K,
                  P.MC_PR_INT_LIM),
                 (P.MC_YAWRATE_P, P.MC_YAWRATE_I, P.MC_YAWRATE_D, P.MC_YAWRATE_FF, P.MC_YAWRATE_K,
                  P.MC_YR_INT_LIM))
        rates = [float(c) for c in est.rates]
        prev = state.prev_rates if state.prev_rates is not None else tuple(rates)
        u = [0.0, 0.0, 0.0]
        integral = list(state.integral)
        for i, (kp, ki, kd, kff, kk, ilim) in enumerate(gains):
            err = rs[i] - rates[i]
            accel = (rates[i] - prev[i]) / dt if dt > 0 else 0.0
            out = kk * (kp * err + integral[i] - kd * accel + kff * rs[i])
            u[i] = _clip(out, -1.0, 1.0)
            # PX4 RateControl: attenuate the integration for large errors (> 400 deg/s)
            i_factor = max(0.0, 1.0 - (err / math.radians(400.0)) ** 2)
            # anti-windup: stop integrating towards the saturation of the paper's tau range
            sat_lim = (TAU_MAX[2], TAU_MAX[1], TAU_MAX[3])[i] / P.torque_scale
            if abs(out) >= sat_lim and err * out > 0:
                i_factor = 0.0
            integral[i] = _clip(integral[i] + i_factor * ki * err * dt, -ilim, ilim)
        return u, (integral[0], integral[1], integral[2])
