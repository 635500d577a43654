"""Numba compilation of the hot paths' kernels, shared by the layers that have them.

A kernel is a plain Python function over arrays and numbers (it also runs, slowly,
uncompiled); :func:`compile_kernels` compiles a set of them once per process, with
Numba's on-disk cache (later processes only load the machine code), each one against the
compiled forms of the kernels before it in the set (and of ``calls``), so that a kernel
may call another. Without Numba (the optional ``fast`` extra), or when it cannot compile
them, the result is ``None`` and the caller keeps its plain numpy path: the two agree to
rounding, and the tests compare them.
"""

from __future__ import annotations

import types
import warnings
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["compile_kernels", "numba_available"]


def numba_available() -> bool:
    """Whether Numba can be imported here."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def compile_kernels(kernels: Mapping[str, Callable[..., Any]], *,
                    calls: Mapping[str, Any] | None = None,
                    warm_up: Callable[[dict[str, Any]], None] | None = None,
                    what: str = "kernels") -> dict[str, Any] | None:
    """The compiled ``kernels`` by name, or None (no Numba, or it could not compile them:
    then a warning says why). ``warm_up`` is called with them once (it compiles them for
    the argument types of the hot path and checks that they run)."""
    try:
        import numba
    except ImportError:
        return None
    try:
        return _compile(numba, kernels, calls or {}, warm_up, cache=True)
    except Exception:  # noqa: BLE001 - e.g. no writable cache: compile in memory
        try:
            return _compile(numba, kernels, calls or {}, warm_up, cache=False)
        except Exception as exc:  # noqa: BLE001
            warnings.warn(f"Numba could not compile the {what}: {exc}"[:300]
                          + "; the numpy path is used", stacklevel=2)
            return None


def _compile(numba: Any, kernels: Mapping[str, Callable[..., Any]], calls: Mapping[str, Any],
             warm_up: Callable[[dict[str, Any]], None] | None, *,
             cache: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, f in kernels.items():
        # a copy of the function whose globals name the compiled kernels it calls
        scope = {**f.__globals__, **calls, **out}
        g = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
        g.__module__, g.__qualname__, g.__doc__ = f.__module__, f.__qualname__, f.__doc__
        out[name] = numba.njit(cache=cache, nogil=True)(g)
    if warm_up is not None:
        warm_up(out)
    return out
