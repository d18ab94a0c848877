"""Eq. (6)-(36) with the observers of eq. (37)-(43): the paper's sliding-mode controller.

* :class:`SmcPositionLaw` — x/y (eq. 6-13) and altitude (eq. 14-18) with the
  x, y, z force observers; outputs des_phi, des_theta (eq. 13) and tau_T.
* :class:`SmcAttitudeLaw` — roll, pitch, yaw (eq. 19-36), the coupled solution
  [tau_R, tau_P, tau_Y] = A^-1 B, with the roll, pitch, yaw torque observers.

Errors are ``e = measured - desired`` as in the paper. All angles in rad,
positions NED in m; ``tau_*`` are the virtual controls of eq. (4)-(5).
"""

from __future__ import annotations

import math
from collections import namedtuple
from functools import cached_property
from dataclasses import dataclass, field, fields

from ..estimate import StateEstimate
from ..frames import wrap_pi
from ..model.dynamics import VP_G, VP_JX, VP_JY, VP_JZ, VP_K1, VP_K2, VP_L, VP_M, VP_QMAX, VP_TMAX, pack_vehicle
from ..model.mixer import TAU_P_HI, TAU_P_LO, TAU_R_HI, TAU_R_LO, TAU_T_HI, TAU_T_LO, TAU_Y_HI, TAU_Y_LO
from ..params import VehicleParams, quantity
from .base import (AttitudeTarget, CascadeController, Setpoint, attitude_from_u, attitude_reference_from,
                   attitude_reference_of, body_attitude_from, body_attitude_of, clip_tau, kinematics_from,
                   kinematics_of, reference_from, reference_of, sat)
from .observer import (ForceObservers, TorqueObservers, dob_step, force_observers_from,
                       torque_observers_from)

__all__ = [
    "SmcGains",
    "StabilityViolation",
    "stability_violations",
    "check_stability",
    "dependent_gains",
    "SmcPositionOut",
    "SmcAttitudeOut",
    "SmcPositionState",
    "SmcPositionLaw",
    "SmcAttitudeState",
    "SmcAttitudeLaw",
    "smc_controller",
    "pack_smc_gains",
    "SMC_GAIN_NAMES",
]

SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class SmcGains:
    """Table 7 and the fixed parameters of section 2.4.2.

    Units follow from the laws: ``a*`` (1/s), ``c_*`` (1/s), ``b1*`` (1/s^2),
    ``b2*`` (1/s), ``b3`` (1/s^2), ``b4`` (1/s); ``k2`` (1/s), ``k4`` (s/m... the
    tau_T per m/s), ``k5..k8`` are in virtual-control units per rad or rad/s.
    """

    a1: float = quantity("1/s", gt=0.0, doc="x/y sliding surface slope (eq. 7)")
    a2: float = quantity("1/s", gt=0.0, doc="z sliding surface slope (eq. 15)")
    k2: float = quantity("1/s", gt=0.0, doc="x/y damping gain (eq. 9); = a1")
    b1x: float = quantity("1/s^2", ge=0.0, doc="x adaptive gain on |e| (eq. 10)")
    b2x: float = quantity("1/s", ge=0.0, doc="x adaptive gain on |e_dot| (eq. 10)")
    b1y: float = quantity("1/s^2", ge=0.0, doc="y adaptive gain on |e|")
    b2y: float = quantity("1/s", ge=0.0, doc="y adaptive gain on |e_dot|")
    c_x: float = quantity("1/s", gt=0.0, doc="x reaching gain on s (eq. 9)")
    c_y: float = quantity("1/s", gt=0.0, doc="y reaching gain on s")
    b3: float = quantity("1/s^2", ge=0.0, doc="z adaptive gain on |e| (eq. 17)")
    b4: float = quantity("1/s", ge=0.0, doc="z adaptive gain on |e_dot| (eq. 17)")
    a3: float = quantity("1/s", gt=0.0, doc="roll/pitch sliding surface slope (eq. 21, 26)")
    k5: float = quantity("-", gt=0.0, doc="roll/pitch switching gain (eq. 22, 27)")
    k6: float = quantity("s", gt=0.0, doc="roll/pitch damping gain; a3 = 2 sqrt2 Tmax l k6 / J")
    a4: float = quantity("1/s", gt=0.0, doc="yaw sliding surface slope (eq. 31)")
    k7: float = quantity("-", gt=0.0, doc="yaw switching gain (eq. 32)")
    k8: float = quantity("s", gt=0.0, doc="yaw damping gain; a4 = 4 Qmax k8 / Jz")
    k4: float = quantity("s/m", gt=0.0, doc="z damping gain (eq. 16); a2 = 4 Tmax k4 / m")
    epsilon: float = quantity("-", gt=0.0, default=0.5, doc="boundary layer of sat (eq. 11)")
    k1: float = quantity("m/s^2", gt=0.0, default=0.001, doc="x/y switching gain floor (eq. 10)")
    k3: float = quantity("m/s^2", gt=0.0, default=0.1, doc="z switching gain floor (eq. 17)")
    k_ob: float = quantity("1/s", gt=0.0, default=5.0, doc="observer gain (eq. 38)")
    observers: bool = field(default=True, metadata={"unit": "-", "doc": "feed the six DOB estimates back"})
    tilt_max_deg: float = quantity("deg", gt=0.0, le=80.0, default=50.0, doc="tilt limit (section 2.1)")

SMC_GAIN_NAMES = tuple(f.name for f in fields(SmcGains))
(G_A1, G_A2, G_K2, G_B1X, G_B2X, G_B1Y, G_B2Y, G_CX, G_CY, G_B3, G_B4, G_A3, G_K5, G_K6, G_A4, G_K7, G_K8,
 G_K4, G_EPS, G_K1, G_K3, G_KOB, G_OBS, G_TILT) = range(len(SMC_GAIN_NAMES))


def pack_smc_gains(g: SmcGains) -> tuple[float, ...]:
    """The gains as the plain tuple the scalar kernels take (order of the fields; observers as 1.0 / 0.0)."""
    return tuple(float(getattr(g, n)) for n in SMC_GAIN_NAMES)


@dataclass(frozen=True)
class StabilityViolation:
    """One section 2.2 condition that a gain set breaks."""

    condition: str
    lhs: float
    rhs: float

    def __str__(self) -> str:
        return f"{self.condition} (is {self.lhs:.6g}, needs {self.rhs:.6g})"


#: Relative tolerance of the equality conditions: Table 7 prints 4 significant
#: digits (k6 = 0.0219 gives a3 = 8.176 against the printed 8.191, 0.18 %).
STABILITY_RTOL = 5e-3


def dependent_gains(a1: float, a2: float, a3: float, a4: float, vehicle: VehicleParams) -> dict[str, float]:
    """The gains fixed by the equality conditions of section 2.2 (eq. 12, 18, 23, 28, 33).

    Returns
    -------
    dict
        ``k2 = a1``, ``k4 = a2 m / (4 Tmax)``, ``k6 = a3 Jx / (2 sqrt2 Tmax l)``,
        ``k8 = a4 Jz / (4 Qmax)``.
    """
    v = vehicle
    return {
        "k2": a1,
        "k4": a2 * v.mass / (4.0 * v.T_max),
        "k6": a3 * v.Jx / (2.0 * SQRT2 * v.T_max * v.arm_length),
        "k8": a4 * v.Jz / (4.0 * v.Q_max),
    }


def stability_violations(g: SmcGains, vehicle: VehicleParams, rtol: float = STABILITY_RTOL,
                         ) -> list[StabilityViolation]:
    """Check the Lyapunov conditions of section 2.2 for a gain set and a vehicle.

    Returns
    -------
    list of StabilityViolation
        Empty when every condition holds: a1 = k2 (eq. 12), a2 = 4 Tmax k4 / m
        (eq. 18), a3 = 2 sqrt2 Tmax l k6 / Jx = 2 sqrt2 Tmax l k6 / Jy (eq. 23, 28),
        a4 = 4 Qmax k8 / Jz (eq. 33), and positive switching gains k1', c, k3', k5, k7.
    """
    v = vehicle
    out: list[StabilityViolation] = []

    def eq(name: str, lhs: float, rhs: float) -> None:
        if not abs(lhs - rhs) <= rtol * max(abs(lhs), abs(rhs)):
            out.append(StabilityViolation(name, lhs, rhs))

    eq("a1 = k2 (eq. 12)", g.a1, g.k2)
    eq("a2 = 4 Tmax k4 / m (eq. 18)", g.a2, 4 * v.T_max * g.k4 / v.mass)
    eq("a3 = 2 sqrt(2) Tmax l k6 / Jx (eq. 23)", g.a3, 2 * SQRT2 * v.T_max * v.arm_length * g.k6 / v.Jx)
    eq("a3 = 2 sqrt(2) Tmax l k6 / Jy (eq. 28)", g.a3, 2 * SQRT2 * v.T_max * v.arm_length * g.k6 / v.Jy)
    eq("a4 = 4 Qmax k8 / Jz (eq. 33)", g.a4, 4 * v.Q_max * g.k8 / v.Jz)
    for name in ("k1", "c_x", "c_y", "k3", "k5", "k7", "k_ob", "epsilon"):
        val = getattr(g, name)
        if not val > 0.0:
            out.append(StabilityViolation(f"{name} > 0", val, 0.0))
    return out


def check_stability(g: SmcGains, vehicle: VehicleParams, allow_unstable: bool = False) -> SmcGains:
    """Refuse a gain set that breaks section 2.2 unless explicitly allowed.

    Raises
    ------
    ValueError
        ``"stability: <condition> (is .., needs ..)"`` naming every broken condition.
    """
    bad = stability_violations(g, vehicle)
    if bad and not allow_unstable:
        raise ValueError("stability: expected the section 2.2 conditions to hold; broken: "
                         + "; ".join(map(str, bad)) + " (pass --allow-unstable-gains to fly anyway)")
    return g


def _adaptive_gain(floor: float, b_e: float, b_edot: float, e: float, edot: float) -> float:
    """Eq. (10) and (17): k' = max(k, b_e |e| + b_edot |e_dot|)."""
    k = b_e * abs(e) + b_edot * abs(edot)
    return k if k >= floor else floor


# --------------------------------------------------------------------------- outer loop

#: One step of the outer law (eq. 6-18, 37-40), as :func:`_smc_position_kernel` returns it. A
#: namedtuple: a plain tuple to numba (built and read in compiled code at no cost), names to a reader.
SmcPositionOut = namedtuple("SmcPositionOut", (
    "des_phi", "des_theta",  # eq. (13), tilt limited (rad)
    "tau_thrust",  # eq. (16) with the z observer's share, clipped (tau_T)
    "z_x", "z_y", "z_z",  # the x, y, z observers' z_in at t + dt (eq. 39, m/s^2)
    "s_x", "s_y", "s_z",  # sliding variables, eq. (7) and (15) (m/s)
    "d_x", "d_y", "d_z",  # the observers' force estimates fed back, eq. (38) (m/s^2)
    "k1p_x", "k1p_y", "k3p_z",  # switching gains applied, eq. (10) and (17) (m/s^2)
    "u1", "u2",  # eq. (9): the horizontal thrust directions eq. (13) turns into des_phi, des_theta
))


@dataclass(frozen=True)
class SmcPositionState:
    """Internal state of the position law: the three force observers' z_in (m/s^2)."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    started: bool = False


@dataclass(frozen=True)
class SmcPositionLaw:
    """x, y (eq. 6-13) and z (eq. 14-18) sliding-mode laws with force observers."""

    gains: SmcGains
    vehicle: VehicleParams
    gravity: float
    name: str = "smc"

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Gains and vehicle as the kernel's float tuples, packed once (the node steps at 100 Hz)."""
        return pack_smc_gains(self.gains), pack_vehicle(self.vehicle, self.gravity)

    def initial_state(self) -> SmcPositionState:
        return SmcPositionState()

    def step(self, state: SmcPositionState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, SmcPositionState, dict[str, float]]:
        """One outer-loop step.

        Parameters
        ----------
        state : SmcPositionState
        est : StateEstimate
            Measured position, velocity (NED) and attitude.
        sp : Setpoint
            des_x, des_y, des_z (NED, m), their rates and accelerations, des_psi.
        dt : float
            Time since the previous step (s).

        Returns
        -------
        (AttitudeTarget, SmcPositionState, dict)
            des_phi, des_theta, des_psi and tau_T; next state; logged signals.
        """
        o = _smc_position_kernel(*self._packed, ForceObservers(*state.z_in, state.started), kinematics_of(est),
                                 reference_of(sp), float(dt))
        # eq. (13)'s attitude and eq. (16)'s thrust go to the inner loop; the yaw reference passes through
        target = AttitudeTarget(euler=(o.des_phi, o.des_theta, sp.yaw), tau_thrust=o.tau_thrust,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        outputs = {"s_x": o.s_x, "s_y": o.s_y, "s_z": o.s_z, "d_x": o.d_x, "d_y": o.d_y, "d_z": o.d_z,
                   "k1p_x": o.k1p_x, "k1p_y": o.k1p_y, "k3p_z": o.k3p_z, "u1": o.u1, "u2": o.u2}
        return target, SmcPositionState((o.z_x, o.z_y, o.z_z), True), outputs


def _smc_position_kernel(gk, vp, obs, est, ref, dt):
    """The outer loop in scalar form: x/y (eq. 6-13), z (eq. 14-18), x/y/z observers (eq. 37-40).

    Floats and namedtuples of floats in and out (``gk`` = :func:`pack_smc_gains`, ``vp`` =
    :func:`px4_smc.model.dynamics.pack_vehicle`; ``obs``: the observers,
    :data:`~px4_smc.control.observer.ForceObservers`; ``est``: :data:`~px4_smc.control.base.Kinematics`; ``ref``:
    :data:`~px4_smc.control.base.Reference`; ``dt`` in s), so :class:`SmcPositionLaw`
    and the compiled fast rollout run this same function: :func:`_smc_position_core`
    with the paper's gains (eq. 10 and 17 switching gains, no extra; reaching gains c_x, c_y).

    Returns
    -------
    SmcPositionOut
        des_phi, des_theta, tau_thrust, the observers' z_in at t + dt, the sliding variables,
        the observers' estimates, the switching gains, u1, u2.
    """
    return _smc_position_core(gk, vp, obs, est, ref, dt, 0.0, 0.0, 0.0, gk[G_CX], gk[G_CY])


def _smc_position_core(gk, vp, obs, est, ref, dt, kx_add, ky_add, kz_add, c_x, c_y):
    """Eq. (6)-(18) and (37)-(40) with the switching and reaching gains given by the caller.

    The one copy of the outer sliding-mode law. The SMC calls it with
    ``kx_add = ky_add = kz_add = 0`` and ``c_x, c_y`` of Table 7; the adaptive SMC
    (:mod:`px4_smc.control.asmc`) with its online gains: ``k*_add`` (m/s^2) are added to
    the switching gains of eq. (10) and (17), ``c_x, c_y`` (1/s) replace the reaching
    gains of eq. (9). Returns as :func:`_smc_position_kernel`, ``k1p_*``/``k3p_z`` being
    the switching gains applied.
    """
    a1, a2, k2 = gk[G_A1], gk[G_A2], gk[G_K2]
    k4, k_ob, eps = gk[G_K4], gk[G_KOB], gk[G_EPS]
    m, K1, Tmax, gravity = vp[VP_M], vp[VP_K1], vp[VP_TMAX], vp[VP_G]
    vx, vy, vz = est.vx, est.vy, est.vz
    phi, theta, psi = est.phi, est.theta, est.psi
    z_x, z_y, z_z = obs.z_x, obs.z_y, obs.z_z
    if not obs.started:  # start each observer at d_ob = 0 for the current velocity
        z_x, z_y, z_z = -k_ob * vx, -k_ob * vy, -k_ob * vz
    d_x, d_y, d_z = (z_x + k_ob * vx, z_y + k_ob * vy, z_z + k_ob * vz)  # eq. (38)
    if gk[G_OBS] == 0.0:
        d_x = d_y = d_z = 0.0

    cc = math.cos(phi) * math.cos(theta)
    cc = max(cc, math.cos(math.radians(80.0)))  # guard the 1/(cos phi cos theta) of eq. (16)

    # --- altitude, eq. (14)-(18)
    e_z = est.z - ref.z  # e = measured - desired, as the paper
    ed_z = vz - ref.vz
    s_z = a2 * e_z + ed_z  # eq. (15)
    k3p = _adaptive_gain(gk[G_K3], gk[G_B3], gk[G_B4], e_z, ed_z) + kz_add  # eq. (17)
    tau_model = (m / (4.0 * cc * Tmax) * k3p * sat(s_z / eps)  # eq. (16)
                 + k4 * ed_z / cc
                 + (-K1 * vz * abs(vz) + m * gravity - m * ref.az) / (4.0 * Tmax * cc)
                 + 1.0)
    tau_t = tau_model + d_z * m / (4.0 * Tmax * cc)  # observer feedback, as eq. (40) for z
    tau_t = min(TAU_T_HI, max(TAU_T_LO, tau_t))
    thrust = Tmax * (4.0 * tau_t - 4.0)  # eq. (5)
    # the x/y laws and observers see the thrust of the law's model, eq. (16) without the z observer's
    # share: a mass or rotor mismatch is then the z observer's alone, not a lagged error in x and y too.
    # Clipped by itself: with the collective at its limit the observer's share would otherwise eat
    # the model's thrust and eq. (9)'s tilt would grow without bound
    thrust_model = Tmax * (4.0 * min(TAU_T_HI, max(TAU_T_LO, tau_model)) - 4.0)
    thrust_ctrl = max(thrust_model, 0.05 * 4.0 * Tmax)  # the x/y laws divide by Thrust

    # --- x and y, eq. (6)-(12), with observer feedback eq. (40)
    e_x, ed_x = est.x - ref.x, vx - ref.vx
    e_y, ed_y = est.y - ref.y, vy - ref.vy
    s_x = a1 * e_x + ed_x  # eq. (7)
    s_y = a1 * e_y + ed_y
    k1p_x = _adaptive_gain(gk[G_K1], gk[G_B1X], gk[G_B2X], e_x, ed_x) + kx_add  # eq. (10)
    k1p_y = _adaptive_gain(gk[G_K1], gk[G_B1Y], gk[G_B2Y], e_y, ed_y) + ky_add
    mt = m / thrust_ctrl
    u1 = (k1p_x * mt * sat(s_x / eps) + k2 * mt * ed_x + c_x * mt * s_x  # eq. (9)
          - K1 * vx * abs(vx) / thrust_ctrl - mt * ref.ax) + d_x * mt  # eq. (40)
    u2 = (k1p_y * mt * sat(s_y / eps) + k2 * mt * ed_y + c_y * mt * s_y
          - K1 * vy * abs(vy) / thrust_ctrl - mt * ref.ay) + d_y * mt

    # --- desired attitude, eq. (13), with the tilt limit of section 2.1 (shared with the PIDs)
    des_phi, des_theta = attitude_from_u(u1, u2, psi, gk[G_TILT])
    sps, cps = math.sin(psi), math.cos(psi)

    # --- advance the observers with the model of eq. (37) and the controls applied
    sf, cf = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    f_x = -((sf * sps + cf * st * cps) * thrust_ctrl + K1 * vx * abs(vx)) / m
    f_y = -((-sf * cps + cf * st * sps) * thrust_ctrl + K1 * vy * abs(vy)) / m
    f_z = -((cf * ct) * thrust + K1 * vz * abs(vz)) / m + gravity
    _, z_x = dob_step(z_x, vx, f_x, k_ob, dt)  # eq. (38), second line: z_in at t + dt
    _, z_y = dob_step(z_y, vy, f_y, k_ob, dt)
    _, z_z = dob_step(z_z, vz, f_z, k_ob, dt)
    return SmcPositionOut(des_phi, des_theta, tau_t, z_x, z_y, z_z, s_x, s_y, s_z, d_x, d_y, d_z, k1p_x, k1p_y, k3p,
                          u1, u2)


# --------------------------------------------------------------------------- inner loop

#: One step of the inner law (eq. 19-36, 41-43), as :func:`_smc_attitude_kernel` returns it.
SmcAttitudeOut = namedtuple("SmcAttitudeOut", (
    "tau_pitch", "tau_roll", "tau_yaw",  # eq. (34)-(36) with the observers' share, clipped (tau_P, tau_R, tau_Y)
    "z_p", "z_q", "z_r",  # the roll, pitch, yaw observers' z_in at t + dt (eq. 42, rad/s^2)
    "s_phi", "s_theta", "s_psi",  # sliding variables, eq. (21), (26), (31) (rad/s)
    "d_p", "d_q", "d_r",  # the observers' torque estimates fed back (eq. 42-43, rad/s^2)
))


@dataclass(frozen=True)
class SmcAttitudeState:
    """Internal state of the attitude law: roll, pitch, yaw observers' z_in (rad/s^2)."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    started: bool = False


#: Roll and pitch are clamped to this for the trigonometric factors of eq. (19)-(36),
#: which are singular at 90 deg; the tilt limit keeps real flight far below it.
ANGLE_GUARD = math.radians(80.0)


@dataclass(frozen=True)
class SmcAttitudeLaw:
    """Roll, pitch, yaw sliding-mode laws (eq. 19-36) with torque observers (eq. 41-43)."""

    gains: SmcGains
    vehicle: VehicleParams
    name: str = "smc"

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Gains and vehicle as the kernel's float tuples, packed once."""
        return pack_smc_gains(self.gains), pack_vehicle(self.vehicle, 0.0)

    def initial_state(self) -> SmcAttitudeState:
        return SmcAttitudeState()

    def step(self, state: SmcAttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], SmcAttitudeState, dict[str, float]]:
        """One inner-loop step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        a = _smc_attitude_kernel(*self._packed, TorqueObservers(*state.z_in, state.started), body_attitude_of(est),
                                 attitude_reference_of(target), float(dt))
        outputs = {"s_phi": a.s_phi, "s_theta": a.s_theta, "s_psi": a.s_psi,
                   "d_p": a.d_p, "d_q": a.d_q, "d_r": a.d_r}
        return (a.tau_pitch, a.tau_roll, a.tau_yaw), SmcAttitudeState((a.z_p, a.z_q, a.z_r), True), outputs


def _smc_attitude_kernel(gk, vp, obs, est, ref, dt):
    """The inner loop in scalar form: roll, pitch, yaw (eq. 19-36) with torque observers (eq. 41-43).

    Floats and namedtuples of floats in and out (``gk``, ``vp`` as :func:`_smc_position_kernel`;
    ``obs``: the observers, :data:`~px4_smc.control.observer.TorqueObservers`; ``est``:
    :data:`~px4_smc.control.base.BodyAttitude`; ``ref``:
    :data:`~px4_smc.control.base.AttitudeReference`; ``dt`` in s), so :class:`SmcAttitudeLaw`
    and the compiled fast rollout run this same function: :func:`_smc_attitude_core` with
    Table 7's switching gains (k5 for roll and pitch, k7 for yaw).

    Returns
    -------
    SmcAttitudeOut
        tau_pitch, tau_roll, tau_yaw, the observers' z_in at t + dt, the sliding variables, the
        observers' estimates.
    """
    return _smc_attitude_core(gk, vp, obs, est, ref, dt, gk[G_K5], gk[G_K5], gk[G_K7])


def _smc_attitude_core(gk, vp, obs, est, ref, dt, k5_phi, k5_theta, k7):
    """Eq. (19)-(36) and (41)-(43) with the switching gains of roll, pitch (eq. 22, 27) and yaw
    (eq. 32) given by the caller: the one copy of the inner sliding-mode law, for the SMC
    (Table 7's k5, k5, k7) and the adaptive SMC (its online gains). Returns as
    :func:`_smc_attitude_kernel`.
    """
    Jx, Jy, Jz, K2 = vp[VP_JX], vp[VP_JY], vp[VP_JZ], vp[VP_K2]
    lT = vp[VP_L] * vp[VP_TMAX]
    Qm = vp[VP_QMAX]
    a3, k6 = gk[G_A3], gk[G_K6]
    a4, k8 = gk[G_A4], gk[G_K8]
    k_ob, eps = gk[G_KOB], gk[G_EPS]
    p, q, r = est.p, est.q, est.r
    phi = max(-ANGLE_GUARD, min(ANGLE_GUARD, est.phi))
    theta = max(-ANGLE_GUARD, min(ANGLE_GUARD, est.theta))
    z_p, z_q, z_r = obs.z_p, obs.z_q, obs.z_r
    if not obs.started:  # start each observer at d_ob = 0 for the current rate
        z_p, z_q, z_r = -k_ob * p, -k_ob * q, -k_ob * r
    d_p, d_q, d_r = (z_p + k_ob * p, z_q + k_ob * q, z_r + k_ob * r)  # eq. (42), first line
    if gk[G_OBS] == 0.0:
        d_p = d_q = d_r = 0.0

    sf, cf, tf = math.sin(phi), math.cos(phi), math.tan(phi)
    st, ct, tt = math.sin(theta), math.cos(theta), math.tan(theta)
    # Euler-angle rates from body rates, eq. (1)
    phid = p + q * tt * sf + r * tt * cf
    thetad = q * cf - r * sf
    psid = (q * sf + r * cf) / ct

    # eq. (20), (25), (30): the drift terms of phi-, theta-, psi-ddot
    f_phi = (q * (thetad * sf / ct**2 + tt * cf * phid) + r * (thetad * cf / ct**2 - tt * sf * phid)
             - (Jz - Jy) / Jx * q * r - K2 / Jx * p * abs(p)
             - (Jx - Jz) / Jy * p * r * tt * sf - K2 / Jy * q * abs(q) * tt * sf
             - (Jy - Jx) / Jz * p * q * tt * cf - K2 / Jz * r * abs(r) * tt * cf)
    f_theta = (-(q * sf * phid + r * cf * phid + (Jx - Jz) / Jy * p * r * cf + K2 / Jy * q * abs(q) * cf)
               + (Jy - Jx) / Jz * p * q * sf + K2 / Jz * r * abs(r) * sf)
    f_psi = (q * (cf * ct * phid + sf * st * thetad) / ct**2
             + r * (-sf * ct * phid + cf * st * thetad) / ct**2
             - cf * (Jy - Jx) / (ct * Jz) * p * q - cf * K2 / (ct * Jz) * r * abs(r)
             - sf * (Jx - Jz) / (ct * Jy) * p * r - sf * K2 / (ct * Jy) * q * abs(q))

    e_phi = phi - ref.phi  # e = measured - desired, as the paper (phi, theta guarded)
    e_theta = theta - ref.theta
    e_psi = wrap_pi(est.psi - ref.psi)
    ed_phi = phid - ref.rate_phi
    ed_theta = thetad - ref.rate_theta
    ed_psi = psid - ref.rate_psi
    s_phi = a3 * e_phi + ed_phi  # eq. (21)
    s_theta = a3 * e_theta + ed_theta  # eq. (26)
    s_psi = a4 * e_psi + ed_psi  # eq. (31)
    # ref.acc_*: des_phi-ddot of eq. (22) etc.

    # eq. (36): B; eq. (22), (27), (32) with des-ddot where the paper prints des
    b1 = k5_phi * sat(s_phi / eps) + k6 * ed_phi + Jx / (2 * SQRT2 * lT) * (f_phi - ref.acc_phi)
    b2 = (k5_theta * sat(s_theta / eps) + k6 * ed_theta) / cf \
        + Jy / (cf * 2 * SQRT2 * lT) * (f_theta - ref.acc_theta)
    b3 = -(ct / cf) * (k7 * sat(s_psi / eps) + k8 * ed_psi) \
        - Jz * ct / (4 * Qm * cf) * (f_psi - ref.acc_psi)
    # eq. (34)-(35): A [tau_R, tau_P, tau_Y] = B; A is block upper-triangular, its
    # lower 2x2 block has determinant 1 + tan(phi)^2 > 0, so solve it directly.
    a12 = Jx / Jy * tt * sf
    a13 = -4 * Jx * Qm * tt * cf / (2 * SQRT2 * Jz * lT)
    a23 = 4 * Jy * Qm * tf / (2 * SQRT2 * Jz * lT)
    a32 = -2 * SQRT2 * Jz * lT * tf / (4 * Jy * Qm)
    det = 1.0 - a23 * a32
    tau_p = (b2 - a23 * b3) / det
    tau_y = (b3 - a32 * b2) / det
    tau_r = b1 - a12 * tau_p - a13 * tau_y

    # observer feedback: eq. (43) for pitch, and by analogy roll and yaw, each
    # with the sign of its own input gain (r-dot = +4 Qmax tau_Y / Jz)
    tau_r += d_p * Jx / (2 * SQRT2 * lT)
    tau_p += d_q * Jy / (2 * SQRT2 * lT)
    tau_y -= d_r * Jz / (4 * Qm)
    tau_p = min(TAU_P_HI, max(TAU_P_LO, tau_p))
    tau_r = min(TAU_R_HI, max(TAU_R_LO, tau_r))
    tau_y = min(TAU_Y_HI, max(TAU_Y_LO, tau_y))

    # observers: model angular accelerations of eq. (1)/(41) with the applied controls
    f_p = (-2 * SQRT2 * lT * tau_r - q * r * (Jz - Jy) - K2 * p * abs(p)) / Jx
    f_q = (-2 * SQRT2 * lT * tau_p - p * r * (Jx - Jz) - K2 * q * abs(q)) / Jy
    f_r = (4 * Qm * tau_y - p * q * (Jy - Jx) - K2 * r * abs(r)) / Jz
    _, z_p = dob_step(z_p, p, f_p, k_ob, dt)  # eq. (42), second line: z_in at t + dt
    _, z_q = dob_step(z_q, q, f_q, k_ob, dt)
    _, z_r = dob_step(z_r, r, f_r, k_ob, dt)
    return SmcAttitudeOut(tau_p, tau_r, tau_y, z_p, z_q, z_r, s_phi, s_theta, s_psi, d_p, d_q, d_r)


# The compiled rollout keeps the SMC's state (:class:`SmcPositionState`, :class:`SmcAttitudeState`) in
# one float array ``cs``: each loop's three observers' z_in from its offset, then its started flag
# (read back with :func:`~px4_smc.control.observer.force_observers_from` / ``torque_observers_from``).
SMC_CS_OUTER, SMC_CS_OUTER_STARTED = 0, 3  # z_in x, y, z (m/s^2); started (1.0 / 0.0)
SMC_CS_INNER, SMC_CS_INNER_STARTED = 4, 7  # z_in p, q, r (rad/s^2); started
SMC_CS_SIZE = 8
assert SMC_CS_OUTER_STARTED == SMC_CS_OUTER + 3 and SMC_CS_INNER_STARTED == SMC_CS_INNER + 3  # *_observers_from


def _smc_kernel(gk, vp, cs, eo, sp, est, dt):
    """Figure 5 in scalar form: position kernel then attitude kernel, as :class:`CascadeController`.

    For the compiled rollout. ``cs`` is the controller state (``SMC_CS_SIZE`` floats, layout
    ``SMC_CS_*``), updated in place; ``eo`` the 12-state the
    position law sees and ``sp`` its reference (x, y, z, vx, vy, vz, ax, ay, az,
    yaw, yaw_rate, yaw_accel), older than ``est``, the state the attitude law sees,
    when the outer loop runs over a link (``eo is est`` without one).
    Returns the clipped :class:`~px4_smc.control.base.Tau`.
    """
    zo, zi = SMC_CS_OUTER, SMC_CS_INNER
    o = _smc_position_kernel(gk, vp, force_observers_from(cs, zo), kinematics_from(eo), reference_from(sp), dt)
    a = _smc_attitude_kernel(gk, vp, torque_observers_from(cs, zi), body_attitude_from(est),
                             attitude_reference_from(o.des_phi, o.des_theta, sp), dt)
    cs[zo], cs[zo + 1], cs[zo + 2], cs[SMC_CS_OUTER_STARTED] = o.z_x, o.z_y, o.z_z, 1.0
    cs[zi], cs[zi + 1], cs[zi + 2], cs[SMC_CS_INNER_STARTED] = a.z_p, a.z_q, a.z_r, 1.0
    # CascadeController clips the assembled command once more
    return clip_tau(o.tau_thrust, a.tau_pitch, a.tau_roll, a.tau_yaw)


def smc_controller(gains: SmcGains, vehicle: VehicleParams, gravity: float):
    """The paper's full SMC: position law + attitude law (Figure 5)."""
    return CascadeController(SmcPositionLaw(gains, vehicle, gravity), SmcAttitudeLaw(gains, vehicle), name="smc")

