"""numba, when it is there: the one place that decides whether the scalar kernels are compiled.

numba is optional at run time (``PX4_SMC_NO_NUMBA=1`` forces the plain-Python path). A kernel
is written once, as plain Python over floats, tuples and float arrays; :func:`kernel` registers
it as callable from compiled code (it stays the same Python function), :func:`compiled` gives
the compiled entry point of a kernel (the function itself without numba: same numbers, slower).
"""

from __future__ import annotations

import hashlib
import inspect
import os
from typing import Any, Callable

try:  # numba is optional: PX4_SMC_NO_NUMBA=1 forces the plain-Python path
    if os.environ.get("PX4_SMC_NO_NUMBA"):
        raise ImportError
    import numba
    from numba.extending import register_jitable
except ImportError:  # pragma: no cover - exercised when numba is absent
    numba = None
    register_jitable = None

__all__ = ["numba", "register_jitable", "available", "kernel", "compiled", "source_key"]


def available() -> bool:
    """True when numba is importable and not disabled."""
    return numba is not None


def kernel(fn: Callable[..., Any] | None = None, *, inline: bool = False) -> Any:
    """Register ``fn`` as callable from compiled code; returns ``fn`` itself (a decorator).

    ``inline=True`` (``@kernel(inline=True)``): numba inlines its body into every compiled caller
    (numba's ``inline="always"``), for a small kernel called once per physics step whose array
    arguments would otherwise cost a call and reference counts each time (the same arithmetic).
    """
    if fn is None:
        return lambda f: kernel(f, inline=inline)
    if numba is not None:
        if inline:
            register_jitable(inline="always")(fn)
        else:
            register_jitable(fn)
    return fn


def compiled(fn: Callable[..., Any], cache: bool = False) -> Callable[..., Any]:
    """The compiled entry point of the kernel ``fn`` (compiled on first call), or ``fn`` without numba.

    ``cache=True`` keeps the machine code on disk (numba's ``cache``; next to the source, or in the
    user's cache folder). numba re-compiles when the entry's own file changes, not when a kernel it
    calls in another file does: such an entry must be a closure over :func:`source_key` of those
    files (numba's cache index hashes the closure's cells), see
    :mod:`px4_smc.estimation.estimator`.
    """
    if numba is None:
        return fn
    return numba.njit(nogil=True, cache=cache)(fn)


def source_key(*modules: Any) -> str:
    """A hash of the source files of ``modules`` (for a cached entry point's closure)."""
    h = hashlib.sha256()
    for m in modules:
        h.update(inspect.getsource(m).encode())
    return h.hexdigest()
