"""Repairs of small inertial defects: the physics (nearest physical tensor) and the XML rewrite.

Policy (docs/urdf.md has the full table):

* ``mass = 0`` with a non-zero inertia tensor: the link is treated as massless, its inertia
  dropped. Exporters write this for frame or "static" links; Pinocchio would otherwise merge the
  tensor into the parent body (a 0.1 kg·m² flange on a 0.01 kg·m² wrist, silently).
* A rotational inertia whose principal moments break the triangle inequality (or positive
  definiteness, which the triangle inequalities imply) by at most :data:`INERTIA_REPAIR_RTOL` of
  the largest principal moment is replaced by the *nearest physical tensor* in the Frobenius
  norm: same principal axes, principal moments projected onto the physical cone
  ``{λ : λi + λj >= λk for all i, j, k}``. Violations up to :data:`INERTIA_RTOL` are printing
  rounding and are accepted unchanged; beyond :data:`INERTIA_REPAIR_RTOL` the file is refused.

Why the projection keeps the axes: for symmetric ``I`` (eigenvalues λ, sorted) and any ``J``
(eigenvalues μ, sorted), ``‖I − J‖_F >= ‖λ − μ‖`` (Hoffman–Wielandt), with equality when ``J``
has ``I``'s eigenvectors in the same order. The physical set is permutation-invariant and convex,
so the nearest physical ``J`` is ``R diag(P(λ)) Rᵀ`` with ``P`` the Euclidean projection onto
the cone in R³, computed exactly by enumerating its faces.

The repair is applied to the XML *before* Pinocchio builds the model (:func:`repaired_xml`), so
Pinocchio's merge of fixed links into their parent body sees the repaired values.
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..validation import strict_keywords

__all__ = [
    "INERTIA_REPAIR_RTOL",
    "INERTIA_RTOL",
    "Repair",
    "inertia_violation",
    "nearest_physical_inertia",
    "project_moments",
    "repaired_xml",
]

#: Violations of the triangle inequality / positive semi-definiteness up to this fraction of the
#: largest principal moment are accepted unchanged: the rounding of values printed with about
#: four significant digits.
INERTIA_RTOL = 1e-4
#: Violations up to this fraction (1 %) are repaired (nearest physical tensor, with a warning):
#: CAD exports rounded to three digits, or a thin rod's near-zero moment printed as -1e-6.
#: Beyond it the tensor is refused as wrong, not rounded.
INERTIA_REPAIR_RTOL = 1e-2

#: Rows a with ``a · λ >= 0`` for every permutation: the triangle inequalities on (λ1, λ2, λ3).
#: Adding two of them gives ``λi >= 0``, so they imply positive semi-definiteness.
_TRIANGLE = np.array([[1.0, 1.0, -1.0], [1.0, -1.0, 1.0], [-1.0, 1.0, 1.0]])


def inertia_violation(moments: Sequence[float] | np.ndarray) -> float:
    """Largest triangle-inequality violation ``max(λk − λi − λj, 0)`` over the largest ``|λ|``.

    Args:
        moments: Principal moments [kg·m²], shape (3,).

    Returns 0 for a physical tensor (and for the all-zero tensor of a point mass).

    """
    lam = np.asarray(moments, dtype=float)
    scale = float(np.abs(lam).max())
    if scale == 0.0:
        return 0.0
    return max(float(-(_TRIANGLE @ lam).min()), 0.0) / scale


def project_moments(moments: Sequence[float] | np.ndarray) -> np.ndarray:
    """Euclidean projection of principal moments (3,) onto ``{λ : λi + λj >= λk}`` [kg·m²].

    Exact: the projection lies in the relative interior of one face of the polyhedral cone and is
    the orthogonal projection onto that face's subspace; every face is tried, the nearest feasible
    candidate is the projection.
    """
    lam = np.asarray(moments, dtype=float)
    if np.all(_TRIANGLE @ lam >= 0.0):
        return lam.copy()
    tol = 1e-12 * float(np.abs(lam).max())
    best, best_d = np.zeros(3), float(np.linalg.norm(lam))  # all three active: the origin
    for k in (1, 2):
        for rows in itertools.combinations(range(3), k):
            a = _TRIANGLE[list(rows)]
            x = lam - a.T @ np.linalg.solve(a @ a.T, a @ lam)
            d = float(np.linalg.norm(x - lam))
            if np.all(_TRIANGLE @ x >= -tol) and d < best_d:
                best, best_d = x, d
    best[np.abs(best) <= tol] = 0.0  # an exact zero, not the rounding left of it
    return best


def nearest_physical_inertia(inertia: np.ndarray) -> np.ndarray:
    """Nearest physical rotational inertia (3, 3) to a symmetric ``inertia`` (3, 3), Frobenius norm.

    Same principal axes, principal moments projected by :func:`project_moments` [kg·m²].
    """
    sym = 0.5 * (np.asarray(inertia, dtype=float) + np.asarray(inertia, dtype=float).T)
    lam, rot = np.linalg.eigh(sym)
    out = rot @ np.diag(project_moments(lam)) @ rot.T
    return np.asarray(0.5 * (out + out.T))


def percent(fraction: float) -> str:
    """A relative violation as text: ``0.0074`` -> ``"0.74 %"``, ``0.6`` -> ``"60 %"``."""
    pct = 100.0 * fraction
    return f"{pct:.0f} %" if pct >= 10 else f"{pct:.2g} %"


def _moments(values: Sequence[float]) -> str:
    return ", ".join(f"{v:.6g}" for v in values)


@strict_keywords
@dataclass(frozen=True)
class Repair:
    """One link whose rotational inertia ftnn changed at load.

    Attributes:
        path: The URDF file.
        link: The link's name.
        kind: ``"massless"`` (mass 0: inertia dropped), ``"inertia"`` (nearest physical tensor,
            within the 1 % tolerance) or ``"inertia-beyond"`` (the same, beyond the tolerance,
            asked for with ``repair_inertia``).
        problem: What was wrong, in words (e.g. "violates the triangle inequality by 0.74 %").
        before: Principal moments in the file [kg·m²], ascending, shape (3,).
        after: Principal moments used [kg·m²] (same principal axes), shape (3,).
        inertia: The tensor used, in the link's ``<inertial>`` frame [kg·m²], 3 × 3 nested tuples.
        carrier: The moving joint whose body carries the link, or None when the link is fixed to
            the world (then the repair has no effect on the dynamics).

    """

    path: Path
    link: str
    kind: str
    problem: str
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    carrier: str | None

    @property
    def change(self) -> float:
        """Relative size of the change, ``‖J − I‖_F / ‖I‖_F`` (file's tensor I, used J).

        Both share the principal axes, so this is ``‖after − before‖ / ‖before‖``; 1 for a
        massless repair (the whole tensor dropped), 0 for none.
        """
        before, after = np.asarray(self.before), np.asarray(self.after)
        norm = float(np.linalg.norm(before))
        return float(np.linalg.norm(after - before)) / norm if norm > 0 else 0.0

    @property
    def message(self) -> str:
        """The one-line warning: file, link, what was wrong, what was changed."""
        moments = f"principal moments {_moments(self.before)} → {_moments(self.after)} kg·m²"
        if self.kind == "massless":
            where = (
                "fixed to the world, no effect on the dynamics"
                if self.carrier is None
                else f"it would have been added to the body moved by joint '{self.carrier}'"
            )
            return (
                f"{self.path}: link '{self.link}': {self.problem}; treated as massless, inertia "
                f"dropped: {moments} ({where})"
            )
        text = (
            f"{self.path}: link '{self.link}': rotational inertia {self.problem}; replaced by the "
            f"nearest physical tensor (same principal axes): {moments}"
        )
        if self.kind == "inertia-beyond":
            text += (f", a change of {percent(self.change)} of the tensor (Frobenius norm), "
                     "beyond the 1 % repaired by default (--repair-inertia)")
        return text

    def as_dict(self) -> dict[str, object]:
        """JSON-ready record (lists instead of tuples, path as text)."""
        return {
            "link": self.link,
            "kind": self.kind,
            "problem": self.problem,
            "moments_before": list(self.before),
            "moments_after": list(self.after),
            "carrier_joint": self.carrier,
            "change": self.change,
            "message": self.message,
        }


def repaired_xml(root: ET.Element, repairs: Sequence[Repair]) -> str:
    """The URDF text of ``root`` with each repaired link's ``<inertia>`` replaced.

    Values are written with ``repr`` (round-trip exact). Only the six ``<inertia>`` attributes of
    the repaired links change; mass, centre of mass and frame stay as in the file.
    """
    by_link = {r.link: r for r in repairs}
    for link in root.findall("link"):
        rep = by_link.get(link.get("name", ""))
        if rep is None:
            continue
        el = link.find("inertial/inertia")
        assert el is not None  # a repair is only planned for a link with an <inertia>
        m = rep.inertia
        for key, (i, j) in (("ixx", (0, 0)), ("ixy", (0, 1)), ("ixz", (0, 2)),
                            ("iyy", (1, 1)), ("iyz", (1, 2)), ("izz", (2, 2))):
            el.set(key, repr(float(m[i][j])))
    return ET.tostring(root, encoding="unicode")
