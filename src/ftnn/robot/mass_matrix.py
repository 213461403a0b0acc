"""The dynamic check of a built model: M(q) finite, symmetric and positive definite.

The XML checks (:mod:`ftnn.robot.checks`) see one link at a time; this check sees what Pinocchio
built from all of them: a moving joint that carries only massless links, or two coaxial joints
separated only by massless links, gives a singular joint-space inertia matrix M(q).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UrdfError
from ..io.files import available_memory
from .limits import joint_limits

__all__ = ["MAX_DATA_BYTES", "check_mass_matrix", "check_model_size"]

#: Bytes of one Pinocchio ``Data`` per nv³, as measured (its second-order derivative tensors,
#: nv × nv × nv each, dominate beyond a few dozen joints: 1.1 GB at nv = 256).
DATA_BYTES_PER_NV3 = 64

#: Largest ``Data`` a model may need [bytes] (a run makes one per model, plant and controller).
MAX_DATA_BYTES = 2 * 2**30


def check_model_size(nv: int, path: str | Path) -> None:
    """Refuse a model whose Pinocchio ``Data`` would not fit, before any is made.

    Raises:
        UrdfError: naming the degrees of freedom, the size and the limit.

    """
    need = DATA_BYTES_PER_NV3 * nv**3
    free = available_memory()
    cap = MAX_DATA_BYTES if free is None else min(MAX_DATA_BYTES, free // 4)
    if need > cap:
        raise UrdfError(f"{path}: the model is too large: with {nv} degrees of freedom one "
                        f"Pinocchio Data takes about {need / 1e9:.3g} GB (it grows as nv³), more "
                        f"than the {cap / 1e9:.3g} GB allowed")


def _sample_configurations(model: Any, samples: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Neutral configuration plus ``samples`` random ones within the model's position limits."""
    import pinocchio as pin

    q0 = pin.neutral(model)
    lo, hi = joint_limits(model)  # per velocity index, ±inf where a joint is unbounded
    qs = [q0]  # sampled with numpy: never touch Pinocchio's global random generator
    for _ in range(samples):
        q, v = q0.copy(), np.zeros(model.nv)
        for jm in model.joints[1:]:
            iq, iv, nq, nv = jm.idx_q, jm.idx_v, jm.nq, jm.nv
            if nv == 0:
                continue
            sv = slice(iv, iv + nv)
            if np.all(np.isfinite(lo[sv]) & np.isfinite(hi[sv])):  # bounded, so nq == nv
                q[iq : iq + nq] = rng.uniform(lo[sv], hi[sv])
            else:  # unbounded or Lie-group joint: random tangent step from neutral
                v[sv] = rng.uniform(-math.pi, math.pi, nv)
        qs.append(np.asarray(pin.integrate(model, q, v)))
    return qs


def check_mass_matrix(
    model: Any,
    path: str | Path,
    joint_names: Sequence[str] | None = None,
    samples: int = 5,
    seed: int = 0,
    hint: str = "",
) -> None:
    """Raise :class:`UrdfError` unless M(q) is finite, symmetric and positive definite.

    M is evaluated with ``pin.crba`` at the neutral configuration and ``samples`` random
    configurations within the position limits. ``joint_names`` (one per velocity index) overrides
    the names taken from ``model``. M counts as singular when its smallest eigenvalue is
    ``<= 1e-12`` times its largest; the message names the joints whose column of M is (near) zero
    (a moving joint carrying only massless links) or, failing that, the joints in the null
    direction. ``hint`` ends the message of a singular M (the way forward the caller knows).
    """
    import pinocchio as pin

    if joint_names is None:
        joint_names = [""] * model.nv
        for name, jm in zip(model.names[1:], model.joints[1:], strict=True):
            for k in range(jm.idx_v, jm.idx_v + jm.nv):
                joint_names[k] = name if jm.nv == 1 else f"{name}[{k - jm.idx_v}]"
    elif len(joint_names) != model.nv:
        raise ValueError(f"joint_names has {len(joint_names)} entries, model.nv is {model.nv}")
    if model.nv == 0:
        raise UrdfError(f"{path}: the model has no moving joints")
    check_model_size(model.nv, path)
    data = model.createData()
    rng = np.random.default_rng(seed)
    for q in _sample_configurations(model, samples, rng):
        M = np.array(pin.crba(model, data, q))
        qs = np.array2string(np.asarray(q), precision=3, separator=", ")
        if not np.all(np.isfinite(M)):
            bad = sorted({joint_names[i] for i in np.argwhere(~np.isfinite(M))[:, 0]})
            raise UrdfError(f"{path}: M(q) is not finite at q={qs} (joints {bad})")
        scale = max(np.abs(M).max(), 1e-300)
        if not np.allclose(M, M.T, rtol=0, atol=1e-9 * scale):
            raise UrdfError(f"{path}: M(q) is not symmetric at q={qs}")
        ev, vecs = np.linalg.eigh(0.5 * (M + M.T))
        if ev[-1] > 0 and ev[0] > 1e-12 * ev[-1]:
            continue
        zero_cols = [
            joint_names[i] for i in range(model.nv) if np.abs(M[:, i]).max() <= 1e-12 * scale
        ]
        if zero_cols:
            js = ", ".join(f"'{n}'" for n in zero_cols)
            raise UrdfError(
                f"{path}: a moving link without mass: joint {js} moves only massless links (no "
                f"<inertial>, or mass 0); M(q) is singular at q={qs}{hint}"
            )
        null = np.abs(vecs[:, 0])
        js = ", ".join(f"'{joint_names[int(i)]}'" for i in np.flatnonzero(null > 0.1 * null.max()))
        raise UrdfError(
            f"{path}: M(q) is singular at q={qs} (min/max eigenvalue {ev[0]:.3g}/{ev[-1]:.3g}); "
            f"joints {js} move together without independent inertia (e.g. coincident axes "
            f"separated only by massless links){hint}"
        )
