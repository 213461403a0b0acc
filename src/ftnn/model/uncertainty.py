"""Nominal models: physically consistent perturbed copies of the true model.

The controller never sees the true model. :func:`perturb` draws, per moving link, a new mass, centre
of mass and rotational inertia at a given relative level, in a parametrisation that cannot leave the
set of physical rigid bodies:

- mass ``m' = m (1 + level u_m)``, ``u_m ~ U(-1, 1)``, positive because ``level < 1``;
- centre of mass ``c' = c + level * r * u_c``, ``u_c ~ U(-1, 1)^3``, with ``r`` the link's size
  (the larger of ``|c|`` and its radius of gyration), so a link with its COM on the axis moves too;
- the density-weighted covariance ``Σ = ½ tr(I_c) 1 − I_c`` (positive semidefinite exactly when
  ``I_c`` satisfies the triangle inequality) has its principal values scaled by ``1 + level u_k``
  and is rotated by a random small rotation of angle ``level·π/2·u``; then ``I_c' = tr(Σ') 1 − Σ'``
  satisfies the triangle inequality by construction and ``m'`` rescales it with the mass.

``level = 0`` returns a model with identical inertias (bit for bit).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..validation import integer


def _rotation(rng: np.random.Generator, angle_scale: float) -> np.ndarray:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = angle_scale * rng.uniform(-1.0, 1.0)
    return pin.exp3(axis * angle)


def perturb_inertia(inertia: pin.Inertia, level: float, rng: np.random.Generator) -> pin.Inertia:
    """One physically consistent random perturbation of a body's inertia (see module docstring)."""
    m, c, ic = float(inertia.mass), np.array(inertia.lever), np.array(inertia.inertia)
    u_m, u_c, u_s = rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.0, 1.0, 3)
    rot = _rotation(rng, level * np.pi / 2)
    if level == 0.0:
        return pin.Inertia(inertia)
    sigma = 0.5 * np.trace(ic) * np.eye(3) - ic
    sigma = 0.5 * (sigma + sigma.T)
    w, vecs = np.linalg.eigh(sigma)
    w = np.clip(w, 0.0, None) * (1.0 + level * u_s)
    vecs = rot @ vecs
    sigma_new = (vecs * w) @ vecs.T
    m_new = m * (1.0 + level * u_m)
    size = max(float(np.linalg.norm(c)), float(np.sqrt(max(np.trace(sigma), 0.0) / max(m, 1e-300))))
    c_new = c + level * size * u_c
    ic_new = (m_new / m) * (np.trace(sigma_new) * np.eye(3) - sigma_new) if m > 0 else ic
    return pin.Inertia(m_new, c_new, 0.5 * (ic_new + ic_new.T))


def perturbation_level(level: float) -> float:
    """``level`` as a float in [0, 1), else a ParameterError naming it and the value."""
    try:
        x = float(level)
    except (TypeError, ValueError):
        x = math.nan
    if isinstance(level, bool) or not 0.0 <= x < 1.0:  # NaN fails the comparison too
        raise ParameterError(f"perturbation level must lie in [0, 1), got {level!r}")
    return x


def perturb(model: pin.Model, level: float, seed: int | np.random.Generator = 0) -> pin.Model:
    """Copy of ``model`` whose moving links' inertial parameters are perturbed by ``level``.

    Args:
        model: The true model (left untouched).
        level: Relative perturbation in [0, 1) (0.2 means up to ±20 % on mass, ...).
        seed: Seed or Generator; the same seed gives the same model, bit for bit.

    Returns:
        A new ``pin.Model`` with the same kinematics, joint limits and friction fields.

    """
    level = perturbation_level(level)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(
        integer("seed", seed, minimum=0))
    nominal = pin.Model(model)
    for i in range(1, model.njoints):
        nominal.inertias[i] = perturb_inertia(model.inertias[i], float(level), rng)
    return nominal


def is_physical(inertia: pin.Inertia, tol: float = 1e-12) -> bool:
    """True if mass > 0 and the rotational inertia is positive semidefinite with the triangle
    inequality (``I_a + I_b ≥ I_c`` for the principal moments).
    """
    if not inertia.mass > 0:
        return False
    moments = np.linalg.eigvalsh(np.array(inertia.inertia))
    scale = tol * max(1.0, float(np.max(np.abs(moments))))
    if moments[0] < -scale:
        return False
    a, b, c = moments
    return bool(a + b >= c - scale)
