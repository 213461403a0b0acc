"""A well-conditioned start for a task: where the frame's Jacobian at the start posture is
(nearly) singular, as on a UR arm at all zeros (stretched out, wrist axes aligned) or a KUKA
iiwa at its home straight up, find a nearby posture where it is not.

The search is greedy and deterministic: from the given posture, it tries moving each joint by
±0.2 and ±0.4 rad (within its limits, 5 % of its range away from them) and keeps the move that
increases the log-manipulability Σ log σᵢ(J) the most, until the smallest singular value reaches
:data:`WELL_CONDITIONED` (or no move helps, or after :data:`MAX_MOVES` moves). The result is
rounded to 0.01 rad, so the ``start = [...]`` it prints is the posture used.

:func:`feasible_start` answers a start from which a path is refused (beyond the arm's reach
with the orientation held, at a singularity or beyond a joint limit on the way): the same moves,
kept greedily by how far along the path the resolution from each gets, until one solves it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..robot.limits import joint_limits

__all__ = ["FEASIBLE_ROUNDS", "MAX_MOVES", "SINGULAR_START", "WELL_CONDITIONED", "feasible_start",
           "nearby_start", "smallest_singular", "start_moves"]

#: A start whose smallest singular value of J is below this [m or rad per rad] is answered.
SINGULAR_START = 1e-2
#: The smallest singular value the search aims for (a UR5 with the elbow bent, [0, -1.3, 1.6,
#: -1.87, -1.57, 0], has 0.23; the search may stop short of it where no move helps).
WELL_CONDITIONED = 0.2
#: At most this many joint moves.
MAX_MOVES = 12
STEPS = (0.2, -0.2, 0.4, -0.4)
#: :func:`feasible_start` moves at most this many joints (one per round).
FEASIBLE_ROUNDS = 6


def _singular_values(model: pin.Model, data: pin.Data, fid: int, rows: int,
                     coords: np.ndarray) -> np.ndarray:
    q = pin.integrate(model, pin.neutral(model), coords)
    J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return np.linalg.svd(np.asarray(J)[:rows], compute_uv=False)


def smallest_singular(model: pin.Model, fid: int, rows: int, coords: np.ndarray) -> float:
    """σ_min of the frame's Jacobian (its first ``rows`` rows, world-aligned) at ``coords`` (nv,)."""
    return float(_singular_values(model, model.createData(), fid, rows, coords)[-1])


def _inner_limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """The position limits (nv,) moved 5 % of each joint's range inward (±inf where unlimited)."""
    lo, hi = joint_limits(model)
    span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)
    return (np.where(np.isfinite(lo), lo + 0.05 * span, -np.inf),
            np.where(np.isfinite(hi), hi - 0.05 * span, np.inf))


def start_moves(model: pin.Model, coords: np.ndarray) -> list[tuple[int, float, np.ndarray]]:
    """The postures one joint move of :data:`STEPS` [rad] from ``coords`` (nv,), each kept 5 % of
    the joint's range inside its limits and rounded to 0.01 rad, as (joint, step, posture); moves
    the limits cancel are left out. Joint by joint, the smaller steps first.
    """
    lo_in, hi_in = _inner_limits(model)
    base = np.asarray(coords, dtype=float)
    moves = []
    for j in range(model.nv):
        for step in STEPS:
            c = base.copy()
            c[j] = np.round(np.clip(c[j] + step, lo_in[j], hi_in[j]), 2)
            if c[j] != base[j]:
                moves.append((j, step, c))
    return moves


def nearby_start(model: pin.Model, fid: int, rows: int,
                 coords: np.ndarray) -> tuple[np.ndarray, float]:
    """A posture (nv,) [rad] near ``coords`` where σ_min(J) ≥ :data:`WELL_CONDITIONED` (module
    doc), rounded to 0.01 rad, and its σ_min (the best found, if the search falls short).
    """
    data = model.createData()
    lo_in, hi_in = _inner_limits(model)

    def score(c: np.ndarray) -> float:
        s = _singular_values(model, data, fid, rows, c)
        return float(np.sum(np.log(np.maximum(s, 1e-12))))

    best = np.round(np.clip(np.asarray(coords, float), lo_in, hi_in), 2)
    best_score = score(best)
    for _ in range(MAX_MOVES):
        if _singular_values(model, data, fid, rows, best)[-1] >= WELL_CONDITIONED:
            break
        moves = [(score(c), j, step, c) for j, step, c in start_moves(model, best)]
        if not moves:
            break
        top = max(moves, key=lambda m: m[0])
        if top[0] <= best_score + 1e-9:
            break
        best_score, best = top[0], top[3]
    return best, float(_singular_values(model, data, fid, rows, best)[-1])


def feasible_start(model: pin.Model, coords: np.ndarray, attempt: Callable[[np.ndarray], float],
                   *, reached: float, rounds: int = FEASIBLE_ROUNDS) -> np.ndarray | None:
    """A posture (nv,) [rad] near ``coords`` from which a path is solved, else None.

    ``attempt(posture)`` resolves the path from ``posture`` and returns ``inf`` where it is
    solved, else the time [s] its resolution was refused at; ``reached`` is that time from
    ``coords``. Each round tries every :func:`start_moves` of the current posture in order and
    returns the first that solves the path; else the round's move that got furthest along it
    (the first of equals) becomes the current posture, if it got further than the current one.
    Deterministic; at most ``rounds`` moves from ``coords``.
    """
    current = np.asarray(coords, dtype=float)
    for _ in range(rounds):
        best: tuple[float, np.ndarray] | None = None
        for _j, _step, c in start_moves(model, current):
            got = attempt(c)
            if got == np.inf:
                return c
            if best is None or got > best[0]:
                best = (got, c)
        if best is None or best[0] <= reached:
            return None
        reached, current = best
    return None
