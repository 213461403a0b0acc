"""The true plant: exact rigid-body model + joint friction + external disturbance (+ saturation).

Equation of motion (eq. 40 with friction): ``M(q) q̈ + C(q, q̇) q̇ + G(q) + f(q̇) + τd(t) = sat(τ)``,
``f(q̇) = fv q̇ + fc sgn(q̇)``.

Integration, one physics step of length h (a Lie splitting of the frictionless motion and the
friction):

1. Classic RK4 of the frictionless dynamics (ABA with ``sat(τ) − τd(t)``), with configurations
   propagated by ``pin.integrate`` (continuous joints, nq ≠ nv), giving ``v*``.
2. Friction, implicitly (backward Euler, as in Moreau/Stewart–Trinkle time stepping):
   ``M (v⁺ − v*) = −h (Fv v⁺ + λ)`` with ``|λ_i| ≤ fc_i`` and ``λ_i = fc_i sgn(v⁺_i)`` wherever
   ``v⁺_i ≠ 0``. With ``K = M + h Fv`` this is the box problem ``v⁺ = K⁻¹M v* − h K⁻¹ λ`` of
   :func:`solve_coulomb_box`, solved exactly by an active-set method. A joint whose load stays
   under its Coulomb level ends the step at exactly ``v = 0`` (it sticks: no chatter, no creep);
   a sliding joint feels ``fv v + fc sgn(v)``. Implicit viscous damping stays stable however
   stiff the URDF's damping is against a light link (xarm7's wrist: ``fv/M ≈ 1.5e4 /s``, which
   explicit RK4 at 1 ms cannot integrate); the price is first order in h for the friction part.
   A sliding joint's position gets the matching correction ``½ h Δv`` (exact for a force
   constant over the step); a stuck joint moves by ``½ h v`` (its velocity ramps to 0), so at
   rest it stays put.

This avoids the classic failures of ``sgn(v)`` (chatter at 1 ms), of a narrow ``tanh`` (stiff,
and a stuck joint creeps under load) and of explicit stiff damping (blow-up).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .disturbances import Disturbance, NoDisturbance
from .dynamics import Dynamics
from .errors import DimensionError, ParameterError
from .friction import Friction
from .validation import no_zero_limits, per_joint, positive, strict_keywords


@strict_keywords
class Instant(NamedTuple):
    """What acts on the plant at one instant, each (nv,): q̈ [rad/s²], friction and τd [N·m]."""

    a: np.ndarray
    friction: np.ndarray
    disturbance: np.ndarray


@strict_keywords
class Plant:
    """True plant of a robot, advanced by fixed steps.

    Args:
        model: The exact Pinocchio model (never shown to the controller).
        friction: Joint friction; default none.
        disturbance: External torque τd(t), shape (nv,), sign as in eq. (40); default none.
        effort_limit: If given, torques are clipped to ±effort_limit (shape (nv,) or scalar) [N·m];
            0 means no limit (a URDF's effort 0: not given).
        joint_names: Names for messages; default the model's joint names.

    Friction and disturbance are fixed at construction (the step keeps values derived from
    them, and the last two τd(t) it evaluated). ``vector_space`` says whether every joint is
    revolute or prismatic (then configurations are advanced with NumPy's ``q + dq``).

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
        # a limit of 0 is a URDF's "not given" (as ftnn.effort reads it): that joint is not clipped
        self.effort_limit = (
            None if effort_limit is None
            else no_zero_limits(per_joint("effort_limit", effort_limit, nv, minimum=0.0))
        )
        self.joint_names = joint_names or tuple(list(model.names)[1:])
        self._fv = np.array(self.friction.viscous)
        self._fc = np.array(self.friction.coulomb)
        self._coulomb = self.friction.has_coulomb
        self._has_coulomb = self._fc > 0
        self._friction = self._coulomb or bool(np.any(self._fv > 0))
        self._no_joint = np.zeros(nv, dtype=bool)
        self._damped: tuple[float, Dynamics] | None = None  # (h, model with armature + h fv)
        self._disturbed = not isinstance(self.disturbance, NoDisturbance)
        self._memo: list[tuple[float, np.ndarray]] = []  # the last two (t, τd(t)) evaluated
        #: True where every joint is a vector space (revolute, prismatic: nq = nv): q ⊕ dq = q + dq
        #: and q1 ⊖ q0 = q1 − q0 exactly (checked once), so the step does NumPy's arithmetic.
        q, dq = np.linspace(0.3, 0.9, model.nq), np.linspace(-0.7, 0.4, nv)
        self.vector_space = model.nq == nv and bool(
            np.array_equal(pin.integrate(model, q, dq), q + dq)
            and np.array_equal(pin.difference(model, q, dq), dq - q))
        # RK4's forward dynamics (pin.aba returns a fresh array)
        self._aba = partial(pin.aba, model, self.dynamics.data)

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
        limit = self.effort_limit
        if limit is None:
            return tau
        return np.minimum(np.maximum(tau, -limit), limit)  # np.clip without its Python wrapper

    def _tau_d(self, t: float) -> np.ndarray:
        """τd(t), read-only; each disturbance is a function of t alone, so the last two values
        are kept (a step needs t, t + h/2 and t + h, the next control instant t + h again).
        """
        if not self._disturbed:
            return self.disturbance(t)
        for t_memo, value in self._memo:
            if t_memo == t:
                return value
        value = np.array(self.disturbance(t), dtype=float)
        value.setflags(write=False)
        self._memo = [self._memo[-1], (t, value)] if self._memo else [(t, value)]
        return value

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> Instant:
        """True q̈, joint friction and disturbance at (t, q, v) under applied torque ``tau``.

        Sliding joints feel ``fv v + fc sgn(v)``; a joint at rest (v = 0) sticks while its load
        stays within ``fc`` (the box problem of the step, at the acceleration level), so a stuck
        joint has q̈ = 0 and its friction is whatever holds it.

        Returns:
            ``Instant(a, friction, disturbance)``: q̈ (nv,) [rad/s²], the friction torque f and
            τd(t) (nv,) [N·m], with ``M a + C v + G + f + τd = tau``.

        """
        fc = self._fc
        friction = self._fv * v + fc * np.sign(v)
        disturbance = self._tau_d(t)
        a = pin.aba(self.model, self.dynamics.data, q, v, tau - friction - disturbance)
        if self._coulomb and not v.all():  # some joint at rest: it may stick
            at_rest = (v == 0.0) & self._has_coulomb
            minv = self.dynamics.mass_matrix_inverse(q)
            lam, a, _ = solve_coulomb_box(minv, a, np.where(at_rest, fc, 0.0), at_rest)
            friction = friction + lam
        return Instant(a, friction, disturbance)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance one physics step of length ``h`` [s] under constant applied torque ``tau``.

        Returns:
            (q, v) after the step, shapes (nq,) and (nv,).

        """
        model, integrate = self.model, self._integrate
        # τ − τd(t) at the three distinct RK4 times (the two midpoint stages share one).
        if self._disturbed:
            u0, u_mid, u1 = (tau - self._tau_d(t), tau - self._tau_d(t + 0.5 * h),
                             tau - self._tau_d(t + h))
        else:
            u0 = u_mid = u1 = tau
        q_new, v_new = rk4(self._aba, integrate, q, v, u0, u_mid, u1, h)
        if not self._friction:
            return q_new, v_new
        v_plus, stuck = self._implicit_friction(q_new, v_new, h)
        # Sliding joints: RK4 displacement + ½ h Δv. Stuck joints: velocity ramps from v to 0
        # over the step, so they move by exactly ½ h v (zero for a joint already at rest).
        moved = q_new - q if self.vector_space else pin.difference(model, q, q_new)
        dq = moved + 0.5 * h * (v_plus - v_new)
        if stuck.any():
            dq[stuck] = 0.5 * h * v[stuck]
        return integrate(q, dq), v_plus

    def _integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The configuration ``q ⊕ dq`` (nq,): ``pin.integrate``, or ``q + dq`` (vector space)."""
        return q + dq if self.vector_space else pin.integrate(self.model, q, dq)

    def _implicit_friction(self, q: np.ndarray, v_star: np.ndarray, h: float,
                           ) -> tuple[np.ndarray, np.ndarray]:
        """Backward-Euler friction step at (q, v*): (v⁺, stuck mask), see the module docstring.

        ``K⁻¹ = (M + h Fv)⁻¹`` comes from Pinocchio's ``computeMinverse`` on a copy of the model
        whose rotor armature is raised by ``h fv`` (armature adds to the diagonal of M).
        """
        if self._damped is None or self._damped[0] != h:
            damped = pin.Model(self.model)
            damped.armature = np.array(self.model.armature) + h * self._fv
            self._damped = (h, Dynamics(damped))
        k_inv = self._damped[1].mass_matrix_inverse(q)
        b = v_star - h * (k_inv @ (self._fv * v_star))  # K⁻¹ M v* = v* − h K⁻¹ Fv v*
        if not self._coulomb:
            return b, self._no_joint
        _, v_plus, stuck = solve_coulomb_box(h * k_inv, b, self._fc, self._has_coulomb)
        return v_plus, stuck


def rk4(forward: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        integrate: Callable[[np.ndarray, np.ndarray], np.ndarray], q: np.ndarray, v: np.ndarray,
        u0: np.ndarray, u_mid: np.ndarray, u1: np.ndarray, h: float,
        ) -> tuple[np.ndarray, np.ndarray]:
    """One classic RK4 step of length ``h`` [s] of ``q̈ = forward(q, v, u)``.

    ``u0``, ``u_mid``, ``u1``: the input at t, t + h/2 (both midpoint stages) and t + h;
    ``integrate(q, dq)`` moves a configuration by a velocity-space step. Elementwise in the
    velocity arrays, so the same step advances (nq,)/(nv,) states or a batch (B, nv) with a
    batched ``forward`` (``ftnn.sweep``). Returns (q, v) after the step.
    """
    a1 = forward(q, v, u0)
    v2 = v + 0.5 * h * a1
    a2 = forward(integrate(q, 0.5 * h * v), v2, u_mid)
    v3 = v + 0.5 * h * a2
    a3 = forward(integrate(q, 0.5 * h * v2), v3, u_mid)
    v4 = v + h * a3
    a4 = forward(integrate(q, h * v3), v4, u1)
    return (integrate(q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)),
            v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4))


def solve_coulomb_box(a: np.ndarray, b: np.ndarray, fc: np.ndarray, has: np.ndarray,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coulomb friction as a box problem: find λ with |λ_i| ≤ fc_i and ``b⁺ = b − a λ`` such
    that ``λ_i = fc_i sgn(b⁺_i)`` wherever ``b⁺_i ≠ 0`` (joints where ``has`` is False: λ = 0).

    With ``a = h K⁻¹`` and ``b = K⁻¹M v*`` it is the implicit friction of a step (b⁺ = v⁺);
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
    stuck = np.abs(b) <= fc * a.diagonal()
    stuck &= has
    if not stuck.any():  # fast path: every joint slides and keeps its direction
        lam = fc * sign
        b_plus = b - a @ lam
        kept = b_plus * sign > 0
        if kept.all() or (kept | ~has).all():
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
