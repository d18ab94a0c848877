"""The fake vehicle's compiled inner loops and mixer, from the shared scalar kernels.

Nothing here re-states the plant or a law. The plant is stepped by the stepping core
(:func:`px4_smc.sim.step.advance_held`, :func:`~px4_smc.sim.step.reference_step`);
:func:`px4_inner` and :func:`smc_inner` call the inner-loop kernels of
:mod:`px4_smc.control.px4_attitude` and :mod:`px4_smc.control.smc` (what
:class:`~px4_smc.control.px4_attitude.Px4AttitudeLaw` and
:class:`~px4_smc.control.smc.SmcAttitudeLaw` run), and :func:`mix` the mixer
kernel of :mod:`px4_smc.model.mixer`.

With numba (:func:`px4_smc.sim.kernels.available`; ``PX4_SMC_NO_NUMBA=1`` turns it off) the very
same function objects are registered as jit-able (:mod:`px4_smc.sim.kernels`) and the three entry
points are compiled once per process and kept on disk (:func:`px4_smc.sim.kernels.entry`: keyed on
the source of every module whose kernels they inline, so an edited kernel is never served from a
stale cache); without it they run as plain Python with the same numbers.
``tests/sitl/test_physics.py`` holds a vehicle flown on this path to one flown on the readable
reference path.
"""

from __future__ import annotations

import sys

import numpy as np

from px4_smc.control import px4_attitude as _att
from px4_smc.control import smc as _smc
from px4_smc.control.base import AttitudeReference, BodyAttitude
from px4_smc.control.observer import torque_observers_from
from px4_smc.control.px4_attitude import Px4AttitudeLaw, Px4AttitudeOut, Px4RateState
from px4_smc.control.smc import SmcAttitudeLaw, SmcAttitudeOut
from px4_smc.frames import euler_to_quat
from px4_smc.model import dynamics as _dyn
from px4_smc.model import mixer as _mixer
from px4_smc.sim import kernels as _kernels
from px4_smc.sim import step as _step

__all__ = ["COMPILED", "px4_inner", "smc_inner", "mix", "warm_up", "CompiledPx4Attitude",
           "CompiledSmcAttitude", "compiled_inner"]

#: True when the entry points below are numba-compiled.
COMPILED = _kernels.available()

_mixer_kernel = _mixer._mixer_kernel
_px4_kernel = _att._px4_attitude_kernel
_smc_att_kernel = _smc._smc_attitude_kernel


#: PX4's attitude law's state (:class:`~px4_smc.control.px4_attitude.Px4AttitudeState`) as
#: :func:`px4_inner` keeps it in a float array: the rate integrators roll, pitch, yaw from ``PX4_CS_I``,
#: the previous p, q, r from ``PX4_CS_PREV`` and whether they are set, the yaw-torque filter, and the
#: allocator's saturation roll, pitch, yaw from ``PX4_CS_SAT`` (the caller's to set).
PX4_CS_I, PX4_CS_PREV, PX4_CS_HAS_PREV, PX4_CS_YAW_TORQUE, PX4_CS_SAT, PX4_CS_SIZE = 0, 3, 6, 7, 8, 11


def _make_px4_inner(key):
    def px4_inner(pk, euler, rates, qsp, yaw_ff, cs, dt, out):
        """PX4's attitude P + rate PID (``_px4_attitude_kernel``) on a StateEstimate's euler / rates.

        ``cs``: ``PX4_CS_SIZE`` floats, layout ``PX4_CS_*``, updated in place; ``out`` receives the
        kernel's :class:`~px4_smc.control.px4_attitude.Px4AttitudeOut`, field by field.
        """
        key  # noqa: B018 - the kernels' sources, for numba's cache index (px4_smc.sim.kernels.entry)
        ci, cp, cz = PX4_CS_I, PX4_CS_PREV, PX4_CS_SAT
        q = euler_to_quat(euler[0], euler[1], euler[2])
        has_prev = cs[PX4_CS_HAS_PREV] != 0.0
        w = (rates[0], rates[1], rates[2])
        st = Px4RateState(cs[ci], cs[ci + 1], cs[ci + 2], cs[cp] if has_prev else w[0],
                          cs[cp + 1] if has_prev else w[1], cs[cp + 2] if has_prev else w[2],
                          cs[PX4_CS_YAW_TORQUE], cs[cz], cs[cz + 1], cs[cz + 2])
        a = _px4_kernel(pk, (q[0], q[1], q[2], q[3]), w, (qsp[0], qsp[1], qsp[2], qsp[3]), yaw_ff, st, dt)
        cs[ci], cs[ci + 1], cs[ci + 2] = a.i_roll, a.i_pitch, a.i_yaw
        cs[cp], cs[cp + 1], cs[cp + 2] = w[0], w[1], w[2]
        cs[PX4_CS_HAS_PREV], cs[PX4_CS_YAW_TORQUE] = 1.0, a.yaw_torque
        for i in range(len(a)):  # a tuple of floats to numba: the fields in order
            out[i] = a[i]

    return px4_inner


#: The SMC attitude law's state as :func:`smc_inner` keeps it in a float array: the observers' z_in p, q, r
#: from ``SMC_CS_Z``, then the started flag (:class:`~px4_smc.control.smc.SmcAttitudeState`).
SMC_CS_Z, SMC_CS_STARTED, SMC_CS_SIZE = 0, 3, 4
assert SMC_CS_STARTED == SMC_CS_Z + 3  # the layout torque_observers_from reads


def _make_smc_inner(key):
    def smc_inner(gk, vp, euler, rates, des, rate, acc, cs, dt, out):
        """The paper's SMC attitude law (``_smc_attitude_kernel``); ``cs``: ``SMC_CS_SIZE`` floats, layout
        ``SMC_CS_*``; ``out`` receives the kernel's :class:`~px4_smc.control.smc.SmcAttitudeOut`, field by
        field."""
        key  # noqa: B018 - see _make_px4_inner
        z = SMC_CS_Z
        a = _smc_att_kernel(gk, vp, torque_observers_from(cs, z),
                            BodyAttitude(euler[0], euler[1], euler[2], rates[0], rates[1], rates[2]),
                            AttitudeReference(des[0], des[1], des[2], rate[0], rate[1], rate[2],
                                              acc[0], acc[1], acc[2]), dt)
        cs[z], cs[z + 1], cs[z + 2], cs[SMC_CS_STARTED] = a.z_p, a.z_q, a.z_r, 1.0
        for i in range(len(a)):
            out[i] = a[i]

    return smc_inner


def _make_mix(key):
    def mix(tau, pwm_min, pwm_max, motors):
        """Eq. (4) with the clip (``_mixer_kernel``) into ``motors``."""
        key  # noqa: B018 - see _make_px4_inner
        v = _mixer_kernel(tau[0], tau[1], tau[2], tau[3], pwm_min, pwm_max, True)
        motors[0], motors[1], motors[2], motors[3] = v[0], v[1], v[2], v[3]

    return mix


px4_inner = _kernels.entry(_make_px4_inner, sys.modules[__name__])
smc_inner = _kernels.entry(_make_smc_inner, sys.modules[__name__])
mix = _kernels.entry(_make_mix, sys.modules[__name__])


def warm_up() -> None:
    """Compile (or load from the cache) every entry point now, not in the first control step."""
    s, p, m = np.zeros(12), np.zeros(12), np.zeros(4)
    vp = np.array([1.0] * 12)
    _step.advance_held(s, p, m, 1e-3, vp, np.zeros(9), 1)
    px4_inner(np.array(_att.pack_px4_attitude_params(_att.Px4AttitudeParams())), np.zeros(3), np.zeros(3),
              np.array([1.0, 0.0, 0.0, 0.0]), 0.0, np.zeros(PX4_CS_SIZE), 4e-3, np.zeros(len(Px4AttitudeOut._fields)))
    smc_inner(np.ones(len(_smc.SMC_GAIN_NAMES)), vp, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
              np.zeros(3), np.zeros(SMC_CS_SIZE), 4e-3, np.zeros(len(SmcAttitudeOut._fields)))
    mix(np.array([1.5, 0.0, 0.0, 0.0]), 1000.0, 2000.0, m)


# --------------------------------------------------------------------------- law adapters


class CompiledPx4Attitude:
    """:class:`~px4_smc.control.px4_attitude.Px4AttitudeLaw` on the compiled kernel, same interface.

    The state is a float array (integrals, previous rates, has-previous flag, yaw-torque filter,
    allocator saturation) instead
    of a :class:`~px4_smc.control.px4_attitude.Px4AttitudeState`; ``step`` returns
    the same commands and logged signals as the law's.
    """

    def __init__(self, law):
        self.law = law
        self.name = law.name
        self._pk = np.array(law.packed)
        self._out = np.zeros(len(Px4AttitudeOut._fields))

    def initial_state(self) -> np.ndarray:
        return np.zeros(PX4_CS_SIZE)

    def step(self, state, est, target, dt):
        q_sp = getattr(target, "quaternion", None)
        if q_sp is None:
            q_sp = euler_to_quat(*target.euler)
        cs = state.copy()
        out = self._out
        px4_inner(self._pk, np.asarray(est.euler, dtype=float), np.asarray(est.rates, dtype=float),
                  np.asarray(q_sp, dtype=float), float(target.euler_rate[2]), cs, float(dt), out)
        a = Px4AttitudeOut(*out.tolist())
        return ((a.tau_pitch, a.tau_roll, a.tau_yaw), cs,
                {"rate_sp_p": a.rate_sp_p, "rate_sp_q": a.rate_sp_q, "rate_sp_r": a.rate_sp_r,
                 "u_roll": a.u_roll, "u_pitch": a.u_pitch, "u_yaw": a.u_yaw})


class CompiledSmcAttitude:
    """:class:`~px4_smc.control.smc.SmcAttitudeLaw` on the compiled kernel, same interface."""

    def __init__(self, law):
        self.law = law
        self.name = law.name
        self._gk = np.array(_smc.pack_smc_gains(law.gains))
        self._vp = np.array(_dyn.pack_vehicle(law.vehicle, 0.0))
        self._out = np.zeros(len(SmcAttitudeOut._fields))

    def initial_state(self) -> np.ndarray:
        return np.zeros(SMC_CS_SIZE)

    def step(self, state, est, target, dt):
        cs = state.copy()
        out = self._out
        smc_inner(self._gk, self._vp, np.asarray(est.euler, dtype=float), np.asarray(est.rates, dtype=float),
                  np.asarray(target.euler, dtype=float), np.asarray(target.euler_rate, dtype=float),
                  np.asarray(target.euler_accel, dtype=float), cs, float(dt), out)
        a = SmcAttitudeOut(*out.tolist())
        return ((a.tau_pitch, a.tau_roll, a.tau_yaw), cs, {"s_phi": a.s_phi, "s_theta": a.s_theta, "s_psi": a.s_psi,
                                                           "d_p": a.d_p, "d_q": a.d_q, "d_r": a.d_r})


def compiled_inner(law):
    """The compiled adapter of an inner law (PX4's or the SMC's)."""
    if isinstance(law, Px4AttitudeLaw):
        return CompiledPx4Attitude(law)
    if isinstance(law, SmcAttitudeLaw):
        return CompiledSmcAttitude(law)
    raise TypeError(f"no compiled kernel for the inner law {law!r}")
