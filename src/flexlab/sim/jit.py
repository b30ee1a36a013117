"""numba, when it is there: compile in place, and fall back per call when it cannot.

The compiled loops of :mod:`flexlab.sim` are written as plain Python functions and
decorated with :func:`jit` where they are defined.  Without numba the decorator leaves
the function as it is (the callers then use their numpy or Python paths).  A compiled
function that cannot be compiled on this machine raises on its first call;
:func:`call_compiled` turns that into :class:`CompileFailed` for that call only, so the
caller runs its fallback without switching numba off for everything else.

Examples
--------
>>> @jit(cache=False)
... def add(a, b):
...     return a + b
>>> call_compiled(add, 1.0, 2.0)
3.0
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

try:  # numba is optional: without it the callers' numpy / Python paths run
    import numba
except Exception:  # noqa: BLE001  (an import that fails for any reason means no numba)
    numba = None

__all__ = ["FIRST_CALL_S", "CompileFailed", "call_compiled", "have_numba", "jit", "prange"]

#: Seconds the first call of each compiled function took in this process (compiling or
#: loading it from numba's on-disk cache); NaN when it could not be compiled.
FIRST_CALL_S: dict[str, float] = {}

prange = numba.prange if numba is not None else range


def have_numba() -> bool:
    """Whether numba is importable here."""
    return numba is not None


class CompileFailed(RuntimeError):
    """A compiled function could not be compiled (or run) on this machine."""


def jit(*, parallel: bool = False, inline: bool = False, fastmath: Any = False,
        cache: bool = True) -> Callable[[Callable], Callable]:
    """``numba.njit`` with the project's options (cached on disk, no GIL, numpy errors).

    Without numba, the function is returned unchanged.
    """
    def wrap(fn: Callable) -> Callable:
        if numba is None:
            return fn
        opts: dict[str, Any] = {"cache": cache, "nogil": True, "error_model": "numpy"}
        if parallel:
            opts["parallel"] = True
        if inline:
            opts["inline"] = "always"
        if fastmath:
            opts["fastmath"] = fastmath
        return numba.njit(**opts)(fn)

    return wrap


def _is_compiled(fn: Callable) -> bool:
    return numba is not None and hasattr(fn, "py_func")


def call_compiled(fn: Callable, *args: Any, key: str | None = None) -> Any:
    """Call a :func:`jit` function; :class:`CompileFailed` if it is not compiled or cannot be.

    The decision is made for this call only: a later call tries to compile again.  The
    first successful call's time is recorded in :data:`FIRST_CALL_S` under ``key``
    (default the function's name).
    """
    if not _is_compiled(fn):
        raise CompileFailed(f"{getattr(fn, '__name__', fn)} is not compiled (numba is not "
                            "installed)")
    name = key or fn.__name__
    first = not (FIRST_CALL_S.get(name, float("nan")) >= 0.0)
    t0 = time.perf_counter()
    try:
        out = fn(*args)
    except numba.core.errors.NumbaError as exc:
        FIRST_CALL_S.setdefault(name, float("nan"))
        raise CompileFailed(f"numba could not compile {name}: {exc}") from exc
    if first:
        FIRST_CALL_S[name] = time.perf_counter() - t0
    return out
