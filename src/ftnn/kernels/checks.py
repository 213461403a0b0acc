"""Compiled checks of the closed loop (one call instead of ``np.abs(x).max() <= bound``)."""

from __future__ import annotations

import numpy as np

from . import kernel


@kernel
def within(x: np.ndarray, bound: float) -> bool:
    """True if every entry of ``x`` (1-D) is finite and ``|x_i| ≤ bound`` (NaN: False)."""
    for i in range(x.shape[0]):
        if not abs(x[i]) <= bound:  # False for NaN too
            return False
    return True
