"""Differential inverse kinematics with the joint limits as constraints: one quadratic program per
sample, built by pink (Pinocchio's QP inverse kinematics) and solved by daqp.

At configuration q, for the frame velocity ẋ_d (rows of J: 3, or 6 with the orientation), the
joint velocity v solves

    minimise   w_p² ‖v − α k_p (q* ⊖ q)‖² + ε ‖v‖²     (the posture task, low weight)
    subject to J(q) v = ẋ_d                             (the frame task, strictly above it)
               −v_max ≤ v ≤ v_max                       (velocity limits)
               r (q_min ⊖ q) ≤ v ≤ r (q_max ⊖ q)        (position limits, a velocity damper)

so the frame follows its path exactly (J v = ẋ_d to round-off) and, of all the joint velocities
that do, the redundant joints take the one nearest the posture's pull α k_p (q* − q) (with
uniform weights: v = J⁺ẋ_d + N α k_p (q* − q), N the null-space projector, while no limit
binds). The pull's weight α = ρ² / (1 + ρ²), ρ² = (‖ṗ_d‖ / 1 cm/s)² + (‖ω_d‖ / 0.05 rad/s)²,
is 0 where the frame's path is at rest and near 1 as soon as it moves (0.5 at 1 cm/s): where
the frame stops (the start, a hold, the junctions of a sequence) the joints stop too, and the
redundant joints drift back to the posture only while the frame moves. α follows ẋ_d smoothly,
so q̇ stays differentiable.
The frame task is an equality constraint rather than a heavier cost so that the posture never
trades frame accuracy: the priority is strict. A joint may approach a position limit at most at
the rate r [1/s] (it cannot cross it), and no joint exceeds its velocity limit.

Why pink and daqp: pink assembles the posture cost (:class:`pink.tasks.PostureTask`), the limits
(:class:`pink.limits.ConfigurationLimit`, :class:`pink.limits.VelocityLimit`) and the equality
constraints (its ``constraints``) on Pinocchio's own model; daqp is a dense active-set solver,
exact on the equality (it solves the KKT system of the active set) and fast on the small dense
problems an arm gives (nv ≤ ~10 variables, 4 nv inequalities).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..validation import positive, strict_keywords

__all__ = ["IKSettings", "LimitsInfeasible", "QPVelocity", "activity"]


@strict_keywords
@dataclass(frozen=True)
class IKSettings:
    """The differential IK's tuning.

    Attributes:
        posture_gain: k_p, how fast the redundant joints return to the posture [1/s].
        posture_weight: w_p, the posture task's cost weight [cost/rad] (low: it only acts in
            the frame task's null space, the frame task being a constraint).
        limit_rate: r, the fastest rate at which a joint may approach a position limit [1/s].
        limits: Whether the limits constrain the QP (False: posture only, beyond_limits).

    """

    posture_gain: float = 1.0
    posture_weight: float = 1e-2
    limit_rate: float = 20.0
    limits: bool = True

    def __post_init__(self) -> None:
        positive("IK posture_gain", self.posture_gain)
        positive("IK posture_weight", self.posture_weight)
        positive("IK limit_rate", self.limit_rate)


class LimitsInfeasible(Exception):
    """The QP had no solution: no joint velocity meets J v = ẋ_d within the limits. ``joint`` is
    the index of the joint the limit-free solution violates most, ``value`` its velocity [rad/s]
    and ``bound`` the (lower, upper) velocity the limits allowed it there.
    """

    def __init__(self, joint: int, value: float, bound: tuple[float, float]) -> None:
        super().__init__(joint, value, bound)
        self.joint, self.value, self.bound = joint, value, bound


def _pink() -> Any:
    try:
        import pink
        import pink.limits
        import pink.tasks
    except ImportError as exc:  # pragma: no cover - a dependency of ftnn
        raise ParameterError("the task-space IK needs pink and daqp: pip install pin-pink daqp"
                             ) from exc
    return pink


@strict_keywords
class QPVelocity:
    """The joint velocity of the module's QP at each sample of one model and frame.

    Args:
        model: The arm (Pinocchio model). fid: The frame's index. rows: The Jacobian's rows
            (slice(0, 3): position only; slice(0, 6): position and orientation).
        posture: q* (nq,), the configuration the redundant joints are pulled to.
        step: The sample period h [s] (the position limits' damper uses it).
        settings: :class:`IKSettings`.

    """

    def __init__(self, model: pin.Model, fid: int, rows: slice, posture: np.ndarray, step: float,
                 settings: IKSettings) -> None:
        pink = _pink()
        self.model, self.fid, self.rows, self.step = model, fid, rows, step
        self.posture = np.asarray(posture, dtype=float)
        self.gain = settings.posture_gain
        self.data = model.createData()
        posture_task = pink.tasks.PostureTask(cost=settings.posture_weight,
                                              gain=min(1.0, settings.posture_gain * step))
        posture_task.set_target(np.asarray(posture, dtype=float))
        self.tasks = [posture_task]
        self.limits = ([pink.limits.ConfigurationLimit(
            model, config_limit_gain=min(1.0, settings.limit_rate * step)),
            pink.limits.VelocityLimit(model)] if settings.limits else [])
        self._frame = _frame_velocity_task()(fid, rows)
        self._config = self.limits[0] if self.limits else None
        self._vmax = np.full(model.nv, np.inf)
        if self.limits and len(self.limits[1].indices):
            velocity = self.limits[1]
            self._vmax[velocity.indices] = np.asarray(velocity.velocity_limit)[velocity.indices]

    def __call__(self, q: np.ndarray, J: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """The joint velocity v (nv,) [rad/s] at ``q`` (nq,), where the frame Jacobian is ``J``
        (its rows), for the frame velocity ``xd`` [m/s, rad/s]; :class:`LimitsInfeasible` when
        the limits leave none.

        While no limit binds, the QP's solution is the closed form v = J⁺ẋ_d + N α k_p (q* ⊖ q)
        (its equality-constrained optimum satisfies the inequalities, so it is the optimum):
        computed directly, the QP is built and solved only where a limit would be crossed.
        """
        weight = activity(xd)
        pull = weight * self.gain * np.asarray(pin.difference(self.model, q, self.posture))
        v = pull + _right_inverse(J, xd - J @ pull)
        lower, upper = self.bounds(q)
        if np.all(v <= upper) and np.all(v >= lower):
            return v
        return self.solve(q, xd)

    def bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The velocity box (lower, upper) (nv,) [rad/s] the limits allow at ``q``: what pink's
        ConfigurationLimit (g (q_min ⊖ q) ≤ Δq ≤ g (q_max ⊖ q)) and VelocityLimit
        (|Δq| ≤ h v_max) write as G Δq ≤ h, read from their own indices and gains, in v = Δq / h
        (±inf without limits; :meth:`pink_bounds` is the same read from G and h).
        """
        lower, upper = -self._vmax, self._vmax.copy()  # new arrays
        if self._config is not None:
            idx, gain = self._config.indices, self._config.config_limit_gain / self.step
            hi = gain * np.asarray(pin.difference(self.model, q, self.model.upperPositionLimit))
            lo = gain * np.asarray(pin.difference(self.model, q, self.model.lowerPositionLimit))
            upper[idx] = np.minimum(upper[idx], hi[idx])
            lower[idx] = np.maximum(lower[idx], lo[idx])
        return lower, upper

    def pink_bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`bounds` from the rows of pink's inequalities G Δq ≤ h (each ±e_j)."""
        nv = self.model.nv
        lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
        for limit in self.limits:
            found = limit.compute_qp_inequalities(_AtQ(q), self.step)
            if found is None:
                continue
            G, h = found
            j = np.argmax(np.abs(G), axis=1)
            up = G[np.arange(len(j)), j] > 0
            np.minimum.at(upper, j[up], h[up] / self.step)
            np.maximum.at(lower, j[~up], -h[~up] / self.step)
        return lower, upper

    def solve(self, q: np.ndarray, xd: np.ndarray) -> np.ndarray:
        """The QP's joint velocity at ``q``, built by pink and solved by daqp (module doc)."""
        import qpsolvers
        from pink import Configuration, build_ik

        config = Configuration(self.model, self.data, q, copy_data=False)
        self._frame.displacement = np.asarray(xd, dtype=float) * self.step
        self.tasks[0].gain = min(1.0, activity(xd) * self.gain * self.step)
        problem = build_ik(config, self.tasks, self.step, damping=1e-12, limits=self.limits,
                           constraints=[self._frame])
        h = self.step  # solved in v = Δq / h (the scale of the solver's tolerances)
        scaled = qpsolvers.Problem(problem.P * h * h, problem.q * h,
                                   problem.G, None if problem.h is None else problem.h / h,
                                   problem.A, problem.b / h)
        result = qpsolvers.solve_problem(scaled, solver="daqp")
        if not result.found or result.x is None:
            raise self._infeasible(q, scaled)
        return np.asarray(result.x, dtype=float)

    def _infeasible(self, q: np.ndarray, problem: Any) -> LimitsInfeasible:
        """The joint the limit-free solution drives furthest beyond the limits' velocity box."""
        import qpsolvers

        free = qpsolvers.solve_problem(qpsolvers.Problem(problem.P, problem.q, A=problem.A,
                                                         b=problem.b), solver="daqp").x
        lower, upper = self.pink_bounds(q)
        if free is None:  # pragma: no cover - the equality alone is feasible (checked rank)
            free = np.zeros(self.model.nv)
        excess = np.maximum(free - upper, lower - free)
        j = int(np.argmax(excess))
        return LimitsInfeasible(j, float(free[j]), (float(lower[j]), float(upper[j])))


#: The frame speeds at which the posture's pull has half its weight (module doc).
REST_SPEED, REST_TURN = 0.01, 0.05


def activity(xd: np.ndarray) -> float:
    """α of the frame velocity ``xd`` (3 or 6) [m/s, rad/s]: ρ² / (1 + ρ²) (module doc)."""
    x = np.asarray(xd, dtype=float)
    rho2 = float(x[:3] @ x[:3]) / REST_SPEED**2 + float(x[3:] @ x[3:]) / REST_TURN**2
    return rho2 / (1.0 + rho2)


class _AtQ:
    """What pink's limits read of a configuration: its ``q``."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = q


def _right_inverse(J: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Minimum-norm x with J x = y (J of full row rank, fewer rows than columns)."""
    return J.T @ np.linalg.solve(J @ J.T, y)


@cache
def _frame_velocity_task() -> type:
    """The frame task J v = ẋ_d as a pink task, used only as an equality constraint: pink's
    constraint is J Δq = −gain · error, so the error is −ẋ_d h (gain 1), with J the frame
    Jacobian in the world-aligned frame (the frame's rows). Made on first use (pink imported
    lazily).
    """
    base = _pink().tasks.Task

    class FrameVelocityTask(base):  # type: ignore[misc, valid-type]
        def __init__(self, fid: int, rows: slice) -> None:
            super().__init__(cost=1.0, gain=1.0)
            self.fid, self.rows = fid, rows
            self.displacement = np.zeros(rows.stop - rows.start)

        def compute_error(self, configuration: Any) -> np.ndarray:
            return -self.displacement

        def compute_jacobian(self, configuration: Any) -> np.ndarray:
            J = pin.getFrameJacobian(configuration.model, configuration.data, self.fid,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            return np.asarray(J)[self.rows]

        def __repr__(self) -> str:
            return f"FrameVelocityTask(frame={self.fid}, rows={self.rows})"

    return FrameVelocityTask
