"""The true plant: exact rigid-body model + joint friction + external disturbance (+ saturation).

Equation of motion (eq. 40 with friction): ``M(q) q̈ + C(q, q̇) q̇ + G(q) + f(q̇) + τd(t) = sat(τ)``,
``f(q̇) = fv q̇ + fc sgn(q̇)``.

Integration, one physics step of length h:

1. Classic RK4 of everything smooth (ABA with ``sat(τ) − fv q̇ − τd(t)``), with configurations
   propagated by ``pin.integrate`` (continuous joints, nq ≠ nv).
2. Coulomb friction as an implicit impulse (time-stepping, as in Moreau/Stewart–Trinkle schemes):
   find ``λ`` with ``|λ_i| ≤ fc_i`` and ``v⁺ = v* − h M⁻¹ λ`` such that ``λ_i = fc_i sgn(v⁺_i)``
   wherever ``v⁺_i ≠ 0``. A joint whose load stays under its Coulomb level ends the step at exactly
   ``v = 0`` (it sticks: no chatter, no creep), a sliding joint feels ``fc sgn(v)``. The position
   gets the matching correction ``½ h Δv`` (exact for a force constant over the step). The box
   problem is solved by projected Gauss–Seidel, skipped when every joint clearly slides.

This avoids the two classic failures of ``sgn(v)`` (chatter at 1 ms) and of a narrow ``tanh``
(stiff, and a stuck joint creeps under load).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .disturbances import Disturbance, NoDisturbance
from .dynamics import Dynamics
from .errors import DimensionError, ParameterError
from .friction import Friction
from .validation import per_joint, positive


class Plant:
    """True plant of a robot, advanced by fixed steps.

    Args:
        model: The exact Pinocchio model (never shown to the controller).
        friction: Joint friction; default none.
        disturbance: External torque τd(t), shape (nv,), sign as in eq. (40); default none.
        effort_limit: If given, torques are clipped to ±effort_limit (shape (nv,) or scalar) [N·m].
        joint_names: Names for messages; default the model's joint names.
    """

    def __init__(
        self,
        model: pin.Model,
        friction: Friction | None = None,
        disturbance: Disturbance | None = None,
        effort_limit: np.ndarray | float | None = None,
        joint_names: tuple[str, ...] | None = None,
    ) -> None:
        self.dynamics = Dynamics(model)
        self.model = model
        nv = model.nv
        self.friction = friction if friction is not None else Friction.create(nv)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(nv)
        if self.friction.nv != nv:
            raise DimensionError(f"friction has {self.friction.nv} joints, the model has {nv}")
        if self.disturbance.nv != nv:
            raise DimensionError(f"disturbance has {self.disturbance.nv} joints, the model has {nv}")
        self.effort_limit = (
            None if effort_limit is None
            else per_joint("effort_limit", effort_limit, nv, minimum=0.0, strict=True)
        )
        self.joint_names = joint_names or tuple(list(model.names)[1:])
        self._fv = np.array(self.friction.viscous)
        self._fc = np.array(self.friction.coulomb)
        self._coulomb = self.friction.has_coulomb
        self.last_coulomb = np.zeros(nv)  # λ of the last step [N·m]

    @property
    def nq(self) -> int:
        """Configuration dimension."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity dimension."""
        return self.model.nv

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Applied torque: ``tau`` clipped to the effort limits (unchanged without saturation)."""
        if self.effort_limit is None:
            return tau
        return np.clip(tau, -self.effort_limit, self.effort_limit)

    def _smooth_acceleration(self, t, q, v, tau):
        return pin.aba(self.model, self.dynamics.data, q, v,
                       tau - self._fv * v - self.disturbance(t))

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """True q̈ (nv,) at (t, q, v) under applied torque ``tau``, Coulomb as ``fc sgn(v)``."""
        return np.array(self._smooth_acceleration(t, q, v, tau - self._fc * np.sign(v)))

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float):
        """Advance one physics step of length ``h`` [s] under constant applied torque ``tau``.

        Returns:
            (q, v) after the step, shapes (nq,) and (nv,).
        """
        model = self.model
        f = self._smooth_acceleration
        a1 = np.array(f(t, q, v, tau))
        v2 = v + 0.5 * h * a1
        a2 = np.array(f(t + 0.5 * h, pin.integrate(model, q, 0.5 * h * v), v2, tau))
        v3 = v + 0.5 * h * a2
        a3 = np.array(f(t + 0.5 * h, pin.integrate(model, q, 0.5 * h * v2), v3, tau))
        v4 = v + h * a3
        a4 = np.array(f(t + h, pin.integrate(model, q, h * v3), v4, tau))
        q_new = pin.integrate(model, q, (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4))
        v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not self._coulomb:
            return q_new, v_new
        lam = self._coulomb_impulse(q_new, v_new, h)
        if lam is None:
            return q_new, v_new
        dv = -h * (self._minv @ lam)
        return pin.integrate(model, q_new, 0.5 * h * dv), v_new + dv

    def _coulomb_impulse(self, q: np.ndarray, v_star: np.ndarray, h: float):
        """Solve the Coulomb box problem at (q, v*); store and return λ (nv,) [N·m]."""
        fc = self._fc
        minv = self.dynamics.mass_matrix_inverse(q)
        self._minv = minv
        lam = fc * np.sign(v_star)
        # Fast path: if every joint with friction keeps its direction under full sliding friction,
        # λ = fc sgn(v*) satisfies the complementarity conditions exactly.
        v_plus = v_star - h * (minv @ lam)
        active = fc > 0
        if np.all(np.sign(v_plus[active]) == np.sign(v_star[active])) and np.all(
            v_star[active] != 0.0
        ):
            self.last_coulomb = lam
            return lam
        diag = h * np.diag(minv)
        idx = np.flatnonzero(active)
        for _ in range(100):
            change = 0.0
            for i in idx:
                residual = v_star[i] - h * (minv[i] @ lam)  # v⁺_i with the current λ
                new = min(max(lam[i] + residual / diag[i], -fc[i]), fc[i])
                change = max(change, abs(new - lam[i]))
                lam[i] = new
            if change <= 1e-12 * (1.0 + fc.max()):
                break
        self.last_coulomb = lam
        return lam

    def friction_torque(self, v: np.ndarray) -> np.ndarray:
        """Friction of the last step: ``fv v + λ`` (nv,) [N·m]."""
        return self._fv * v + self.last_coulomb


def check_steps(control_dt: float, physics_dt: float) -> int:
    """Number of physics steps per control period; error unless it is a whole number ≥ 1."""
    positive("control_dt", control_dt)
    positive("physics_dt", physics_dt)
    ratio = control_dt / physics_dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ParameterError(
            f"control_dt ({control_dt:g} s) must be an integer multiple of physics_dt "
            f"({physics_dt:g} s); the ratio is {ratio:g}"
        )
    return n
