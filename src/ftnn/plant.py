"""The true plant: exact rigid-body model + joint friction + external disturbance (+ saturation).

Equation of motion (eq. 40 with friction): ``M(q) q̈ + C(q, q̇) q̇ + G(q) + f(q̇) + τd(t) = sat(τ)``,
``f(q̇) = fv q̇ + fc sgn(q̇)``.

Integration, one physics step of length h:

1. Classic RK4 of everything smooth (ABA with ``sat(τ) − fv q̇ − τd(t)``), with configurations
   propagated by ``pin.integrate`` (continuous joints, nq ≠ nv).
2. Coulomb friction as an implicit impulse (time-stepping, as in Moreau/Stewart–Trinkle schemes):
   find ``λ`` with ``|λ_i| ≤ fc_i`` and ``v⁺ = v* − h M⁻¹ λ`` such that ``λ_i = fc_i sgn(v⁺_i)``
   wherever ``v⁺_i ≠ 0``. A joint whose load stays under its Coulomb level ends the step at exactly
   ``v = 0`` (it sticks: no chatter, no creep), a sliding joint feels ``fc sgn(v)``. A sliding
   joint's position gets the matching correction ``½ h Δv`` (exact for a force constant over the
   step); a stuck joint moves by ``½ h v`` (its velocity ramps to 0), so at rest it stays put. The box
   problem is solved exactly by an active-set method (few joints, a few passes).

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
        self._has_coulomb = self._fc > 0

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

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray,
                     tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """True q̈ and joint friction at (t, q, v) under applied torque ``tau``.

        Sliding joints feel ``fv v + fc sgn(v)``; a joint at rest (v = 0) sticks while its load
        stays within ``fc`` (the box problem of the step, at the acceleration level), so a stuck
        joint has q̈ = 0 and its friction is whatever holds it.

        Returns:
            ``(a, f)``: q̈ (nv,) [rad/s²] and the friction torque f (nv,) [N·m], with
            ``M a + C v + G + f + τd = tau``.

        """
        fc = self._fc
        friction = self._fv * v + fc * np.sign(v)
        a = np.array(pin.aba(self.model, self.dynamics.data, q, v,
                             tau - friction - self.disturbance(t)))
        at_rest = (v == 0.0) & self._has_coulomb
        if at_rest.any():
            minv = self.dynamics.mass_matrix_inverse(q)
            lam, a, _ = solve_coulomb_box(minv, a, np.where(at_rest, fc, 0.0), at_rest)
            friction = friction + lam
        return a, friction

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float):
        """Advance one physics step of length ``h`` [s] under constant applied torque ``tau``.

        Returns:
            (q, v) after the step, shapes (nq,) and (nv,).

        """
        model, data, fv = self.model, self.dynamics.data, self._fv
        # τ − τd(t) at the three distinct RK4 times (the two midpoint stages share one).
        u0 = tau - self.disturbance(t)
        u_mid = tau - self.disturbance(t + 0.5 * h)
        u1 = tau - self.disturbance(t + h)
        a1 = pin.aba(model, data, q, v, u0 - fv * v).copy()
        v2 = v + 0.5 * h * a1
        a2 = pin.aba(model, data, pin.integrate(model, q, 0.5 * h * v), v2, u_mid - fv * v2).copy()
        v3 = v + 0.5 * h * a2
        a3 = pin.aba(model, data, pin.integrate(model, q, 0.5 * h * v2), v3, u_mid - fv * v3).copy()
        v4 = v + h * a3
        a4 = pin.aba(model, data, pin.integrate(model, q, h * v3), v4, u1 - fv * v4)
        q_new = pin.integrate(model, q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4))
        v_new = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
        if not self._coulomb:
            return q_new, v_new
        _, v_plus, stuck = self._coulomb_impulse(q_new, v_new, h)
        # Sliding joints: RK4 displacement + ½ h Δv. Stuck joints: velocity ramps from v to 0
        # over the step, so they move by exactly ½ h v (zero for a joint already at rest).
        dq = pin.difference(model, q, q_new) + 0.5 * h * (v_plus - v_new)
        dq[stuck] = 0.5 * h * v[stuck]
        return pin.integrate(model, q, dq), v_plus

    def _coulomb_impulse(self, q: np.ndarray, v_star: np.ndarray, h: float):
        """The Coulomb impulse at (q, v*): (λ, v⁺, stuck mask), see :func:`solve_coulomb_box`."""
        a = h * self.dynamics.mass_matrix_inverse(q)
        return solve_coulomb_box(a, v_star, self._fc, self._has_coulomb)


def solve_coulomb_box(a: np.ndarray, b: np.ndarray, fc: np.ndarray, has: np.ndarray):
    """Coulomb friction as a box problem: find λ with |λ_i| ≤ fc_i and ``b⁺ = b − a λ`` such
    that ``λ_i = fc_i sgn(b⁺_i)`` wherever ``b⁺_i ≠ 0`` (joints where ``has`` is False: λ = 0).

    With ``a = h M⁻¹`` and ``b = v*`` it is the implicit friction impulse of a step (b⁺ = v⁺);
    with ``a = M⁻¹`` and ``b`` the acceleration without the unknown friction it is the sticking
    condition at one instant (b⁺ = q̈). Active-set method, exact for the joints found to stick
    (their b⁺ is set to 0 exactly): sticking joints S satisfy ``(a λ)_S = b_S``, sliding joints
    have ``λ = fc sgn``; a sticking joint whose λ exceeds fc breaks away, a sliding joint that
    friction would reverse sticks. Converges in a few passes (bounded by 4 n).

    Args:
        a: Symmetric positive definite, (n, n).
        b: (n,).
        fc: Bounds, (n,), ≥ 0.
        has: Boolean mask (n,) of the joints with friction.

    Returns:
        ``(λ, b⁺, stuck)``: (n,), (n,) and a boolean mask (n,).

    """
    sign = np.sign(b)
    stuck = has & (np.abs(b) <= fc * np.diag(a))
    if not stuck.any():  # fast path: every joint slides and keeps its direction
        lam = fc * sign
        b_plus = b - a @ lam
        if np.all((b_plus * sign > 0) | ~has):
            return lam, b_plus, stuck
    safe_fc = np.where(has, fc, 1.0)
    for _ in range(4 * len(b) + 1):
        slide = has & ~stuck
        lam = np.where(slide, fc * sign, 0.0)
        if stuck.any():
            rhs = b[stuck] - a[np.ix_(stuck, slide)] @ lam[slide]
            lam[stuck] = np.linalg.solve(a[np.ix_(stuck, stuck)], rhs)
        b_plus = b - a @ lam
        ratio = np.where(stuck, np.abs(lam) / safe_fc, 0.0)
        reverse = slide & (b_plus * sign < 0)
        if ratio.max(initial=0.0) > 1.0 + 1e-12:
            i = int(np.argmax(ratio))  # the most overloaded joint breaks away
            stuck[i], sign[i] = False, np.sign(lam[i])
        elif reverse.any():
            stuck |= reverse
        else:
            break
    b_plus[stuck] = 0.0
    return lam, b_plus, stuck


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
