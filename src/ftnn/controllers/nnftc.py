"""Adaptive neural-network finite-time control, NNFTC (Liu & Zhang 2013, Theorem 4.1).

On the nominal model (eq. 46), ``τ = τ0 + τ1 + τ2 + τ_f`` with::

    τ0 = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇(x1)) + C0 q̇ + G0      (shared with FTC, eq. 20)
    τ1 = −M0 ŵ,  ŵ = θ̂ᵀ φ(x)                                  (RBF estimate, eqs. 26–27)
    τ2 = −M0 K3 z/‖z‖   with the boundary layer of eq. (39), ‖·‖ per unit (rad, m)
    τ_f = fv q̇r + fc sgn(q̇d),  q̇r = q̇d + φ(x1)              (shared with FTC; not in the paper)
    θ̂̇ = Γ φ(x) zᵀ                                             (eq. 47, Γ as in eq. 33)

``τ_f`` is the nominal model's ``<dynamics>`` friction on the reference velocity
(:class:`ftnn.controllers.ftc.FTCParams`, ``friction_feedforward``; docs/tuning.md, "Joints
dominated by their friction"); ``friction_feedforward=False`` is the paper's law, eq. (46) alone.
With it, ``w`` below is what the feed-forward leaves: ``a_cmd = M0⁻¹(τ − τ_f − C0 q̇ − G0)``.

Sign convention (checked against eq. 45): substituting eq. (46) into
``ẋ2 = M0⁻¹(τ − C0 q̇ − G0) + w − q̈d`` gives ``ż = −x1 − K2 Sig(z)^α + (w − θ̂ᵀφ) − K3 z/‖z‖``,
so ``ŵ = θ̂ᵀφ`` estimates ``w = q̈ − M0⁻¹(τ − C0 q̇ − G0) = −M0⁻¹(ρ + τd)`` itself (not −w), and
the law ``θ̂̇ = +Γ φ zᵀ`` makes ``ŵ`` grow in the direction of a persistent ``z``. The controller
logs ``ŵ`` (``w_hat``) and its commanded acceleration ``a_cmd = M0⁻¹(τ − C0 q̇ − G0)``; the
simulation, which alone knows the plant's q̈, logs ``w = q̈ − a_cmd``.

Adaptation is integrated by forward Euler at the control period: the update for step k is
applied at the start of step k+1 with ``dt = t_{k+1} − t_k``, ``θ̂_{k+1} = θ̂_k + dt Γ φ(x_k)
z_kᵀ``; the torque of step k uses ``θ̂_k``. ``θ̂_0 = 0``. With ``Γ = diag(Γ_i)`` per joint,
column i of θ̂ (joint i's output) adapts with ``Γ_i``.

The network (``network`` chooses a preset; ``input``, ``layout``, ``nodes``, ``span`` and
``widths`` override its parts):

- ``"ftnn"`` (default): per-joint networks (:class:`ftnn.controllers.rbf.JointwiseRBF`) on the reference's
  own state, ``x_i = (q_d,i, q̇_d,i)``, a ``5 × 5`` grid of Gaussians tiling the range the
  reference sweeps on each joint (σ = the grid spacing): ``25 n`` nodes, linear in n. The lumped
  uncertainty along a tracked trajectory is mostly a function of where on the trajectory the arm
  is (friction of q̇, gravity and inertia errors of q and q̈); the reference's state says that
  without the feedback through the measured state, so the regressor is smooth and persistently
  exciting along any periodic reference. docs/network.md compares it with the alternatives.
- ``"paper"``: the paper's reading, eq. (26): one network on ``x = [e; ė]``, 5 Gaussians on the
  diagonal of ``[−1, 1]^(2n)``, σ = 10, raw (unnormalised) input.
- ``"state-grid"``: one network on ``x = [q; q̇]`` with the full ``5^(2n)`` tensor grid over the
  reference's range (low n only: 625 nodes on a two-link arm).

Inputs are normalised coordinate-wise, ``x̄ = (x − x_mid)/span`` (eq. 27 applied to ``x̄`` is
eq. 27 with per-coordinate widths ``σ·span``). For ``"reference"`` and ``"state"`` inputs with
``span = None`` the box is the reference's range over the run, which :func:`ftnn.simulate` hands
over through :meth:`NNFTC.plan` (position: mid-range ± 1.1 × half the range, at least 0.05 rad;
velocity: ± 1.1 × the largest |q̇d|, at least 0.5 rad/s); without a plan (``compute`` called
directly) the joint limits and velocity limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pinocchio as pin

from ..errors import DimensionError, ParameterError
from ..kernels import law
from ..model.dynamics import joint_limits
from ..validation import per_joint, positive, strict_keywords
from .base import AdaptationClock, Controller, DiagnosticRows, InverseDynamicsBatch, stack
from .finite_time import BOUNDARIES, Boundary, unit_vector_term
from .ftc import FTC, NO_INPUT, REFERENCE, STATE, FTCParams
from .rbf import JointwiseRBF, RBFNetwork

if TYPE_CHECKING:
    from ..references.trajectories import Trajectory, TrajectoryPoint

Input = Literal["reference", "state", "error"]
Layout = Literal["per-joint", "diagonal", "grid"]
Network = Literal["ftnn", "paper", "state-grid"]
INPUTS: tuple[Input, ...] = ("reference", "state", "error")
LAYOUTS: tuple[Layout, ...] = ("per-joint", "diagonal", "grid")

#: Network presets: what ``input``, ``layout``, ``nodes``, ``span`` and ``widths`` default to.
NETWORKS: dict[str, dict[str, Any]] = {
    "ftnn": {"input": "reference", "layout": "per-joint", "nodes": 5, "span": None,
             "widths": None},
    "paper": {"input": "error", "layout": "diagonal", "nodes": 5, "span": (1.0, 1.0),
              "widths": 10.0},
    "state-grid": {"input": "state", "layout": "grid", "nodes": 5, "span": None, "widths": None},
}

#: Padding of the reference's range and the smallest half-widths of the input box.
SPAN_PAD, MIN_SPAN_Q, MIN_SPAN_V = 1.1, 0.05, 0.5


@strict_keywords
@dataclass(frozen=True)
class NNFTCParams(FTCParams):
    """Parameters of NNFTC (eqs. 46–47); ``k1 … error_scale`` as in :class:`FTCParams`.

    The robust gain ``k3`` is applied as ``−M0 K3 z/‖z‖`` (norm-normalised, eq. 46), not per
    joint as in FTC; on a robot mixing revolute and prismatic joints the norm is per unit,
    ``z_i/‖z_g‖`` over the joints g of joint i's unit (docs/equations.md, "Units inside the laws").

    Attributes:
        gamma: Γ > 0 of eq. (47), scalar or (nv,) [1/s² per unit feature]; paper 100. Default
            per joint ``Γ_i = min((ω²/4)(1 + fv_i/(m_i ω)), 1/(4 dt² ‖φ‖²max))``: with
            ``z ≈ (w − ŵ)/ω`` the estimate follows ``ŵ̇ ≈ Γ‖φ‖²(w − ŵ)/ω``, about ω/4 per unit
            ‖φ‖²; a joint whose damping ``fv_i`` dominates its inertia at ω lets through
            ``1 + fv_i/(m_i ω)`` times less of ``w − ŵ`` into z, so its Γ is raised by that
            factor — but never past the rate at which one control period's z, turned into ŵ the
            next, would overshoot (``dt² Γ ‖φ‖² = 1``) with a factor 4 of room. ``fv_i`` is the
            nominal model's ``<dynamics>`` damping, which a scenario's ``friction`` sets with
            the plant's (so ``friction = "none"`` takes no credit for a damping that is not there).
        boundary: Boundary layer of eq. (39), see
            :func:`ftnn.controllers.finite_time.unit_vector_term`: ``"linear"`` (default,
            ``z/max(‖z‖, δ)``, continuous), ``"paper"`` (``z/(‖z‖ + δ)`` inside ``‖z‖ < δ``, which
            jumps from ½ to 1 at ‖z‖ = δ) or ``"none"``.
        network: Preset of the network (module docstring): ``"ftnn"`` (default), ``"paper"``,
            ``"state-grid"``.
        input: ``"reference"`` (x_i = (q_d,i, q̇_d,i)), ``"state"`` ([q coordinates; q̇]) or
            ``"error"`` (paper: [e; ė]); None = the preset's.
        layout: ``"per-joint"`` (k × k grid per joint), ``"diagonal"`` (m centres on the diagonal
            of ``[−1, 1]^(2n)``) or ``"grid"`` (full tensor grid, low dimension only).
        nodes: Nodes per axis (``"per-joint"``, ``"grid"``) or in all (``"diagonal"``).
        span: Half-widths of the normalisation box, ``(position, velocity)``, each a scalar or
            (nv,) [rad, rad/s]; None = the reference's range (see the module docstring), or
            ``(0.5, 5.0)`` for the ``"error"`` input.
        centers: Explicit centres, shape (m, 2 nv), in normalised units (overrides nodes/layout;
            then give ``widths`` too).
        widths: σ in normalised units, scalar (or (m,) with ``centers``); None = the spacing.
        leakage: σ-modification ``θ̂̇ = Γ φ zᵀ − leakage θ̂``: the rate [1/s] at which the weights
            forget, ≥ 0, independent of Γ. Default 0 (the paper has none).
        freeze_after: Stop adapting at this time [s] and hold θ̂ (None: adapt throughout). A
            network that has learned w as a function of its input keeps estimating w once
            frozen; one that only integrates z (wide Gaussians that are all ≈ 1) does not.
        anti_windup: With effort limits (the controller's ``effort_limit``), pause joint i's
            column of θ̂ at every step whose command τ_i is at the limit (default True; False
            adapts on regardless, and winds up; docs/sensors.md).

    """

    gamma: float | tuple[float, ...] | None = None
    boundary: Boundary = "linear"
    network: Network = "ftnn"
    input: Input | None = None
    layout: Layout | None = None
    nodes: int | None = None
    span: tuple[Any, Any] | None = None
    centers: Any = None
    widths: Any = None
    leakage: float = 0.0
    freeze_after: float | None = None
    anti_windup: bool = True


def _choice(name: str, value: Any, valid: tuple[str, ...]) -> Any:
    if value not in valid:
        raise ParameterError(f"{name} must be one of {list(valid)}, got {value!r}")
    return value


class NNFTC(FTC):
    """NNFTC of Theorem 4.1 (eqs. 46–47) on the nominal model; the finite-time part is FTC's."""

    name = "nnftc"
    Params = NNFTCParams

    def setup(self) -> None:
        """Validate the parameters, derive Γ and build the RBF network (see the module)."""
        super().setup()
        p, nv = self.params, self.nv
        preset = NETWORKS[_choice("network", p.network, tuple(NETWORKS))]
        spec = {key: preset[key] if getattr(p, key) is None else getattr(p, key)
                for key in ("input", "layout", "nodes", "span", "widths")}
        self.input = _choice("input", spec["input"], INPUTS)
        self.layout = _choice("layout", spec["layout"], LAYOUTS)
        self.boundary = _choice("boundary", p.boundary, BOUNDARIES)
        self.leakage = positive("leakage", p.leakage, allow_zero=True)
        self.freeze_after = (np.inf if p.freeze_after is None
                             else positive("freeze_after", p.freeze_after, allow_zero=True))
        self._span_spec = spec["span"]
        self.jointwise: JointwiseRBF | None = None
        self.network: RBFNetwork | None = None
        dim = 2 * nv
        if p.centers is not None:
            centers = np.asarray(p.centers, dtype=float)
            if centers.ndim != 2 or centers.shape[1] != dim:
                raise DimensionError(f"centers must have shape (m, {dim}) (m nodes, input "
                                     f"dimension 2·nv = {dim}), got {centers.shape}")
            if p.widths is None:
                raise ParameterError("give widths together with centers")
            self.network = RBFNetwork(centers, p.widths)
        elif self.layout == "per-joint":
            self.jointwise = JointwiseRBF(spec["nodes"], spec["widths"])
        elif self.layout == "diagonal":
            self.network = RBFNetwork.diagonal(-1.0, 1.0, spec["nodes"], width=spec["widths"],
                                               dim=dim)
        else:
            self.network = RBFNetwork.grid(-np.ones(dim), np.ones(dim), spec["nodes"],
                                           width=spec["widths"])
        self._set_box(*self._default_box())
        #: True until plan() places the network (its box depends on the reference): compute()
        #: refuses to run on the joint-limit box of _default_box (docs/external_loop.md)
        self._needs_plan = self.input != "error" and self._span_spec is None
        net = self.jointwise if self.jointwise is not None else self.network
        assert net is not None
        self.m = net.m  # nodes per joint (per-joint layout) or in all (one shared network)
        if p.gamma is None:
            w, dt = self.bandwidth, self.control_dt
            damped = 0.25 * w * w * (1.0 + self.viscous / (self.inertia * w))
            gamma: Any = np.minimum(damped, 0.25 / (dt * dt * self.max_feature_norm2()))
        else:
            gamma = p.gamma
        self.gamma = per_joint("gamma", gamma, nv, minimum=0.0, strict=True)
        robust = {"paper": law.PAPER, "linear": law.LINEAR, "none": law.NONE}[self.boundary]
        network = law.PER_JOINT if self.jointwise is not None else law.SHARED
        self._pack(robust, network, law.ERROR if self.input == "error" else law.GIVEN)
        self._source = {"reference": REFERENCE, "state": STATE, "error": NO_INPUT}[self.input]
        self._gains[law.GAMMA] = self.gamma
        if p.anti_windup and self.effort_limit is not None:
            self._gains[law.WINDUP_LIMIT] = self.effort_limit
        self._node_factor = (np.zeros(1) if self.network is None
                             else np.array(self.network._neg_inv_2s2))

    def max_feature_norm2(self) -> float:
        """The largest ‖φ(x)‖² of the layout (at its centres, where the Gaussians pile up)."""
        if self.jointwise is not None:
            g = self.jointwise.grid
            xq, xv = np.repeat(g, g.size), np.tile(g, g.size)
            return float(np.max(np.sum(self.jointwise.features(xq, xv) ** 2, axis=0)))
        assert self.network is not None
        return float(np.max(np.sum(self.network.features(self.network.centers) ** 2, axis=1)))

    # -- the input box -----------------------------------------------------------------------------

    def _default_box(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mid, position half-span, velocity half-span), each (nv,), before any plan."""
        nv = self.nv
        if self.input == "error":
            return np.zeros(nv), *self._explicit_span(0.5, 5.0)
        if self._span_spec is not None:
            lo, hi = joint_limits(self._model)
            mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
            return mid, *self._explicit_span(None, None)
        lo, hi = joint_limits(self._model)
        bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        lo, hi = np.where(bounded, lo, -np.pi), np.where(bounded, hi, np.pi)
        vmax = np.array(self._model.velocityLimit, dtype=float)
        vmax = np.where(np.isfinite(vmax) & (vmax > 0) & (vmax < 1e10), vmax, 2 * np.pi)
        return 0.5 * (lo + hi), 0.5 * (hi - lo), vmax

    def _explicit_span(self, q_default: Any, v_default: Any) -> tuple[np.ndarray, np.ndarray]:
        span = self._span_spec if self._span_spec is not None else (q_default, v_default)
        if isinstance(span, str) or not hasattr(span, "__len__") or len(span) != 2:
            raise DimensionError(f"span must be a pair (position, velocity), got {span!r}")
        return (per_joint("span (position)", span[0], self.nv, minimum=0.0, strict=True),
                per_joint("span (velocity)", span[1], self.nv, minimum=0.0, strict=True))

    def _set_box(self, mid: np.ndarray, half_q: np.ndarray, half_v: np.ndarray) -> None:
        self.input_mid = np.concatenate([mid, np.zeros(self.nv)])
        self.input_span = np.concatenate([half_q, half_v])
        self._inv_span = 1.0 / self.input_span
        # the compiled step reads raw coordinates where nq = nv (q − q_neutral = q − 0 there), so
        # the neutral is folded into the offset (not for the error input: e is a tangent vector)
        raw = self._vector_space and self.input != "error"
        offset = self.input_mid + (np.concatenate([pin.neutral(self._model), np.zeros(self.nv)])
                                   if raw else 0.0)
        if self.jointwise is not None:
            grid, factor = self.jointwise.raw_grid(offset, self._inv_span)
            self._net = np.vstack([grid, factor])  # (k + 1, 2 nv), as ftnn.kernels.law reads it
        else:
            assert self.network is not None
            self._net = np.vstack([self.network.centers, offset, self._inv_span])  # (m + 2, 2 nv)

    def plan(self, reference: Trajectory, duration: float) -> None:
        """Place the network on the range ``reference`` sweeps over ``[0, duration]`` s.

        Only for the ``"reference"`` and ``"state"`` inputs with ``span = None``; samples the
        reference at up to 2001 instants.
        """
        if self.input == "error" or self._span_spec is not None:
            return
        t = np.linspace(0.0, duration, int(min(2001, max(2, duration / self.control_dt + 1))))
        q, v, _ = reference.sample(t)
        lo, hi = q.min(axis=0), q.max(axis=0)
        half_q = np.maximum(SPAN_PAD * 0.5 * (hi - lo), MIN_SPAN_Q)
        half_v = np.maximum(SPAN_PAD * np.abs(v).max(axis=0), MIN_SPAN_V)
        self._set_box(0.5 * (lo + hi), half_q, half_v)
        self._needs_plan = False

    # -- the law -----------------------------------------------------------------------------------

    def reset(self) -> None:
        """θ̂ = 0 (m, nv), no previous step."""
        super().reset()
        m, nv = self.m, self.nv
        #: θ̂ (rows 0…m−1), the last φ (m…2m−1) and Γ z (2m), as ftnn.kernels.law updates them
        self._work = np.zeros((2 * m + 1, nv))
        self._clock = AdaptationClock(self.name)

    @property
    def theta(self) -> np.ndarray:
        """The weights θ̂, shape (m, nv), a view of those the compiled step updates in place."""
        return self._work[:self.m]

    @theta.setter
    def theta(self, value: Any) -> None:
        """Set θ̂ (e.g. a warm start): copied into the weights, shape (m, nv)."""
        theta = np.asarray(value, dtype=float)
        if theta.shape != (self.m, self.nv):
            raise DimensionError(f"theta must have shape ({self.m}, {self.nv}), got {theta.shape}")
        self._work[:self.m] = theta

    def network_input(self, q: np.ndarray, v: np.ndarray, e: np.ndarray, de: np.ndarray,
                      ref: TrajectoryPoint | None = None) -> np.ndarray:
        """Normalised network input ``x̄`` (2 nv,): ``(x − x_mid)/span``.

        x is [q_d coordinates; q̇_d], [q coordinates; q̇] or [e; ė] by ``input``.
        """
        if self.input == "reference":
            if ref is None:
                raise ParameterError("the reference input needs ref (the reference at t)")
            x = np.concatenate((pin.difference(self._model, self._neutral, ref.q), ref.v))
        elif self.input == "state":
            x = np.concatenate((pin.difference(self._model, self._neutral, q), v))
        else:
            x = np.concatenate((e, de))
        return (x - self.input_mid) * self._inv_span

    def features(self, x: np.ndarray) -> np.ndarray:
        """φ(x̄) as (m, nv) (per joint) or (m, 1) (one network shared by every joint)."""
        if self.jointwise is not None:
            nv = self.nv
            return self.jointwise.features(x[:nv], x[nv:])
        assert self.network is not None
        return self.network.features_unchecked(x)[:, None]

    def gains(self) -> dict[str, np.ndarray | float]:
        """FTC's gains and ``gamma`` (Γ per joint, (nv,))."""
        return {**super().gains(), "gamma": self.gamma}

    def robust_term(self, z: np.ndarray) -> np.ndarray:
        """``−K3 z/‖z_g‖`` of eq. (46) with the boundary layer of eq. (39), ‖z_g‖ over the
        joints of each unit [rad/s² or m/s²] (NumPy, as :meth:`finite_time_terms`).
        """
        return -self.k3 * unit_vector_term(z, self._delta_joint, self.boundary, self.unit_groups)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ = τ0 + τ1 + τ2 of eq. (46), shape (nv,); first advances θ̂ by eq. (47).

        One compiled step (:func:`ftnn.kernels.law.law`): ``θ̂_k = θ̂_{k−1}(1 − dt·leakage) +
        dt Γ φ(x_{k−1}) z_{k−1}ᵀ`` (none on the first step, after ``freeze_after`` or on a joint
        whose last command was clipped), then the torque on ``θ̂_k``.
        """
        if self._needs_plan:
            raise ParameterError(
                f"{self.name}: call plan(reference, duration) before the first compute() (the "
                "network is placed on the range the reference sweeps), or give span=(position, "
                "velocity) half-widths, or use input='error'; ftnn.simulation.external.ExternalLoop does it")
        dt = self._clock.step(t)
        if not (dt > 0 and t <= self.freeze_after):
            dt = 0.0
        return self._law(q, v, ref, self._source, self._work, self._net, self._node_factor, dt,
                         1.0 - dt * self.leakage)

    def diagnostics(self) -> dict[str, Any]:
        """FTC's (z, tau0, tau2, a_cmd) plus w_hat (= θ̂ᵀφ), tau1 and theta_norm (‖θ̂‖_F)."""
        if not self._stepped:
            return {}
        out = self._out
        diag = self._diagnostics()
        diag["w_hat"], diag["tau1"] = out[law.W_HAT].copy(), out[law.TAU1].copy()
        diag["theta_norm"] = self._theta_norm
        return diag

    def diagnostic_rows(self) -> DiagnosticRows | None:
        """FTC's, and ``w_hat``, ``tau1`` and ``theta_norm`` (entry 0 of row NORM) of the
        same rows.
        """
        rows = super().diagnostic_rows()
        assert rows is not None
        out, index = rows
        index.update(w_hat=(law.W_HAT,), tau1=(law.TAU1,), theta_norm=(law.NORM, 0))
        return out, index


@strict_keywords
class NNFTCBatch(InverseDynamicsBatch):
    """Eqs. (46)–(47) of B runs in one compiled call (:func:`ftnn.kernels.law.law_batch`, the
    law of :meth:`NNFTC.compute` over a batch axis) on each run's own packed gains, network and
    θ̂, with the torque from each run's nominal model (RNEA).
    """

    def __init__(self, controllers: Sequence[Controller]) -> None:
        super().__init__(controllers, friction=False)
        cs: list[NNFTC] = [c for c in controllers if isinstance(c, NNFTC)]
        self._cs = cs
        self._work = stack([c._work for c in cs])  # θ̂, φ, Γ z of every run (B, 2m + 1, nv)
        self._gains, self._consts = stack([c._gains for c in cs]), stack([c._consts for c in cs])
        self._net, self._node_factor = stack([c._net for c in cs]), stack([c._node_factor for c in cs])
        self._leakage = stack([c.leakage for c in cs])
        self._freeze_after = stack([c.freeze_after for c in cs])
        self._reference_input = cs[0].input == "reference"
        self._t_prev: float | None = None

    @classmethod
    def applies(cls, controllers: Sequence[Controller]) -> bool:
        """The runs share the network's input, layout, centres and widths, the boundary layer
        and the exponent α (their gains and weights may differ).
        """
        cs = [c for c in controllers if isinstance(c, NNFTC)]
        c0 = cs[0]
        for c in cs[1:]:
            if (c.input, c.layout, c.boundary, c.alpha) != (c0.input, c0.layout, c0.boundary,
                                                            c0.alpha):
                return False
            if c.network is not None and c0.network is not None and not (
                    np.array_equal(c.network.centers, c0.network.centers)
                    and np.array_equal(c.network.widths, c0.network.widths)):
                return False
        return True

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """Each run's τ (B, nv) after its θ̂ update (eq. 47), anti-windup as a single run's."""
        prev, self._t_prev = self._t_prev, t
        dt = np.where(t <= self._freeze_after, 0.0 if prev is None else t - prev, 0.0)
        batch = q.shape[0]
        rqd, rvd, rad = (np.repeat(x[None], batch, axis=0) for x in (ref.q, ref.v, ref.a))
        xq, xv = (rqd, rvd) if self._reference_input else (q, v)
        out = law.law_batch(q, rqd, v, rvd, rad, xq, xv, self._work, self._gains, self._consts,
                            self._net, self._node_factor, dt, 1.0 - dt * self._leakage)
        tau = self.nominal_torque(q, v, np.ascontiguousarray(out[:, law.A_CMD])) + out[:, law.TAUF]
        law.windup_batch(self._work, self._gains, self._consts, out, tau)
        return tau


NNFTC.vectorised = NNFTCBatch
