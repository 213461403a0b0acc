"""A robot's configuration space, decided once: integrate, difference, coordinates.

Every module that moves between a Pinocchio configuration ``q`` (nq,) and joint coordinates
(nv,) asks a :class:`JointSpace` instead of deciding for itself. Where every joint is revolute
or prismatic (nq = nv and ``pin.integrate`` is ``q + dq``, checked once on the model), the space
is a *vector space* and the operations are NumPy's ``+`` and ``−`` (the hot path's fast case);
otherwise (continuous joints as (cos, sin), free flyers) they are Pinocchio's ``integrate`` and
``difference``. Joint coordinates are measured from the neutral configuration, so where the
neutral configuration is zero as well (:attr:`JointSpace.flat`), ``q`` *is* its coordinates.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..validation import strict_keywords

__all__ = ["JointSpace"]


@strict_keywords
class JointSpace:
    """The configuration space of ``model``.

    Attributes:
        nq: Configuration dimension.
        nv: Velocity (tangent) dimension: the number of joint coordinates.
        neutral: The neutral configuration (nq,), read-only.
        vector_space: True where ``q ⊕ dq = q + dq`` and ``q1 ⊖ q0 = q1 − q0`` exactly
            (revolute and prismatic joints).
        flat: ``vector_space`` with a zero neutral configuration: configurations are the joint
            coordinates themselves.

    The operations take one state, (nq,)/(nv,), or a batch with a leading axis, (B, nq)/(B, nv).

    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.nq, self.nv = model.nq, model.nv
        self.neutral = pin.neutral(model)
        self.neutral.setflags(write=False)
        q, dq = np.linspace(0.3, 0.9, model.nq), np.linspace(-0.7, 0.4, model.nv)
        self.vector_space = model.nq == model.nv and bool(
            np.array_equal(pin.integrate(model, q, dq), q + dq)
            and np.array_equal(pin.difference(model, q, dq), dq - q))
        self.flat = self.vector_space and not self.neutral.any()

    def __repr__(self) -> str:
        kind = "flat" if self.flat else "vector space" if self.vector_space else "manifold"
        return f"JointSpace(nq={self.nq}, nv={self.nv}, {kind})"

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q ⊕ dq``: the configuration reached from ``q`` by the displacement ``dq``."""
        if self.vector_space:
            return q + dq
        if np.ndim(q) == 1:
            return pin.integrate(self.model, q, dq)
        return np.array([pin.integrate(self.model, qi, di) for qi, di in zip(q, dq)])

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """``q1 ⊖ q0`` (nv,): the displacement that takes ``q0`` to ``q1``."""
        if self.vector_space:
            return q1 - q0
        if np.ndim(q0) == 1 and np.ndim(q1) == 1:
            return pin.difference(self.model, q0, q1)
        q0, q1 = np.broadcast_arrays(np.atleast_2d(q0), np.atleast_2d(q1))
        return np.array([pin.difference(self.model, a, b) for a, b in zip(q0, q1)])

    def configuration(self, coordinates: np.ndarray) -> np.ndarray:
        """The configuration (nq,) of joint coordinates (nv,) [rad or m]: neutral ⊕ coordinates."""
        return coordinates if self.flat else self.integrate(self.neutral, coordinates)

    def coordinates(self, q: np.ndarray) -> np.ndarray:
        """The joint coordinates (nv,) of a configuration (nq,): q ⊖ neutral."""
        return q if self.flat else self.difference(self.neutral, q)
