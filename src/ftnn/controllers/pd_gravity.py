"""PD plus gravity compensation: ``τ = −Kp e − Kd ė + G0(q)``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..validation import per_joint
from .base import Controller


@dataclass(frozen=True)
class PDGravityParams:
    """Gains of ``τ = −Kp e − Kd ė + G0(q)``.

    Attributes:
        kp: Kp, scalar or (nv,) [N·m/rad]; default ``omega**2 · diag M0(q_neutral)``.
        kd: Kd, scalar or (nv,) [N·m·s/rad]; default ``2 omega · diag M0(q_neutral)``.
        omega: Closed-loop bandwidth [rad/s] used for the default gains.

    """

    kp: float | tuple[float, ...] | None = None
    kd: float | tuple[float, ...] | None = None
    omega: float = 20.0


class PDGravity(Controller):
    """Joint PD with nominal gravity compensation (no model of inertia or Coriolis terms)."""

    name = "pd-gravity"
    Params = PDGravityParams

    def setup(self) -> None:
        """Validate the gains; default gains scale with the nominal inertia of each joint."""
        p = self.params
        inertia = np.diag(self.dynamics.mass_matrix(pin.neutral(self.dynamics.model)))
        kp = p.omega**2 * inertia if p.kp is None else p.kp
        kd = 2 * p.omega * inertia if p.kd is None else p.kd
        self.kp = per_joint("kp", kp, self.nv, minimum=0.0, strict=True)
        self.kd = per_joint("kd", kd, self.nv, minimum=0.0, strict=True)

    def compute(self, t, q, v, ref):
        """τ = −Kp e − Kd ė + G0(q), shape (nv,)."""
        e, de = self.tracking_error(q, v, ref)
        return -self.kp * e - self.kd * de + self.dynamics.gravity(q)
