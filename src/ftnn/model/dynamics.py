"""Rigid-body dynamics terms of one Pinocchio model (true or nominal), each from Pinocchio.

``M(q)`` comes from CRBA (symmetrised), ``C(q, v)`` from ``computeCoriolisMatrix``, ``G(q)`` from
``computeGeneralizedGravity``, ``C(q, v) v + G(q)`` from ``nonLinearEffects`` (RNEA with a = 0,
cheaper than forming C and the same vector), forward dynamics from ABA. Each instance owns its own
``pin.Data``, so a controller and the plant never share state. Pinocchio's Python functions
return fresh arrays (copies of ``data.M``, ``data.nle``, ...): the hot-path methods hand them on
without a second copy (``tests/test_dynamics.py`` checks that they do not alias ``data``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot.limits import joint_limits as joint_limits  # re-exported: it lives with the robot
from ..validation import strict_keywords


@strict_keywords
class Dynamics:
    """Dynamics of ``model`` with a private ``pin.Data``.

    All vectors are numpy arrays: ``q`` shape (nq,), ``v``/``a``/``tau`` shape (nv,).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.data = model.createData()
        self.nq, self.nv = model.nq, model.nv
        self._lower = np.tril_indices(model.nv, -1)
        # Pinocchio's Python crba and computeMinverse fill the whole matrix (its C++ fills the
        # upper triangle only): symmetrise only where this build does not, checked once away
        # from any symmetry.
        q = pin.integrate(model, pin.neutral(model), np.linspace(0.3, 0.9, model.nv))
        probe = pin.crba(model, self.data, q)
        self._crba_full = bool(np.array_equal(probe, probe.T))
        probe = pin.computeMinverse(model, self.data, q)
        self._minv_full = bool(np.array_equal(probe, probe.T))

    def _sym(self, upper: np.ndarray) -> np.ndarray:
        out = np.array(upper)
        out[self._lower] = out.T[self._lower]
        return out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), shape (nv, nv), symmetric positive definite [kg·m²]."""
        upper = pin.crba(self.model, self.data, q)
        return upper if self._crba_full else self._sym(upper)

    def mass_matrix_inverse(self, q: np.ndarray) -> np.ndarray:
        """M(q)⁻¹, shape (nv, nv), from Pinocchio's ``computeMinverse``."""
        upper = pin.computeMinverse(self.model, self.data, q)
        return upper if self._minv_full else self._sym(upper)

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Christoffel-consistent C(q, v), shape (nv, nv): Ṁ − 2C is skew-symmetric."""
        return np.array(pin.computeCoriolisMatrix(self.model, self.data, q, v))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q), shape (nv,) [N·m]."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, q))

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + G(q), shape (nv,) [N·m]."""
        return pin.nonLinearEffects(self.model, self.data, q, v)

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """RNEA: M(q) a + C(q, v) v + G(q), shape (nv,)."""
        return np.array(pin.rnea(self.model, self.data, q, v, a))

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """ABA: the acceleration a with M a + C v + G = tau, shape (nv,)."""
        return np.array(pin.aba(self.model, self.data, q, v, tau))

    def regressor(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint-torque regressor Y(q, v, a), shape (nv, 10·nbodies): Y π = M a + C v + G."""
        return np.array(pin.computeJointTorqueRegressor(self.model, self.data, q, v, a))

    def parameters(self) -> np.ndarray:
        """Inertial parameters π of every body (10 per body, Pinocchio's order), shape (10·nb,)."""
        return np.concatenate(
            [self.model.inertias[i].toDynamicParameters() for i in range(1, self.model.njoints)]
        )

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """½ vᵀ M(q) v [J]."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy [J]."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def difference(self, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        """q1 ⊖ q0 in the tangent space, shape (nv,) (wraps continuous joints)."""
        return pin.difference(self.model, q0, q1)

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Q ⊕ dq, shape (nq,)."""
        return pin.integrate(self.model, q, dq)
