"""Computed-torque (inverse-dynamics PD) control on the nominal model."""

from __future__ import annotations

from dataclasses import dataclass

from ..validation import per_joint
from .base import Controller


@dataclass(frozen=True)
class ComputedTorqueParams:
    """Gains of ``τ = M0 (q̈d − Kp e − Kd ė) + C0 q̇ + G0 + F0(q̇)``.

    Attributes:
        kp: Kp, scalar or (nv,) [1/s²] (> 0).
        kd: Kd, scalar or (nv,) [1/s] (> 0).

    """

    kp: float | tuple[float, ...] = 100.0
    kd: float | tuple[float, ...] = 20.0


class ComputedTorque(Controller):
    """Classic computed torque: exact linearisation when the nominal model is exact."""

    name = "computed-torque"
    Params = ComputedTorqueParams

    def setup(self) -> None:
        """Validate the gains."""
        self.kp = per_joint("kp", self.params.kp, self.nv, minimum=0.0, strict=True)
        self.kd = per_joint("kd", self.params.kd, self.nv, minimum=0.0, strict=True)

    def compute(self, t, q, v, ref):
        """τ = M0 (q̈d − Kp e − Kd ė) + C0 q̇ + G0 + F0(q̇), shape (nv,)."""
        e, de = self.tracking_error(q, v, ref)
        dyn = self.dynamics
        a_cmd = ref.a - self.kp * e - self.kd * de
        return dyn.mass_matrix(q) @ a_cmd + dyn.nonlinear_effects(q, v) + self.nominal_friction(v)
