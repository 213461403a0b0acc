"""Robust finite-time control without the network (Liu & Zhang 2013, Theorem 3.1, eq. 20).

Applied to the manipulator written as eq. (45) (``g = M0⁻¹``, ``f = M0⁻¹(−C0 q̇ − G0) − q̈d``)::

    τ = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇(x1) − K3 sat(z/δ)) + C0 q̇ + G0 + τ_f

with ``x1 = e = q ⊖ q_d``, ``x2 = ė`` (eq. 44), ``φ(x1) = −K1 Sig(x1)^α``, ``z = x2 − φ(x1)``
(eq. 10), ``φ̇`` guarded as in Remark 1 (eq. 24) and the per-joint boundary layer ``sat`` of
Remark 3 (eq. 25) in place of ``sgn(z)``. With ``k3i ≥ ‖w‖`` (w of eq. 45) the ideal loop is
finite-time stable with the settling-time bound of eq. (23)
(:func:`ftnn.controllers.finite_time.settling_time_bound`).

``τ_f = fv q̇r + fc sgn(q̇d)``, ``q̇r = q̇d + φ(x1)``, is not the paper's: the nominal model's
``<dynamics>`` friction fed forward on the reference velocity (``friction_feedforward``, default
on; False is eq. 20 as printed). Since ``q̇ − q̇r = z``, an exact model with this friction leaves
``w = −M⁻¹(fv z + fc (sgn q̇ − sgn q̇d))``: a damping of z by the plant itself (zero at z = 0),
not a loop the controller closes through the measured q̇ (docs/tuning.md, "Joints dominated by
their friction"). The Coulomb part takes the sign of q̇d, the reference's, not of q̇r: q̇r's sign
follows the error's while the reference holds still, and ``fc sgn(q̇r)`` chattered ±fc there
(4.6e3 N·m/s on the CENTAURO's sensor mount holding a pose).

:class:`FTC` holds everything :class:`ftnn.controllers.nnftc.NNFTC` shares (validation, the
finite-time part ``τ0`` of eq. 46, the cache of ``M0`` and ``C0 q̇ + G0``); NNFTC subclasses it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numba.core.errors import NumbaError

from ..kernels import law
from ..model.friction import Friction
from ..model.units import coordinate_units
from ..references.trajectories import TrajectoryPoint
from ..validation import per_joint, positive, signal, strict_keywords
from .base import Controller, DiagnosticRows, model_friction
from .finite_time import check_alpha, sat, sig, virtual_control, virtual_control_rate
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
            Remark 7 asks K3 > ‖θ̃ᵀφ‖). Default per joint ``ω² e_s``, the acceleration a
            linear loop at ω leaves as an error e_s, when the friction is fed forward
            (``friction_feedforward``); without the feed-forward ``max(ω² e_s, fc_i/m_i)``: the
            joint's nominal Coulomb friction (the discontinuous part no smooth network can
            learn) if larger — so a light wrist with 1 N·m of friction gets a robust *torque*
            of the order of its friction, not ``m_i · 1 rad/s²``.
        alpha: α in the open interval (0, 1); paper: 0.8 (Remark 2: 0.7 < α < 0.9).
        delta: δ > 0, boundary-layer thickness [rad/s or m/s: the same number in each joint's
            unit] of eq. (25) (FTC, per joint) and eq. (39) (NNFTC, on ‖z_g‖ per unit group);
            the paper's lost "= 0.01" symbol. Default, per unit (the max over the joints of
            that unit only: k3 of a prismatic joint is in m/s², of a revolute one in rad/s²)
            ``max_i k3_i / (ω (1 + fv_i dt / m_i))``: inside the layer the robust term is the
            linear gain ``K3/δ`` on z, at most ``ω (1 + fv_i dt/m_i)`` on joint i — the rule's
            velocity gain ω (``ω dt = 0.1`` per period however large K3 is on a light link),
            raised by the share of a period's command the joint's viscous damping absorbs (a
            joint damped far beyond its inertia answers ``1 + fv dt/m`` times less within a
            period). It saturates from ``|z| = δ`` on: ``ω e_s`` where K3 = ω² e_s, the
            velocity scale at which K2's secant gain is ω too. The damping is the nominal
            model's ``<dynamics>`` value, which a scenario's ``friction`` sets with the plant's.
        lam: λ > 0 of eq. (24) [rad]: below ``|x1i| < λ`` the singular factor ``|x1i|^(α−1)`` is
            frozen. Default 1e-4 rad (see ``Delta``).
        Delta: Δ > 0 of eq. (24) [rad], scalar or (nv,). Default ``Delta = lam = 1e-4``: equal
            values make φ̇ continuous at ``|x1i| = λ`` (the guard just clamps ``|x1i|`` from below
            at λ); the largest derivative gain is then ``k1 α λ^(α−1)`` (252 /s for the paper's
            K1 and α, × 1 ms = 0.25 ≪ 2, stable in discrete time).
        error_scale: e_s > 0 [rad or m: the same number in each joint's unit], the error at
            which the default gains linearise to the bandwidth. Default 1e-3 (rad or m).
        friction_feedforward: Add the nominal model's ``<dynamics>`` friction evaluated on the
            *reference* velocity, ``τ_f = fv q̇r + fc sgn(q̇d)`` with
            ``q̇r = q̇d + φ(x1) = q̇d − K1 Sig(x1)^α`` (so ``q̇ − q̇r = z``), to the torque
            (default True; docs/tuning.md, "Joints dominated by their friction"). It closes no
            loop on the measured q̇: on a joint whose damping makes it a velocity source
            (``fv dt/m ≫ 1``, ``q̇ ≈ (τ − fc sgn q̇)/fv``) it sets ``q̇ ≈ q̇r``, i.e.
            ``ẋ1 = φ(x1)``, the finite-time virtual loop of eq. (10) itself; what the plant's
            friction differs by, ``F0(q̇r) − F(q̇) = −fv z + …``, is left to the plant's own
            damping, the network and K3. With it the Coulomb share leaves K3's default (the
            friction is fed forward, not dominated). False is the paper's law (friction is
            part of ρ, eq. 43), which the paper presets use.

    """

    k1: float | tuple[float, ...] | None = None
    k2: float | tuple[float, ...] | None = None
    k3: float | tuple[float, ...] | None = None
    alpha: float = 0.8
    delta: float | None = None
    lam: float = 1e-4
    Delta: float | tuple[float, ...] = 1e-4
    error_scale: float = ERROR_SCALE
    friction_feedforward: bool = True


def nominal_joint_scales(model: pin.Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(m, fv, fc)``, each (nv,): diag M0 at the neutral configuration [kg·m²] and the model's
    ``<dynamics>`` damping [N·m·s/rad] and friction [N·m] (zero where the URDF gives none).
    """
    data = model.createData()
    inertia = np.diag(pin.crba(model, data, pin.neutral(model))).copy()
    return (inertia, *model_friction(model))


#: The network input coordinates the compiled step reads (see :meth:`FTC._law`).
NO_INPUT, REFERENCE, STATE = 0, 1, 2


class FTC(Controller):
    """Finite-time controller of Theorem 3.1 (eq. 20) on the nominal model, with eq. (25).

    The gains are packed for the compiled step (:mod:`ftnn.kernels.law`) when the controller is
    built: to change one, build a new controller (``make_controller(..., k3=...)``); assigning
    ``k3`` afterwards does not reach the law. :meth:`finite_time_terms` and :meth:`robust_term`
    are the same terms in NumPy, for checks and plots: ``compute()`` does not call them.
    """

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
        self.friction_feedforward = bool(p.friction_feedforward)
        #: the friction fed forward on q̇r, fv and fc (nv,) each (zeros without the feed-forward)
        on = 1.0 if self.friction_feedforward else 0.0
        self.ff_viscous: np.ndarray = on * self.viscous
        self.ff_coulomb: np.ndarray = on * self.coulomb
        #: what this law feeds forward (:meth:`Controller.reference_friction`): the nominal
        #: ``<dynamics>`` with the switch on, a given F0 or not (the law never uses F0)
        self.feedforward = (Friction(viscous=self.ff_viscous, coulomb=self.ff_coulomb)
                            if np.any(self.ff_viscous > 0) or np.any(self.ff_coulomb > 0) else None)
        unfed = self.coulomb - self.ff_coulomb  # the Coulomb friction the law does not feed forward
        k3 = np.maximum(w * w * es, unfed / self.inertia) if p.k3 is None else p.k3
        self.k1 = per_joint("k1", k1, nv, minimum=0.0, strict=True)
        self.k2 = per_joint("k2", k2, nv, minimum=0.0, strict=True)
        self.k3 = per_joint("k3", k3, nv, minimum=0.0, strict=True)
        #: The unit group of each joint (0, 1, … in the order the units are first met): the
        #: robust term's norms and the boundary layer δ are per unit (docs/equations.md,
        #: "Units inside the laws").
        units = coordinate_units(self.dynamics.model)
        self.unit_groups = np.array([list(dict.fromkeys(units)).index(u) for u in units], dtype=int)
        if p.delta is None:  # per unit: the largest of its joints' values, never across units
            ratio = self.k3 / (1.0 + self.viscous * dt / self.inertia)  # the damping per period
            self._delta_joint = np.empty(nv)
            for g in np.unique(self.unit_groups):
                group = self.unit_groups == g
                self._delta_joint[group] = float(np.max(ratio[group])) / w
        else:
            self._delta_joint = np.full(nv, positive("delta", p.delta))
        #: δ [rad/s or m/s]: a float where the joints share one unit, else per joint (nv,)
        self.delta: float | np.ndarray = (float(self._delta_joint[0]) if len(set(units)) <= 1
                                          else self._delta_joint)
        self.lam = positive("lam", p.lam)
        self.Delta = per_joint("Delta", p.Delta, nv, minimum=0.0, strict=True)
        self._delta_is_lam = bool(np.all(self.Delta == self.lam))  # then eq. (24) is a clamp
        self._neg_alpha_k1 = -self.alpha * self.k1
        self._model = self.dynamics.model
        self._pack(law.SAT)
        self._neutral = pin.neutral(self._model)
        self._no_work, self._no_net = np.zeros((1, nv)), np.zeros((1, 1))

    def reset(self) -> None:
        """Forget the last step (FTC itself has no adaptive state)."""
        #: The last step's rows (ftnn.kernels.law), written in place by every step
        self._out = np.zeros((law.OUT_ROWS, self.nv))
        self._stepped = False
        self._theta_norm = 0.0

    # -- shared by FTC and NNFTC -------------------------------------------------------------------

    def _pack(self, robust: int, network: int = law.NO_NETWORK, source: int = law.GIVEN) -> None:
        """The packed gains and constants of :func:`ftnn.kernels.law.law` (see that module)."""
        nv = self.nv
        gains = np.empty((law.GAIN_ROWS, nv))
        gains[law.K1], gains[law.K2], gains[law.NEG_ALPHA_K1] = self.k1, self.k2, self._neg_alpha_k1
        gains[law.DELTA_GUARD], gains[law.K3] = self.Delta, self.k3
        gains[law.GAMMA], gains[law.WINDUP_LIMIT] = 0.0, np.inf
        gains[law.DELTA], gains[law.UNIT] = self._delta_joint, self.unit_groups
        gains[law.FF_V], gains[law.FF_C] = self.ff_viscous, self.ff_coulomb
        consts = np.zeros(law.N_CONSTS)
        consts[law.ALPHA], consts[law.LAM] = self.alpha, self.lam
        consts[law.DELTA_IS_LAM] = float(self._delta_is_lam)
        consts[law.ROBUST], consts[law.NETWORK], consts[law.INPUT] = robust, network, source
        self._gains, self._consts = gains, consts
        self._zeros = np.zeros(nv)

    def _signals(self, q: Any, v: Any, ref: TrajectoryPoint,
                 ) -> tuple[np.ndarray, np.ndarray, TrajectoryPoint]:
        """``compute()``'s inputs as float arrays: q, ref.q (nq,) and v, ref.v, ref.a (nv,), a
        scalar broadcast; a wrong shape is a DimensionError naming the argument.
        """
        nq, nv = self._model.nq, self.nv
        return signal("q", q, nq), signal("v", v, nv), TrajectoryPoint(
            signal("ref.q", ref.q, nq), signal("ref.v", ref.v, nv), signal("ref.a", ref.a, nv))

    def _law(self, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint, source: int, work: np.ndarray,
             net: np.ndarray, node_factor: np.ndarray, dt: float, keep: float) -> np.ndarray:
        """τ of eqs. (20)/(46) (nv,), by :func:`ftnn.kernels.law.law` after Pinocchio's two calls
        (``M0 = crba``, symmetrised; ``C0 q̇ + G0 = nonLinearEffects``); keeps the step's rows.

        ``source``: the network's input coordinates, :data:`REFERENCE` (q_d, q̇_d),
        :data:`STATE` (q, q̇) or :data:`NO_INPUT` (none, or the error [e; ė] the kernel forms).
        Inputs that are not float arrays of the model's shapes (lists, scalars) make Pinocchio or
        the kernel refuse them before anything is computed or adapted; they are then converted
        (:meth:`_signals`, which names a wrong shape) and the step is taken once more.
        """
        try:
            return self._compiled_step(q, v, ref, source, work, net, node_factor, dt, keep)
        except (TypeError, ValueError, NumbaError):
            q, v, ref = self._signals(q, v, ref)
            return self._compiled_step(q, v, ref, source, work, net, node_factor, dt, keep)

    def _compiled_step(self, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint, source: int,
                       work: np.ndarray, net: np.ndarray, node_factor: np.ndarray, dt: float,
                       keep: float) -> np.ndarray:
        """:meth:`_law` on inputs taken as they are (e = qa − qb: subtracted in the kernel
        where nq = nv, else ``configuration_error`` and 0).
        """
        dyn, model = self.dynamics, self._model
        M0, h0 = dyn.mass_matrix(q), dyn.nonlinear_effects(q, v)
        if self._vector_space:
            qa, qb = q, ref.q
        else:
            qa, qb = self.configuration_error(q, ref.q), self._zeros
        if source == REFERENCE:
            xq, xv = ref.q, ref.v
        elif source == STATE:
            xq, xv = q, v
        else:
            xq = xv = self._zeros
        if source != NO_INPUT and not self._vector_space:
            xq = pin.difference(model, self._neutral, xq)
        out = self._out
        self._theta_norm = law.law(qa, qb, v, ref.v, ref.a, M0, h0, xq, xv, work, self._gains,
                                   self._consts, net, node_factor, dt, keep, out)
        self._stepped = True
        return out[law.TAU].copy()  # the caller's to keep: the rows are the next step's

    def finite_time_terms(self, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint,
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The finite-time part of eqs. (20)/(46) at one instant, in NumPy (what the compiled step
        computes, for checks and plots; the controller itself does not call it).

        Returns:
            ``(e, de, z, a0)``: ``x1 = e = q ⊖ q_d`` (nv,), ``x2 = ė`` (nv,), ``z`` of eq. (10)
            and ``a0 = q̈d − x1 − K2 Sig(z)^α + φ̇(x1)`` so that ``τ0 = M0 a0 + C0 q̇ + G0``.

        """
        e, de = self.tracking_error(q, v, ref)
        z = de - virtual_control(e, self.k1, self.alpha)
        dphi = virtual_control_rate(e, de, self.k1, self.alpha, self.lam, self.Delta)
        return e, de, z, ref.a - e - self.k2 * sig(z, self.alpha) + dphi

    def friction_term(self, e: np.ndarray, vd: np.ndarray) -> np.ndarray:
        """The friction feed-forward ``τ_f = fv q̇r + fc sgn(q̇d)`` [N·m] (nv,) on the reference
        velocity ``q̇r = q̇d + φ(x1)`` (``e = x1``, ``vd = q̇d``; zeros without the feed-forward), in
        NumPy (what the compiled step adds to τ).
        """
        return self.reference_friction(vd + virtual_control(e, self.k1, self.alpha), vd)

    def gains(self) -> dict[str, np.ndarray | float]:
        """The effective gains: ``k1``, ``k2``, ``k3`` (each (nv,)), ``alpha``, ``delta`` (a
        float, or (nv,) on a robot mixing units: each joint's unit's value).
        """
        return {"k1": self.k1, "k2": self.k2, "k3": self.k3, "alpha": self.alpha,
                "delta": self.delta}

    def robust_term(self, z: np.ndarray) -> np.ndarray:
        """``−K3 sat(z/δ)`` of eqs. (20)/(25), per joint [rad/s²] (NumPy, as :meth:`finite_time_terms`)."""
        return -self.k3 * sat(z, self._delta_joint)

    def _diagnostics(self) -> dict[str, Any]:
        """z, tau0, tau2 and a_cmd of the last compute() (copies of its rows, which the next
        step overwrites).

        ``a_cmd = M0⁻¹(τ − C0 q̇ − G0)`` exactly (τ − h0 = M0 a_cmd, so no solve): the simulation
        logs the lumped uncertainty of eq. (45) as ``w = q̈ − a_cmd`` from the plant's q̈ (with
        saturation, the clipped part counts as w).
        """
        out = self._out
        return {"z": out[law.Z].copy(), "tau0": out[law.TAU0].copy(),
                "tau2": out[law.TAU2].copy(), "a_cmd": out[law.A_CMD].copy(),
                "tau_f": out[law.TAUF].copy()}

    def diagnostic_rows(self) -> DiagnosticRows | None:
        """The step's rows of :func:`ftnn.kernels.law.law` ((OUT_ROWS, nv), written in place);
        each diagnostic is one of them (NNFTC's ``theta_norm``: entry 0 of row NORM).
        """
        names = {"z": law.Z, "tau0": law.TAU0, "tau2": law.TAU2, "a_cmd": law.A_CMD,
                 "tau_f": law.TAUF}
        return self._out, {name: (i,) for name, i in names.items()}

    # -- FTC ---------------------------------------------------------------------------------------

    def compute(self, t: float, q: np.ndarray, v: np.ndarray, ref: TrajectoryPoint) -> np.ndarray:
        """τ = M0 (q̈d − x1 − K2 Sig(z)^α + φ̇ − K3 sat(z/δ)) + C0 q̇ + G0 + τ_f, shape (nv,)."""
        return self._law(q, v, ref, NO_INPUT, self._no_work, self._no_net, self._zeros, 0.0, 1.0)

    def diagnostics(self) -> dict[str, Any]:
        """``z``, ``tau0``, ``tau2`` and ``a_cmd``, each (nv,) (see :meth:`_diagnostics`)."""
        return self._diagnostics() if self._stepped else {}
