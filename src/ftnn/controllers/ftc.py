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

import numpy as np
import pinocchio as pin

from ..validation import per_joint, positive
from .base import Controller
from .finite_time import check_alpha, sat, sig, virtual_control_rate


@dataclass(frozen=True)
class FTCParams:
    """Parameters of the finite-time law (eq. 20; shared with NNFTC, eq. 46).

    Attributes:
        k1: K1 diagonal, scalar or (nv,), > 0 [rad^(1−α)/s]; paper: 50.
        k2: K2 diagonal, scalar or (nv,), > 0 [(rad/s)^(1−α)/s]; paper: 50.
        k3: K3 diagonal, scalar or (nv,), > 0 [rad/s²], the robust (variable-structure) gain.
            Not given by the paper (Remark 7: "trial and error"; theory wants K3 above the
            uncertainty, k3i ≥ ‖w‖ for eq. 20). Default 1: inside the boundary layer the term is
            the linear gain ``K3/δ = 100 /s``, and since the plant sees ``M⁻¹M0 K3/δ``, the
            discrete loop at period dt needs roughly ``λmax(M⁻¹M0)·(K3/δ)·dt < 1`` to stay free of
            boundary-layer chatter. ``(K3/δ)·dt = 0.1`` at 1 ms leaves room for
            ``λmax(M⁻¹M0)`` up to ~10 (measured: up to 3.8 on the Panda at 30 % inertial
            perturbation, up to 16 for the paper's estimated two-link model). Measured on the
            Panda (perturb 0.3, seed 0, Coulomb 0.5 N·m, 0.5 N·m sine): FTC's chattering index
            on joint 1 is 350 N·m/s at K3 = 1 (the smooth trajectory's own torque variation),
            570 at K3 = 2 and 4200 at K3 = 5, while the tracking error barely changes (‖w‖ is
            tens of rad/s², far above any K3 the 1 ms loop tolerates, so K2 and, in NNFTC,
            the network carry the uncertainty).
        alpha: α in the open interval (0, 1); paper: 0.8 (Remark 2: 0.7 < α < 0.9).
        delta: δ > 0, boundary-layer thickness [rad/s] of eq. (25) (FTC, per joint) and
            eq. (39) (NNFTC, on ‖z‖); paper: 0.01 (the symbol lost in the extraction, most
            plausibly δ).
        lam: λ > 0 of eq. (24) [rad]: below ``|x1i| < λ`` the singular factor ``|x1i|^(α−1)`` is
            frozen. Default 1e-4 rad (see ``Delta``).
        Delta: Δ > 0 of eq. (24) [rad], scalar or (nv,). Default ``Delta = lam = 1e-4``: equal
            values make φ̇ continuous at ``|x1i| = λ`` (the guard just clamps ``|x1i|`` from below
            at λ); the largest derivative gain is then ``k1 α λ^(α−1) ≈ 252 /s`` for the paper's
            K1 and α (× 1 ms = 0.25 ≪ 2, stable in discrete time), and λ is ten times below the
            1e-3 rad band used to measure settling, so the guard does not touch the transient
            the bound of eq. (23) describes.

    """

    k1: float | tuple[float, ...] = 50.0
    k2: float | tuple[float, ...] = 50.0
    k3: float | tuple[float, ...] = 1.0
    alpha: float = 0.8
    delta: float = 0.01
    lam: float = 1e-4
    Delta: float | tuple[float, ...] = 1e-4


class FTC(Controller):
    """Finite-time controller of Theorem 3.1 (eq. 20) on the nominal model, with eq. (25)."""

    name = "ftc"
    Params = FTCParams

    def setup(self) -> None:
        """Validate the gains (ParameterError / DimensionError naming the parameter)."""
        p, nv = self.params, self.nv
        self.alpha = check_alpha(p.alpha)
        self.k1 = per_joint("k1", p.k1, nv, minimum=0.0, strict=True)
        self.k2 = per_joint("k2", p.k2, nv, minimum=0.0, strict=True)
        self.k3 = per_joint("k3", p.k3, nv, minimum=0.0, strict=True)
        self.delta = positive("delta", p.delta)
        self.lam = positive("lam", p.lam)
        self.Delta = per_joint("Delta", p.Delta, nv, minimum=0.0, strict=True)
        self._model = self.dynamics.model

    def reset(self) -> None:
        """Forget the last step (FTC itself has no adaptive state)."""
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    # -- shared by FTC and NNFTC -------------------------------------------------------------------

    def finite_time_terms(self, q: np.ndarray, v: np.ndarray, ref) -> tuple:
        """The finite-time part of eqs. (20)/(46) at one instant (caches ``M0`` and ``h0``).

        Returns:
            ``(e, de, z, a0)``: ``x1 = e`` (nv,), ``x2 = ė`` (nv,), ``z`` of eq. (10) and
            ``a0 = q̈d − x1 − K2 Sig(z)^α + φ̇(x1)`` so that ``τ0 = M0 a0 + C0 q̇ + G0``
            (eq. 46). Sets ``self._M0`` (crba, symmetrised) and ``self._h0 = C0 q̇ + G0``
            (``nonLinearEffects``) — the only two Pinocchio dynamics calls of a step.

        """
        e = pin.difference(self._model, ref.q, q)
        de = v - ref.v
        self._M0 = self.dynamics.mass_matrix(q)
        self._h0 = self.dynamics.nonlinear_effects(q, v)
        alpha = self.alpha
        z = de + self.k1 * sig(e, alpha)  # z = x2 − φ(x1), φ = −K1 Sig(x1)^α
        dphi = virtual_control_rate(e, de, self.k1, alpha, self.lam, self.Delta)
        a0 = ref.a - e - self.k2 * sig(z, alpha) + dphi
        return e, de, z, a0

    def robust_term(self, z: np.ndarray) -> np.ndarray:
        """``−K3 sat(z/δ)`` of eqs. (20)/(25), per joint [rad/s²]."""
        return -self.k3 * sat(z, self.delta)

    def _diagnostics(self, a_true: np.ndarray) -> dict:
        """z, tau0, tau2 and w (eq. 45) from the cache of the last compute()."""
        assert self._last is not None
        z, a0, u2, a_cmd = self._last
        M0 = self._M0
        # w = q̈ − M0⁻¹(τ − C0 q̇ − G0) (eq. 45); τ − C0 q̇ − G0 = M0 a_cmd exactly, so
        # M0⁻¹(τ − h0) = a_cmd with no solve (the commanded τ; saturation would count as w).
        return {
            "z": z,
            "tau0": M0 @ a0 + self._h0,
            "tau2": M0 @ u2,
            "w": a_true - a_cmd,
        }

    # -- FTC ---------------------------------------------------------------------------------------

    def compute(self, t, q, v, ref):
        """τ = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇ − K3 sat(z/δ)) + C0 q̇ + G0, shape (nv,)."""
        _, _, z, a0 = self.finite_time_terms(q, v, ref)
        u2 = self.robust_term(z)
        a_cmd = a0 + u2
        self._last = (z, a0, u2, a_cmd)
        return self._M0 @ a_cmd + self._h0

    def diagnostics(self, a_true):
        """``z``, ``tau0``, ``tau2`` (each (nv,)) and ``w`` = true lumped uncertainty (eq. 45)."""
        return {} if self._last is None else self._diagnostics(a_true)
