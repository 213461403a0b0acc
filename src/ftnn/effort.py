"""Effort limits said out loud: where the commanded torque passed a joint's URDF effort limit.

:func:`excess` measures it on a run's arrays; :func:`warn_excess` issues one
:class:`ftnn.errors.EffortLimitWarning` per joint. The torque of sample k is held over
``[t_k, t_k+1)``, so the time beyond a limit is ``dt`` per sample beyond it (the last sample,
which is not applied, excluded). A limit of 0 or ∞ (the URDF gives none) is not checked.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from .errors import EffortLimitWarning


def excess(tau: np.ndarray, limit: np.ndarray, control_dt: float,
           names: Sequence[str]) -> list[dict[str, Any]]:
    """The joints whose ``|τ|`` passed their limit, each ``{joint, limit, peak, time_beyond_s}``.

    Args:
        tau: Commanded torque per sample (N+1, nv) [N·m].
        limit: Effort limit per joint (nv,) [N·m].
        control_dt: Control period [s].
        names: Joint names (nv,).

    """
    applied = np.abs(np.asarray(tau)[:-1])
    if not applied.size:
        return []
    checked = (limit > 0) & np.isfinite(limit)
    beyond = (applied > limit) & checked
    count = beyond.sum(axis=0)
    peak = applied.max(axis=0)
    return [{"joint": names[i], "limit": float(limit[i]), "peak": float(peak[i]),
             "time_beyond_s": float(count[i] * control_dt)}
            for i in map(int, np.flatnonzero(count))]


def warn_excess(report: list[dict[str, Any]], controller: str) -> None:
    """One :class:`EffortLimitWarning` per joint of an :func:`excess` report."""
    for r in report:
        warnings.warn(
            f"{controller} commanded up to {r['peak']:.4g} N·m at joint {r['joint']!r}, whose "
            f"URDF effort limit is {r['limit']:.4g} N·m, for {r['time_beyond_s']:.4g} s in all; "
            f"the plant applied it unclipped (add --saturate to clip at the limits)",
            EffortLimitWarning, stacklevel=3)
