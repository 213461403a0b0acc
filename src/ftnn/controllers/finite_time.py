"""Finite-time control primitives of Liu & Zhang (2013), in NumPy.

Pure, vectorised functions of per-joint arrays (no model, no state). They state each term as the
paper writes it and are what the tests check by hand; FTC and NNFTC run the same terms compiled,
in one call per step (:mod:`ftnn.kernels.law`, tested equal to these to round-off):

- :func:`sig` — ``Sig(ξ)^α`` of eq. (7) with ``sgn(0) = 0`` (eq. 8);
- :func:`virtual_control` — ``φ(x1) = −K1 Sig(x1)^α`` of eq. (10);
- :func:`virtual_control_rate` — ``φ̇(x1)`` with the singularity guard of Remark 1, eq. (24);
- :func:`sat` — the per-joint boundary layer of Remark 3, eq. (25);
- :func:`unit_vector_term` — ``z/‖z‖`` of eqs. (30)/(46) with the boundary layer of Remark 6,
  eq. (39);
- :func:`settling_time_bound` — the settling-time estimate of eq. (23) (a run's measured
  settling next to it: :func:`ftnn.analysis.metrics.settling_report`).

On eq. (23) and Lemma 2.3 (checked, not only transcribed): if ``V̇ ≤ −k V^μ`` with ``0 < μ < 1``,
then ``d/dt V^(1−μ) = (1−μ) V^(−μ) V̇ ≤ −(1−μ) k``, so ``V`` reaches 0 no later than
``T = V(x0)^(1−μ) / (k (1−μ))`` — eq. (4) with ``c = k``, and eq. (23) is exactly that. The constant
``k`` follows from eqs. (15)/(19): ``Σ k1i |x1i|^(1+α) ≥ k1min Σ (x1i²)^μ ≥ k1min (Σ x1i²)^μ =
2^μ k1min V1^μ`` (subadditivity of ``s ↦ s^μ`` for μ < 1), likewise for ``z``, and
``k (V1^μ + Vz^μ) ≥ k (V1 + Vz)^μ``; so ``k = min(2^μ k1min, 2^μ k2min)`` as printed. It is an
upper bound for the *ideal* continuous-time loop (uncertainty dominated by the robust term, exact
φ̇): the guard of eq. (24) and the boundary layers of eqs. (25)/(39) only change the dynamics inside
``|x1i| < λ`` / ``|z| < δ``, so the bound is a bound on the time to reach those small sets.
Dimensionally the sum ``½x1ᵀx1 + ½zᵀz`` adds rad² and (rad/s)² (and the design feeds ``−x1`` into
``ż``): the formula is a statement about the numbers in SI units, as in the paper, not a
unit-consistent one — ``T`` changes if the units of ``x1`` and ``z`` are rescaled differently.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np

from ..errors import DimensionError, ParameterError
from ..validation import per_joint


def check_exponent(name: str, value: Any, hint: str = "") -> float:
    """An exponent of a Sig(·)^α term as a float in the open interval (0, 1), else ParameterError.

    ``hint`` is added to the message (where the paper advises a range).
    """
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number in (0, 1), got {value!r}") from None
    if not (0.0 < x < 1.0):  # False for NaN too
        raise ParameterError(f"{name} must lie in the open interval (0, 1){hint}, got "
                             f"{name} = {value!r}")
    return x


def check_alpha(alpha: Any) -> float:
    """The exponent α of eq. (7), see :func:`check_exponent`."""
    return check_exponent("alpha", alpha, " (eq. 7; Remark 2 advises 0.7 < alpha < 0.9)")


def sig(x: np.ndarray, alpha: float | np.ndarray) -> np.ndarray:
    """``Sig(x)^α = |x|^α sgn(x)`` elementwise, eq. (7), with ``sgn(0) = 0`` (eq. 8).

    ``copysign(|x|^α, x)`` gives ``±0`` at ``x = ±0``, i.e. 0, as eq. (8) requires.
    """
    return np.copysign(np.abs(x) ** alpha, x)


def virtual_control(x1: np.ndarray, k1: np.ndarray, alpha: float) -> np.ndarray:
    """``φ(x1) = −K1 Sig(x1)^α``, eq. (10), with ``K1 = diag(k1)``."""
    return -k1 * sig(x1, alpha)


def virtual_control_rate(x1: np.ndarray, dx1: np.ndarray, k1: np.ndarray, alpha: float,
                         lam: float | np.ndarray, Delta: np.ndarray | float) -> np.ndarray:
    """``φ̇(x1)``, the time derivative of eq. (10), guarded as in Remark 1, eq. (24).

    Per joint i (``ẋ1i = dx1[i]``, the measured ``ė_i``)::

        φ̇i = −k1i α |x1i|^(α−1) ẋ1i   if |x1i| ≥ λ and ẋ1i ≠ 0
        φ̇i = −k1i α |Δi|^(α−1)  ẋ1i   if |x1i| < λ and ẋ1i ≠ 0
        φ̇i = 0                        if ẋ1i = 0

    The third branch is the product with ``ẋ1i = 0`` (the base is ≥ min(λ, Δ) > 0, so finite).

    Args:
        x1: e = q ⊖ q_d, shape (n,) [rad].
        dx1: ẋ1 = ė, shape (n,) [rad/s].
        k1: K1 diagonal, shape (n,).
        alpha: α in (0, 1).
        lam: λ > 0 [rad].
        Delta: Δ > 0, scalar or shape (n,) [rad].

    """
    base = np.where(np.abs(x1) >= lam, np.abs(x1), Delta)
    return (-alpha) * k1 * base ** (alpha - 1.0) * dx1


def sat(z: np.ndarray, delta: float | np.ndarray) -> np.ndarray:
    """Per-joint saturation of Remark 3, eq. (25): ``sgn(z/δ)`` if ``|z/δ| ≥ 1``, else ``z/δ``."""
    return np.minimum(np.maximum(z / delta, -1.0), 1.0)  # np.clip, without its Python wrapper


#: Readings of the boundary layer of eq. (39) accepted by :func:`unit_vector_term`.
Boundary = Literal["paper", "linear", "none"]
BOUNDARIES: tuple[Boundary, ...] = ("paper", "linear", "none")


def unit_vector_term(z: np.ndarray, delta: float | np.ndarray, boundary: Boundary = "paper",
                     groups: np.ndarray | None = None) -> np.ndarray:
    """The direction ``z/‖z‖`` of the robust term of eqs. (30)/(46), with a boundary layer, per
    unit: the joints of one unit (``groups``) share a norm, so a robot mixing revolute and
    prismatic joints never adds (rad/s)² to (m/s)² (docs/equations.md, "Units inside the laws").

    The robust acceleration is ``−K3 · unit_vector_term(z)`` (then multiplied by ``M0``).

    Args:
        z: shape (n,), or (..., n): a batch of vectors, each along the last axis.
        delta: δ > 0, boundary-layer thickness (of ``‖z_g‖``, in the unit of z), a scalar or
            per joint (n,) (the same value on the joints of one group); for a batch also
            (..., 1).
        boundary: Which law to use inside ``‖z_g‖ < δ``:

            - ``"paper"`` (default): eq. (39) read as ``z / (‖z‖ + δ)``; outside, ``z/‖z‖``. The
              printed ``−g⁻¹ z/‖z‖ + δ K3`` is taken to mean ``−g⁻¹ K3 z/(‖z‖ + δ)``. It is
              Lipschitz inside the layer (gain ≤ 1/δ) but *not* continuous at ``‖z‖ = δ``:
              the magnitude jumps from ½ (inside) to 1 (outside).
            - ``"linear"``: ``z / max(‖z‖, δ)``, the vector analogue of eq. (25), continuous.
            - ``"none"``: eq. (46) as printed, ``z/‖z‖`` for ``z ≠ 0`` and 0 at ``z = 0``.
        groups: The unit group of each joint (n,) (integers: joints of one position unit
            share one); None = one group, the paper's ``‖z‖`` over every joint.

    """
    if groups is not None and np.unique(groups).size > 1:
        per_joint = np.ndim(delta) == 1
        out = np.empty(np.shape(z))
        for g in np.unique(groups):
            mask = groups == g
            out[..., mask] = unit_vector_term(z[..., mask], np.asarray(delta)[mask] if per_joint
                                              else delta, boundary)
        return out
    if np.ndim(delta) == 1:  # per joint, one group here: its joints share one δ
        delta = float(np.asarray(delta)[0])
    if z.ndim > 1:  # a batch of vectors along the last axis (lockstep runs, ftnn.sweep)
        return _unit_vector_terms(z, delta, boundary)
    # scaled: sqrt(z·z) loses precision once z·z is subnormal (|z| < 1e-154); Python floats
    # are unpacked faster than NumPy scalars
    nz = math.hypot(*z.tolist())
    if boundary == "paper":
        return z / nz if nz >= delta else z / (nz + delta)
    if boundary == "linear":
        return z / max(nz, delta)
    if boundary == "none":
        return z / nz if nz > 0.0 else np.zeros_like(z)
    raise ParameterError(f"boundary must be one of {list(BOUNDARIES)}, got {boundary!r}")


def _unit_vector_terms(z: np.ndarray, delta: float | np.ndarray, boundary: Boundary,
                       ) -> np.ndarray:
    """:func:`unit_vector_term` of each z[..., :] (``delta`` scalar or broadcast as (..., 1))."""
    nz = np.hypot.reduce(z, axis=-1, keepdims=True)  # scaled, as math.hypot
    if boundary == "paper":
        return z / np.where(nz >= delta, nz, nz + delta)
    if boundary == "linear":
        return z / np.maximum(nz, delta)
    if boundary == "none":
        return np.where(nz > 0.0, z / np.where(nz > 0.0, nz, 1.0), 0.0)
    raise ParameterError(f"boundary must be one of {list(BOUNDARIES)}, got {boundary!r}")


def settling_time_bound(x1_0: Any, z_0: Any, k1: Any, k2: Any, alpha: float) -> float:
    """Upper bound on the settling time of ``(x1, z)``, eq. (23) [s].

    ``T ≤ V2(x0)^(1−μ) / (k (1−μ))`` with ``V2 = ½x1ᵀx1 + ½zᵀz``, ``μ = (1+α)/2`` and
    ``k = min(2^μ min k1i, 2^μ min k2i)`` (see the module docstring for the derivation).

    Args:
        x1_0: x1(0) = e(0), shape (n,) [rad].
        z_0: z(0) = ė(0) + K1 Sig(e(0))^α, shape (n,) [rad/s].
        k1, k2: K1, K2 diagonals, scalars or shape (n,), > 0.
        alpha: α in (0, 1).

    """
    x1 = np.atleast_1d(np.asarray(x1_0, dtype=float))
    z = np.atleast_1d(np.asarray(z_0, dtype=float))
    if x1.ndim != 1 or z.shape != x1.shape:
        raise DimensionError(
            f"x1_0 and z_0 must both have shape (n,), got {x1.shape} and {z.shape}"
        )
    n = x1.shape[0]
    a = check_alpha(alpha)
    k1 = per_joint("k1", k1, n, minimum=0.0, strict=True)
    k2 = per_joint("k2", k2, n, minimum=0.0, strict=True)
    mu = 0.5 * (1.0 + a)
    k = min(2.0**mu * k1.min(), 2.0**mu * k2.min())
    v2 = 0.5 * float(x1 @ x1) + 0.5 * float(z @ z)
    return v2 ** (1.0 - mu) / (k * (1.0 - mu))
