"""Compiled arithmetic of :class:`ftnn.plants.PinocchioPlant`: the RK4 stage combinations (with
the non-stiff viscous friction in each stage), the implicit friction step (backward Euler of the
stiff viscous friction and the Coulomb box problem), the position correction, and the friction
prediction held in the stages where friction acts within a step (:func:`predict_friction`).

The algorithm is the one of :mod:`ftnn.plants.pinocchio` (its module docstring); these kernels only do its
NumPy arithmetic in a few compiled calls between Pinocchio's ``aba`` and ``computeMinverse``.
The RK4 combinations are the same floating-point operations in the same order as the NumPy
formulas (bit for bit); matrix-vector products and the stuck joints' solve (a Cholesky
factorisation, the subsystem being symmetric positive definite) sum in their own order, so the
friction step agrees with a NumPy version to round-off.

An RK4 step keeps its stages in a work array ``w`` of shape (ROWS, nv), one row per vector
(the row constants below), so that each kernel call passes one array instead of many; its last
four rows hold the friction coefficients, set once per plant and step length.
"""

from __future__ import annotations

import numpy as np

from ..errors import DimensionError
from . import kernel

#: Rows of the RK4 work array: q, v (start of the step), the stage states (q2, v2), (q3, v3),
#: (q4, v4), the inputs τ − τd(t), τ − τd(t + h/2), τ − τd(t + h), the stage inputs u2, u3, u4
#: (the stage's input less its explicit viscous friction FE·v; the first stage's is U0), the
#: accelerations a1…a3, the step's q_new (known once v4 is); then the constants: the implicit
#: viscous coefficients fv [N·m·s/rad], fc [N·m], 1.0 where fc > 0 (else 0.0) and the explicit
#: viscous coefficients FE [N·m·s/rad] (each joint's fv is in FV or in FE, the other is 0); last,
#: FP, the friction torque [N·m] predicted at the step's start and held in its stages
#: (:func:`predict_friction`; 0 where the plant does not predict).
Q, V, Q2, V2, Q3, V3, Q4, V4, U0, UM, U1, U2, U3, U4, A1, A2, A3, QN, FV, FC, HAS, FE, FP = (
    range(23))
ROWS = 23


@kernel
def rk4_load(w: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray, d: np.ndarray,
             ) -> None:
    """Start an RK4 step: rows Q, V of ``w`` (ROWS, nv) ← q, v (nv,) and U0, UM, U1 ←
    ``tau − d[i]``, where ``d`` (3, nv) [N·m] holds τd at t, t + h/2 and t + h; the first
    stage's input U0 less the explicit viscous friction ``FE v``.
    """
    n = w.shape[1]
    if not (q.shape[0] == v.shape[0] == tau.shape[0] == d.shape[1] == n and d.shape[0] == 3):
        raise DimensionError("ftnn.kernels.plant.rk4_load: q, v, tau and τd must each have the "
                             "plant's nq = nv joints")
    for j in range(n):
        w[Q, j] = q[j]
        w[V, j] = v[j]
        w[U0, j] = (tau[j] - d[0, j]) - w[FE, j] * v[j]
        w[UM, j] = tau[j] - d[1, j]
        w[U1, j] = tau[j] - d[2, j]


@kernel
def rk4_load_sine(w: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                  amplitude: np.ndarray, omega: float, phase: np.ndarray, t: float, h: float,
                  ) -> None:
    """:func:`rk4_load` with τd = ``A_j sin(ω t + φ_j)`` (:func:`sine_values`, the same
    arithmetic) at t, t + h/2 and t + h computed here: one call instead of three.
    """
    n = w.shape[1]
    if not (q.shape[0] == v.shape[0] == tau.shape[0] == amplitude.shape[0] == phase.shape[0]
            == n):
        raise DimensionError("ftnn.kernels.plant.rk4_load_sine: q, v, tau and the sine's "
                             "amplitude and phase must each have the plant's nq = nv joints")
    w0, wm, w1 = omega * t, omega * (t + 0.5 * h), omega * (t + h)
    for j in range(n):
        w[Q, j] = q[j]
        w[V, j] = v[j]
        w[U0, j] = (tau[j] - amplitude[j] * np.sin(w0 + phase[j])) - w[FE, j] * v[j]
        w[UM, j] = tau[j] - amplitude[j] * np.sin(wm + phase[j])
        w[U1, j] = tau[j] - amplitude[j] * np.sin(w1 + phase[j])


@kernel
def rk4_stage(w: np.ndarray, a: np.ndarray, stage: int, h: float) -> None:
    """After the ABA of RK4 stage ``stage`` (1, 2 or 3), whose acceleration is ``a`` (nv,):
    keep it and write the next stage's state and input into ``w`` (ROWS, nv); ``h`` [s].

    Stage 1: (q2, v2) = (q + ½h v, v + ½h a1); stage 2: (q + ½h v2, v + ½h a2);
    stage 3: (q + h v3, v + h a3) and the step's q_new = q + h/6 (v + 2 (v2 + v3) + v4).
    The next stage's input: u2 = UM − FE v2, u3 = UM − FE v3, u4 = U1 − FE v4.
    """
    c = 0.5 * h if stage < 3 else h
    row_a = A1 + stage - 1
    row_q = Q2 + 2 * (stage - 1)
    row_v = row_q - 1  # the velocity that moves q: v, v2, v3
    row_u = U2 + stage - 1
    row_in = U1 if stage == 3 else UM
    for j in range(a.shape[0]):
        w[row_a, j] = a[j]
        w[row_q, j] = w[Q, j] + c * w[row_v, j]
        v_next = w[V, j] + c * a[j]
        w[row_q + 1, j] = v_next
        w[row_u, j] = w[row_in, j] - w[FE, j] * v_next
    if stage == 3:
        c = h / 6.0
        for j in range(a.shape[0]):
            w[QN, j] = w[Q, j] + c * (w[V, j] + 2.0 * (w[V2, j] + w[V3, j]) + w[V4, j])


@kernel
def rk4_final(w: np.ndarray, a4: np.ndarray, k_inv: np.ndarray, h: float, friction: bool,
              coulomb: bool, out: np.ndarray) -> None:
    """The end of a vector-space step from ``w`` (ROWS, nv) and the last stage's acceleration
    ``a4`` (nv,), written into ``out`` (2, nv): (q⁺, v⁺).

    (An array returned from a kernel costs about 0.7 µs of boxing, the caller's ``np.empty``
    a fifth of that.)

    RK4 gives q_new (row QN) and v* = v + h/6 (a1 + 2 (a2 + a3) + a4); without ``friction``
    that is the result. Else the implicit friction step (coefficients in rows FV: the stiff
    joints' viscous friction, FC, HAS): ``k_inv`` = (M(q_new) + h Fv)⁻¹ (nv, nv), only its
    upper triangle read; v⁺ from the backward-Euler step and the box problem (if
    ``coulomb``: any fc > 0); sliding joints q⁺ = q + ((q_new − q) + ½ h (v⁺ − v*)), stuck
    joints q⁺ = q + ½ h v. h [s]. Row FP: the friction torque already held in the stages
    (:func:`predict_friction`), so the box finds the whole friction of the step.
    """
    n = a4.shape[0]
    if out.shape[0] != 2 or out.shape[1] != n:
        raise DimensionError("ftnn.kernels.plant.rk4_final: out must be (2, nv), nv of a4")
    c = h / 6.0
    for j in range(n):
        out[0, j] = w[QN, j]
        out[1, j] = w[V, j] + c * (w[A1, j] + 2.0 * (w[A2, j] + w[A3, j]) + a4[j])
    if not friction:
        return
    v_plus, stuck = np.empty(n), np.empty(n, dtype=np.bool_)
    _implicit_friction(k_inv, out[1], w[FV], w[FC], w[HAS] != 0.0, h, coulomb, w[FP], v_plus,
                       stuck)
    c = 0.5 * h
    for j in range(n):
        q = w[Q, j]
        dq = c * w[V, j] if stuck[j] else (w[QN, j] - q) + c * (v_plus[j] - out[1, j])
        out[0, j] = q + dq
        out[1, j] = v_plus[j]


@kernel
def _symmetric(upper: np.ndarray, scale: float) -> np.ndarray:
    """``scale`` times the symmetric matrix whose upper triangle is ``upper`` (n, n)."""
    n = upper.shape[0]
    out = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            x = scale * upper[i, j]
            out[i, j] = x
            out[j, i] = x
    return out


@kernel
def _box(a: np.ndarray, b: np.ndarray, fc: np.ndarray, has: np.ndarray, lam: np.ndarray,
         b_plus: np.ndarray, stuck: np.ndarray) -> None:
    """:func:`solve_coulomb_box` into ``lam``, ``b_plus`` and ``stuck`` (n,)."""
    n = b.shape[0]
    sign = np.sign(b)
    any_stuck = False
    for i in range(n):
        stuck[i] = has[i] and abs(b[i]) <= fc[i] * a[i, i]
        any_stuck = any_stuck or stuck[i]
    if not any_stuck:  # fast path: every joint slides and keeps its direction
        for i in range(n):
            lam[i] = fc[i] * sign[i] if has[i] else 0.0
        _residual(a, b, lam, b_plus)
        kept = True
        for i in range(n):
            if has[i] and not b_plus[i] * sign[i] > 0.0:
                kept = False
        if kept:
            return
    slide = np.empty(n, dtype=np.bool_)
    index = np.empty(n, dtype=np.int64)
    for _ in range(4 * n + 1):
        m = 0
        for i in range(n):
            slide[i] = has[i] and not stuck[i]
            lam[i] = fc[i] * sign[i] if slide[i] else 0.0
            if stuck[i]:
                index[m] = i
                m += 1
        if m:  # the stuck joints S hold: (a λ)_S = b_S
            _solve_stuck(a, b, lam, index[:m])
        _residual(a, b, lam, b_plus)
        worst, overload, reverse = -1, 1.0 + 1e-12, False
        for i in range(n):
            if stuck[i]:
                ratio = abs(lam[i]) / fc[i]
                if ratio > overload:
                    worst, overload = i, ratio
            elif slide[i] and b_plus[i] * sign[i] < 0.0:
                reverse = True
        if worst >= 0:  # the most overloaded joint breaks away
            stuck[worst] = False
            sign[worst] = np.sign(lam[worst])
        elif reverse:  # sliding joints that friction would reverse stick
            for i in range(n):
                if slide[i] and b_plus[i] * sign[i] < 0.0:
                    stuck[i] = True
        else:
            break
    for i in range(n):
        if stuck[i]:
            b_plus[i] = 0.0


@kernel
def _residual(a: np.ndarray, b: np.ndarray, lam: np.ndarray, out: np.ndarray) -> None:
    """``out = b − a λ``, (n,)."""
    n = b.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += a[i, j] * lam[j]
        out[i] = b[i] - s


@kernel
def _solve_stuck(a: np.ndarray, b: np.ndarray, lam: np.ndarray, index: np.ndarray) -> None:
    """λ_S of the stuck joints S = ``index`` (m,) such that ``(a λ)_S = b_S`` with the other
    λ as given: a Cholesky solve of the SPD subsystem ``a_SS``; writes ``lam[index]``.
    """
    m, n = index.shape[0], b.shape[0]
    low = np.zeros((m, m))
    rhs = np.empty(m)
    for r in range(m):
        i = index[r]
        s = b[i]
        for j in range(n):
            s -= a[i, j] * lam[j]  # λ_S is 0 here: the sliding joints' push
        rhs[r] = s
    for r in range(m):  # a_SS = L Lᵀ
        for c in range(r + 1):
            s = a[index[r], index[c]]
            for k in range(c):
                s -= low[r, k] * low[c, k]
            low[r, c] = np.sqrt(s) if r == c else s / low[c, c]
    for r in range(m):  # L y = rhs
        s = rhs[r]
        for k in range(r):
            s -= low[r, k] * rhs[k]
        rhs[r] = s / low[r, r]
    for r in range(m - 1, -1, -1):  # Lᵀ x = y
        s = rhs[r]
        for k in range(r + 1, m):
            s -= low[k, r] * rhs[k]
        rhs[r] = s / low[r, r]
    for r in range(m):
        lam[index[r]] = rhs[r]


@kernel
def solve_coulomb_box(a: np.ndarray, b: np.ndarray, fc: np.ndarray, has: np.ndarray,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coulomb friction as a box problem: find λ with |λ_i| ≤ fc_i and ``b⁺ = b − a λ`` such
    that ``λ_i = fc_i sgn(b⁺_i)`` wherever ``b⁺_i ≠ 0`` (joints where ``has`` is False: λ = 0).

    With ``a = h K⁻¹`` and ``b = K⁻¹M v*`` it is the implicit friction of a step (b⁺ = v⁺);
    with ``a = M⁻¹`` and ``b`` the acceleration without the unknown friction it is the sticking
    condition at one instant (b⁺ = q̈). Active-set method, exact for the joints found to stick
    (their b⁺ is set to 0 exactly): sticking joints S satisfy ``(a λ)_S = b_S``, sliding joints
    have ``λ = fc sgn``; a sticking joint whose λ exceeds fc breaks away, a sliding joint that
    friction would reverse sticks. Converges in a few passes (bounded by 4 n). Compiled (numba).

    Args:
        a: Symmetric positive definite, (n, n), float64.
        b: (n,), float64.
        fc: Bounds, (n,), ≥ 0, float64.
        has: Boolean mask (n,) of the joints with friction.

    Returns:
        ``(λ, b⁺, stuck)``: (n,), (n,) and a boolean mask (n,), fresh arrays.

    """
    n = b.shape[0]
    if not (a.shape[0] == a.shape[1] == fc.shape[0] == has.shape[0] == n):
        raise DimensionError("solve_coulomb_box: a must be (n, n) and fc, has (n,) for b of "
                             "shape (n,)")
    lam, b_plus, stuck = np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
    _box(a, b, fc, has, lam, b_plus, stuck)
    return lam, b_plus, stuck


@kernel
def _implicit_friction(k_inv: np.ndarray, v_star: np.ndarray, fv: np.ndarray, fc: np.ndarray,
                       has: np.ndarray, h: float, coulomb: bool, held: np.ndarray,
                       v_plus: np.ndarray, stuck: np.ndarray) -> None:
    """The backward-Euler friction step at v* into ``v_plus`` and ``stuck`` (n,): ``b = v* −
    h K⁻¹ (fv v* − held)`` (= K⁻¹(M v* + h held)), then the box problem ``(h K⁻¹, b)`` if
    ``coulomb``. ``k_inv``: (M + h Fv)⁻¹, (n, n), only its upper triangle is read; ``held``
    (n,) [N·m]: a friction torque that v* already felt over the step (the prediction of
    :func:`predict_friction`, else 0), taken back so that λ is the step's whole Coulomb torque:
    ``M (v⁺ − v*) = −h (Fv v⁺ + λ − held)``.
    """
    n = v_star.shape[0]
    k = _symmetric(k_inv, 1.0)
    x = fv * v_star - held
    b = np.empty(n)
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += k[i, j] * x[j]
        b[i] = v_star[i] - h * s
    if coulomb:
        lam = np.empty(n)
        _box(_symmetric(k_inv, h), b, fc, has, lam, v_plus, stuck)
    else:
        for i in range(n):
            v_plus[i] = b[i]
            stuck[i] = False


@kernel
def friction_correction(k_inv: np.ndarray, v: np.ndarray, v_star: np.ndarray,
                        moved: np.ndarray, fv: np.ndarray, fc: np.ndarray, has: np.ndarray,
                        h: float, coulomb: bool, held: np.ndarray) -> np.ndarray:
    """The implicit friction of a step on any joints: a fresh (2, nv) array (dq, v⁺), where
    ``dq`` is the velocity-space displacement over the step (``q⁺ = q ⊕ dq``).

    ``moved`` = q_new ⊖ q (nv,) of the RK4 step, v and v* (nv,) its start and end velocities;
    ``k_inv`` as in :func:`rk4_final`, fv, fc (nv,) [N·m·s/rad, N·m], ``has`` (fc > 0), h [s],
    ``coulomb`` (any fc > 0), ``held`` (nv,) [N·m] the friction held in the RK4 stages
    (:func:`predict_friction`; zeros if none).
    """
    n = fv.shape[0]
    out = np.empty((2, n))
    stuck = np.empty(n, dtype=np.bool_)
    _implicit_friction(k_inv, v_star, fv, fc, has, h, coulomb, held, out[1], stuck)
    c = 0.5 * h
    for j in range(n):
        out[0, j] = c * v[j] if stuck[j] else moved[j] + c * (out[1, j] - v_star[j])
    return out


@kernel
def hard_stop(q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> bool:
    """The hard stop's positions after a physics step, in place on q (nq,): a joint beyond its
    range is put back on the limit. ``stop`` (4, m) describes the m bounded joints, one column
    each: the coordinate's index in q and the velocity's in v (integers stored as floats), the
    lower and the upper limit [rad or m]. One packed argument, not four arrays: each array
    argument costs a kernel call ~0.4 µs of dispatch.

    Returns True where a joint on a limit (put back there, or exactly on it) moves into it,
    ``v`` (nv,) pointing out of the range: then the stop's impulse is due
    (:func:`stop_impulse`); v itself is not changed here. :class:`ftnn.plants.PinocchioPlant`.
    """
    into = False
    for i in range(stop.shape[1]):
        iq, iv = int(stop[0, i]), int(stop[1, i])
        x = q[iq]
        if x >= stop[3, i]:
            q[iq] = stop[3, i]
            into = into or v[iv] > 0.0
        elif x <= stop[2, i]:
            q[iq] = stop[2, i]
            into = into or v[iv] < 0.0
    return into


@kernel
def hard_stop_rows(q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """:func:`hard_stop` of B runs of one model in place, q (B, nq) and v (B, nv): a fresh
    boolean array (B,), True for the runs whose stop's impulse is due.
    """
    out = np.empty(q.shape[0], dtype=np.bool_)
    for r in range(q.shape[0]):
        out[r] = hard_stop(q[r], v[r], stop)
    return out


@kernel
def stop_impulse(minv: np.ndarray, q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> None:
    """The inelastic impact of the hard stop, in place on v (nv,): the joints on a limit
    (after :func:`hard_stop`; ``stop`` as there) receive the impulses λ ≥ 0 of their
    constraints through the mass matrix, ``Δv = −M⁻¹ Jᵀ λ``, with J (k, nv) the rows
    ``s_c e_cᵀ`` of the k joints on a limit (s = +1 on an upper limit, −1 on a lower one).

    λ solves the linear complementarity problem of a perfectly plastic impact: with
    ``W = J M⁻¹ Jᵀ`` (symmetric positive definite) and the velocities into the limits
    ``u = J v``, ``u⁺ = u − W λ ≤ 0``, ``λ ≥ 0``, ``λ_c u⁺_c = 0``: a joint pushed into its
    limit ends with no velocity into it, a joint leaving it is not held. Solved exactly by
    Murty's least-index principal pivoting (finite for a positive definite W). The kinetic
    energy changes by ``−½ λᵀ W λ ≤ 0``; the stopped joints' velocity into the limit is set to
    exactly 0 (it is 0 to round-off). With M diagonal this is the joint's velocity zeroed.

    ``minv``: M(q)⁻¹ (nv, nv) [1/(kg·m²) or 1/kg], only its upper triangle read (Pinocchio's
    ``computeMinverse``).
    """
    m = stop.shape[1]
    index = np.empty(m, dtype=np.int64)
    sign = np.empty(m)
    k = 0
    for i in range(m):
        x = q[int(stop[0, i])]
        if x >= stop[3, i] or x <= stop[2, i]:
            index[k] = int(stop[1, i])
            sign[k] = 1.0 if x >= stop[3, i] else -1.0
            k += 1
    if k == 0:
        return
    w = np.empty((k, k))
    u = np.empty(k)
    for a in range(k):
        u[a] = sign[a] * v[index[a]]
        for b in range(k):
            i, j = min(index[a], index[b]), max(index[a], index[b])
            w[a, b] = sign[a] * sign[b] * minv[i, j]
    tol = 1e-12 * np.max(np.abs(u))
    active = np.empty(k, dtype=np.bool_)
    for a in range(k):
        active[a] = u[a] > 0.0
    lam, u_plus, chosen = np.zeros(k), np.empty(k), np.empty(k, dtype=np.int64)
    for _ in range(4 * k + (1 << min(k, 20))):  # Murty: at most 2^k active sets
        n_active = 0
        for a in range(k):
            lam[a] = 0.0
            if active[a]:
                chosen[n_active] = a
                n_active += 1
        if n_active:
            _solve_stuck(w, u, lam, chosen[:n_active])  # W_AA λ_A = u_A
        _residual(w, u, lam, u_plus)
        flip = -1
        for a in range(k):  # the least index that breaks λ ≥ 0 or u⁺ ≤ 0
            if (active[a] and lam[a] * w[a, a] < -tol) or (not active[a] and u_plus[a] > tol):
                flip = a
                break
        if flip < 0:
            break
        active[flip] = not active[flip]
    for a in range(k):
        if lam[a] != 0.0:
            x = sign[a] * lam[a]
            for j in range(v.shape[0]):
                v[j] -= minv[min(j, index[a]), max(j, index[a])] * x
    for a in range(k):
        if active[a] or sign[a] * v[index[a]] > 0.0:
            v[index[a]] = 0.0


@kernel
def sine_values(amplitude: np.ndarray, omega: float, phase: np.ndarray, times: np.ndarray,
                ) -> np.ndarray:
    """``A_j sin(ω t_k + φ_j)`` (m, nv) at the instants ``times`` (m,) [s]: amplitude A and phase
    φ (nv,), ω [rad/s] (:class:`ftnn.plants.disturbances.SinusoidalDisturbance`).
    """
    m, n = times.shape[0], amplitude.shape[0]
    out = np.empty((m, n))
    for k in range(m):
        wt = omega * times[k]
        for j in range(n):
            out[k, j] = amplitude[j] * np.sin(wt + phase[j])
    return out


@kernel
def sine_sum_values(scale: np.ndarray, omega: np.ndarray, phase: np.ndarray, times: np.ndarray,
                    ) -> np.ndarray:
    """``s_j Σ_c sin(ω_cj t_k + φ_cj)`` (m, nv) at the instants ``times`` (m,) [s], summed over
    the rows c of ω and φ (C, nv) in order: scale s (nv,)
    (:class:`ftnn.plants.disturbances.BandLimitedNoise`).
    """
    m, (c_n, n) = times.shape[0], omega.shape
    out = np.empty((m, n))
    for k in range(m):
        t = times[k]
        for j in range(n):
            s = np.sin(omega[0, j] * t + phase[0, j])
            for c in range(1, c_n):
                s += np.sin(omega[c, j] * t + phase[c, j])
            out[k, j] = scale[j] * s
    return out


@kernel
def friction_rows(k_inv: np.ndarray, v: np.ndarray, v_star: np.ndarray, moved: np.ndarray,
                  fv: np.ndarray, fc: np.ndarray, has: np.ndarray, h: float, coulomb: bool,
                  held: np.ndarray) -> np.ndarray:
    """:func:`friction_correction` of B runs in one call: ``k_inv`` (B, nv, nv), the others
    (B, nv) (``has`` boolean); a fresh (B, 2, nv) array of (dq, v⁺) per run.
    """
    b, n = v.shape
    out = np.empty((b, 2, n))
    for i in range(b):
        out[i] = friction_correction(k_inv[i], v[i], v_star[i], moved[i], fv[i], fc[i], has[i],
                                     h, coulomb, held[i])
    return out


@kernel
def predict_friction(k_inv: np.ndarray, v: np.ndarray, a1: np.ndarray, fv: np.ndarray,
                     fc: np.ndarray, has: np.ndarray, h: float, coulomb: bool,
                     held: np.ndarray) -> None:
    """The friction of a step predicted at its start (one Moreau/Stewart–Trinkle velocity step),
    in place: ``held`` (nv,) ← its torque [N·m], ``a1`` (nv,) ← the first RK4 stage's
    acceleration with it.

    ``a1`` on entry: the free acceleration at the step's start, ``M⁻¹(u − C v − G − Fe v)``
    [rad/s²] (the applied torque, the bias forces at the current velocity v and the explicit
    viscous friction); ``k_inv`` = (M(q) + h Fv)⁻¹ at the start (upper triangle read), fv the
    implicit viscous coefficients, fc, has, h [s], coulomb as in :func:`friction_correction`.
    The backward-Euler step ``M (v⁺ − v) = h (M a1 − Fv v⁺ − λ)``, λ in the Coulomb box, is
    :func:`friction_correction`'s at ``v* = v + h a1``; the prediction is ``f = Fv v⁺ + λ``, and
    since ``M⁻¹ f = a1 − (v⁺ − v)/h`` the first stage's acceleration with it is ``(v⁺ − v)/h``
    (a stuck joint's: ``−v/h``), with no further ABA.
    """
    n = v.shape[0]
    k = _symmetric(k_inv, 1.0)
    b, lam, v_plus = np.empty(n), np.zeros(n), np.empty(n)
    stuck = np.empty(n, dtype=np.bool_)
    for i in range(n):  # b = K⁻¹ M v* = v* − h K⁻¹ (fv v*), v* = v + h a1
        s = 0.0
        for j in range(n):
            s += k[i, j] * (fv[j] * (v[j] + h * a1[j]))
        b[i] = (v[i] + h * a1[i]) - h * s
    if coulomb:
        _box(_symmetric(k_inv, h), b, fc, has, lam, v_plus, stuck)
    else:
        v_plus[:] = b
    for j in range(n):
        held[j] = fv[j] * v_plus[j] + lam[j]
        a1[j] = (v_plus[j] - v[j]) / h


@kernel
def rk4_predict(w: np.ndarray, a1: np.ndarray, k_inv: np.ndarray, h: float, coulomb: bool,
                ) -> None:
    """:func:`predict_friction` of a vector-space step from ``w`` (ROWS, nv), after
    :func:`rk4_load` and the first stage's ABA (``a1``, changed in place): the prediction into
    row FP, and taken from the later stages' inputs UM and U1 (so that every RK4 stage feels it).
    """
    n = a1.shape[0]
    predict_friction(k_inv, w[V], a1, w[FV], w[FC], w[HAS] != 0.0, h, coulomb, w[FP])
    for j in range(n):
        w[UM, j] -= w[FP, j]
        w[U1, j] -= w[FP, j]
