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

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def kernel(fn: F) -> F:
    """``numba.njit`` with the settings every kernel shares (cached, no GIL, NumPy's errors)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)  # type: ignore[return-value]
