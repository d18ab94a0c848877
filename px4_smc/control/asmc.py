"""An adaptive sliding-mode controller: the paper's section 5 future work (not in the paper).

The sliding surfaces, equivalent control and the six disturbance observers are the
SMC's, called, not copied: :func:`px4_smc.control.smc._smc_position_core` (eq. 6-18,
37-40) and :func:`px4_smc.control.smc._smc_attitude_core` (eq. 19-36, 41-43). What is
new is that the gains acting on the sliding variables are states, adapted online by
one law (:func:`adapt_gain`), for each surface ``s``:

    k_dot = rate(s)              when |s| > epsilon (outside the boundary layer of eq. 11)
    k_dot = -leak (k - k_lo)     inside it (leakage back to the floor)
    k in [k_lo, k_hi]            (projection)

with ``rate = gamma |s|`` for a switching gain and ``rate = gamma s^2`` for a
reaching gain. The adapted gains:

* x, y, z: an extra switching gain ``kh_*`` in [0, k_xy_max] / [0, k_z_max] (m/s^2)
  added to eq. (10) / (17)'s (x/y: off in the shipped gains, k_xy_max = 0), and for x, y the reaching gain of eq. (9)
  ``ch_* in [c_floor c_*, c_*]`` (1/s; Table 7's c_x, c_y are the ceilings);
* roll, pitch, yaw: the switching gains of eq. (22), (27), (32)
  ``k5_phi, k5_theta in [k_floor k5, k5]``, ``k7_psi in [k_floor k7, k7]``.

So near the surface (hover, noise) the law runs on its floors, and a large |s| (a step,
a gust) raises the gains to at most the SMC's. The Lyapunov argument, what it
guarantees and its bounds: ``docs/adaptive-smc.md``. The dependent gains of section
2.2 (k2, k4, k6, k8) are the SMC's conditions, checked as for the SMC.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property

from ..estimate import StateEstimate
from ..model.dynamics import pack_vehicle
from ..model.mixer import TAU_P_HI, TAU_P_LO, TAU_R_HI, TAU_R_LO, TAU_T_HI, TAU_T_LO, TAU_Y_HI, TAU_Y_LO
from ..params import VehicleParams, quantity
from .base import AttitudeTarget, CascadeController, Setpoint
from .smc import (G_CX, G_CY, G_EPS, G_K5, G_K7, SMC_GAIN_NAMES, SmcGains, _smc_attitude_core,
                  _smc_position_core)

__all__ = ["AsmcGains", "ASMC_GAIN_NAMES", "pack_asmc_gains", "adapt_gain", "AsmcPositionState",
           "AsmcPositionLaw", "AsmcAttitudeState", "AsmcAttitudeLaw", "asmc_controller"]


@dataclass(frozen=True)
class AsmcGains(SmcGains):
    """The SMC's gains (Table 7's fields, the same section 2.2 conditions) and the adaptation's.

    ``c_x, c_y`` (eq. 9) and ``k5, k7`` (eq. 22, 27, 32) are the ceilings of their adapted
    gains; ``epsilon`` (eq. 11) is also the adaptation's boundary layer.
    """

    gamma_xy: float = quantity("1/s^2", ge=0.0, default=0.0,
                               doc="x/y switching-gain adaptation: kh_dot = gamma_xy |s| outside the layer")
    # off by default: an extra x/y switching gain of 2.45 m/s^2 locked the flower into a +-50 deg limit
    # cycle (docs/adaptive-smc.md, Results)
    k_xy_max: float = quantity("m/s^2", ge=0.0, default=0.0, doc="ceiling of the x/y extra switching gain")
    gamma_z: float = quantity("1/s^2", ge=0.0, default=2.0, doc="z switching-gain adaptation rate")
    k_z_max: float = quantity("m/s^2", ge=0.0, default=2.0, doc="ceiling of the z extra switching gain")
    gamma_c: float = quantity("1/m^2", ge=0.0, default=2.0,
                              doc="x/y reaching-gain adaptation: ch_dot = gamma_c s^2 outside the layer")
    c_floor: float = quantity("-", gt=0.0, le=1.0, default=0.2,
                              doc="floor of the x/y reaching gains, as a share of c_x, c_y")
    gamma_att: float = quantity("1/rad", ge=0.0, default=0.5,
                                doc="roll/pitch switching-gain adaptation: k5_dot = gamma_att |s|")
    gamma_yaw: float = quantity("1/rad", ge=0.0, default=0.5, doc="yaw switching-gain adaptation rate")
    k_floor: float = quantity("-", gt=0.0, le=1.0, default=0.3,
                              doc="floor of the attitude switching gains, as a share of k5, k7")
    leak: float = quantity("1/s", ge=0.0, default=0.5, doc="leakage rate inside the boundary layer")


ASMC_GAIN_NAMES = tuple(f.name for f in fields(AsmcGains))
# the SMC's indices (G_*) address the same fields of the packed tuple; the adaptation's follow them
(A_GXY, A_KXY, A_GZ, A_KZ, A_GC, A_CFLOOR, A_GATT, A_GYAW, A_KFLOOR, A_LEAK) = range(
    len(SMC_GAIN_NAMES), len(ASMC_GAIN_NAMES))


def pack_asmc_gains(g: AsmcGains) -> tuple[float, ...]:
    """The gains as the kernels' float tuple: the SMC's fields in their order, then the adaptation's."""
    return tuple(float(getattr(g, n)) for n in ASMC_GAIN_NAMES)


def adapt_gain(k: float, s: float, rate: float, layer: float, leak: float, k_lo: float, k_hi: float,
               dt: float) -> float:
    """One forward-Euler step (dt, s) of the adaptation law (docs/adaptive-smc.md).

    Parameters
    ----------
    k : float
        The gain now.
    s : float
        The sliding variable now (the surface's unit).
    rate : float
        k_dot outside the boundary layer, >= 0 (``gamma |s|`` or ``gamma s^2``).
    layer : float
        The boundary layer: |s| > layer is outside (epsilon of eq. 11).
    leak : float
        Inside the layer k_dot = -leak (k - k_lo) (1/s).
    k_lo, k_hi : float
        The projection's bounds.

    Returns
    -------
    float
        The gain at t + dt, in [k_lo, k_hi].
    """
    k_dot = rate if abs(s) > layer else -leak * (k - k_lo)
    k = k + dt * k_dot
    return k_lo if k < k_lo else (k_hi if k > k_hi else k)


# --------------------------------------------------------------------------- outer loop


@dataclass(frozen=True)
class AsmcPositionState:
    """Force observers' z_in (m/s^2) and the adapted gains kh_x, kh_y, kh_z (m/s^2), ch_x, ch_y (1/s)."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gains: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    started: bool = False


def _asmc_position_kernel(gk, vp, zx, zy, zz, started, kx, ky, kz, cx, cy, x, y, z, vx, vy, vz, phi, theta,
                          psi, px, py, pz, pvx, pvy, pvz, pax, pay, paz, dt):
    """The SMC's outer law (:func:`~px4_smc.control.smc._smc_position_core`) on the adapted gains,
    then one step of their adaptation from the surfaces it computed.

    Returns
    -------
    (tuple, tuple)
        The SMC core's 17 outputs (its ``k1p_*``, ``k3p_z`` are the switching gains applied) and
        the gains (kh_x, kh_y, kh_z, ch_x, ch_y) for the next step.
    """
    c_lo_x, c_lo_y = gk[A_CFLOOR] * gk[G_CX], gk[A_CFLOOR] * gk[G_CY]
    if not started:  # start on the floors
        kx = ky = kz = 0.0
        cx, cy = c_lo_x, c_lo_y
    o = _smc_position_core(gk, vp, zx, zy, zz, started, x, y, z, vx, vy, vz, phi, theta, psi,
                           px, py, pz, pvx, pvy, pvz, pax, pay, paz, dt, kx, ky, kz, cx, cy)
    s_x, s_y, s_z = o[6], o[7], o[8]
    eps, leak = gk[G_EPS], gk[A_LEAK]
    kx = adapt_gain(kx, s_x, gk[A_GXY] * abs(s_x), eps, leak, 0.0, gk[A_KXY], dt)
    ky = adapt_gain(ky, s_y, gk[A_GXY] * abs(s_y), eps, leak, 0.0, gk[A_KXY], dt)
    kz = adapt_gain(kz, s_z, gk[A_GZ] * abs(s_z), eps, leak, 0.0, gk[A_KZ], dt)
    cx = adapt_gain(cx, s_x, gk[A_GC] * s_x * s_x, eps, leak, c_lo_x, gk[G_CX], dt)
    cy = adapt_gain(cy, s_y, gk[A_GC] * s_y * s_y, eps, leak, c_lo_y, gk[G_CY], dt)
    return o, (kx, ky, kz, cx, cy)


@dataclass(frozen=True)
class AsmcPositionLaw:
    """x, y, z: the SMC's sliding-mode laws (eq. 6-18) with adapted switching and reaching gains."""

    gains: AsmcGains
    vehicle: VehicleParams
    gravity: float
    name: str = "asmc"

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return pack_asmc_gains(self.gains), pack_vehicle(self.vehicle, self.gravity)

    def initial_state(self) -> AsmcPositionState:
        return AsmcPositionState()

    def step(self, state: AsmcPositionState, est: StateEstimate, sp: Setpoint, dt: float,
             ) -> tuple[AttitudeTarget, AsmcPositionState, dict[str, float]]:
        """One outer-loop step (dt in s), as :meth:`px4_smc.control.smc.SmcPositionLaw.step`."""
        x, y, z = (float(c) for c in est.position)
        vx, vy, vz = (float(c) for c in est.velocity)
        phi, theta, psi = (float(c) for c in est.euler)
        zx, zy, zz = state.z_in
        kx, ky, kz, cx, cy = state.gains
        o, nxt = _asmc_position_kernel(
            *self._packed, zx, zy, zz, state.started, kx, ky, kz, cx, cy, x, y, z, vx, vy, vz, phi, theta, psi,
            float(sp.position[0]), float(sp.position[1]), float(sp.position[2]),
            float(sp.velocity[0]), float(sp.velocity[1]), float(sp.velocity[2]),
            float(sp.acceleration[0]), float(sp.acceleration[1]), float(sp.acceleration[2]), float(dt))
        (des_phi, des_theta, tau_t, zx, zy, zz, s_x, s_y, s_z, d_x, d_y, d_z, k1p_x, k1p_y, k3p, u1, u2) = o
        target = AttitudeTarget(euler=(des_phi, des_theta, sp.yaw), tau_thrust=tau_t,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        # the gains this step applied (the state holds the next step's)
        applied = state.gains if state.started else (0.0, 0.0, 0.0, self.gains.c_floor * self.gains.c_x,
                                                     self.gains.c_floor * self.gains.c_y)
        outputs = {"s_x": s_x, "s_y": s_y, "s_z": s_z, "d_x": d_x, "d_y": d_y, "d_z": d_z,
                   "k1p_x": k1p_x, "k1p_y": k1p_y, "k3p_z": k3p, "u1": u1, "u2": u2,
                   "kh_x": applied[0], "kh_y": applied[1], "kh_z": applied[2], "ch_x": applied[3],
                   "ch_y": applied[4]}
        return target, AsmcPositionState((zx, zy, zz), nxt, True), outputs


# --------------------------------------------------------------------------- inner loop


@dataclass(frozen=True)
class AsmcAttitudeState:
    """Torque observers' z_in (rad/s^2) and the adapted switching gains k5_phi, k5_theta, k7_psi."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gains: tuple[float, float, float] = (0.0, 0.0, 0.0)
    started: bool = False


def _asmc_attitude_kernel(gk, vp, zp, zq, zr, started, kphi, ktheta, kpsi, p, q, r, phi, theta, psi,
                          des_phi, des_theta, des_psi, rate_phi, rate_theta, rate_psi,
                          acc_phi, acc_theta, acc_psi, dt):
    """The SMC's inner law (:func:`~px4_smc.control.smc._smc_attitude_core`) on the adapted
    switching gains, then one step of their adaptation.

    Returns
    -------
    (tuple, tuple)
        The SMC core's 12 outputs and (k5_phi, k5_theta, k7_psi) for the next step.
    """
    lo5, lo7 = gk[A_KFLOOR] * gk[G_K5], gk[A_KFLOOR] * gk[G_K7]
    if not started:
        kphi = ktheta = lo5
        kpsi = lo7
    i = _smc_attitude_core(gk, vp, zp, zq, zr, started, p, q, r, phi, theta, psi,
                           des_phi, des_theta, des_psi, rate_phi, rate_theta, rate_psi,
                           acc_phi, acc_theta, acc_psi, dt, kphi, ktheta, kpsi)
    s_phi, s_theta, s_psi = i[6], i[7], i[8]
    eps, leak = gk[G_EPS], gk[A_LEAK]
    kphi = adapt_gain(kphi, s_phi, gk[A_GATT] * abs(s_phi), eps, leak, lo5, gk[G_K5], dt)
    ktheta = adapt_gain(ktheta, s_theta, gk[A_GATT] * abs(s_theta), eps, leak, lo5, gk[G_K5], dt)
    kpsi = adapt_gain(kpsi, s_psi, gk[A_GYAW] * abs(s_psi), eps, leak, lo7, gk[G_K7], dt)
    return i, (kphi, ktheta, kpsi)


@dataclass(frozen=True)
class AsmcAttitudeLaw:
    """Roll, pitch, yaw: the SMC's laws (eq. 19-36, observers eq. 41-43) with adapted switching gains."""

    gains: AsmcGains
    vehicle: VehicleParams
    name: str = "asmc"

    @cached_property
    def _packed(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return pack_asmc_gains(self.gains), pack_vehicle(self.vehicle, 0.0)

    def initial_state(self) -> AsmcAttitudeState:
        return AsmcAttitudeState()

    def step(self, state: AsmcAttitudeState, est: StateEstimate, target: AttitudeTarget, dt: float,
             ) -> tuple[tuple[float, float, float], AsmcAttitudeState, dict[str, float]]:
        """One inner-loop step -> ((tau_P, tau_R, tau_Y), next state, logged signals)."""
        p, q, r = (float(c) for c in est.rates)
        phi, theta, psi = (float(c) for c in est.euler)
        zp, zq, zr = state.z_in
        kphi, ktheta, kpsi = state.gains
        des, rate, acc = target.euler, target.euler_rate, target.euler_accel
        i, nxt = _asmc_attitude_kernel(
            *self._packed, zp, zq, zr, state.started, kphi, ktheta, kpsi,
            p, q, r, phi, theta, psi, float(des[0]), float(des[1]), float(des[2]),
            float(rate[0]), float(rate[1]), float(rate[2]), float(acc[0]), float(acc[1]), float(acc[2]),
            float(dt))
        (tau_p, tau_r, tau_y, zp, zq, zr, s_phi, s_theta, s_psi, d_p, d_q, d_r) = i
        g = self.gains
        applied = state.gains if state.started else (g.k_floor * g.k5, g.k_floor * g.k5, g.k_floor * g.k7)
        outputs = {"s_phi": s_phi, "s_theta": s_theta, "s_psi": s_psi, "d_p": d_p, "d_q": d_q, "d_r": d_r,
                   "k5_phi": applied[0], "k5_theta": applied[1], "k7_psi": applied[2]}
        return (tau_p, tau_r, tau_y), AsmcAttitudeState((zp, zq, zr), nxt, True), outputs


def _asmc_kernel(gk, vp, cs, eo, sp, est, dt):
    """Figure 5 in scalar form with the adaptive laws, for the compiled rollout (as
    :func:`px4_smc.control.smc._smc_kernel`).

    ``cs`` is the 16-float controller state, updated in place: z_in x, y, z, started,
    kh_x, kh_y, kh_z, ch_x, ch_y | z_in p, q, r, started, k5_phi, k5_theta, k7_psi.
    Returns the clipped (tau_T, tau_P, tau_R, tau_Y).
    """
    o, ko = _asmc_position_kernel(gk, vp, cs[0], cs[1], cs[2], cs[3] != 0.0, cs[4], cs[5], cs[6], cs[7], cs[8],
                                  eo[0], eo[1], eo[2], eo[3], eo[4], eo[5], eo[6], eo[7], eo[8],
                                  sp[0], sp[1], sp[2], sp[3], sp[4], sp[5], sp[6], sp[7], sp[8], dt)
    i, ki = _asmc_attitude_kernel(gk, vp, cs[9], cs[10], cs[11], cs[12] != 0.0, cs[13], cs[14], cs[15],
                                  est[9], est[10], est[11], est[6], est[7], est[8],
                                  o[0], o[1], sp[9], 0.0, 0.0, sp[10], 0.0, 0.0, sp[11], dt)
    cs[0], cs[1], cs[2], cs[3] = o[3], o[4], o[5], 1.0
    cs[4], cs[5], cs[6], cs[7], cs[8] = ko[0], ko[1], ko[2], ko[3], ko[4]
    cs[9], cs[10], cs[11], cs[12] = i[3], i[4], i[5], 1.0
    cs[13], cs[14], cs[15] = ki[0], ki[1], ki[2]
    # CascadeController clips the assembled command once more
    return (min(max(o[2], TAU_T_LO), TAU_T_HI), min(max(i[0], TAU_P_LO), TAU_P_HI),
            min(max(i[1], TAU_R_LO), TAU_R_HI), min(max(i[2], TAU_Y_LO), TAU_Y_HI))


def asmc_controller(gains: AsmcGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """The adaptive SMC: adaptive position law + adaptive attitude law (Figure 5's structure)."""
    return CascadeController(AsmcPositionLaw(gains, vehicle, gravity), AsmcAttitudeLaw(gains, vehicle), name="asmc")
