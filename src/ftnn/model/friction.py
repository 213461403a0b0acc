"""Joint friction: viscous plus Coulomb, ``f(v) = fv v + fc sgn(v)`` per joint (eq. 51's f_i).

The plant does not integrate ``sgn(v)`` explicitly (it would chatter around v = 0); it treats the
Coulomb part as an implicit impulse (see :mod:`ftnn.plants.pinocchio`). :meth:`Friction.torque` is the
model a controller may use as its nominal friction F0 (FIDC, eq. 52).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..validation import per_joint, strict_keywords


@strict_keywords
@dataclass(frozen=True)
class Friction:
    """Per-joint viscous + Coulomb friction.

    Attributes:
        viscous: fv, shape (nv,) [N·m·s/rad] (or N·s/m for prismatic joints).
        coulomb: fc, shape (nv,) [N·m] (or N).

    """

    viscous: np.ndarray
    coulomb: np.ndarray

    @classmethod
    def create(cls, nv: int, viscous: ArrayLike = 0.0, coulomb: ArrayLike = 0.0) -> Friction:
        """Friction from scalars or per-joint sequences, validated."""
        return cls(
            per_joint("viscous friction", viscous, nv, minimum=0.0),
            per_joint("coulomb friction", coulomb, nv, minimum=0.0),
        )

    @classmethod
    def from_model(cls, model: pin.Model) -> Friction:
        """The URDF's ``<dynamics damping friction>`` values as parsed by Pinocchio."""
        return cls.create(model.nv, np.array(model.damping), np.array(model.friction))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.viscous.shape[0]

    @property
    def has_coulomb(self) -> bool:
        """True if any joint has Coulomb friction."""
        return bool(np.any(self.coulomb > 0))

    def torque(self, v: np.ndarray) -> np.ndarray:
        """``fv v + fc sgn(v)``, shape (nv,): the friction torque opposing motion."""
        return self.viscous * v + self.coulomb * np.sign(v)
