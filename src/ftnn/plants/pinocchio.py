"""The true plant: exact rigid-body model + joint friction + external disturbance (+ saturation).

Equation of motion (eq. 40 with friction): ``M(q) q̈ + C(q, q̇) q̇ + G(q) + f(q̇) + τd(t) = sat(τ)``,
``f(q̇) = fv q̇ + fc sgn(q̇)``.

Integration, one physics step of length h (a Lie splitting of the non-stiff and the stiff parts):

1. Classic RK4 of the dynamics with the *non-stiff* viscous friction (ABA with
   ``sat(τ) − τd(t) − Fe v`` at each stage), configurations propagated by ``pin.integrate``
   (continuous joints, nq ≠ nv), giving ``v*``. A joint's viscous friction is non-stiff, and
   integrated here to RK4's fourth order, where ``h fv_j (M⁻¹)_jj ≤ STIFF`` (0.5) at the
   model's neutral configuration (a margin of 5 to RK4's 2.8 on the negative real axis), and
   where the explicit joints together keep ``h λmax(M⁻¹ Fe) ≤ STIFF_MODE`` (1.4) at the neutral
   configuration, the limits' centre and a few seeded configurations (:func:`stiff_joints`):
   joints coupled by M share modes, and M⁻¹ varies with q (decided once per step length).
2. The stiff viscous friction ``Fi`` (the other joints: xarm7's wrist, ``fv/M ≈ 1.5e4 /s``,
   which explicit RK4 at 1 ms cannot integrate) and Coulomb friction, implicitly (backward
   Euler, as in Moreau/Stewart–Trinkle time stepping): ``M (v⁺ − v*) = −h (Fi v⁺ + λ)`` with
   ``|λ_i| ≤ fc_i`` and ``λ_i = fc_i sgn(v⁺_i)`` wherever ``v⁺_i ≠ 0``. With ``K = M + h Fi``
   this is the box problem ``v⁺ = K⁻¹M v* − h K⁻¹ λ`` of :func:`solve_coulomb_box`, solved
   exactly by an active-set method. A joint whose load stays under its Coulomb level ends the
   step at exactly ``v = 0`` (it sticks: no chatter, no creep); a sliding joint feels
   ``fv v + fc sgn(v)``. Implicit damping stays stable however stiff the URDF's damping is;
   its price is first order in h, paid only by the stiff joints and by Coulomb friction.
   A sliding joint's position gets the matching correction ``½ h Δv`` (exact for a force
   constant over the step); a stuck joint moves by ``½ h v`` (its velocity ramps to 0), so at
   rest it stays put. Without stiff joints and Coulomb friction there is no step 2.

3. *Friction acting within a step* (the friction prediction). Where a joint with Coulomb
   friction has friction faster than the step — one step of free flight under its Coulomb
   torque, ``½ h² fc_j (M⁻¹)_jj``, exceeds :data:`FLIGHT` (1e-4 rad or m, a hundredth of the
   1e-2 rad a controller is judged at) at some configuration of :func:`split_configurations`
   (:meth:`PinocchioPlant.free_flight`), or its viscous friction is stiff (step 2's rule) —
   decided once per step length (:meth:`PinocchioPlant.predicts_friction`), the stages of step 1
   are not free. At the start of the step one backward-Euler velocity step of the applied
   torque, the bias forces at the current velocity and the friction (step 2's box problem at
   ``v* = v + h a1``, ``a1`` the free acceleration at (q, v): a Moreau/Stewart–Trinkle step)
   predicts the step's friction torque ``f = Fi v⁺ + λ``, which every RK4 stage then feels as a
   constant input (the first stage's acceleration with it is ``(v⁺ − v)/h``: no further ABA).
   Step 2 then solves for the whole friction of the step with the prediction taken back, ``M (v⁺
   − v*) = −h (Fi v⁺ + λ − f)``, with the K⁻¹ of the step's start (still one ``computeMinverse``
   per step). Without the prediction the stages of an Allegro finger (``fc`` 5..12 N·m on
   1e-5..1e-3 kg·m²: ``½ h² fc/m`` ≈ 1 rad at 1 ms) reach velocities ``h fc/m`` ≈ 1e3 rad/s,
   where the coupled finger's Coriolis terms and M(q) are far from the step's, and step 2's
   linear correction cannot undo that. Pushed 0.3 N·m past each joint's Coulomb level for 20 ms
   from rest (its friction's time constant M/fv is ~1e-5 s, so it slides at ``v = 0.3/fv``), the
   finger's largest error against that quasi-static motion was 0.61 rad at 1 ms and 2e-3 to 7e-3
   from 0.1 ms to 5 µs; with the prediction it is 9e-5 rad at 1 ms and 4e-5 rad from 0.1 ms down,
   and closed-loop NNFTC and FTC, which diverged at 0.07 s, track. The stiff-viscous half of the
   rule keeps the prediction on below ~10 µs, where the Allegro's flight falls under FLIGHT (at
   0.1 µs, under both halves, the unpredicted step still misses by 6e-4 rad). The prediction is
   first order, like step 2; outside the rule (the paper's two-link arm: a flight of 3e-5 rad at
   1 ms, no stiff joint) the step is steps 1 and 2 above, bit for bit.

Measured (1 ms against a 1e-5 s reference, fv = 0.5, closed-loop NNFTC over 2 s): the largest
joint error fell from 2.8e-4 rad (two-link arm) and 2.0e-4 rad (Panda) with every joint's
viscous friction in step 2 to 5.7e-8 and 4.0e-9 rad with it in the RK4 stages (README,
"Modelling choices"). A Strang splitting (half friction steps around RK4) would be second order with
the same stability; the stage form is fourth order at no extra Pinocchio call.

This avoids the classic failures of ``sgn(v)`` (chatter at 1 ms), of a narrow ``tanh`` (stiff,
and a stuck joint creeps under load) and of explicit stiff damping (blow-up).

Where every joint is revolute or prismatic (``Plant.vector_space``) the arithmetic between
Pinocchio's calls (four ``aba``, one ``computeMinverse`` of the damped model) is compiled
(:mod:`ftnn.kernels.plant`; the prediction: :func:`ftnn.kernels.plant.rk4_predict`); other
models step with :func:`rk4` and ``pin.integrate`` and the same compiled friction step.
:func:`solve_coulomb_box` is the compiled box solver.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..errors import DimensionError
from ..kernels import plant as kernels
from ..kernels.plant import solve_coulomb_box
from ..model.dynamics import Dynamics
from ..model.friction import Friction
from ..model.joint_space import JointSpace
from ..validation import no_zero_limits, per_joint, signal, strict_keywords
from .base import BatchPlant, Instant, Plant
from .disturbances import Disturbance, NoDisturbance, SinusoidalDisturbance, stack
from .limits_check import POSITION_LIMITS, Bounds, PositionLimits, check_position_limits

__all__ = ["FLIGHT", "POSITION_LIMITS", "STIFF", "STIFF_MODE", "PinocchioBatch", "PinocchioPlant",
           "aba_in_parallel", "rk4", "solve_coulomb_box", "split_configurations", "stiff_joints"]

#: A joint's viscous friction is integrated explicitly (in the RK4 stages) where
#: ``h fv_j (M⁻¹)_jj`` at the neutral configuration is at most this, else implicitly.
STIFF = 0.5
#: ... and where the explicit joints' damping modes, ``h λmax(M⁻¹ Fe)``, stay at most this at
#: every configuration of :func:`split_configurations` (half RK4's 2.8 on the real axis: a
#: margin of 2 for the configurations between them).
STIFF_MODE = 1.4

#: A plant predicts its friction at each step's start and holds it in the RK4 stages
#: (:func:`ftnn.kernels.plant.predict_friction`) where one step of free flight under a joint's
#: Coulomb torque, ``½ h² fc_j (M⁻¹)_jj``, exceeds this [rad or m] at some configuration of
#: :func:`split_configurations` (a hundredth of the 1e-2 rad a controller's tracking is judged
#: at), or where a joint with Coulomb friction has stiff viscous friction (module docstring).
FLIGHT = 1e-4

#: Threads of :meth:`Plant.accelerations`' ``abaInParallel``: one. On the 2-core machine two are
#: ~1.4x faster (3.2 against 4.4 µs per Panda state) when one process runs it, but ~1.6x slower
#: (7.5 against 4.5 µs) when two processes run it at once, as sweep workers do.
ACCELERATION_THREADS = 1


#: Configurations, besides the neutral one and the limits' centre, at which :func:`stiff_joints`
#: is checked (seeded, so a plant's split is the same on every run).
SPLIT_SAMPLES, SPLIT_SEED = 8, 0


def split_configurations(model: pin.Model) -> list[np.ndarray]:
    """Where the stiffness split is decided, each (nq,): the neutral configuration, the centre of
    the joint limits and :data:`SPLIT_SAMPLES` seeded configurations within them (±π where a
    joint is unbounded). M⁻¹ varies with q: iCub's explicit joints have ``h λmax = 0.31`` at the
    neutral configuration and 6.3 at the centre of its limits, past RK4's 2.8.
    """
    lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    bounded = np.isfinite(lo) & np.isfinite(hi)
    for joint in model.joints[1:]:  # a continuous joint's (cos, sin) has ±1.01 "limits"
        if joint.nq != joint.nv:
            bounded[joint.idx_q:joint.idx_q + joint.nq] = False
    neutral = pin.neutral(model)
    centre = np.where(bounded, 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0)),
                      neutral)  # (no −inf + inf where a joint is unbounded)
    rng = np.random.default_rng(SPLIT_SEED)
    out = [neutral, centre]
    for _ in range(SPLIT_SAMPLES):
        q = pin.integrate(model, neutral, rng.uniform(-np.pi, np.pi, model.nv))
        out.append(np.where(bounded, np.clip(q, lo, hi), q))
    return out


def stiff_joints(m_inv: np.ndarray, fv: np.ndarray, h: float, stiff: np.ndarray) -> np.ndarray:
    """``stiff`` (nv,) bool, the joints whose viscous friction the step integrates implicitly,
    grown until the explicit ones are stable at one configuration.

    ``m_inv``: M⁻¹ (nv, nv) [1/(kg·m²)] there; ``fv`` (nv,) [N·m·s/rad]; ``h`` [s]. The RK4
    stages see the damping Jacobian ``−M⁻¹ Fe`` (``Fe``: the explicit joints' fv), whose
    eigenvalues are those of the symmetric ``√Fe M⁻¹ √Fe``. While ``h λmax(√Fe M⁻¹ √Fe)`` exceeds
    :data:`STIFF_MODE`, the explicit joint with the largest share of that mode becomes implicit.
    Joints each mild on the diagonal may share one stiff mode when M couples them, and M⁻¹ varies
    with q: iCub's arms (``fv = 1`` on every joint) have ``h λmax = 0.31`` at the neutral
    configuration and 6.3 at the centre of their limits, at 1 ms.
    """
    stiff = stiff.copy()
    while True:
        explicit = np.flatnonzero(~stiff & (fv > 0))
        if explicit.size == 0:
            return stiff
        root = np.sqrt(fv[explicit])
        values, vectors = np.linalg.eigh(h * root[:, None] * m_inv[np.ix_(explicit, explicit)]
                                         * root[None, :])
        if values[-1] <= STIFF_MODE:
            return stiff
        stiff[explicit[np.argmax(vectors[:, -1] ** 2)]] = True


class _Split(NamedTuple):
    """The friction treatment at one step length h [s] (:meth:`PinocchioPlant.viscous_split`)."""

    h: float
    explicit: np.ndarray  # fv of the non-stiff joints (RK4 stages), else 0 (nv,)
    implicit: np.ndarray  # fv of the stiff joints (backward Euler), else 0 (nv,)
    damped: pin.Model  # K = M + h Fi: the armature raised by h · implicit
    data: pin.Data
    step: bool  # an implicit step is taken (stiff joints or Coulomb friction)
    predict: bool  # the friction is predicted at the step's start and held in the stages
    forward: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]  # RK4's q̈(q, v, u)


@strict_keywords
class PinocchioPlant(Plant):
    """ftnn's own true plant of a robot on Pinocchio's algorithms, advanced by fixed steps.

    Args:
        model: The exact Pinocchio model (never shown to the controller).
        friction: Joint friction; default none.
        disturbance: External torque τd(t), shape (nv,), sign as in eq. (40); default none.
        effort_limit: If given, torques are clipped to ±effort_limit (shape (nv,) or scalar) [N·m];
            0 means no limit (a URDF's effort 0: not given).
        joint_names: Names for messages; default the model's joint names.
        position_limits: What a joint at its URDF position limit meets (:data:`POSITION_LIMITS`):
            ``"warn"`` (default) nothing, and :func:`ftnn.simulate` warns after the run with
            the joints that passed a limit; ``"stop"`` the hard stop below; ``"off"`` nothing,
            no warning.

    **The hard stop** (``position_limits="stop"``): after each physics step, a bounded joint
    beyond its range is put back on the limit; if a joint on a limit moves into it, the joints
    on their limits receive the impulses of their constraints through the mass matrix,
    ``Δv = −M(q)⁻¹ Jᵀ λ`` (J selects them, λ ≥ 0 from the small complementarity problem of a
    perfectly plastic impact, :func:`ftnn.kernels.plant.stop_impulse`): each ends with no
    velocity into its limit, a velocity away from it is kept (no bounce), and the other joints
    respond as the stop's reaction makes them. The kinetic energy ``½ vᵀ M v`` changes by
    ``−½ λᵀ J M⁻¹ Jᵀ λ ≤ 0``: the stop never adds energy. The joint stays on the limit while
    the dynamics push it outwards and leaves as soon as its acceleration points back inside
    (nothing holds it there but the next step's impulse), so the power the actuator puts into
    a joint held on its limit is absorbed by the stop. The stop's reaction is not in the log's
    friction or q̈ (:meth:`accelerations` gives the free acceleration of a joint held on a
    limit). M⁻¹ (Pinocchio's ``computeMinverse``) is computed only at a step with an impact.
    Continuous joints are unbounded.

    Friction and disturbance are fixed at construction (the step keeps values derived from
    them, and a scratch array: a plant steps one state at a time, like its ``pin.Data``).
    Where the joint space is a vector space (every joint revolute or prismatic) configurations
    are advanced with ``q + dq``, in compiled code.

    """

    name = "pinocchio"

    def __init__(
        self,
        model: pin.Model,
        friction: Friction | None = None,
        disturbance: Disturbance | None = None,
        effort_limit: np.ndarray | float | None = None,
        joint_names: tuple[str, ...] | None = None,
        position_limits: PositionLimits = "warn",
    ) -> None:
        self.dynamics = Dynamics(model)
        self.model = model
        self.joint_space = JointSpace(model)
        self._vector_space = self.joint_space.vector_space  # the compiled step's case
        nv = model.nv
        self.friction = friction if friction is not None else Friction.create(nv)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(nv)
        if self.friction.nv != nv:
            raise DimensionError(f"friction has {self.friction.nv} joints, the model has {nv}")
        if self.disturbance.nv != nv:
            raise DimensionError(f"disturbance has {self.disturbance.nv} joints, the model has {nv}")
        # a limit of 0 is a URDF's "not given" (as ftnn.plants.effort reads it): that joint is not clipped
        self.effort_limit = (
            None if effort_limit is None
            else no_zero_limits(per_joint("effort_limit", effort_limit, nv, minimum=0.0))
        )
        self.joint_names = joint_names or tuple(list(model.names)[1:])
        self._fv = np.array(self.friction.viscous)
        self._fc = np.array(self.friction.coulomb)
        self._coulomb = self.friction.has_coulomb
        self._has_coulomb = self._fc > 0
        self._held = np.zeros(nv)  # no friction held in the stages (read only)
        self._held.setflags(write=False)
        self._split: _Split | None = None  # the friction treatment at the last step length
        self._m_inv_samples: list[np.ndarray] | None = None  # M⁻¹ at split_configurations
        self._pool: tuple[int, pin.ModelPool] | None = None  # accelerations(): threads, pool
        self._disturbed = not isinstance(self.disturbance, NoDisturbance)
        # RK4's forward dynamics (pin.aba returns a fresh array)
        self._aba = partial(pin.aba, model, self.dynamics.data)
        # The vector-space step's stages, one row each (ftnn.kernels.plant; no state is kept
        # there from one step to the next), and views of the rows that go to pin.aba.
        self._work = np.zeros((kernels.ROWS, nv))
        self._work[kernels.FC], self._work[kernels.HAS] = self._fc, self._has_coulomb
        self._zeros3 = np.zeros((3, nv))  # τd of an undisturbed step
        self._zeros3.setflags(write=False)
        self._v_shape = (nv,)
        self._state_shape = (2, nv)  # (q⁺, v⁺) of a vector-space step
        w = self._work
        self._stage_inputs = ((w[kernels.Q2], w[kernels.V2], w[kernels.U2]),
                              (w[kernels.Q3], w[kernels.V3], w[kernels.U3]),
                              (w[kernels.Q4], w[kernels.V4], w[kernels.U4]))
        self._u0, self._q_new = w[kernels.U0], w[kernels.QN]
        self._data = self.dynamics.data
        self._tau_d_at = self.disturbance.at_times  # τd at the step's three instants …
        self._times = np.empty(3)  # … t, t + h/2, t + h (a scratch array)
        # a sine τd on a vector-space model: computed inside the step's first kernel
        sine = self.disturbance
        self._sine = ((sine.amplitude, float(sine.omega), np.asarray(sine.phase, float))
                      if type(sine) is SinusoidalDisturbance else None)
        self.position_limits = check_position_limits(position_limits)
        self._stop = _stops(model) if position_limits == "stop" else None

    def accelerations(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                      threads: int = ACCELERATION_THREADS) -> Instant:
        """What the plant feels at N instants at once (a whole log; row i at ``(t[i], q[i],
        v[i], tau[i])``, independently of the other rows). Sliding joints feel ``fv v + fc
        sgn(v)``; a joint at rest (v = 0) sticks while its load stays within ``fc`` (the box
        problem of the step, at the acceleration level), so a stuck joint has q̈ = 0 and its
        friction is whatever holds it.

        One ``pin.abaInParallel`` over the batch (a ``pin.ModelPool`` of the model, made on
        the first call, with ``threads`` threads), τd from one ``disturbance.at_times(t)``;
        then, for the rows where a joint with Coulomb friction is at rest (v = 0 exactly), the
        sticking box problem of that row (``a = M⁻¹``).

        Args:
            t: Instants (N,) [s].
            q: Configurations (N, nq).
            v: Velocities (N, nv) [rad/s].
            tau: Applied torques (N, nv) [N·m] (after saturation).
            threads: Threads of ``abaInParallel``.

        Returns:
            ``Instant(a, friction, disturbance)`` of fresh (N, nv) arrays: q̈ [rad/s²], the
            friction torque and τd [N·m].

        """
        t = np.asarray(t, dtype=float)
        q, v, tau = (np.ascontiguousarray(x, dtype=float) for x in (q, v, tau))
        n, nq, nv = t.shape[0], self.nq, self.nv
        if t.shape != (n,) or q.shape != (n, nq) or v.shape != (n, nv) or tau.shape != (n, nv):
            raise DimensionError(f"accelerations needs t (N,), q (N, {nq}), v and tau (N, {nv}); "
                                 f"got {t.shape}, {q.shape}, {v.shape}, {tau.shape}")
        fc = self._fc
        friction = self._fv * v + fc * np.sign(v)
        disturbance = (np.array(self.disturbance.at_times(t), dtype=float) if self._disturbed
                       else np.zeros((n, nv)))
        if n == 0:
            return Instant(np.zeros((0, nv)), friction, disturbance)
        if self._pool is None or self._pool[0] != threads:
            self._pool = (threads, pin.ModelPool(self.model, threads))
        u = tau - friction - disturbance
        a = aba_in_parallel(threads, self._pool[1], q, v, u)
        if self._coulomb:
            at_rest_rows = (v == 0.0) & self._has_coulomb
            for i in np.flatnonzero(at_rest_rows.any(axis=1)):  # a joint at rest: it may stick
                at_rest = at_rest_rows[i]
                minv = self.dynamics.mass_matrix_inverse(q[i])
                lam, a[i], _ = solve_coulomb_box(minv, a[i], np.where(at_rest, fc, 0.0), at_rest)
                friction[i] += lam
        return Instant(a, friction, disturbance)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """Advance one physics step of length ``h`` [s] under constant applied torque ``tau``.

        Returns:
            (q, v) after the step, shapes (nq,) and (nv,) (fresh arrays; for a vector-space
            model the two rows of one (2, nv) array).

        """
        if not (type(tau) is np.ndarray and tau.shape == self._v_shape):
            tau = signal("tau", tau, self.nv)
        split = self._split
        if split is None or split.h != h:
            split = self._split_at(h)
        sine = self._sine if self._vector_space else None
        if sine is not None:  # τd inside rk4_load_sine, below
            d = self._zeros3
        elif self._disturbed:  # τd at the three distinct RK4 times (both midpoints share one)
            times = self._times
            times[0], times[1], times[2] = t, t + 0.5 * h, t + h
            d = self._tau_d_at(times)
        else:
            d = self._zeros3
        if not self._vector_space:
            q_new, v_new = self._step_manifold(split, q, v, tau - d[0], tau - d[1], tau - d[2])
            if self._stop is not None:
                self._hard_stop(q_new, v_new, self._stop)
            return q_new, v_new
        # The vector-space step: the RK4 combinations and the friction step compiled
        # (ftnn.kernels.plant), the same arithmetic as rk4() and _step_manifold.
        w, model, data, aba, stage = self._work, self.model, self._data, pin.aba, kernels.rk4_stage
        if sine is None:
            kernels.rk4_load(w, q, v, tau, d)
        else:
            kernels.rk4_load_sine(w, q, v, tau, sine[0], sine[1], sine[2], t, h)
        a1 = aba(model, data, q, v, self._u0)
        if split.predict:  # the step's friction predicted and held in the stages
            k_inv = pin.computeMinverse(split.damped, split.data, q)
            kernels.rk4_predict(w, a1, k_inv, h, self._coulomb)
        stage(w, a1, 1, h)
        (q2, v2, u2), (q3, v3, u3), (q4, v4, u4) = self._stage_inputs
        stage(w, aba(model, data, q2, v2, u2), 2, h)
        stage(w, aba(model, data, q3, v3, u3), 3, h)  # also q_new (row QN)
        a4 = aba(model, data, q4, v4, u4)
        x = np.empty(self._state_shape)  # fresh: the caller keeps the rows it is given
        if split.step:
            if not split.predict:
                k_inv = pin.computeMinverse(split.damped, split.data, self._q_new)
            kernels.rk4_final(w, a4, k_inv, h, True, self._coulomb, x)
        else:
            kernels.rk4_final(w, a4, w, h, False, False, x)
        q_new, v_new = x[0], x[1]
        if self._stop is not None:
            self._hard_stop(q_new, v_new, self._stop)
        return q_new, v_new

    def _hard_stop(self, q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> None:
        """The hard stop on a step's end state, in place: joints back on their limits, then,
        if one moves into its limit, the impulse through M(q)⁻¹ (class docstring).
        """
        if kernels.hard_stop(q, v, stop):
            kernels.stop_impulse(pin.computeMinverse(self.model, self._data, q), q, v, stop)

    def _step_manifold(self, split: _Split, q: np.ndarray, v: np.ndarray, u0: np.ndarray,
                       u_mid: np.ndarray, u1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`step` of any model (continuous joints, free flyers: nq ≠ nv), ``u = τ − τd``
        at t, t + h/2 and t + h: :func:`rk4` with ``pin.integrate``, then the friction step.
        """
        model, h = self.model, split.h
        integrate = partial(pin.integrate, model)
        held, a1 = self._held, None
        if split.predict:  # the step's friction predicted and held in the stages
            k_inv = pin.computeMinverse(split.damped, split.data, q)
            a1, held = split.forward(q, v, u0), np.empty(self.nv)
            kernels.predict_friction(k_inv, v, a1, split.implicit, self._fc, self._has_coulomb,
                                     h, self._coulomb, held)
            u_mid, u1 = u_mid - held, u1 - held
        q_new, v_new = rk4(split.forward, integrate, q, v, u0, u_mid, u1, h, a1)
        if not split.step:
            return q_new, v_new
        if not split.predict:
            k_inv = pin.computeMinverse(split.damped, split.data, q_new)
        # Sliding joints: RK4 displacement + ½ h Δv. Stuck joints: velocity ramps from v to 0
        # over the step, so they move by exactly ½ h v (zero for a joint already at rest).
        dq, v_plus = kernels.friction_correction(
            k_inv, v, v_new, pin.difference(model, q, q_new), split.implicit, self._fc,
            self._has_coulomb, h, self._coulomb, held)
        return integrate(q, dq), v_plus

    def viscous_split(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The viscous coefficients (nv,) [N·m·s/rad] integrated explicitly (in the RK4 stages)
        and implicitly (backward Euler) at step length ``h`` [s]: each joint's fv is in one of
        them (the other is 0), implicit where ``h fv_j (M⁻¹)_jj > STIFF`` at the neutral
        configuration (module docstring). Fresh arrays.
        """
        split = self._split if self._split is not None and self._split.h == h else self._split_at(h)
        return split.explicit.copy(), split.implicit.copy()

    def predicts_friction(self, h: float) -> bool:
        """Whether a step of length ``h`` [s] predicts its friction and holds it in the RK4
        stages (module docstring, step 3).
        """
        split = self._split if self._split is not None and self._split.h == h else self._split_at(h)
        return split.predict

    def free_flight(self, h: float) -> float:
        """The largest displacement [rad or m] one step of length ``h`` [s] of free flight under
        a joint's Coulomb torque makes, ``max_j ½ h² fc_j (M⁻¹)_jj`` over the configurations
        of :func:`split_configurations` (0 without Coulomb friction). Above :data:`FLIGHT` the
        plant predicts its friction (module docstring).
        """
        if not self._coulomb:
            return 0.0
        diag = np.max([np.diagonal(m_inv) for m_inv in self._sampled_m_inv()], axis=0)
        return float(np.max(0.5 * h * h * self._fc * diag))

    def _sampled_m_inv(self) -> list[np.ndarray]:
        """M⁻¹ (nv, nv) at each configuration of :func:`split_configurations` (computed once:
        the stiffness split and the free flight read the same ones).
        """
        if self._m_inv_samples is None:
            dyn = self.dynamics
            self._m_inv_samples = [dyn.mass_matrix_inverse(q)
                                   for q in split_configurations(self.model)]
        return self._m_inv_samples

    def _split_at(self, h: float) -> _Split:
        """The friction treatment at step length ``h`` (kept until the step length changes)."""
        fv = self._fv
        if np.any(fv > 0):
            samples = self._sampled_m_inv()  # samples[0]: the neutral configuration
            stiff = h * fv * np.diagonal(samples[0]) > STIFF
            for m_inv in samples:
                stiff = stiff_joints(m_inv, fv, h, stiff)
        else:
            stiff = np.zeros(fv.shape, dtype=bool)
        implicit, explicit = np.where(stiff, fv, 0.0), np.where(stiff, 0.0, fv)
        damped = pin.Model(self.model)  # armature adds to M's diagonal: computeMinverse → K⁻¹
        damped.armature = np.array(self.model.armature) + h * implicit
        self._work[kernels.FV], self._work[kernels.FE] = implicit, explicit
        aba = self._aba

        def damped_aba(q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
            return aba(q, v, u - explicit * v)

        forward: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = (
            damped_aba if np.any(explicit > 0) else aba)
        # a joint with Coulomb friction whose friction acts within a step: its viscous friction
        # is stiff, or its free flight under fc over one step passes FLIGHT
        predict = self._coulomb and (bool((stiff & self._has_coulomb).any())
                                     or self.free_flight(h) > FLIGHT)
        self._work[kernels.FP] = 0.0
        self._split = _Split(h, explicit, implicit, damped, damped.createData(),
                             self._coulomb or bool(stiff.any()), predict, forward)
        return self._split

    @classmethod
    def batch(cls, plants: Sequence[Plant]) -> BatchPlant:
        """:class:`PinocchioBatch` where the runs share one vector-space model (else stacked)."""
        first = plants[0]
        if (first.vector_space and all(isinstance(p, PinocchioPlant) for p in plants)
                and all(p.model == first.model for p in plants)  # type: ignore[attr-defined]
                and len({p.position_limits for p in plants}) == 1):  # type: ignore[attr-defined]
            return PinocchioBatch(plants)  # type: ignore[arg-type]
        return super().batch(plants)


@strict_keywords
class PinocchioBatch(BatchPlant):
    """B runs of one robot's :class:`PinocchioPlant` (one vector-space model; friction,
    disturbance and limits may differ per run), states (B, nv).

    Each RK4 stage is one ``abaInParallel`` over the batch (a ``ModelPool`` of the model, one
    thread), with the non-stiff viscous friction in its stages; K = M + h Fi (the stiff joints)
    per run from ABA of the damped model on unit torques; the friction
    step is the plant's own compiled one, per run (:func:`ftnn.kernels.plant.friction_rows`).
    Agrees with each run's :meth:`PinocchioPlant.step` to round-off (ABA's columns against
    ``computeMinverse`` sum in another order).
    """

    def __init__(self, plants: Sequence[PinocchioPlant]) -> None:
        self.plants = tuple(plants)
        self._runs = tuple(plants)  # typed as what they are
        model = plants[0].model
        self._model = model
        self._pool = pin.ModelPool(model, 1)
        self._fc = np.stack([p._fc for p in plants])
        self._has = self._fc > 0
        self._coulomb = bool(self._has.any())
        self._h: float | None = None  # the step length of the split below
        self._fe = self._fv = np.zeros((len(plants), model.nv))  # explicit, implicit viscous
        self._friction = False  # an implicit step is taken (stiff joints or Coulomb friction)
        self._predict = np.zeros(len(plants), dtype=bool)  # runs that predict their friction
        self._damped: tuple[float, pin.ModelPool] | None = None  # h, the pool of K
        limits = [p.effort_limit for p in plants]
        self._limit = None if any(x is None for x in limits) else np.stack(limits)  # type: ignore
        self._mixed_limits = self._limit is None and any(x is not None for x in limits)
        self._disturbance = stack([p.disturbance for p in plants])
        self._units: tuple[np.ndarray, list[np.ndarray]] | None = None  # v = 0, unit torques
        self.position_limits = plants[0].position_limits  # one setting (PinocchioPlant.batch)
        self._stop = plants[0]._stop
        self._stop_data = model.createData()  # M⁻¹ of a run whose stop's impulse is due

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Each run's torque clipped to its limits (one NumPy call where every run has some)."""
        if self._mixed_limits:
            return super().saturate(tau)
        limit = self._limit
        return tau if limit is None else np.minimum(np.maximum(tau, -limit), limit)

    def _aba(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        return aba_in_parallel(1, self._pool, q, v, u - self._fe * v)

    def _split_at(self, h: float) -> None:
        """Each run's viscous split at ``h`` (:meth:`PinocchioPlant.viscous_split`)."""
        splits = [p._split if p._split is not None and p._split.h == h else p._split_at(h)
                  for p in self._runs]
        self._fe = np.stack([x.explicit for x in splits])
        self._fv = np.stack([x.implicit for x in splits])
        self._friction = any(x.step for x in splits)
        self._predict = np.array([x.predict for x in splits])
        self._h = h

    @staticmethod
    def _integrate(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq  # a vector-space model

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`PinocchioPlant.step` of every run: (B, nv), (B, nv)."""
        if self._h != h:
            self._split_at(h)
        d = self._disturbance
        u0, u_mid, u1 = tau - d(t), tau - d(t + 0.5 * h), tau - d(t + h)
        held, a1, k_start = np.zeros(q.shape), None, None
        if self._predict.any():  # those runs' friction predicted and held in their stages
            k_start = self._k_inv(q, h)
            a1 = self._aba(q, v, u0)
            for r in np.flatnonzero(self._predict):
                kernels.predict_friction(k_start[r], v[r], a1[r], self._fv[r], self._fc[r],
                                         self._has[r], h, self._coulomb, held[r])
            u_mid, u1 = u_mid - held, u1 - held
        q_new, v_new = rk4(self._aba, self._integrate, q, v, u0, u_mid, u1, h, a1)
        if self._friction:
            if k_start is not None and self._predict.all():
                k_inv = k_start
            else:
                k_inv = self._k_inv(q_new, h)
                if k_start is not None:
                    k_inv[self._predict] = k_start[self._predict]
            out = kernels.friction_rows(k_inv, v, v_new, q_new - q, self._fv, self._fc,
                                        self._has, h, self._coulomb, held)
            q_new, v_new = q + out[:, 0], out[:, 1]
        if self._stop is not None:  # fresh arrays: stopped in place
            stop = self._stop
            for r in np.flatnonzero(kernels.hard_stop_rows(q_new, v_new, stop)):
                minv = pin.computeMinverse(self._model, self._stop_data, q_new[r])
                kernels.stop_impulse(minv, q_new[r], v_new[r], stop)
        return q_new, v_new

    def _k_inv(self, q: np.ndarray, h: float) -> np.ndarray:
        """(M(q) + h Fv)⁻¹ of every run, (B, nv, nv): ABA of the damped model on unit torques."""
        if self._damped is None or self._damped[0] != h:
            if not all(np.array_equal(self._fv[0], fv) for fv in self._fv):
                raise DimensionError("PinocchioBatch: the runs' viscous friction differs")
            damped = pin.Model(self._model)  # K = M + h Fv as armature, no gravity: aba → K⁻¹ τ
            damped.armature = np.array(self._model.armature) + h * self._fv[0]
            damped.gravity = pin.Motion.Zero()
            self._damped = (h, pin.ModelPool(damped, 1))
        pool = self._damped[1]
        batch, nv = q.shape
        if self._units is None or self._units[0].shape[0] != batch:
            zero = np.zeros((batch, nv))
            self._units = (zero, [np.repeat(np.eye(nv)[i:i + 1], batch, axis=0) for i in range(nv)])
        zero, units = self._units
        out = np.empty((batch, nv, nv))
        for i, unit in enumerate(units):
            out[:, :, i] = aba_in_parallel(1, pool, q, zero, unit)
        return out


def _stops(model: pin.Model) -> np.ndarray | None:
    """The hard stop's table (:func:`ftnn.kernels.plant.hard_stop`), (4, m) over the m bounded
    joints (:class:`ftnn.plants.limits_check.Bounds`): configuration index, velocity index, lower and
    upper limit; None if no joint is bounded.
    """
    bounds = Bounds.of_model(model)
    bounded = np.flatnonzero(np.isfinite(bounds.lower) | np.isfinite(bounds.upper))
    if not bounded.size:
        return None
    index_q = np.empty(model.nv)
    for joint in model.joints[1:]:  # bounded joints have nq = nv (joint_limits)
        for k in range(joint.nv):
            index_q[joint.idx_v + k] = joint.idx_q + k
    return np.ascontiguousarray(np.stack([index_q[bounded], bounded.astype(float),
                                          bounds.lower[bounded], bounds.upper[bounded]]))


def aba_in_parallel(threads: int, pool: pin.ModelPool, q: np.ndarray, v: np.ndarray,
                    u: np.ndarray) -> np.ndarray:
    """Pinocchio's ``abaInParallel`` over N states, q (N, nq), v and u (N, nv): q̈ (N, nv).

    Pinocchio takes and gives the states as columns, and gives a 1-D array for one joint; this
    is (N, nv) either way (a fresh C-contiguous array).
    """
    n, nv = v.shape
    return np.ascontiguousarray(pin.abaInParallel(threads, pool, q.T, v.T, u.T).T).reshape(n, nv)


def rk4(forward: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        integrate: Callable[[np.ndarray, np.ndarray], np.ndarray], q: np.ndarray, v: np.ndarray,
        u0: np.ndarray, u_mid: np.ndarray, u1: np.ndarray, h: float,
        a1: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One classic RK4 step of length ``h`` [s] of ``q̈ = forward(q, v, u)``.

    ``u0``, ``u_mid``, ``u1``: the input at t, t + h/2 (both midpoint stages) and t + h;
    ``integrate(q, dq)`` moves a configuration by a velocity-space step. Elementwise in the
    velocity arrays, so the same step advances (nq,)/(nv,) states or a batch (B, nv) with a
    batched ``forward`` (``ftnn.sweep``). ``a1``: the first stage's acceleration if known (then
    ``u0`` is not read; the friction prediction's). Returns (q, v) after the step.
    """
    if a1 is None:
        a1 = forward(q, v, u0)
    v2 = v + 0.5 * h * a1
    a2 = forward(integrate(q, 0.5 * h * v), v2, u_mid)
    v3 = v + 0.5 * h * a2
    a3 = forward(integrate(q, 0.5 * h * v2), v3, u_mid)
    v4 = v + h * a3
    a4 = forward(integrate(q, h * v3), v4, u1)
    return (integrate(q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)),
            v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4))
