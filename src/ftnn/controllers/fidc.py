"""Su & Zheng's finite-time inverse dynamics control (FIDC), the paper's comparison law, eq. (52).

``τ = M0(q) [q̈d − Kp Sig(e)^α1 − Kd Sig(ė)^α2] + C0(q, q̇) q̇ + G0(q) + F0(q̇)``

with ``e = q ⊖ qd``, ``ė = q̇ − q̇d`` (eq. 44) and ``Sig(ξ)^α = |ξ|^α sgn(ξ)`` elementwise, sgn(0) = 0
(eqs. 7–8). With an exact nominal model the closed loop is ``ë = −Kp Sig(e)^α1 − Kd Sig(ė)^α2``,
which is globally finite-time stable (Bhat & Bernstein) when ``0 < α1 < 1`` and
``α2 = 2α1/(1 + α1)``; this pairing is the default (α2 = 0.8235 for α1 = 0.7, as in the paper).

Readings taken (documented in docs/equations.md): ``C0 q̇ + G0`` is Pinocchio's ``nonLinearEffects`` of
the nominal model (on the horizontal two-link arm G0 = 0, so this is exactly eq. 52; on a robot
with gravity G0 is added, as the paper's remark says); ``F0`` is the nominal friction the controller
was given (zero without one); the paper's F0 is the *estimated* arm's friction.

Sampling. The law is continuous-time; held over a control period dt its velocity loop is
``ė_{k+1} ≈ (1 − λ Kd dt) ė_k`` along an eigenvector of ``M⁻¹M0`` (eigenvalue λ), stable only for
``λ Kd dt < 2`` (less still with ``Sig^α2``, whose gain grows as ė → 0). On the paper's arm with
the estimated nominal, λ ≈ 6–14 along the reference (M0 overestimates joint 2's inertia), so the
paper's Kd = 500 is unstable at dt = 1 ms (errors of radians, kN·m torques), chatters at 0.5 ms
and runs cleanly at 0.1 ms
(``tests/test_fidc.py``).

Default gains (the tuning rule, :mod:`ftnn.controllers.tuning`, docs/tuning.md). The secant gain
of ``Kp Sig(e)^α1`` at ``|e| = e0`` is ``Kp e0^(α1−1)``; matching the linear loop
``ë + 2ω ė + ω² e = 0`` of the other controllers at the error scale ``e0`` (``error_scale``,
default ``tuning.ERROR_SCALE`` = 1e-3 rad, as FTC/NNFTC) and the velocity scale ``ω e0`` gives
``Kp = ω² e0^(1−α1)``, ``Kd = 2ω (ω e0)^(1−α2)``: at 1 kHz (ω = 100 rad/s) and the paper's
α1 = 0.7, Kp = 10⁴ · 0.001^0.3 = 1259 and Kd = 200 · 0.1^0.1765 = 133.2 (the paper's Kp = 1000
is this rule at ω = 89 rad/s). Below e0 the law is stiffer than the linear loop, above it softer.
The paper's presets (:mod:`ftnn.paper`) pass the paper's Kp = 1000, Kd = 500 explicitly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..references.trajectories import TrajectoryPoint
from ..validation import per_joint, positive, strict_keywords
from .base import Controller, InverseDynamicsBatch, stack
from .finite_time import check_exponent, sig
from .tuning import ERROR_SCALE, finite_time_gain, linear_gains


@strict_keywords
@dataclass(frozen=True)
class FIDCParams:
    """Gains of eq. (52); the defaults follow the tuning rule (the paper's are explicit presets).

    Attributes:
        kp: Kp, scalar or (nv,) (> 0) [rad^(1−α1)/s²]; None = ``ω² e0^(1−α1)``; paper
            diag(1000, 1000).
        kd: Kd, scalar or (nv,) (> 0) [(rad/s)^(1−α2)/s]; None = ``2ω (ω e0)^(1−α2)``; paper
            diag(500, 500).
        alpha1: α1 in (0, 1), exponent on the position error; paper 0.7.
        alpha2: α2 in (0, 1), exponent on the velocity error; None = 2α1/(α1 + 1) (the pairing of
            the finite-time stability proof; 0.8235 for α1 = 0.7).
        error_scale: e0 > 0 [rad or m: the same number in each joint's unit], the error at
            which the default gains linearise to the bandwidth; None = ``tuning.ERROR_SCALE``
            (1e-3 rad or m).
        friction_feedforward: With no friction model F0 given (``nominal_friction``), feed the
            nominal model's ``<dynamics>`` friction forward on the reference velocity, ``F0(q̇d)``
            (default True, as FTC and NNFTC: every law knows the same nominal friction;
            docs/tuning.md, "Joints dominated by their friction"). False: no friction term.

    """

    kp: float | tuple[float, ...] | None = None
    kd: float | tuple[float, ...] | None = None
    alpha1: float = 0.7
    alpha2: float | None = None
    error_scale: float | None = None
    friction_feedforward: bool = True


def commanded_acceleration(a_ref: np.ndarray, e: np.ndarray, de: np.ndarray, kp: np.ndarray,
                           kd: np.ndarray, alpha1: float | np.ndarray,
                           alpha2: float | np.ndarray) -> np.ndarray:
    """``q̈d − Kp Sig(e)^α1 − Kd Sig(ė)^α2`` of eq. (52) [rad/s²], elementwise: shapes (nv,) or
    with leading batch axes.
    """
    return a_ref - kp * sig(e, alpha1) - kd * sig(de, alpha2)


class FIDC(Controller):
    """Finite-time inverse dynamics control, eq. (52) (Su & Zheng; the paper's baseline)."""

    name = "fidc"
    Params = FIDCParams

    def setup(self) -> None:
        """Validate gains (> 0, scalar or per joint) and exponents (in (0, 1)); derive α2."""
        p = self.params
        self.alpha1 = check_exponent("alpha1", p.alpha1)
        alpha2 = 2.0 * self.alpha1 / (self.alpha1 + 1.0) if p.alpha2 is None else p.alpha2
        self.alpha2 = check_exponent("alpha2", alpha2)
        kp0, kd0 = linear_gains(self.bandwidth)
        e0 = ERROR_SCALE if p.error_scale is None else positive("error_scale", p.error_scale)
        kp = finite_time_gain(kp0, self.alpha1, e0) if p.kp is None else p.kp
        kd = finite_time_gain(kd0, self.alpha2, self.bandwidth * e0) if p.kd is None else p.kd
        self.kp = per_joint("kp", kp, self.nv, minimum=0.0, strict=True)
        self.kd = per_joint("kd", kd, self.nv, minimum=0.0, strict=True)

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains: ``kp``, ``kd`` (each (nv,)), ``alpha1``, ``alpha2``."""
        return {"kp": self.kp, "kd": self.kd, "alpha1": self.alpha1, "alpha2": self.alpha2}

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ (nv,) of eq. (52): M0 [q̈d − Kp Sig(e)^α1 − Kd Sig(ė)^α2] + C0 q̇ + G0 + F0(q̇)."""
        e, de = self.tracking_error(q, v, ref)
        dyn = self.dynamics
        a_cmd = commanded_acceleration(ref.a, e, de, self.kp, self.kd, self.alpha1, self.alpha2)
        return (dyn.mass_matrix(q) @ a_cmd + dyn.nonlinear_effects(q, v)
                + self.nominal_friction(v) + self.reference_friction(ref.v, ref.v))


@strict_keywords
class FIDCBatch(InverseDynamicsBatch):
    """Eq. (52) over a batch: the exponents' signed powers on stacked gains, RNEA per run."""

    def __init__(self, controllers: Sequence[Controller]) -> None:
        super().__init__(controllers)
        cs: list[FIDC] = [c for c in controllers if isinstance(c, FIDC)]
        self.kp, self.kd = stack([c.kp for c in cs]), stack([c.kd for c in cs])
        same = all((c.alpha1, c.alpha2) == (cs[0].alpha1, cs[0].alpha2) for c in cs)
        self.alpha1: float | np.ndarray = cs[0].alpha1 if same else stack([[c.alpha1] for c in cs])
        self.alpha2: float | np.ndarray = cs[0].alpha2 if same else stack([[c.alpha2] for c in cs])

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """``q̈d − Kp Sig(e)^α1 − Kd Sig(ė)^α2`` (B, nv)."""
        return commanded_acceleration(ref.a, q - ref.q, v - ref.v, self.kp, self.kd, self.alpha1,
                                      self.alpha2)


FIDC.vectorised = FIDCBatch
