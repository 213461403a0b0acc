"""Compiled checks of the closed loop (one call instead of ``np.abs(x).max() <= bound``)."""

from __future__ import annotations

import numpy as np

from . import kernel


@kernel
def within(x: np.ndarray, bound: float) -> bool:
    """True if every entry of ``x`` (one run's (n,) or a batch's (B, n)) is finite and
    ``|x_i| ≤ bound`` (NaN: False).
    """
    for value in x.flat:
        if not abs(value) <= bound:  # False for NaN too
            return False
    return True
