"""Robust finite-time control without the network (Liu & Zhang 2013, Theorem 3.1, eq. 20).

Applied to the manipulator written as eq. (45) (``g = M0⁻¹``, ``f = M0⁻¹(−C0 q̇ − G0) − q̈d``)::

    τ = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇(x1) − K3 sat(z/δ)) + C0 q̇ + G0

with ``x1 = e = q ⊖ q_d``, ``x2 = ė`` (eq. 44), ``φ(x1) = −K1 Sig(x1)^α``, ``z = x2 − φ(x1)``
(eq. 10), ``φ̇`` guarded as in Remark 1 (eq. 24) and the per-joint boundary layer ``sat`` of
Remark 3 (eq. 25) in place of ``sgn(z)``. With ``k3i ≥ ‖w‖`` (w of eq. 45) the ideal loop is
finite-time stable with the settling-time bound of eq. (23)
(:func:`ftnn.controllers.finite_time.settling_time_bound`).

:class:`FTC` holds everything :class:`ftnn.controllers.nnftc.NNFTC` shares (validation, the
finite-time part ``τ0`` of eq. 46, the cache of ``M0`` and ``C0 q̇ + G0``); NNFTC subclasses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..trajectories import Reference
from ..validation import per_joint, positive, strict_keywords
from .base import Controller
from .finite_time import check_alpha, sat
from .tuning import ERROR_SCALE


@strict_keywords
@dataclass(frozen=True)
class FTCParams:
    """Parameters of the finite-time law (eq. 20; shared with NNFTC, eq. 46).

    Every gain left at ``None`` is derived from the controller's bandwidth ω (see
    :mod:`ftnn.controllers.tuning`), the control period dt, the nominal inertia
    ``m_i = M0(q_n)_ii`` at the neutral configuration and the nominal model's ``<dynamics>`` values
    (viscous ``fv_i``, Coulomb ``fc_i``); docs/tuning.md derives each rule.

    Attributes:
        k1: K1 diagonal, scalar or (nv,), > 0 [rad^(1−α)/s]; paper: 50. Default
            ``ω e_s^(1−α)``: the secant gain ``k1 |x1|^(α−1)`` of ``K1 Sig(x1)^α`` equals ω at
            ``|x1| = e_s``.
        k2: K2 diagonal, scalar or (nv,), > 0 [(rad/s)^(1−α)/s]; paper: 50. Default
            ``ω (ω e_s)^(1−α)``: secant gain ω at ``|z| = ω e_s``. With both secant gains equal to
            ω the linearised loop ``ẋ1 = −ω x1 + z``, ``ż = −x1 − ω z`` has the characteristic
            polynomial ``s² + 2ω s + ω² + 1`` — computed torque's ``(s + ω)²`` but for the 1.
        k3: K3 diagonal, scalar or (nv,), > 0 [rad/s²], the robust gain (not given by the paper;
            Remark 7 asks K3 > ‖θ̃ᵀφ‖). Default per joint ``max(ω² e_s, fc_i/m_i)``: the
            acceleration a linear loop at ω leaves as an error e_s, or the joint's nominal
            Coulomb friction (the discontinuous part no smooth network can learn), whichever is
            larger — so a light wrist with 1 N·m of friction gets a robust *torque* of the order
            of its friction, not ``m_i · 1 rad/s²``.
        alpha: α in the open interval (0, 1); paper: 0.8 (Remark 2: 0.7 < α < 0.9).
        delta: δ > 0, boundary-layer thickness [rad/s] of eq. (25) (FTC, per joint) and
            eq. (39) (NNFTC, on ‖z‖); the paper's lost "= 0.01" symbol. Default
            ``4 dt max_i k3_i / (1 + fv_i dt / m_i)``: inside the layer the robust term is the
            linear gain ``K3/δ`` on z, and the sampled loop stays clear of boundary-layer chatter
            when ``(K3/δ)·dt ≤ 1/4`` per joint, divided by the joint's viscous damping over one
            period (a heavily damped joint answers a commanded acceleration ``1 + fv dt/m`` times
            less within a period) — a factor 4 of room for ``M⁻¹M0`` above 1.
        lam: λ > 0 of eq. (24) [rad]: below ``|x1i| < λ`` the singular factor ``|x1i|^(α−1)`` is
            frozen. Default 1e-4 rad (see ``Delta``).
        Delta: Δ > 0 of eq. (24) [rad], scalar or (nv,). Default ``Delta = lam = 1e-4``: equal
            values make φ̇ continuous at ``|x1i| = λ`` (the guard just clamps ``|x1i|`` from below
            at λ); the largest derivative gain is then ``k1 α λ^(α−1)`` (252 /s for the paper's
            K1 and α, × 1 ms = 0.25 ≪ 2, stable in discrete time).
        error_scale: e_s > 0 [rad], the error at which the default gains linearise to the
            bandwidth. Default 1e-3 rad.

    """

    k1: float | tuple[float, ...] | None = None
    k2: float | tuple[float, ...] | None = None
    k3: float | tuple[float, ...] | None = None
    alpha: float = 0.8
    delta: float | None = None
    lam: float = 1e-4
    Delta: float | tuple[float, ...] = 1e-4
    error_scale: float = ERROR_SCALE


def nominal_joint_scales(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(m, fv, fc)``, each (nv,): diag M0 at the neutral configuration [kg·m²] and the model's
    ``<dynamics>`` damping [N·m·s/rad] and friction [N·m] (zero where the URDF gives none).
    """
    data = model.createData()
    inertia = np.diag(pin.crba(model, data, pin.neutral(model))).copy()
    fv = np.nan_to_num(np.asarray(model.damping, dtype=float), nan=0.0, posinf=0.0)
    fc = np.nan_to_num(np.asarray(model.friction, dtype=float), nan=0.0, posinf=0.0)
    return inertia, np.maximum(fv, 0.0), np.maximum(fc, 0.0)


class FTC(Controller):
    """Finite-time controller of Theorem 3.1 (eq. 20) on the nominal model, with eq. (25)."""

    name = "ftc"
    Params = FTCParams

    def setup(self) -> None:
        """Validate the gains (ParameterError / DimensionError naming the parameter)."""
        p, nv = self.params, self.nv
        self.alpha = check_alpha(p.alpha)
        w, dt, es = self.bandwidth, self.control_dt, positive("error_scale", p.error_scale)
        self.inertia, self.viscous, self.coulomb = nominal_joint_scales(self.dynamics.model)
        k1 = w * es ** (1.0 - self.alpha) if p.k1 is None else p.k1
        k2 = w * (w * es) ** (1.0 - self.alpha) if p.k2 is None else p.k2
        k3 = np.maximum(w * w * es, self.coulomb / self.inertia) if p.k3 is None else p.k3
        self.k1 = per_joint("k1", k1, nv, minimum=0.0, strict=True)
        self.k2 = per_joint("k2", k2, nv, minimum=0.0, strict=True)
        self.k3 = per_joint("k3", k3, nv, minimum=0.0, strict=True)
        if p.delta is None:
            self.delta = 4.0 * dt * float(np.max(self.k3 / (1.0 + self.viscous * dt / self.inertia)))
        else:
            self.delta = positive("delta", p.delta)
        self.lam = positive("lam", p.lam)
        self.Delta = per_joint("Delta", p.Delta, nv, minimum=0.0, strict=True)
        self._delta_is_lam = bool(np.all(self.Delta == self.lam))  # then eq. (24) is a clamp
        self._neg_alpha_k1 = -self.alpha * self.k1
        self._model = self.dynamics.model

    def reset(self) -> None:
        """Forget the last step (FTC itself has no adaptive state)."""
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    # -- shared by FTC and NNFTC -------------------------------------------------------------------

    def finite_time_terms(self, q: np.ndarray, v: np.ndarray, ref: Reference,
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The finite-time part of eqs. (20)/(46) at one instant (caches ``M0`` and ``h0``).

        Returns:
            ``(e, de, z, a0)``: ``x1 = e`` (nv,), ``x2 = ė`` (nv,), ``z`` of eq. (10) and
            ``a0 = q̈d − x1 − K2 Sig(z)^α + φ̇(x1)`` so that ``τ0 = M0 a0 + C0 q̇ + G0``
            (eq. 46). Sets ``self._M0`` (crba, symmetrised) and ``self._h0 = C0 q̇ + G0``
            (``nonLinearEffects``) — the only two Pinocchio dynamics calls of a step.

        """
        e = self.configuration_error(q, ref.q)
        de = v - ref.v
        self._M0 = self.dynamics.mass_matrix(q)
        self._h0 = self.dynamics.nonlinear_effects(q, v)
        alpha = self.alpha
        abs_e = np.abs(e)
        z = de + self.k1 * np.copysign(abs_e**alpha, e)  # z = x2 − φ(x1), φ = −K1 Sig(x1)^α
        # φ̇ of eq. (24), as virtual_control_rate: |x1i| clamped from below at λ (to Δ)
        base = np.maximum(abs_e, self.lam) if self._delta_is_lam else np.where(
            abs_e >= self.lam, abs_e, self.Delta)
        dphi = self._neg_alpha_k1 * base ** (alpha - 1.0) * de
        a0 = ref.a - e - self.k2 * np.copysign(np.abs(z) ** alpha, z) + dphi
        return e, de, z, a0

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains: ``k1``, ``k2``, ``k3`` (each (nv,)), ``alpha``, ``delta``."""
        return {"k1": self.k1, "k2": self.k2, "k3": self.k3, "alpha": self.alpha,
                "delta": self.delta}

    def robust_term(self, z: np.ndarray) -> np.ndarray:
        """``−K3 sat(z/δ)`` of eqs. (20)/(25), per joint [rad/s²]."""
        return -self.k3 * sat(z, self.delta)

    def _diagnostics(self) -> dict[str, Any]:
        """z, tau0, tau2 and a_cmd from the cache of the last compute().

        ``a_cmd = M0⁻¹(τ − C0 q̇ − G0)`` exactly (τ − h0 = M0 a_cmd, so no solve): the simulation
        logs the lumped uncertainty of eq. (45) as ``w = q̈ − a_cmd`` from the plant's q̈ (with
        saturation, the clipped part counts as w).
        """
        assert self._last is not None
        z, a0, u2, a_cmd = self._last
        M0 = self._M0
        return {"z": z, "tau0": M0 @ a0 + self._h0, "tau2": M0 @ u2, "a_cmd": a_cmd}

    # -- FTC ---------------------------------------------------------------------------------------

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """τ = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇ − K3 sat(z/δ)) + C0 q̇ + G0, shape (nv,)."""
        _, _, z, a0 = self.finite_time_terms(q, v, ref)
        u2 = self.robust_term(z)
        a_cmd = a0 + u2
        self._last = (z, a0, u2, a_cmd)
        return self._M0 @ a_cmd + self._h0

    def diagnostics(self) -> dict[str, Any]:
        """``z``, ``tau0``, ``tau2`` and ``a_cmd``, each (nv,) (see :meth:`_diagnostics`)."""
        return {} if self._last is None else self._diagnostics()
