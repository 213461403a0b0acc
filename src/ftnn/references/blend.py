"""A start that meets the robot where it is: the reference begins at the initial state and blends
into its path.

With the path p(t) and the robot's initial state (q0, v0), the blended reference is
``r(t) = p(t) + w(t) δ(t)`` with the initial mismatch ``δ(t) = (q0 − p(0)) + (v0 − ṗ(0)) t`` and
the weight ``w(t) = 1 − (10 s³ − 15 s⁴ + 6 s⁵)``, ``s = t/T``: w(0) = 1, ẇ(0) = ẅ(0) = 0 and
w = ẇ = ẅ = 0 from T on. So r(0) = q0, ṙ(0) = v0 (no step in position or velocity, hence zero
tracking error and error rate at t = 0), r is C² and equals p from t = T.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..validation import positive, strict_keywords
from .trajectories import Trajectory, _vec

__all__ = ["Blend"]


@strict_keywords
@dataclass(frozen=True)
class Blend(Trajectory):
    """``path`` started from (``q0``, ``v0``) (joint coordinates, (nv,)) and joined by ``duration`` [s]."""

    path: Trajectory
    q0: np.ndarray
    v0: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        positive("blend duration", self.duration)
        nv = self.path.nv
        object.__setattr__(self, "q0", _vec("blend q0", self.q0, nv))
        object.__setattr__(self, "v0", _vec("blend v0", self.v0, nv))
        p0, pv0, _ = self.path.evaluate(0.0)
        object.__setattr__(self, "_mismatch", (self.q0 - p0, self.v0 - pv0))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.path.nv

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s], each (nv,)."""
        t = float(t)
        q, v, a = self.path.evaluate(t)
        if t >= self.duration:
            return q, v, a
        if t <= 0:
            return self.q0.copy(), self.v0.copy(), np.array(a, dtype=float)
        d0, d1 = self._mismatch  # type: ignore[attr-defined]
        s = t / self.duration
        w = 1 - s**3 * (10 - 15 * s + 6 * s * s)
        dw = -30 * s * s * (1 - s) ** 2 / self.duration
        ddw = -60 * s * (1 - s) * (1 - 2 * s) / self.duration**2
        delta = d0 + d1 * t
        return q + w * delta, v + dw * delta + w * d1, a + ddw * delta + 2 * dw * d1

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at each of ``times`` (T,) [s], each (T, nv)."""
        t = np.asarray(times, dtype=float).ravel()
        q, v, a = (np.array(x, dtype=float) for x in self.path.sample(t))
        d0, d1 = self._mismatch  # type: ignore[attr-defined]
        T = self.duration
        s = np.clip(t / T, 0.0, 1.0)[:, None]
        inside = ((t >= 0) & (t < T))[:, None]
        w = np.where(t[:, None] < 0, 1.0, 1 - s**3 * (10 - 15 * s + 6 * s**2))
        dw = np.where(inside, -30 * s**2 * (1 - s) ** 2 / T, 0.0)
        ddw = np.where(inside, -60 * s * (1 - s) * (1 - 2 * s) / T**2, 0.0)
        delta = d0 + d1 * t[:, None]
        q, v, a = q + w * delta, v + dw * delta + w * d1, a + ddw * delta + 2 * dw * d1
        start = t <= 0  # the initial state itself, not p(0) + (q0 − p(0)) with its round-off
        q[start], v[start] = self.q0, self.v0
        return q, v, a
