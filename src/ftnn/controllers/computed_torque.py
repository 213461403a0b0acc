"""Computed-torque (inverse-dynamics PD) control on the nominal model.

``τ = M0(q) (q̈d − Kp e − Kd ė) + C0(q, q̇) q̇ + G0(q) + F0(q̇)`` with ``e = q ⊖ qd``, ``ė = q̇ − q̇d``.

Default gains (the tuning rule, :mod:`ftnn.controllers.tuning`, docs/tuning.md): with an exact
nominal model the error obeys ``ë + Kd ė + Kp e = 0``; ``Kp = ω²``, ``Kd = 2ω`` put a double pole
at ``−ω``, the controller's bandwidth (100 rad/s at a 1 ms control period: Kp = 10⁴ /s²,
Kd = 200 /s). The gains are in acceleration units, so ``M0`` already scales them to each robot.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..references.trajectories import TrajectoryPoint
from ..validation import per_joint, strict_keywords
from .base import Controller, InverseDynamicsBatch, stack
from .tuning import linear_gains


@strict_keywords
@dataclass(frozen=True)
class ComputedTorqueParams:
    """Gains of ``τ = M0 (q̈d − Kp e − Kd ė) + C0 q̇ + G0 + F0(q̇)``.

    Attributes:
        kp: Kp, scalar or (nv,) [1/s²] (> 0); None = ω² (ω the controller's bandwidth).
        kd: Kd, scalar or (nv,) [1/s] (> 0); None = 2ω.
        friction_feedforward: With no friction model F0 given (``nominal_friction``), feed the
            nominal model's ``<dynamics>`` friction forward on the reference velocity, ``F0(q̇d)``
            (default True, as FTC and NNFTC: every law knows the same nominal friction;
            docs/tuning.md, "Joints dominated by their friction"). False: no friction term.

    """

    kp: float | tuple[float, ...] | None = None
    kd: float | tuple[float, ...] | None = None
    friction_feedforward: bool = True


def commanded_acceleration(a_ref: np.ndarray, e: np.ndarray, de: np.ndarray, kp: np.ndarray,
                           kd: np.ndarray) -> np.ndarray:
    """``q̈d − Kp e − Kd ė`` [rad/s²], elementwise: shapes (nv,) or with leading batch axes."""
    return a_ref - kp * e - kd * de


class ComputedTorque(Controller):
    """Classic computed torque: exact linearisation when the nominal model is exact."""

    name = "computed-torque"
    Params = ComputedTorqueParams

    def setup(self) -> None:
        """Validate the gains; defaults ω², 2ω from the bandwidth."""
        p = self.params
        kp0, kd0 = linear_gains(self.bandwidth)
        self.kp = per_joint("kp", kp0 if p.kp is None else p.kp, self.nv, minimum=0.0, strict=True)
        self.kd = per_joint("kd", kd0 if p.kd is None else p.kd, self.nv, minimum=0.0, strict=True)

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains: ``kp`` [1/s²] and ``kd`` [1/s], each (nv,)."""
        return {"kp": self.kp, "kd": self.kd}

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ = M0 (q̈d − Kp e − Kd ė) + C0 q̇ + G0 + F0(q̇) (or ``+ F0(q̇d)``), shape (nv,)."""
        e, de = self.tracking_error(q, v, ref)
        dyn = self.dynamics
        a_cmd = commanded_acceleration(ref.a, e, de, self.kp, self.kd)
        return (dyn.mass_matrix(q) @ a_cmd + dyn.nonlinear_effects(q, v)
                + self.nominal_friction(v) + self.reference_friction(ref.v, ref.v))


@strict_keywords
class ComputedTorqueBatch(InverseDynamicsBatch):
    """Computed torque over a batch: ``q̈d − Kp e − Kd ė`` on stacked gains, RNEA per run."""

    def __init__(self, controllers: Sequence[Controller]) -> None:
        super().__init__(controllers)
        self.kp = stack([c.kp for c in controllers])  # type: ignore[attr-defined]
        self.kd = stack([c.kd for c in controllers])  # type: ignore[attr-defined]

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """``q̈d − Kp (q − q_d) − Kd (v − v_d)`` (B, nv)."""
        return commanded_acceleration(ref.a, q - ref.q, v - ref.v, self.kp, self.kd)


ComputedTorque.vectorised = ComputedTorqueBatch
