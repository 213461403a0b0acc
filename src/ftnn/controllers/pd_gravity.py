"""PD plus gravity compensation: ``τ = −Kp e − Kd ė + G0(q)``.

With ``e = q ⊖ qd``, ``ė = q̇ − q̇d``. For constant symmetric positive-definite Kp, Kd and exact
gravity, a set point is globally asymptotically stable (Takegaki & Arimoto); a moving reference
is tracked with an error of order ``Kp⁻¹ (M q̈d + C q̇)`` since the law has no feedforward.

Default gains (the tuning rule, :mod:`ftnn.controllers.tuning`, docs/tuning.md): near the
mid-range configuration ``q̄`` the error obeys ``M ë + Kd ė + Kp e ≈ 0``, so the constant
stiffness ``Kp = ω² M0(q̄)`` and the damping ``Kd(q) = 2ω M0(q)`` (full matrices) give
``ë + 2ω ė + ω² e ≈ 0`` when ``M0 = M``: the same double pole at ``−ω`` as computed torque. The
full nominal inertia and not ``diag M0``: on a coupled chain ``diag M0`` makes the loop
``M⁻¹ diag M0`` times stiffer along some direction (77× on the Panda, 364× on a light 5-link
chain), far past the 1 ms sampled-loop limit. Kp stays constant (the proof needs a potential);
Kd follows ``M0(q)`` because a constant Kd passes that limit where ``M(q)`` shrinks (xArm7), and
any ``Kd(q) > 0`` keeps ``V = ½ ėᵀMė + ½ eᵀKp e`` non-increasing at a set point. The law still
uses no inertia feedforward, no Coriolis term and no acceleration of the reference. Explicit
gains (``kp``, ``kd``) are constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..references.trajectories import TrajectoryPoint
from ..validation import strict_keywords
from .base import Controller
from .tuning import gain_matrix, inertia_gain, linear_gains


@strict_keywords
@dataclass(frozen=True)
class PDGravityParams:
    """Gains of ``τ = −Kp e − Kd ė + G0(q)``.

    Attributes:
        kp: Kp [N·m/rad]: scalar, (nv,) (diagonal) or (nv, nv) symmetric positive definite;
            None = ``ω² M0(q̄)`` (ω the controller's bandwidth, q̄ the mid-range configuration).
        kd: Kd [N·m·s/rad], same forms; None = ``2ω M0(q̄)``.

    """

    kp: float | tuple | None = None
    kd: float | tuple | None = None


class PDGravity(Controller):
    """Joint PD with nominal gravity compensation (no model of inertia or Coriolis terms)."""

    name = "pd-gravity"
    Params = PDGravityParams

    def setup(self) -> None:
        """Validate the gains; default gains ω² M0(q̄), 2ω M0(q̄)."""
        p = self.params
        kp0, kd0 = linear_gains(self.bandwidth)
        kp = inertia_gain(self.dynamics, kp0) if p.kp is None else p.kp
        self.kp = gain_matrix("kp", kp, self.nv)
        #: 2ω when Kd follows the inertia (Kd(q) = 2ω M0(q)), None for an explicit constant Kd.
        self.damping_rate = kd0 if p.kd is None else None
        self.kd = gain_matrix("kd", inertia_gain(self.dynamics, kd0) if p.kd is None else p.kd,
                              self.nv)

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains ``kp`` [N·m/rad] and ``kd`` [N·m·s/rad], each (nv, nv).

        With the default damping, ``kd`` is ``Kd(q̄)`` and ``damping_rate`` = 2ω [1/s] is the
        factor of ``Kd(q) = 2ω M0(q)``.
        """
        out: dict[str, np.ndarray | float] = {"kp": self.kp, "kd": self.kd}
        if self.damping_rate is not None:
            out["damping_rate"] = self.damping_rate
        return out

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ = −Kp e − Kd ė + G0(q), shape (nv,)."""
        e, de = self.tracking_error(q, v, ref)
        if self.damping_rate is None:
            damping = self.kd @ de
        else:
            damping = self.dynamics.mass_matrix(q) @ (self.damping_rate * de)
        return -(self.kp @ e) - damping + self.dynamics.gravity(q)
