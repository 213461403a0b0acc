"""Joint position limits of a model in joint coordinates (a property of the robot description)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["joint_limits"]


def joint_limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Position limits in joint coordinates: (lower, upper), each (nv,) [rad or m].

    ``±inf`` where a joint is unbounded: continuous joints (nq ≠ nv), limits a URDF leaves
    out or sets beyond 1e10, and a range of zero width (lower = upper, what a ``<limit>``
    without ``lower`` and ``upper`` is read as: no range, not a joint locked at one value).
    """
    lower, upper = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    for joint in model.joints[1:]:
        if joint.nq != joint.nv:
            continue
        lo = model.lowerPositionLimit[joint.idx_q : joint.idx_q + joint.nq]
        hi = model.upperPositionLimit[joint.idx_q : joint.idx_q + joint.nq]
        ok = np.isfinite(lo) & np.isfinite(hi) & (hi - lo < 1e10) & (hi > lo)
        sl = slice(joint.idx_v, joint.idx_v + joint.nv)
        lower[sl] = np.where(ok, lo, -np.inf)
        upper[sl] = np.where(ok, hi, np.inf)
    return lower, upper
