"""Validation helpers shared by every parameter dataclass (messages name the parameter and value)."""

from __future__ import annotations

import numpy as np

from .errors import DimensionError, ParameterError


def per_joint(name: str, value, nv: int, *, minimum: float | None = None,
              strict: bool = False) -> np.ndarray:
    """A scalar or a shape-(nv,) sequence as a read-only float array of shape (nv,).

    Args:
        name: Parameter name used in error messages.
        value: Scalar or sequence.
        nv: Number of joints.
        minimum: If given, every entry must be ≥ minimum (> minimum when ``strict``).
        strict: Require entries strictly greater than ``minimum``.

    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    elif arr.shape != (nv,):
        raise DimensionError(f"{name} must be a scalar or have shape ({nv},), got {arr.shape}")
    else:
        arr = arr.copy()
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if minimum is not None:
        bad = arr <= minimum if strict else arr < minimum
        if np.any(bad):
            rel = ">" if strict else "≥"
            raise ParameterError(f"{name} must be {rel} {minimum:g}, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite positive scalar (or non-negative with ``allow_zero``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        rel = "≥ 0" if allow_zero else "> 0"
        raise ParameterError(f"{name} must be finite and {rel}, got {value!r}")
    return x
