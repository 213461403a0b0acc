"""The finite-time laws of FTC (eq. 20) and NNFTC (eqs. 46–47), compiled: one call per control step.

:func:`law` is the whole step after Pinocchio's two calls (``M0 = crba``, ``h0 =
nonLinearEffects``): the adaptation of θ̂ (eq. 47, forward Euler), the finite-time terms (eqs. 10,
24), the RBF features (eqs. 26–27), the robust term with its boundary layer (eqs. 25/39), the
torque (eq. 46) and the diagnostics. :mod:`ftnn.controllers.ftc` and
:mod:`ftnn.controllers.nnftc` document each term and pack the arrays below;
:mod:`ftnn.controllers.finite_time` keeps the same terms as plain NumPy functions (the reference
the tests compare with).

Packed arrays (n joints, m nodes per joint or in all):

- ``gains`` (:data:`GAIN_ROWS`, n): k1, k2, −α k1, Δ, k3, Γ, the anti-windup limit (inf: none),
  the boundary layer δ (the value of the joint's unit), the joint's unit group (0, 1, …) and the
  nominal friction the law feeds forward, viscous ``fv`` and Coulomb ``fc`` (0: none).
- ``consts`` (:data:`N_CONSTS`,): α, λ, and codes: Δ = λ (1/0), robust term, network, input.
- ``work`` (2m + 1, n), read and written: θ̂ (rows 0…m−1), φ of the last step (rows m…2m−1;
  column 0 only for one shared network), Γ z of the last step after anti-windup (row 2m).
- ``net`` (network codes): per joint, ``(k + 1, 2n)``: the centres in raw input units (k rows)
  and the factors ``−s²/(2σ²)`` (last row), see :meth:`ftnn.controllers.rbf.JointwiseRBF.raw_features`;
  one shared network, ``(m + 2, 2n)``: the centres (m rows), the input offset and the inverse
  span (x̄ = (x − offset)·inv_span); ``node_factor`` (m,) its ``−1/(2σ_i²)``.

``‖z‖`` of the robust term is taken per unit group (the joints of one position unit: rad or
m), ``‖z_g‖`` over the joints of group g, so that no norm adds (rad/s)² to (m/s)²; on a robot
whose joints share one unit that is the paper's ``‖z‖`` over every joint, with the same
arithmetic. Each is the scaled 2-norm ``s·sqrt(Σ(z_i/s)²)``, ``s = max|z_i|`` (no underflow);
it can differ from the NumPy reference's ``math.hypot`` by one ulp, so exactly at
``‖z_g‖ = δ`` the paper's boundary layer (which jumps from ½ to 1 there) may fall on either side.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DimensionError
from . import kernel

#: Rows of ``gains``.
K1, K2, NEG_ALPHA_K1, DELTA_GUARD, K3, GAMMA, WINDUP_LIMIT, DELTA, UNIT, FF_V, FF_C = range(11)
GAIN_ROWS = 11
#: Entries of ``consts``.
ALPHA, LAM, DELTA_IS_LAM, ROBUST, NETWORK, INPUT = range(6)
N_CONSTS = 6
#: Robust terms: per-joint ``sat`` (FTC, eq. 25) or ``z/‖z_g‖`` per unit group with a boundary
#: layer (eq. 39).
SAT, PAPER, LINEAR, NONE = 0, 1, 2, 3
#: Networks: none (FTC), per-joint grids, one shared network.
NO_NETWORK, PER_JOINT, SHARED = 0, 1, 2
#: Network inputs: the given coordinates (reference or measured state), or the error [e; ė].
GIVEN, ERROR = 0, 1
#: What :func:`law` and :func:`law_batch` say when their arrays disagree in length (the kernels
#: read without bounds checks; the controllers pass shapes they have checked).
SHAPES = ("ftnn.kernels.law: the state, the reference, M0, h0, the network inputs and the packed "
          "arrays must all have the same number of joints (and runs)")
#: Rows of the output of :func:`law`; every entry of row NORM is ‖θ̂‖_F. TAUF is the friction
#: feed-forward ``fv q̇r + fc sgn(q̇d)`` on the reference velocity ``q̇r = q̇d + φ(x1)``.
TAU, Z, A0, U2, A_CMD, W_HAT, TAU0, TAU1, TAU2, NORM, TAUF = range(11)
OUT_ROWS = 11


@kernel
def law(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray, ad: np.ndarray,
        M0: np.ndarray, h0: np.ndarray, xq: np.ndarray, xv: np.ndarray, work: np.ndarray,
        gains: np.ndarray, consts: np.ndarray, net: np.ndarray, node_factor: np.ndarray,
        dt: float, keep: float, out: np.ndarray) -> float:
    """One control step into ``out`` (:data:`OUT_ROWS`, n): every row named above; returns ‖θ̂‖_F.

    ``out`` is the caller's array, not a fresh one: an array returned from a kernel costs
    about 0.7 µs of boxing.

    Args:
        qa, qb: ``x1 = e = qa − qb`` (n,): (q, q_d) where nq = nv, else (q ⊖ q_d, 0) [rad].
        v, vd, ad: q̇, q̇_d, q̈_d (n,).
        M0, h0: the nominal ``M0(q)`` (n, n) and ``C0 q̇ + G0`` (n,).
        xq, xv: the network's raw input coordinates (n,) each (reference or measured state;
            unused for the error input and without a network).
        work, gains, consts, net, node_factor: see the module docstring (``work`` is updated).
        dt: the adaptation step (0: no adaptation this step) [s].
        keep: ``1 − dt·leakage``, the factor θ̂ keeps before the update.
        out: the step's rows (:data:`OUT_ROWS`, n), written.

    """
    n = qa.shape[0]
    if not (qb.shape[0] == v.shape[0] == vd.shape[0] == ad.shape[0] == h0.shape[0] == n
            and xq.shape[0] == xv.shape[0] == M0.shape[0] == M0.shape[1] == n
            and work.shape[1] == gains.shape[1] == n
            and out.shape[0] == OUT_ROWS and out.shape[1] == n):
        raise DimensionError(SHAPES)
    norm = _acceleration(qa, qb, v, vd, ad, xq, xv, work, gains, consts, net, node_factor, dt,
                         keep, out)
    _torque(M0, h0, out)
    _windup(work, gains, consts, out[Z], out[TAU])
    return norm


@kernel
def law_batch(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray, ad: np.ndarray,
              xq: np.ndarray, xv: np.ndarray, work: np.ndarray, gains: np.ndarray,
              consts: np.ndarray, net: np.ndarray, node_factor: np.ndarray, dt: np.ndarray,
              keep: np.ndarray) -> np.ndarray:
    """The commanded acceleration of B runs: :func:`law` up to ``a_cmd``, without M0 and h0.

    Every argument of :func:`law` with a leading batch axis (B runs; ``dt``, ``keep`` (B,));
    returns out (B, :data:`OUT_ROWS`, n) with the rows Z … W_HAT, NORM and TAUF set (the torque
    rows are left to the caller's ``τ = M0 a_cmd + C0 q̇ + G0 + τ_f``, then :func:`windup_batch`).
    """
    batch, n = qa.shape
    if not (qb.shape == v.shape == vd.shape == ad.shape == xq.shape == xv.shape == (batch, n)
            and work.shape[0] == gains.shape[0] == consts.shape[0] == net.shape[0] == batch
            and work.shape[2] == gains.shape[2] == n and dt.shape[0] == keep.shape[0] == batch):
        raise DimensionError(SHAPES)
    out = np.zeros((batch, OUT_ROWS, n))
    for r in range(batch):
        _acceleration(qa[r], qb[r], v[r], vd[r], ad[r], xq[r], xv[r], work[r], gains[r],
                      consts[r], net[r], node_factor[r], dt[r], keep[r], out[r])
    return out


@kernel
def windup_batch(work: np.ndarray, gains: np.ndarray, consts: np.ndarray, out: np.ndarray,
                 tau: np.ndarray) -> None:
    """Γ z of B runs for their next step given the torques ``tau`` (B, n) (see :func:`law`)."""
    for r in range(tau.shape[0]):
        _windup(work[r], gains[r], consts[r], out[r, Z], tau[r])


@kernel
def _acceleration(qa: np.ndarray, qb: np.ndarray, v: np.ndarray, vd: np.ndarray,
                  ad: np.ndarray, xq: np.ndarray, xv: np.ndarray, work: np.ndarray,
                  gains: np.ndarray, consts: np.ndarray, net: np.ndarray,
                  node_factor: np.ndarray, dt: float, keep: float, out: np.ndarray) -> float:
    """Rows Z, A0, U2, A_CMD, W_HAT, NORM and TAUF of ``out`` (adapting θ̂ first); returns ‖θ̂‖_F."""
    n = qa.shape[0]
    alpha, lam = consts[ALPHA], consts[LAM]
    delta_is_lam = consts[DELTA_IS_LAM] != 0.0
    robust, network, source = int(consts[ROBUST]), int(consts[NETWORK]), int(consts[INPUT])
    e, de, z = np.empty(n), np.empty(n), out[Z]
    # finite-time terms, eqs. (10), (24): z = ė + K1 Sig(e)^α, a0 = q̈d − e − K2 Sig(z)^α + φ̇
    for i in range(n):
        e[i] = qa[i] - qb[i]
        de[i] = v[i] - vd[i]
        ae = abs(e[i])
        sig_e = math.copysign(ae ** alpha, e[i])
        z[i] = de[i] + gains[K1, i] * sig_e
        # the nominal friction on the reference velocity q̇r = q̇d + φ(x1) = q̇d − K1 Sig(e)^α
        vr = vd[i] - gains[K1, i] * sig_e
        # Coulomb on the sign of q̇d: a reference's, not an error's (which flips at rest)
        out[TAUF, i] = gains[FF_V, i] * vr + (gains[FF_C, i] * math.copysign(1.0, vd[i])
                                              if vd[i] != 0.0 else 0.0)
        if delta_is_lam:
            base = max(ae, lam)
        else:
            base = ae if ae >= lam else gains[DELTA_GUARD, i]
        dphi = gains[NEG_ALPHA_K1, i] * base ** (alpha - 1.0) * de[i]
        out[A0, i] = ad[i] - e[i] - gains[K2, i] * math.copysign(abs(z[i]) ** alpha, z[i]) + dphi
    # the network: adapt θ̂ on the last step's φ and Γ z (eq. 47), then ŵ = θ̂ᵀφ (eq. 26)
    w_hat = out[W_HAT]
    w_hat[:] = 0.0
    theta_norm2 = 0.0
    if network != NO_NETWORK:
        m = (work.shape[0] - 1) // 2
        cols = n if network == PER_JOINT else 1
        gz = work[2 * m]
        if dt > 0.0:
            for a in range(m):
                for i in range(n):
                    work[a, i] = work[a, i] * keep + work[m + a, i if cols > 1 else 0] * (dt * gz[i])
        x = np.empty(2 * n)
        for i in range(n):
            if source == ERROR:
                x[i], x[n + i] = e[i], de[i]
            else:
                x[i], x[n + i] = xq[i], xv[i]
        if network == PER_JOINT:
            k = net.shape[0] - 1
            g = np.empty((k, 2 * n))
            for b in range(k):
                for j in range(2 * n):
                    d = x[j] - net[b, j]
                    g[b, j] = math.exp(d * d * net[k, j])
            for b in range(k):
                for c in range(k):
                    for i in range(n):
                        work[m + b * k + c, i] = g[b, i] * g[c, n + i]
        else:
            for a in range(m):
                s = 0.0
                for j in range(2 * n):
                    d = (x[j] - net[m, j]) * net[m + 1, j] - net[a, j]
                    s += d * d
                work[m + a, 0] = math.exp(s * node_factor[a])
        for a in range(m):
            for i in range(n):
                th = work[a, i]
                w_hat[i] += work[m + a, i if cols > 1 else 0] * th
                theta_norm2 += th * th
    # the robust term: −K3 sat(z/δ) per joint (eq. 25) or −K3 z/‖z_g‖ with a boundary (eq. 39),
    # ‖z_g‖ over the joints of one unit group g (the module docstring)
    u2 = out[U2]
    if robust == SAT:
        for i in range(n):
            u2[i] = -gains[K3, i] * min(max(z[i] / gains[DELTA, i], -1.0), 1.0)
    else:
        groups = 1
        for i in range(n):
            groups = max(groups, int(gains[UNIT, i]) + 1)
        scale, nz = np.zeros(groups), np.zeros(groups)
        for i in range(n):
            group = int(gains[UNIT, i])
            scale[group] = max(scale[group], abs(z[i]))
        for i in range(n):  # ‖z_g‖ scaled, as math.hypot (no underflow of z·z)
            group = int(gains[UNIT, i])
            if scale[group] > 0.0:
                nz[group] += (z[i] / scale[group]) ** 2
        for group in range(groups):
            if scale[group] > 0.0:
                nz[group] = scale[group] * math.sqrt(nz[group])
        for i in range(n):
            norm_g, delta = nz[int(gains[UNIT, i])], gains[DELTA, i]
            if robust == PAPER:
                den = norm_g if norm_g >= delta else norm_g + delta
            elif robust == LINEAR:
                den = max(norm_g, delta)
            else:
                den = norm_g if norm_g > 0.0 else math.inf
            u2[i] = -gains[K3, i] * (z[i] / den)
    for i in range(n):  # a_cmd = a0 − ŵ + u2
        out[A_CMD, i] = out[A0, i] - w_hat[i] + u2[i]
    norm = math.sqrt(theta_norm2)
    out[NORM, :] = norm
    return norm


@kernel
def _torque(M0: np.ndarray, h0: np.ndarray, out: np.ndarray) -> None:
    """Rows TAU, TAU0, TAU1, TAU2 of ``out``: τ = M0 a_cmd + h0 + τ_f (eq. 46 with the friction
    feed-forward row TAUF) and its three parts of eq. (46).
    """
    n = h0.shape[0]
    for i in range(n):
        t0, t1, t2, tau = h0[i], 0.0, 0.0, h0[i] + out[TAUF, i]
        for j in range(n):
            mij = M0[i, j]
            t0 += mij * out[A0, j]
            t1 -= mij * out[W_HAT, j]
            t2 += mij * out[U2, j]
            tau += mij * out[A_CMD, j]
        out[TAU, i], out[TAU0, i], out[TAU1, i], out[TAU2, i] = tau, t0, t1, t2


@kernel
def _windup(work: np.ndarray, gains: np.ndarray, consts: np.ndarray, z: np.ndarray,
            tau: np.ndarray) -> None:
    """Γ z for the next step (row 2m of ``work``), none on a joint the actuator clips."""
    if int(consts[NETWORK]) == NO_NETWORK:
        return
    m = (work.shape[0] - 1) // 2
    for i in range(z.shape[0]):
        free = abs(tau[i]) < gains[WINDUP_LIMIT, i]
        work[2 * m, i] = gains[GAMMA, i] * z[i] if free else 0.0
