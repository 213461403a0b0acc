"""Slotine & Li adaptive control on the inertial parameters, with Pinocchio's regressor.

Beyond the paper (docs/equations.md, "Beyond the paper"). With ``e = q ⊖ qd``, ``ė = q̇ − q̇d`` (eq. 44):

- reference velocity and acceleration ``q̇r = q̇d − Λ e``, ``q̈r = q̈d − Λ ė``;
- sliding variable ``s = q̇ − q̇r = ė + Λ e``;
- control ``τ = Y(q, q̇, q̇r, q̈r) π̂ − KD s + F0(q̇)``, with ``Y π = M(q) q̈r + C(q, q̇) q̇r + G(q)``;
- adaptation ``π̂̇ = −Γ Yᵀ s`` (the printed ``−P⁻¹ Yᵀ s`` with ``P⁻¹ = Γ``).

Sign convention. For the rigid-body plant (eq. 40 without τd, friction compensated exactly),
``M ṡ + C s = Y π̃ − KD s`` with ``π̃ = π̂ − π``. With ``V = ½ sᵀ M s + ½ π̃ᵀ Γ⁻¹ π̃`` and the
skew symmetry of ``Ṁ − 2C``, ``V̇ = sᵀ Y π̃ − sᵀ KD s + π̃ᵀ Γ⁻¹ π̂̇``; the law ``π̂̇ = −Γ Yᵀ s``
cancels the cross term and leaves ``V̇ = −sᵀ KD s ≤ 0`` (so s → 0, hence e, ė → 0; π̂ need not
converge to π without persistent excitation). Hence the minus sign for ``e = q − qd``.

Regressor. Pinocchio's ``computeJointTorqueRegressor(q, v, a)`` gives ``Y(q, v, a)`` with
``Y π = M a + C(q, v) v + G``. The Christoffel form ``B(v, w) = C(q, v) w`` is symmetric bilinear,
so by polarisation ``Y(q, q̇, q̇r, q̈r) = Y(q, 0, q̈r) + ¼ [Y(q, q̇ + q̇r, 0) − Y(q, q̇ − q̇r, 0)]``
(gravity cancels in the bracket): three regressor calls per step, no hand-written regressor.
Parameters are Pinocchio's 10 per body, ``[m, m c, I_o(xx, xy, yy, xz, yz, zz)]`` about the joint
frame, in the order of ``Dynamics.parameters()``. Continuous joints (nq ≠ nv) work unchanged.

Adaptation gain scaling. The parameters differ by orders of magnitude (masses ~1 kg, first
moments ~0.1 kg·m, inertias ~0.01 kg·m²), so one scalar Γ is either too slow on the inertias or
too fast on the masses. With ``scaling = "body"`` each body b gets a mass scale ``m_b`` (its nominal
mass; the mean nominal mass if it is zero) and a length ``ℓ_b = sqrt(tr(I_o,b) / (2 m_b))`` (the
RMS distance of its mass from the joint frame, ≥ |c_b|; floor 1 mm), and the scale vector
``S_b = [m, mℓ, mℓ, mℓ, mℓ², …, mℓ²]``. Then ``Γ = γ diag(S²)``: the adaptation law of the
dimensionless ``θ = S⁻¹ π`` is ``θ̇ = −γ (Y S)ᵀ s``, every column of ``Y S`` being the torque of
a nominal-sized parameter, so one γ [1/J] suits every parameter. ``scaling = "none"`` uses
``Γ = diag(γ)`` as given.

Default gains (the tuning rule, :mod:`ftnn.controllers.tuning`, docs/tuning.md): ``Λ = ω`` and
``KD(q) = ω M0(q)`` make the exact-model loop ``M ṡ + (C + KD) s = 0``, i.e. near any q
``ë + 2ω ė + ω² e = 0``, computed torque's double pole at ``−ω``; KD follows the configuration
(V̇ = −sᵀ KD(q) s holds for any positive-definite KD(q)), so the sampled velocity loop keeps its
margin where M(q) shrinks. ``γ = 50/ω²`` [1/J] (0.005 at 1 kHz): the forward-Euler update's gain
grows as ω², and 0.05 already diverges on the Bravo7 at ω = 100 rad/s. Explicit ``kd`` is
constant.

Integration. π̂ is advanced by forward Euler at the next :meth:`compute` call, with
``dt = t − t_prev`` and the ``Γ Yᵀ s`` of the previous call (so τ at time t uses π̂(t)).
``reset()`` restores π̂ = π0, the nominal model's parameters.

Projection (optional, on by default). After each step the mass of every body is clipped to
``m̂_b ≥ min_mass_ratio · m0_b``. Γ is diagonal, so this coordinate clipping is the Γ⁻¹-weighted
projection onto a convex set; if the true masses satisfy the bound it cannot increase
``π̃ᵀ Γ⁻¹ π̃``, and V̇ ≤ 0 is kept. It keeps the masses positive only; full physical consistency
(the LMI on the pseudo-inertia) is not enforced.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import DimensionError, ParameterError
from ..references.trajectories import TrajectoryPoint
from ..validation import per_joint, strict_keywords
from .base import AdaptationClock, Controller
from .tuning import adaptation_gain, gain_matrix, inertia_gain

SCALINGS = ("body", "none")


@strict_keywords
@dataclass(frozen=True)
class SlotineLiParams:
    """Parameters of the Slotine–Li adaptive law.

    Attributes:
        lam: Λ, scalar or (nv,) [1/s] (> 0); None = ω, the controller's bandwidth.
        kd: KD [N·m·s/rad]: scalar, (nv,) (diagonal) or (nv, nv) symmetric positive definite;
            None = ``ω M0(q̄)`` (q̄ the mid-range configuration), so that near q̄ the exact-model
            loop ``ë + (Λ + M⁻¹KD) ė + M⁻¹KD Λ e = 0`` is ``ë + 2ω ė + ω² e = 0``, computed
            torque's default loop (the tuning rule, docs/tuning.md).
        gamma: γ, scalar or one per inertial parameter (10·nbodies,) (≥ 0; 0 freezes a parameter);
            [1/J] with body scaling. None = ``50/ω²`` (0.5 at ω = 10 rad/s, 0.005 at 100): on the
            Panda with a 30 % perturbed nominal and ω = 10 it cuts the error of the last of 3 s
            from 0.19 rad (computed torque) to 0.048 rad (γ = 5: 0.010 rad).
        scaling: ``"body"`` (Γ = γ diag(S²), see the module docstring) or ``"none"`` (Γ = γ).
        min_mass_ratio: Project every body's mass to ``m̂ ≥ min_mass_ratio · m0``; in [0, 1), or
            None for no projection.
        anti_windup: With effort limits (the controller's ``effort_limit``), pause the
            adaptation (π̂̇ = 0) at every step where some joint's command is at its limit: π̂
            couples all joints, so any clipped joint voids the cancellation of ``sᵀ Y π̃``
            (default True; False adapts on regardless; docs/sensors.md).
        friction_feedforward: With no friction model F0 given (``nominal_friction``), feed the
            nominal model's ``<dynamics>`` friction forward on the reference velocity,
            ``fv q̇r + fc sgn(q̇d)``, ``q̇r = q̇d − Λ e``
            (default True, as FTC and NNFTC: every law knows the same nominal friction;
            docs/tuning.md, "Joints dominated by their friction"). False: no friction term.

    """

    lam: float | tuple[float, ...] | None = None
    kd: float | tuple | None = None
    gamma: float | tuple[float, ...] | None = None
    scaling: str = "body"
    min_mass_ratio: float | None = 0.1
    anti_windup: bool = True
    friction_feedforward: bool = True


def parameter_scales(pi0: np.ndarray) -> np.ndarray:
    """Scale vector S (10·nb,) of the inertial parameters ``pi0`` (see the module docstring)."""
    p = np.asarray(pi0, float).reshape(-1, 10)
    masses = p[:, 0]
    positive = masses[masses > 0]
    fallback = float(positive.mean()) if positive.size else 1.0
    m = np.where(masses > 0, masses, fallback)
    trace = p[:, 4] + p[:, 6] + p[:, 9]
    length = np.sqrt(np.clip(trace, 0.0, None) / (2.0 * m))
    length = np.maximum(length, 1e-3)
    scales = np.empty_like(p)
    scales[:, 0] = m
    scales[:, 1:4] = (m * length)[:, None]
    scales[:, 4:] = (m * length**2)[:, None]
    return scales.ravel()


class SlotineLi(Controller):
    """Slotine & Li (1987) adaptive computed torque on the inertial parameters π (10 per body)."""

    name = "slotine-li"
    Params = SlotineLiParams

    def setup(self) -> None:
        """Validate the parameters; build Γ (diagonal) and the mass projection bounds."""
        p = self.params
        dyn = self.dynamics
        lam = self.bandwidth if p.lam is None else p.lam
        self.lam = per_joint("lam", lam, self.nv, minimum=0.0, strict=True)
        #: ω when KD follows the inertia (KD(q) = ω M0(q)), None for an explicit constant KD.
        self.damping_rate = self.bandwidth if p.kd is None else None
        self.kd = gain_matrix("kd", inertia_gain(dyn, self.bandwidth) if p.kd is None else p.kd,
                              self.nv)
        self.pi0 = dyn.parameters()
        self.pi0.setflags(write=False)
        n_par = self.pi0.size
        gamma = np.asarray(adaptation_gain(self.bandwidth) if p.gamma is None else p.gamma,
                           dtype=float)
        if gamma.ndim == 0:
            gamma = np.full(n_par, float(gamma))
        elif gamma.shape != (n_par,):
            raise DimensionError(
                f"gamma must be a scalar or have shape ({n_par},) (10 inertial parameters per "
                f"body), got {gamma.shape}"
            )
        if not np.all(np.isfinite(gamma)) or np.any(gamma < 0):
            raise ParameterError(f"gamma must be finite and ≥ 0, got {gamma.tolist()}")
        if p.scaling not in SCALINGS:
            raise ParameterError(f"scaling must be one of {list(SCALINGS)}, got {p.scaling!r}")
        scales = parameter_scales(self.pi0) if p.scaling == "body" else np.ones(n_par)
        self.adaptation_gain = gamma * scales**2  # diagonal of Γ
        self.adaptation_gain.setflags(write=False)
        self._mass_index = np.arange(0, n_par, 10)
        if p.min_mass_ratio is None:
            self._mass_floor = None
        else:
            ratio = float(p.min_mass_ratio)
            if not (np.isfinite(ratio) and 0.0 <= ratio < 1.0):
                raise ParameterError(f"min_mass_ratio must lie in [0, 1) or be None, got "
                                     f"{p.min_mass_ratio!r}")
            self._mass_floor = ratio * np.clip(self.pi0[self._mass_index], 0.0, None)

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains: ``lam`` Λ (nv,) [1/s], ``kd`` KD (nv, nv) [N·m·s/rad], ``gamma``.

        ``gamma`` is Γ's diagonal (10·nbodies,): ``γ S²`` with body scaling. With the default
        damping, ``kd`` is ``KD(q̄)`` and ``damping_rate`` = ω [1/s] the factor of
        ``KD(q) = ω M0(q)``.
        """
        out: dict[str, np.ndarray | float] = {"lam": self.lam, "kd": self.kd,
                                              "gamma": self.adaptation_gain}
        if self.damping_rate is not None:
            out["damping_rate"] = self.damping_rate
        return out

    def reset(self) -> None:
        """π̂ = π0 (the nominal model's parameters); forget the previous time and update."""
        self.pi_hat = np.array(self.pi0)
        self._clock = AdaptationClock(self.name)
        self._pi_dot = np.zeros_like(self.pi_hat)
        self._s = np.zeros(self.nv)
        self._tau = np.zeros(self.nv)

    def regressor(self, q: np.ndarray, v: np.ndarray, vr: np.ndarray,
                  ar: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̇r, q̈r) (nv, 10·nb) with ``Y π = M(q) q̈r + C(q, q̇) q̇r + G(q)`` (polarisation)."""
        reg = self.dynamics.regressor
        zero = np.zeros(self.nv)
        return reg(q, zero, ar) + 0.25 * (reg(q, v + vr, zero) - reg(q, v - vr, zero))

    def _project(self, pi: np.ndarray) -> np.ndarray:
        if self._mass_floor is not None:
            idx = self._mass_index
            pi[idx] = np.maximum(pi[idx], self._mass_floor)
        return pi

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ = Y(q, q̇, q̇r, q̈r) π̂ − KD s + F0(q̇) (or ``+ fv q̇r + fc sgn(q̇d)``), shape (nv,); advances π̂
        from the last call.
        """
        dt = self._clock.step(t)
        if dt > 0:
            self.pi_hat = self._project(self.pi_hat + dt * self._pi_dot)
        e, de = self.tracking_error(q, v, ref)
        vr = ref.v - self.lam * e
        ar = ref.a - self.lam * de
        s = de + self.lam * e
        y = self.regressor(q, v, vr, ar)
        if self.damping_rate is None:
            damping = self.kd @ s
        else:
            damping = self.dynamics.mass_matrix(q) @ (self.damping_rate * s)
        tau = y @ self.pi_hat - damping + self.nominal_friction(v) + self.reference_friction(vr, ref.v)
        self._pi_dot = -self.adaptation_gain * (y.T @ s)
        free = self.unsaturated(tau) if self.params.anti_windup else None
        if free is not None and not free.all():  # pause while a joint is clipped
            self._pi_dot[:] = 0.0
        self._s, self._tau = s, tau
        return tau

    def diagnostics(self) -> dict[str, Any]:
        """``s`` (nv,), ``pi_hat_norm`` = ‖π̂ − π0‖ (scalar, π̂ used for τ) and ``tau`` (nv,)."""
        return {
            "s": self._s,
            "pi_hat_norm": np.array(np.linalg.norm(self.pi_hat - self.pi0)),
            "tau": self._tau,
        }
