"""Laws stepped one at a time from Python (the offboard node, ``simulate --airframe``), on the compiled kernels.

A law the node steps at its telemetry rate runs its scalar kernel as plain Python: the
:class:`~px4_smc.control.yaw_reference.YawReference` (the SMC yaw law flying an RK4 model of the
yaw axis) took about 70 us a step on its readable path, the largest of the node's own costs in the
main job (``scripts/bench_node.py --profile``). The adapters here call the very same kernel
(:func:`~px4_smc.control.yaw_reference._yaw_reference_kernel`, registered in
:mod:`px4_smc.sim.kernels`) compiled, through the same interface, and give the same numbers to the
bit (``tests/test_compiled_laws.py``). Without numba (:func:`px4_smc.sim.kernels.available`) the law
is returned as it is.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ..control import yaw_reference as _yaw
from ..control.observer import TorqueObservers
from ..control.yaw_reference import YawReference, YawReferenceState
from . import kernels as _kernels

__all__ = ["CompiledYawReference", "compiled_yaw_reference"]


def _make_yaw_reference_step(key):
    def yaw_reference_step(gk, vp_law, vp, z_p, z_q, z_r, started, psi, r, psi_d, rate_d, acc_d, dt, tau_thrust):
        """:func:`~px4_smc.control.yaw_reference._yaw_reference_kernel` -> its :data:`YAW_MODEL_OUT` tuple."""
        key  # noqa: B018 - the kernels' sources, for numba's cache index (px4_smc.sim.kernels.entry)
        return _yaw._yaw_reference_kernel(gk, vp_law, vp, TorqueObservers(z_p, z_q, z_r, started), psi, r, psi_d,
                                          rate_d, acc_d, dt, tau_thrust)

    return yaw_reference_step


_yaw_reference_step = _kernels.entry(_make_yaw_reference_step, sys.modules[__name__])


class CompiledYawReference:
    """:class:`~px4_smc.control.yaw_reference.YawReference` on the compiled kernel, same interface and state.

    Parameters
    ----------
    reference : YawReference
        The law, model and gravity flown (kept as ``reference``; ``law``, ``vehicle``, ``gravity`` and
        ``rate_lead_s`` read through).
    """

    def __init__(self, reference: YawReference):
        self.reference = reference
        self.law, self.vehicle, self.gravity = reference.law, reference.vehicle, reference.gravity
        self.rate_lead_s = reference.rate_lead_s
        gk, vp_law = reference.law._packed
        self._gk, self._vp_law = np.array(gk), np.array(vp_law)
        self._vp = np.array(reference._vp)
        self._tau_thrust = float(reference._tau_thrust)
        # compile (or load from numba's cache) now, not in the first control step of a flight, where a
        # compile of a second or more would look like silent telemetry to the node's watchdog
        self.step(self.initial_state(0.0), 0.0, 0.0, 0.0, 1e-3)

    def initial_state(self, psi: float) -> YawReferenceState:
        return self.reference.initial_state(psi)

    def step(self, state: YawReferenceState, psi_d: float, rate_d: float, acc_d: float,
             dt: float) -> tuple[float, float, YawReferenceState]:
        """As :meth:`YawReference.step <px4_smc.control.yaw_reference.YawReference.step>`."""
        if not (dt > 0.0 and math.isfinite(dt)):
            return state.psi, state.r, state
        z = state.law
        o = _yaw_reference_step(self._gk, self._vp_law, self._vp, z.z_in[0], z.z_in[1], z.z_in[2], bool(z.started),
                                state.psi, state.r, float(psi_d), float(rate_d), float(acc_d), float(dt),
                                self._tau_thrust)
        return self.reference.advanced(state, o)


def compiled_yaw_reference(reference: YawReference | None):
    """The compiled adapter of ``reference`` (itself without numba, or None for None)."""
    if reference is None or not _kernels.available():
        return reference
    return CompiledYawReference(reference)
