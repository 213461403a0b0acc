"""Adaptive neural-network finite-time control, NNFTC (Liu & Zhang 2013, Theorem 4.1).

On the nominal model (eq. 46), ``τ = τ0 + τ1 + τ2`` with::

    τ0 = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇(x1)) + C0 q̇ + G0      (shared with FTC, eq. 20)
    τ1 = −M0 θ̂ᵀ φ(x)                                          (RBF estimate ŵ, eqs. 26–27)
    τ2 = −M0 K3 z/‖z‖   with the boundary layer of eq. (39)
    θ̂̇ = Γ φ(x) zᵀ                                             (eq. 47, Γ as in eq. 33)

Sign convention (checked against eq. 45): substituting eq. (46) into
``ẋ2 = M0⁻¹(τ − C0 q̇ − G0) + w − q̈d`` gives ``ż = −x1 − K2 Sig(z)^α + (w − θ̂ᵀφ) − K3 z/‖z‖``,
so ``ŵ = θ̂ᵀφ`` estimates ``w = q̈ − M0⁻¹(τ − C0 q̇ − G0) = −M0⁻¹(ρ + τd)`` itself (not −w), and
the law ``θ̂̇ = +Γ φ zᵀ`` makes ``ŵ`` grow in the direction of a persistent ``z``. Both ``ŵ``
(``w_hat``) and the true ``w`` are logged by :meth:`NNFTC.diagnostics`.

Adaptation is integrated by forward Euler at the control period. ``compute`` is given only ``t``,
so the update for step k is applied at the start of step k+1 with ``dt = t_{k+1} − t_k``:
``θ̂_{k+1} = θ̂_k + dt Γ φ(x_k) z_kᵀ``; the torque of step k uses ``θ̂_k``. ``θ̂_0 = 0``.

Network input (``input``): ``"error"`` — ``x = [e; ė]`` as in the paper (eq. 26), or ``"state"``
— ``x = [q coordinates; q̇]``. Either is first normalised coordinate-wise to the box
``[−1, 1]^(2n)``: ``x̄ = (x − x_mid) / span`` (eq. 27 is then applied to ``x̄``; this is eq. 27
with per-coordinate widths ``σ_i·span``, and with ``span = (1, 1)`` under ``"error"`` it is the
paper's unscaled input). Centres and widths (``centers``/``widths``) are in these normalised
units. Defaults: ``nodes = 7`` centres on the diagonal of ``[−1, 1]^(2n)`` (see
:meth:`ftnn.rbf.RBFNetwork.diagonal`), width = neighbour spacing ``2√(2n)/(nodes−1)``; span
``(0.5 rad, 5 rad/s)`` for ``"error"`` and, for ``"state"``, the nominal model's joint ranges
(mid-range ± half range; ±π where unbounded) and velocity limits (2π rad/s where unbounded).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..dynamics import joint_limits
from ..errors import DimensionError, ParameterError
from ..rbf import RBFNetwork
from ..validation import per_joint, positive
from .finite_time import BOUNDARIES, unit_vector_term
from .ftc import FTC, FTCParams

INPUTS = ("error", "state")
LAYOUTS = ("diagonal", "grid")


@dataclass(frozen=True)
class NNFTCParams(FTCParams):
    """Parameters of NNFTC (eqs. 46–47); ``k1 … Delta`` as in :class:`FTCParams`.

    The robust gain ``k3`` (default 1 rad/s², see :class:`FTCParams`) is applied as
    ``−M0 K3 z/‖z‖`` (norm-normalised, eq. 46), not per joint as in FTC.

    Attributes:
        gamma: Γ > 0, adaptation gain of eq. (47); paper: 100.
        boundary: Boundary layer of eq. (39), see
            :func:`ftnn.controllers.finite_time.unit_vector_term`: ``"paper"`` (default,
            ``z/(‖z‖ + δ)`` inside ``‖z‖ < δ``), ``"linear"`` (``z/max(‖z‖, δ)``) or ``"none"``.
        input: ``"error"`` (paper: x = [e; ė]) or ``"state"`` (x = [q coordinates; q̇]).
        nodes: Number of RBF nodes m (``"diagonal"``) or nodes per input coordinate (``"grid"``,
            low dimension only). Default 7.
        layout: ``"diagonal"`` (default; any dimension) or ``"grid"``.
        span: Half-widths of the normalisation box, ``(position, velocity)``, each a scalar or
            (nv,) [rad, rad/s]. Default: ``(0.5, 5.0)`` for ``"error"``; the nominal model's
            joint half-ranges and velocity limits for ``"state"``.
        centers: Explicit centres, shape (m, 2 nv), in normalised units (overrides nodes/layout;
            then give ``widths`` too).
        widths: σ_i in normalised units, scalar or (m,); default the neighbour spacing of the
            layout.
        leakage: σ-modification ``θ̂̇ = Γ (φ zᵀ − leakage θ̂)`` [1/s], ≥ 0. Default 0 (the paper
            has none).

    """

    gamma: float = 100.0
    boundary: str = "paper"
    input: str = "error"
    nodes: int = 7
    layout: str = "diagonal"
    span: tuple[Any, Any] | None = None
    centers: Any = None
    widths: Any = None
    leakage: float = 0.0


def _state_box(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(mid, half range) of each joint coordinate and the velocity limits of ``model``, (nv,)."""
    lo, hi = joint_limits(model)
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo, hi = np.where(bounded, lo, -np.pi), np.where(bounded, hi, np.pi)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    vmax = np.array(model.velocityLimit, dtype=float)
    vmax = np.where(np.isfinite(vmax) & (vmax > 0) & (vmax < 1e10), vmax, 2 * np.pi)
    return mid, half, vmax


class NNFTC(FTC):
    """NNFTC of Theorem 4.1 (eqs. 46–47) on the nominal model; the finite-time part is FTC's."""

    name = "nnftc"
    Params = NNFTCParams

    def setup(self) -> None:
        """Validate the parameters and build the RBF network (normalised input, see module)."""
        super().setup()
        p, nv = self.params, self.nv
        self.gamma = positive("gamma", p.gamma)
        self.leakage = positive("leakage", p.leakage, allow_zero=True)
        if p.boundary not in BOUNDARIES:
            raise ParameterError(f"boundary must be one of {list(BOUNDARIES)}, got {p.boundary!r}")
        if p.input not in INPUTS:
            raise ParameterError(f"input must be one of {list(INPUTS)}, got {p.input!r}")
        if p.layout not in LAYOUTS:
            raise ParameterError(f"layout must be one of {list(LAYOUTS)}, got {p.layout!r}")
        self.boundary = p.boundary
        self._state_input = p.input == "state"
        mid = np.zeros(2 * nv)
        if self._state_input:
            qmid, qhalf, vmax = _state_box(self._model)
            mid[:nv] = qmid
            default_span: tuple[Any, Any] = (qhalf, vmax)
            self._neutral = pin.neutral(self._model)
        else:
            default_span = (0.5, 5.0)
        span = default_span if p.span is None else p.span
        if isinstance(span, str) or not hasattr(span, "__len__") or len(span) != 2:
            raise DimensionError(f"span must be a pair (position, velocity), got {span!r}")
        half = np.concatenate([per_joint("span (position)", span[0], nv, minimum=0.0, strict=True),
                               per_joint("span (velocity)", span[1], nv, minimum=0.0, strict=True)])
        self.input_mid = mid
        self.input_span = half
        self._inv_span = 1.0 / half
        dim = 2 * nv
        if p.centers is not None:
            centers = np.asarray(p.centers, dtype=float)
            if centers.ndim != 2 or centers.shape[1] != dim:
                raise DimensionError(f"centers must have shape (m, {dim}) (m nodes, input "
                                     f"dimension 2·nv = {dim}), got {centers.shape}")
            if p.widths is None:
                raise ParameterError("give widths together with centers")
            self.network = RBFNetwork(centers, p.widths)
        elif p.layout == "diagonal":
            self.network = RBFNetwork.diagonal(-1.0, 1.0, p.nodes, width=p.widths, dim=dim)
        else:
            self.network = RBFNetwork.grid(-np.ones(dim), np.ones(dim), p.nodes, width=p.widths)

    def reset(self) -> None:
        """θ̂ = 0 (m, nv), no previous step."""
        super().reset()
        self.theta = np.zeros((self.network.m, self.nv))
        self._t_prev = None
        self._phi = None
        self._z = None

    def network_input(self, q: np.ndarray, v: np.ndarray, e: np.ndarray,
                      de: np.ndarray) -> np.ndarray:
        """Normalised network input ``x̄`` (2 nv,): ``([e; ė] or [q coords; q̇] − x_mid)/span``."""
        if self._state_input:
            x = np.concatenate((pin.difference(self._model, self._neutral, q), v))
        else:
            x = np.concatenate((e, de))
        return (x - self.input_mid) * self._inv_span

    def robust_term(self, z: np.ndarray) -> np.ndarray:
        """``−K3 z/‖z‖`` of eq. (46) with the boundary layer of eq. (39) [rad/s²]."""
        return -self.k3 * unit_vector_term(z, self.delta, self.boundary)

    def compute(self, t, q, v, ref):
        """τ = τ0 + τ1 + τ2 of eq. (46), shape (nv,); first advances θ̂ by eq. (47)."""
        if self._t_prev is not None:
            dt = t - self._t_prev
            if dt < 0:
                raise ParameterError(f"time went backwards ({self._t_prev:g} s -> {t:g} s): "
                                     "call reset() before a new run")
            if dt > 0:  # θ̂_{k+1} = θ̂_k + dt Γ (φ(x_k) z_kᵀ − leakage θ̂_k)
                step = np.outer(self._phi, self._z)
                if self.leakage:
                    step -= self.leakage * self.theta
                self.theta += (dt * self.gamma) * step
        self._t_prev = t
        e, de, z, a0 = self.finite_time_terms(q, v, ref)
        phi = self.network.features_unchecked(self.network_input(q, v, e, de))
        w_hat = phi @ self.theta  # θ̂ᵀ φ, (nv,)
        u2 = self.robust_term(z)
        a_cmd = a0 - w_hat + u2
        self._phi, self._z = phi, z
        self._last = (z, a0, u2, a_cmd)
        self._w_hat = w_hat
        return self._M0 @ a_cmd + self._h0

    def diagnostics(self, a_true):
        """z, w_hat (= θ̂ᵀφ), tau0, tau1, tau2, theta_norm (‖θ̂‖_F) and w (eq. 45) of the last step.

        ``w = q̈_true − M0⁻¹(τ − C0 q̇ − G0)`` is what ``w_hat`` estimates (same sign).
        """
        if self._last is None:
            return {}
        out = self._diagnostics(a_true)
        out["w_hat"] = self._w_hat
        out["tau1"] = -(self._M0 @ self._w_hat)
        out["theta_norm"] = float(np.linalg.norm(self.theta))
        return out
