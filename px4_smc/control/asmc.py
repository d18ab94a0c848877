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

from collections import namedtuple
from dataclasses import dataclass, fields
from functools import cached_property

from ..estimate import StateEstimate
from ..model.dynamics import pack_vehicle
from ..params import VehicleParams, quantity
from .base import (AttitudeTarget, CascadeController, Setpoint, attitude_reference_from, attitude_reference_of,
                   body_attitude_from, body_attitude_of, clip_tau, kinematics_from, kinematics_of, reference_from,
                   reference_of)
from .observer import ForceObservers, TorqueObservers, force_observers_from, torque_observers_from
from .smc import (G_CX, G_CY, G_EPS, G_K5, G_K7, SMC_GAIN_NAMES, SmcGains, _smc_attitude_core,
                  _smc_position_core)

__all__ = ["AsmcGains", "ASMC_GAIN_NAMES", "pack_asmc_gains", "adapt_gain", "AsmcPositionGains",
           "AsmcAttitudeGains", "AsmcPositionState",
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

#: The adapted gains of the outer law: extra switching gains added to eq. (10) / (17) (m/s^2) and the
#: reaching gains of eq. (9) (1/s). Numba passes a namedtuple as a plain tuple.
AsmcPositionGains = namedtuple("AsmcPositionGains", ("kh_x", "kh_y", "kh_z", "ch_x", "ch_y"))


@dataclass(frozen=True)
class AsmcPositionState:
    """Force observers' z_in (m/s^2) and the adapted gains kh_x, kh_y, kh_z (m/s^2), ch_x, ch_y (1/s)."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gains: AsmcPositionGains = AsmcPositionGains(0.0, 0.0, 0.0, 0.0, 0.0)
    started: bool = False


def _asmc_position_kernel(gk, vp, obs, kh, est, ref, dt):
    """The SMC's outer law (:func:`~px4_smc.control.smc._smc_position_core`) on the adapted gains
    ``kh`` (:data:`AsmcPositionGains`), then one step of their adaptation from the surfaces it computed.

    The other arguments as :func:`~px4_smc.control.smc._smc_position_kernel`.

    Returns
    -------
    (SmcPositionOut, AsmcPositionGains)
        The SMC core's step (its ``k1p_*``, ``k3p_z`` are the switching gains applied) and the
        adapted gains for the next step.
    """
    c_lo_x, c_lo_y = gk[A_CFLOOR] * gk[G_CX], gk[A_CFLOOR] * gk[G_CY]
    kx, ky, kz, cx, cy = kh.kh_x, kh.kh_y, kh.kh_z, kh.ch_x, kh.ch_y
    if not obs.started:  # start on the floors
        kx = ky = kz = 0.0
        cx, cy = c_lo_x, c_lo_y
    o = _smc_position_core(gk, vp, obs, est, ref, dt, kx, ky, kz, cx, cy)
    s_x, s_y, s_z = o.s_x, o.s_y, o.s_z
    eps, leak = gk[G_EPS], gk[A_LEAK]
    kx = adapt_gain(kx, s_x, gk[A_GXY] * abs(s_x), eps, leak, 0.0, gk[A_KXY], dt)
    ky = adapt_gain(ky, s_y, gk[A_GXY] * abs(s_y), eps, leak, 0.0, gk[A_KXY], dt)
    kz = adapt_gain(kz, s_z, gk[A_GZ] * abs(s_z), eps, leak, 0.0, gk[A_KZ], dt)
    cx = adapt_gain(cx, s_x, gk[A_GC] * s_x * s_x, eps, leak, c_lo_x, gk[G_CX], dt)
    cy = adapt_gain(cy, s_y, gk[A_GC] * s_y * s_y, eps, leak, c_lo_y, gk[G_CY], dt)
    return o, AsmcPositionGains(kx, ky, kz, cx, cy)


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
        o, nxt = _asmc_position_kernel(*self._packed, ForceObservers(*state.z_in, state.started), state.gains,
                                       kinematics_of(est), reference_of(sp), float(dt))
        target = AttitudeTarget(euler=(o.des_phi, o.des_theta, sp.yaw), tau_thrust=o.tau_thrust,
                                euler_rate=(0.0, 0.0, sp.yaw_rate), euler_accel=(0.0, 0.0, sp.yaw_accel))
        # the gains this step applied (the state holds the next step's)
        g = self.gains
        applied = state.gains if state.started else AsmcPositionGains(0.0, 0.0, 0.0, g.c_floor * g.c_x,
                                                                      g.c_floor * g.c_y)
        outputs = {"s_x": o.s_x, "s_y": o.s_y, "s_z": o.s_z, "d_x": o.d_x, "d_y": o.d_y, "d_z": o.d_z,
                   "k1p_x": o.k1p_x, "k1p_y": o.k1p_y, "k3p_z": o.k3p_z, "u1": o.u1, "u2": o.u2,
                   "kh_x": applied.kh_x, "kh_y": applied.kh_y, "kh_z": applied.kh_z, "ch_x": applied.ch_x,
                   "ch_y": applied.ch_y}
        return target, AsmcPositionState((o.z_x, o.z_y, o.z_z), nxt, True), outputs


# --------------------------------------------------------------------------- inner loop

#: The adapted switching gains of eq. (22), (27) (roll, pitch) and (32) (yaw).
AsmcAttitudeGains = namedtuple("AsmcAttitudeGains", ("k5_phi", "k5_theta", "k7_psi"))


@dataclass(frozen=True)
class AsmcAttitudeState:
    """Torque observers' z_in (rad/s^2) and the adapted switching gains k5_phi, k5_theta, k7_psi."""

    z_in: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gains: AsmcAttitudeGains = AsmcAttitudeGains(0.0, 0.0, 0.0)
    started: bool = False


def _asmc_attitude_kernel(gk, vp, obs, k, est, ref, dt):
    """The SMC's inner law (:func:`~px4_smc.control.smc._smc_attitude_core`) on the adapted
    switching gains ``k`` (:data:`AsmcAttitudeGains`), then one step of their adaptation.

    The other arguments as :func:`~px4_smc.control.smc._smc_attitude_kernel`.

    Returns
    -------
    (SmcAttitudeOut, AsmcAttitudeGains)
        The SMC core's step and the adapted gains for the next step.
    """
    lo5, lo7 = gk[A_KFLOOR] * gk[G_K5], gk[A_KFLOOR] * gk[G_K7]
    kphi, ktheta, kpsi = k.k5_phi, k.k5_theta, k.k7_psi
    if not obs.started:
        kphi = ktheta = lo5
        kpsi = lo7
    i = _smc_attitude_core(gk, vp, obs, est, ref, dt, kphi, ktheta, kpsi)
    s_phi, s_theta, s_psi = i.s_phi, i.s_theta, i.s_psi
    eps, leak = gk[G_EPS], gk[A_LEAK]
    kphi = adapt_gain(kphi, s_phi, gk[A_GATT] * abs(s_phi), eps, leak, lo5, gk[G_K5], dt)
    ktheta = adapt_gain(ktheta, s_theta, gk[A_GATT] * abs(s_theta), eps, leak, lo5, gk[G_K5], dt)
    kpsi = adapt_gain(kpsi, s_psi, gk[A_GYAW] * abs(s_psi), eps, leak, lo7, gk[G_K7], dt)
    return i, AsmcAttitudeGains(kphi, ktheta, kpsi)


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
        a, nxt = _asmc_attitude_kernel(*self._packed, TorqueObservers(*state.z_in, state.started), state.gains,
                                       body_attitude_of(est), attitude_reference_of(target), float(dt))
        g = self.gains
        applied = state.gains if state.started else AsmcAttitudeGains(g.k_floor * g.k5, g.k_floor * g.k5,
                                                                      g.k_floor * g.k7)
        outputs = {"s_phi": a.s_phi, "s_theta": a.s_theta, "s_psi": a.s_psi, "d_p": a.d_p, "d_q": a.d_q,
                   "d_r": a.d_r, "k5_phi": applied.k5_phi, "k5_theta": applied.k5_theta, "k7_psi": applied.k7_psi}
        return (a.tau_pitch, a.tau_roll, a.tau_yaw), AsmcAttitudeState((a.z_p, a.z_q, a.z_r), nxt, True), outputs


# The compiled rollout keeps the ASMC's state (:class:`AsmcPositionState`, :class:`AsmcAttitudeState`)
# in one float array ``cs``: per loop, the observers' z_in, the started flag, then the adapted gains in
# the order of their namedtuple.
ASMC_CS_OUTER, ASMC_CS_OUTER_STARTED, ASMC_CS_OUTER_GAINS = 0, 3, 4  # z_in x, y, z; started; AsmcPositionGains
ASMC_CS_INNER, ASMC_CS_INNER_STARTED, ASMC_CS_INNER_GAINS = 9, 12, 13  # z_in p, q, r; started; AsmcAttitudeGains
ASMC_CS_SIZE = 16
assert ASMC_CS_OUTER_STARTED == ASMC_CS_OUTER + 3 and ASMC_CS_INNER_STARTED == ASMC_CS_INNER + 3
assert ASMC_CS_INNER == ASMC_CS_OUTER_GAINS + len(AsmcPositionGains._fields)
assert ASMC_CS_SIZE == ASMC_CS_INNER_GAINS + len(AsmcAttitudeGains._fields)


def _asmc_kernel(gk, vp, cs, eo, sp, est, dt):
    """Figure 5 in scalar form with the adaptive laws, for the compiled rollout (as
    :func:`px4_smc.control.smc._smc_kernel`).

    ``cs`` is the controller state (``ASMC_CS_SIZE`` floats, layout ``ASMC_CS_*``), updated in place.
    Returns the clipped :class:`~px4_smc.control.base.Tau`.
    """
    zo, go, zi, gi = ASMC_CS_OUTER, ASMC_CS_OUTER_GAINS, ASMC_CS_INNER, ASMC_CS_INNER_GAINS
    o, ko = _asmc_position_kernel(gk, vp, force_observers_from(cs, zo),
                                  AsmcPositionGains(cs[go], cs[go + 1], cs[go + 2], cs[go + 3], cs[go + 4]),
                                  kinematics_from(eo), reference_from(sp), dt)
    a, ka = _asmc_attitude_kernel(gk, vp, torque_observers_from(cs, zi),
                                  AsmcAttitudeGains(cs[gi], cs[gi + 1], cs[gi + 2]), body_attitude_from(est),
                                  attitude_reference_from(o.des_phi, o.des_theta, sp), dt)
    cs[zo], cs[zo + 1], cs[zo + 2], cs[ASMC_CS_OUTER_STARTED] = o.z_x, o.z_y, o.z_z, 1.0
    cs[go], cs[go + 1], cs[go + 2], cs[go + 3], cs[go + 4] = ko.kh_x, ko.kh_y, ko.kh_z, ko.ch_x, ko.ch_y
    cs[zi], cs[zi + 1], cs[zi + 2], cs[ASMC_CS_INNER_STARTED] = a.z_p, a.z_q, a.z_r, 1.0
    cs[gi], cs[gi + 1], cs[gi + 2] = ka.k5_phi, ka.k5_theta, ka.k7_psi
    # CascadeController clips the assembled command once more
    return clip_tau(o.tau_thrust, a.tau_pitch, a.tau_roll, a.tau_yaw)


def asmc_controller(gains: AsmcGains, vehicle: VehicleParams, gravity: float) -> CascadeController:
    """The adaptive SMC: adaptive position law + adaptive attitude law (Figure 5's structure)."""
    return CascadeController(AsmcPositionLaw(gains, vehicle, gravity), AsmcAttitudeLaw(gains, vehicle), name="asmc")
