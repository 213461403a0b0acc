"""NumPy references of every compiled kernel, one function per kernel with its signature.

Each function here computes what the kernel of the same name in :mod:`ftnn.kernels.law`,
:mod:`ftnn.kernels.plant` or :mod:`ftnn.kernels.checks` computes, as plain vectorised NumPy
written from the equations (the paper's numbers in the kernels' docstrings), and writes the
same arrays in place where the kernel does. ``tests/test_kernel_references.py`` is the one
harness that runs each kernel and its reference on the same cases (every controller and
network preset, boundary layer, friction kind, joint kind) and compares them to round-off.
They are for checking and for reading, never on the hot path. :data:`REFERENCES` maps each
kernel's name to its reference.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from . import checks as _checks
from . import law as _law
from . import plant as _plant
from .law import (
    A0,
    A_CMD,
    ALPHA,
    DELTA,
    DELTA_GUARD,
    DELTA_IS_LAM,
    ERROR,
    FF_C,
    FF_V,
    GAMMA,
    INPUT,
    K1,
    K2,
    K3,
    LAM,
    LINEAR,
    NEG_ALPHA_K1,
    NETWORK,
    NO_NETWORK,
    NORM,
    OUT_ROWS,
    PAPER,
    PER_JOINT,
    ROBUST,
    SAT,
    TAU,
    TAU0,
    TAU1,
    TAU2,
    TAUF,
    U2,
    UNIT,
    W_HAT,
    WINDUP_LIMIT,
    Z,
)
from .plant import A1, A2, A3, FC, FE, FP, FV, HAS, Q2, QN, U0, U1, UM, V2, V3, V4, Q, V
from .plant import U2 as STAGE2_INPUT

# ----------------------------------------------------------------- the laws (eqs. 10, 20–27, 39, 46–47)


def _acceleration(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray,
                  ad: np.ndarray, xq: np.ndarray, xv: np.ndarray, work: np.ndarray,
                  gains: np.ndarray, consts: np.ndarray, net: np.ndarray,
                  node_factor: np.ndarray, dt: float, keep: float, out: np.ndarray) -> float:
    """Rows Z … A_CMD and TAUF of ``out`` after the adaptation of θ̂ in ``work``; returns ‖θ̂‖_F."""
    alpha, lam, delta = consts[ALPHA], consts[LAM], gains[DELTA]
    robust, network = int(consts[ROBUST]), int(consts[NETWORK])
    e, de = qa - qb, v - vd
    # eq. (10): z = ė + K1 Sig(e)^α; eq. (24): φ̇ with the guard Δ below λ; eq. (20)'s a0
    z = de + gains[K1] * np.copysign(np.abs(e) ** alpha, e)
    vr = vd - gains[K1] * np.copysign(np.abs(e) ** alpha, e)  # q̇r = q̇d + φ(x1)
    out[TAUF] = gains[FF_V] * vr + gains[FF_C] * np.sign(vd)
    base = (np.maximum(np.abs(e), lam) if consts[DELTA_IS_LAM] != 0.0
            else np.where(np.abs(e) >= lam, np.abs(e), gains[DELTA_GUARD]))
    a0 = ad - e - gains[K2] * np.copysign(np.abs(z) ** alpha, z) + gains[NEG_ALPHA_K1] * base ** (
        alpha - 1.0) * de
    w_hat, theta_norm = np.zeros_like(z), 0.0
    if network != NO_NETWORK:
        m = (work.shape[0] - 1) // 2
        theta, phi = work[:m], work[m:2 * m]
        per_joint = network == PER_JOINT
        if dt > 0.0:  # eq. (47), forward Euler on the last step's φ and Γ z
            theta[:] = theta * keep + (phi if per_joint else phi[:, :1]) * (dt * work[2 * m])
        x = np.concatenate((e, de) if int(consts[INPUT]) == ERROR else (xq, xv))
        n = z.shape[0]
        if per_joint:  # a k × k grid per joint on (x_i, x_{n+i}), eq. (27)
            k = net.shape[0] - 1
            g = np.exp((x - net[:k]) ** 2 * net[k])
            phi[:] = (g[:, None, :n] * g[None, :, n:]).reshape(k * k, n)
        else:  # one network on the normalised input
            d = (x - net[m]) * net[m + 1] - net[:m]
            phi[:, 0] = np.exp(np.sum(d * d, axis=1) * node_factor)
        w_hat = np.sum((phi if per_joint else phi[:, :1]) * theta, axis=0)  # eq. (26)
        theta_norm = float(np.sqrt(np.sum(theta * theta)))
    if robust == SAT:  # eq. (25)
        u2 = -gains[K3] * np.clip(z / delta, -1.0, 1.0)
    else:  # eq. (39): z/‖z_g‖ with a boundary layer, per unit group g
        den = np.empty_like(z)
        for g in np.unique(gains[UNIT]):
            mask = gains[UNIT] == g
            nz, d = math.hypot(*z[mask]), delta[mask][0]
            den[mask] = {PAPER: nz if nz >= d else nz + d, LINEAR: max(nz, d)}.get(
                robust, nz if nz > 0.0 else math.inf)
        u2 = -gains[K3] * (z / den)
    out[Z], out[A0], out[U2], out[W_HAT], out[NORM] = z, a0, u2, w_hat, theta_norm
    out[A_CMD] = a0 - w_hat + u2
    return theta_norm


def _windup(work: np.ndarray, gains: np.ndarray, consts: np.ndarray, z: np.ndarray,
            tau: np.ndarray) -> None:
    """Γ z for the next step (row 2m of ``work``), 0 on a joint whose command is clipped."""
    if int(consts[NETWORK]) != NO_NETWORK:
        work[-1] = np.where(np.abs(tau) < gains[WINDUP_LIMIT], gains[GAMMA] * z, 0.0)


def law(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray, ad: np.ndarray,
        M0: np.ndarray, h0: np.ndarray, xq: np.ndarray, xv: np.ndarray, work: np.ndarray,
        gains: np.ndarray, consts: np.ndarray, net: np.ndarray, node_factor: np.ndarray,
        dt: float, keep: float, out: np.ndarray) -> float:
    """:func:`ftnn.kernels.law.law`: one FTC/NNFTC step into ``out``, τ = M0 a_cmd + h0 + τ_f
    (eq. 46 and the friction feed-forward) and parts; returns ‖θ̂‖_F.
    """
    norm = _acceleration(qa, qb, v, vd, ad, xq, xv, work, gains, consts, net, node_factor, dt,
                         keep, out)
    out[TAU], out[TAU0] = M0 @ out[A_CMD] + h0 + out[TAUF], M0 @ out[A0] + h0
    out[TAU1], out[TAU2] = -(M0 @ out[W_HAT]), M0 @ out[U2]
    _windup(work, gains, consts, out[Z], out[TAU])
    return norm


def law_batch(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray, ad: np.ndarray,
              xq: np.ndarray, xv: np.ndarray, work: np.ndarray, gains: np.ndarray,
              consts: np.ndarray, net: np.ndarray, node_factor: np.ndarray, dt: np.ndarray,
              keep: np.ndarray) -> np.ndarray:
    """:func:`ftnn.kernels.law.law_batch`: the rows Z … A_CMD of B runs."""
    out = np.zeros((qa.shape[0], OUT_ROWS, qa.shape[1]))
    for r in range(qa.shape[0]):
        _acceleration(qa[r], qb[r], v[r], vd[r], ad[r], xq[r], xv[r], work[r], gains[r],
                      consts[r], net[r], node_factor[r], float(dt[r]), float(keep[r]), out[r])
    return out


def windup_batch(work: np.ndarray, gains: np.ndarray, consts: np.ndarray, out: np.ndarray,
                 tau: np.ndarray) -> None:
    """:func:`ftnn.kernels.law.windup_batch`: Γ z of B runs given their torques."""
    for r in range(tau.shape[0]):
        _windup(work[r], gains[r], consts[r], out[r, Z], tau[r])


# ----------------------------------------------------------------- the plant step


def rk4_load(w: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray, d: np.ndarray,
             ) -> None:
    """:func:`ftnn.kernels.plant.rk4_load`: q, v and τ − τd at the step's three instants (the
    first stage's less the explicit viscous friction FE v).
    """
    w[Q], w[V], w[U0], w[UM], w[U1] = q, v, (tau - d[0]) - w[FE] * v, tau - d[1], tau - d[2]


def rk4_load_sine(w: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                  amplitude: np.ndarray, omega: float, phase: np.ndarray, t: float, h: float,
                  ) -> None:
    """:func:`ftnn.kernels.plant.rk4_load_sine`: :func:`rk4_load` of the sine's τd."""
    rk4_load(w, q, v, tau, sine_values(amplitude, omega, phase, np.array([t, t + 0.5 * h, t + h])))


def rk4_stage(w: np.ndarray, a: np.ndarray, stage: int, h: float) -> None:
    """:func:`ftnn.kernels.plant.rk4_stage`: keep a_stage, write the next stage's state and
    input (less the explicit viscous friction FE v of that stage).
    """
    c = 0.5 * h if stage < 3 else h
    row_q = Q2 + 2 * (stage - 1)
    w[A1 + stage - 1] = a
    w[row_q], w[row_q + 1] = w[Q] + c * w[row_q - 1], w[V] + c * a
    w[STAGE2_INPUT + stage - 1] = w[U1 if stage == 3 else UM] - w[FE] * w[row_q + 1]
    if stage == 3:
        w[QN] = w[Q] + (h / 6.0) * (w[V] + 2.0 * (w[V2] + w[V3]) + w[V4])


def _implicit_friction(k_inv: np.ndarray, v_star: np.ndarray, fv: np.ndarray, fc: np.ndarray,
                       has: np.ndarray, h: float, coulomb: bool, held: np.ndarray,
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Backward Euler of the friction at v*, less the friction ``held`` in the stages: (v⁺,
    stuck); K⁻¹ read from its upper triangle.
    """
    k = np.triu(k_inv) + np.triu(k_inv, 1).T
    b = v_star - h * (k @ (fv * v_star - held))  # = K⁻¹ (M v* + h held)
    if not coulomb:
        return b, np.zeros(b.shape, dtype=bool)
    _, v_plus, stuck = solve_coulomb_box(h * k, b, fc, has)
    return v_plus, stuck


def rk4_final(w: np.ndarray, a4: np.ndarray, k_inv: np.ndarray, h: float, friction: bool,
              coulomb: bool, out: np.ndarray) -> None:
    """:func:`ftnn.kernels.plant.rk4_final`: (q⁺, v⁺) of a vector-space step into ``out``."""
    q_new = w[QN].copy()
    v_star = w[V] + (h / 6.0) * (w[A1] + 2.0 * (w[A2] + w[A3]) + a4)
    if not friction:
        out[0], out[1] = q_new, v_star
        return
    dq_v = friction_correction(k_inv, w[V], v_star, q_new - w[Q], w[FV], w[FC], w[HAS] != 0.0,
                               h, coulomb, w[FP])
    out[0], out[1] = w[Q] + dq_v[0], dq_v[1]


def friction_correction(k_inv: np.ndarray, v: np.ndarray, v_star: np.ndarray,
                        moved: np.ndarray, fv: np.ndarray, fc: np.ndarray, has: np.ndarray,
                        h: float, coulomb: bool, held: np.ndarray) -> np.ndarray:
    """:func:`ftnn.kernels.plant.friction_correction`: (dq, v⁺); a sliding joint moves by the
    RK4 displacement + ½ h Δv, a stuck one by ½ h v.
    """
    v_plus, stuck = _implicit_friction(k_inv, v_star, fv, fc, has, h, coulomb, held)
    return np.array([np.where(stuck, 0.5 * h * v, moved + 0.5 * h * (v_plus - v_star)), v_plus])


def friction_rows(k_inv: np.ndarray, v: np.ndarray, v_star: np.ndarray, moved: np.ndarray,
                  fv: np.ndarray, fc: np.ndarray, has: np.ndarray, h: float, coulomb: bool,
                  held: np.ndarray) -> np.ndarray:
    """:func:`ftnn.kernels.plant.friction_rows`: :func:`friction_correction` of B runs."""
    return np.array([friction_correction(k_inv[i], v[i], v_star[i], moved[i], fv[i], fc[i],
                                         has[i], h, coulomb, held[i]) for i in range(v.shape[0])])


def predict_friction(k_inv: np.ndarray, v: np.ndarray, a1: np.ndarray, fv: np.ndarray,
                     fc: np.ndarray, has: np.ndarray, h: float, coulomb: bool,
                     held: np.ndarray) -> None:
    """:func:`ftnn.kernels.plant.predict_friction`: one backward-Euler velocity step from v with
    the free acceleration a1; ``held`` ← ``Fv v⁺ + λ``, ``a1`` ← ``(v⁺ − v)/h``.
    """
    k = np.triu(k_inv) + np.triu(k_inv, 1).T
    v_star = v + h * a1
    b = v_star - h * (k @ (fv * v_star))
    lam, v_plus = np.zeros(v.shape), b
    if coulomb:
        lam, v_plus, _ = solve_coulomb_box(h * k, b, fc, has)
    held[:] = fv * v_plus + lam
    a1[:] = (v_plus - v) / h


def rk4_predict(w: np.ndarray, a1: np.ndarray, k_inv: np.ndarray, h: float, coulomb: bool,
                ) -> None:
    """:func:`ftnn.kernels.plant.rk4_predict`: the prediction into row FP, less in UM and U1."""
    held = np.empty(a1.shape)
    predict_friction(k_inv, w[V], a1, w[FV], w[FC], w[HAS] != 0.0, h, coulomb, held)
    w[FP] = held
    w[UM] -= held
    w[U1] -= held


def solve_coulomb_box(a: np.ndarray, b: np.ndarray, fc: np.ndarray, has: np.ndarray,
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`ftnn.kernels.plant.solve_coulomb_box`: ``b⁺ = b − a λ`` with ``|λ_i| ≤ fc_i``,
    ``λ_i = fc_i sgn(b⁺_i)`` where ``b⁺_i ≠ 0`` (an active-set method; a, SPD (n, n)).
    """
    sign = np.sign(b)
    stuck = np.abs(b) <= fc * a.diagonal()
    stuck &= has
    if not stuck.any():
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
            i = int(np.argmax(ratio))
            stuck[i], sign[i] = False, np.sign(lam[i])
        elif reverse.any():
            stuck |= reverse
        else:
            break
    b_plus[stuck] = 0.0
    return lam, b_plus, stuck


def hard_stop(q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> bool:
    """:func:`ftnn.kernels.plant.hard_stop`: a joint beyond a limit back on it (in place on q;
    ``stop`` (4, m): q index, v index, lower, upper); whether a joint on a limit moves into it.
    """
    index_q, index_v = stop[0].astype(np.int64), stop[1].astype(np.int64)
    lower, upper = stop[2], stop[3]
    x, w = q[index_q], v[index_v]
    above = x >= upper
    below = (x <= lower) & ~above
    q[index_q] = np.where(above, upper, np.where(below, lower, x))
    return bool(np.any((above & (w > 0.0)) | (below & (w < 0.0))))


def hard_stop_rows(q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """:func:`ftnn.kernels.plant.hard_stop_rows`: :func:`hard_stop` of B runs (in place)."""
    return np.array([hard_stop(q[r], v[r], stop) for r in range(q.shape[0])], dtype=bool)


def stop_impulse(minv: np.ndarray, q: np.ndarray, v: np.ndarray, stop: np.ndarray) -> None:
    """:func:`ftnn.kernels.plant.stop_impulse`: the plastic impact ``Δv = −M⁻¹ Jᵀ λ`` of the
    joints on a limit, λ from the complementarity problem ``u⁺ = u − W λ ≤ 0``, ``λ ≥ 0``,
    ``λ·u⁺ = 0`` (``W = J M⁻¹ Jᵀ``, ``u = J v``), here by trying every active set A of the k
    joints on a limit (2^k solves of ``W_AA λ_A = u_A``; the solution is unique) and taking the
    first that satisfies the conditions. In place on v.
    """
    full = np.triu(minv) + np.triu(minv, 1).T
    index_q, index_v = stop[0].astype(np.int64), stop[1].astype(np.int64)
    x = q[index_q]
    on_upper, on_lower = x >= stop[3], x <= stop[2]
    on = on_upper | on_lower
    if not on.any():
        return
    index, sign = index_v[on], np.where(on_upper, 1.0, -1.0)[on]
    w = np.outer(sign, sign) * full[np.ix_(index, index)]
    u = sign * v[index]
    tol = 1e-12 * np.max(np.abs(u))
    k = index.size
    for code in range(2 ** k):
        active = np.array([(code >> a) & 1 == 1 for a in range(k)])
        lam = np.zeros(k)
        if active.any():
            lam[active] = np.linalg.solve(w[np.ix_(active, active)], u[active])
        u_plus = u - w @ lam
        if np.all(lam[active] * np.diag(w)[active] >= -tol) and np.all(u_plus[~active] <= tol):
            break
    v -= full[:, index] @ (sign * lam)
    v[index] = np.where(active | (sign * v[index] > 0.0), 0.0, v[index])


def sine_values(amplitude: np.ndarray, omega: float, phase: np.ndarray, times: np.ndarray,
                ) -> np.ndarray:
    """:func:`ftnn.kernels.plant.sine_values`: ``A sin(ω t + φ)`` (m, nv)."""
    return amplitude * np.sin(omega * times[:, None] + phase)


def sine_sum_values(scale: np.ndarray, omega: np.ndarray, phase: np.ndarray, times: np.ndarray,
                    ) -> np.ndarray:
    """:func:`ftnn.kernels.plant.sine_sum_values`: ``s Σ_c sin(ω_c t + φ_c)`` (m, nv)."""
    return scale * np.sin(omega[None] * times[:, None, None] + phase[None]).sum(axis=1)


# ----------------------------------------------------------------- checks


def within(x: np.ndarray, bound: float) -> bool:
    """:func:`ftnn.kernels.checks.within`: every entry finite and ``|x_i| ≤ bound``."""
    return bool(np.all(np.abs(x) <= bound))


def state_within(q: np.ndarray, q_bound: float, v: np.ndarray, v_bound: float) -> bool:
    """:func:`ftnn.kernels.checks.state_within`: ``within(v, v_bound) and within(q, q_bound)``."""
    return within(v, v_bound) and within(q, q_bound)


#: Each compiled kernel (by module-qualified name) and its reference here.
REFERENCES: dict[str, tuple[Callable[..., Any], Callable[..., Any]]] = {
    f"{module.__name__.rsplit('.', 1)[-1]}.{name}": (getattr(module, name), globals()[name])
    for module, names in ((_law, ("law", "law_batch", "windup_batch")),
                          (_plant, ("rk4_load", "rk4_load_sine", "rk4_stage", "rk4_final",
                                    "friction_correction", "friction_rows", "solve_coulomb_box",
                                    "sine_values", "sine_sum_values", "hard_stop",
                                    "hard_stop_rows", "stop_impulse", "predict_friction",
                                    "rk4_predict")),
                          (_checks, ("within", "state_within")))
    for name in names
}
