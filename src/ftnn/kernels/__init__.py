"""Compiled kernels of the hot path (numba): the control law and the plant step arithmetic.

One NumPy call on a 7-vector costs about a microsecond of dispatch, whatever it computes; a step
of NNFTC and of the RK4 plant made some 140 of them. These kernels do the same arithmetic in one
compiled call each, between the Pinocchio calls (CRBA, RNEA, ABA, ``computeMinverse``), which stay
Pinocchio's. Each kernel is a plain function of arrays and floats, compiled once per process
(cached on disk by numba), with NumPy's floating-point rules (``error_model="numpy"``: a division
by zero gives inf/NaN, never an exception) and no fast-math, so results agree with the NumPy
formulas they replace to round-off.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numba

from .cache import enable_checked_cache

F = TypeVar("F", bound=Callable[..., Any])


#: Set once a kernel could not be cached (then the others are compiled without trying).
_NO_CACHE: list[str] = []


def kernel(fn: F) -> F:
    """``numba.njit`` with the settings every kernel shares (cached, no GIL, NumPy's errors).

    Where numba finds no writable place for its cache (a read-only install and no writable
    home, e.g. some containers), the kernels are compiled in every process instead, with one
    warning that says how to keep them (``NUMBA_CACHE_DIR``). A damaged cache file is rebuilt
    with a warning, and a cache that cannot be written is skipped with one (:mod:`.cache`).
    """
    compiled = numba.njit(cache=False, nogil=True, error_model="numpy")(fn)
    if not _NO_CACHE:
        try:  # numba's cache=True, with files checked before they are trusted (.cache)
            enable_checked_cache(compiled)
        except RuntimeError as exc:  # numba: "cannot cache function …: no locator available"
            _NO_CACHE.append(str(exc))
            warnings.warn(f"ftnn: numba cannot cache the compiled kernels ({exc}); they are "
                          "compiled again in every process (a few seconds): set NUMBA_CACHE_DIR "
                          "to a writable directory to keep them", RuntimeWarning, stacklevel=2)
    return compiled  # type: ignore[return-value]
