"""A well-conditioned start for a task: where the frame's Jacobian at the start posture is
(nearly) singular, as on a UR arm at all zeros (stretched out, wrist axes aligned) or a KUKA
iiwa at its home straight up, find a nearby posture where it is not.

The search is greedy and deterministic: from the given posture, it tries moving each joint by
±0.2 and ±0.4 rad (within its limits, 5 % of its range away from them) and keeps the move that
increases the log-manipulability Σ log σᵢ(J) the most, until the smallest singular value reaches
:data:`WELL_CONDITIONED` (or no move helps, or after :data:`MAX_MOVES` moves). The result is
rounded to 0.01 rad, so the ``start = [...]`` it prints is the posture used.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot.limits import joint_limits

__all__ = ["MAX_MOVES", "SINGULAR_START", "WELL_CONDITIONED", "nearby_start", "smallest_singular"]

#: A start whose smallest singular value of J is below this [m or rad per rad] is answered.
SINGULAR_START = 1e-2
#: The smallest singular value the search aims for (a UR5 with the elbow bent, [0, -1.3, 1.6,
#: -1.87, -1.57, 0], has 0.23; the search may stop short of it where no move helps).
WELL_CONDITIONED = 0.2
#: At most this many joint moves.
MAX_MOVES = 12
STEPS = (0.2, -0.2, 0.4, -0.4)


def _singular_values(model: pin.Model, data: pin.Data, fid: int, rows: int,
                     coords: np.ndarray) -> np.ndarray:
    q = pin.integrate(model, pin.neutral(model), coords)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return np.linalg.svd(np.asarray(J)[:rows], compute_uv=False)


def smallest_singular(model: pin.Model, fid: int, rows: int, coords: np.ndarray) -> float:
    """σ_min of the frame's Jacobian (its first ``rows`` rows, world-aligned) at ``coords`` (nv,)."""
    return float(_singular_values(model, model.createData(), fid, rows, coords)[-1])


def nearby_start(model: pin.Model, fid: int, rows: int,
                 coords: np.ndarray) -> tuple[np.ndarray, float]:
    """A posture (nv,) [rad] near ``coords`` where σ_min(J) ≥ :data:`WELL_CONDITIONED` (module
    doc), rounded to 0.01 rad, and its σ_min (the best found, if the search falls short).
    """
    data = model.createData()
    lo, hi = joint_limits(model)
    span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
    lo_in = np.where(np.isfinite(lo), lo + 0.05 * span, -np.inf)
    hi_in = np.where(np.isfinite(hi), hi - 0.05 * span, np.inf)

    def score(c: np.ndarray) -> float:
        s = _singular_values(model, data, fid, rows, c)
        return float(np.sum(np.log(np.maximum(s, 1e-12))))

    best = np.round(np.clip(np.asarray(coords, float), lo_in, hi_in), 2)
    best_score = score(best)
    for _ in range(MAX_MOVES):
        if _singular_values(model, data, fid, rows, best)[-1] >= WELL_CONDITIONED:
            break
        moves = []
        for j in range(model.nv):
            for step in STEPS:
                c = best.copy()
                c[j] = np.round(np.clip(c[j] + step, lo_in[j], hi_in[j]), 2)
                if c[j] != best[j]:
                    moves.append((score(c), j, step, c))
        if not moves:
            break
        top = max(moves, key=lambda m: m[0])
        if top[0] <= best_score + 1e-9:
            break
        best_score, best = top[0], top[3]
    return best, float(_singular_values(model, data, fid, rows, best)[-1])
