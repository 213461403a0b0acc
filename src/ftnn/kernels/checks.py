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


@kernel
def state_within(q: np.ndarray, q_bound: float, v: np.ndarray, v_bound: float) -> bool:
    """:func:`within` of both halves of a state in one call: ``within(v, v_bound) and
    within(q, q_bound)`` (the loop's check after each control period).
    """
    for value in v.flat:
        if not abs(value) <= v_bound:
            return False
    for value in q.flat:
        if not abs(value) <= q_bound:
            return False
    return True
