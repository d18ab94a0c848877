"""Where the scalar kernels are registered with numba and the stepping entry points compiled.

The laws and the plant are written once, as plain Python over floats and tuples, in the modules
that own them (``model/``, ``control/``, :mod:`px4_smc.frames`). Importing this module registers
every one of them that a closed loop reaches as callable from compiled code (numba's
``register_jitable``, which returns the function itself: the readable API keeps calling the same
objects), so a compiled loop and the Python path run the same functions. Without numba
(``PX4_SMC_NO_NUMBA=1`` or not installed, :mod:`px4_smc.jit` decides) nothing is registered and the
loops run as plain Python with the same numbers.

:func:`entry` compiles an entry point kept on disk: numba's cache re-compiles when the entry's own
file changes, not when a kernel it inlines does, so the entry is a closure over the sources of
:data:`KERNEL_MODULES` (numba's cache index hashes the closure's cells).
"""

from __future__ import annotations

import sys
from typing import Any, Callable

from .. import frames as _frames
from .. import jit as _jit
from ..control import asmc as _asmc
from ..control import base as _base
from ..control import observer as _observer
from ..control import pid as _pid
from ..control import px4_attitude as _att
from ..control import smc as _smc
from ..control import yaw_reference as _yaw
from ..model import dynamics as _dyn
from ..model import ground as _ground
from ..model import mixer as _mixer
from ..model import px4_airframe as _airframe
from ..model import wind as _wind

__all__ = ["available", "SHARED_KERNELS", "KERNEL_MODULES", "register", "compiled", "entry", "source_key",
           "GUST_RECURSION"]

numba = _jit.numba


def available() -> bool:
    """True when the loops are compiled (numba importable and not disabled)."""
    return numba is not None


#: Every scalar function a closed loop reaches, in the modules that own them.
SHARED_KERNELS: tuple[Callable[..., Any], ...] = (
    _base.sat,
    _frames.wrap_pi,
    _observer.dob_step,
    _observer.force_observers_from,
    _observer.torque_observers_from,
    _mixer._forces_kernel,
    _mixer._mixer_kernel,
    _dyn._eq1_kernel,
    _dyn._axpy12,
    _dyn._rk4_kernel,
    _ground.in_contact,
    _ground.settle,
    _ground.apply_ground,
    _smc._adaptive_gain,
    _smc._smc_position_core,
    _smc._smc_attitude_core,
    _smc._smc_position_kernel,
    _smc._smc_attitude_kernel,
    _smc._smc_kernel,
    _asmc.adapt_gain,
    _asmc._asmc_position_kernel,
    _asmc._asmc_attitude_kernel,
    _asmc._asmc_kernel,
    _base.limit_tilt,
    _base.attitude_from_u,
    _pid.pid_update,
    _pid.lowpass_alpha,
    _pid._pid_axis,
    _pid.euler_rates,
    _pid._pid_params,
    _pid._pid_run,
    _pid._attitude_params,
    _pid._pid_attitude_kernel,
    _pid._acc_limits_f,
    _pid.thrust_and_attitude,
    _pid._pid_position_kernel,
    _pid._pid_rate_kernel,
    _base.clip_tau,
    _base.kinematics_from,
    _base.reference_from,
    _base.body_attitude_from,
    _base.attitude_reference_from,
    _pid._load_axis,
    _pid._store_axis,
    _pid._pid_attitude_step,
    _pid._pid_position_controller_kernel,
    _pid._pid_rate_controller_kernel,
    _frames.euler_to_quat,
    _yaw._yaw_reference_kernel,
    *_att.KERNELS,
    *_airframe.KERNELS,
)

#: The modules whose kernels a compiled entry point inlines (its disk cache is keyed on their sources).
KERNEL_MODULES = (_frames, _jit, _dyn, _ground, _mixer, _airframe, _base, _observer, _smc, _asmc, _pid, _att,
                  _yaw)


def register(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Register ``fn`` as callable from compiled code (a no-op without numba); returns ``fn``."""
    return _jit.kernel(fn)


for _fn in SHARED_KERNELS:
    register(_fn)

#: The gust's Gauss-Markov recursion (:func:`px4_smc.model.wind._gust_recursion`), compiled.
GUST_RECURSION = _jit.compiled(_wind._gust_recursion)


def source_key(*modules: Any) -> str:
    """A hash of the sources of :data:`KERNEL_MODULES`, of this module and of ``modules`` (the caller's,
    e.g. :mod:`px4_smc.sim.step` for its stepping kernels); "" when a source cannot be read (the entry is
    then compiled and not kept on disk)."""
    try:
        return _jit.source_key(*KERNEL_MODULES, sys.modules[__name__], *modules)
    except (OSError, TypeError):
        return ""


def compiled(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The compiled entry point of ``fn`` (compiled on first call, not kept on disk), or ``fn`` without numba."""
    return _jit.compiled(fn)


def entry(make: Callable[[str], Callable[..., Any]], *modules: Any) -> Callable[..., Any]:
    """The compiled entry point ``make(key)`` (plain Python without numba).

    ``make`` builds the function around ``key``, :func:`source_key` of the kernels and of
    ``modules`` (the caller's own, when its loop reaches kernels of its own), which it must name in
    its body so that numba's cache index holds it. Kept on disk when the key could be made.
    """
    key = source_key(*modules)
    return _jit.compiled(make(key), cache=bool(key))
