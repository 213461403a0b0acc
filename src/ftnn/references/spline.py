"""The one interpolant of every user reference: a piecewise quintic through knots (t_k, q_k, v_k, a_k).

Each segment [t_k, t_{k+1}] is the quintic polynomial that matches position, velocity and
acceleration at both ends (a quintic Hermite segment), so the path is C² by construction and
passes exactly through every knot (at a knot time the segment starting there is evaluated at
τ = 0, which returns the knot's values bit for bit). Where the knots give no velocities and
accelerations, :func:`knot_derivatives` supplies them from the clamped C² cubic spline through the
positions (zero velocity and acceleration at the ends and at every stop).

Why this spline: a clamped cubic spline alone is C² and passes through the points with zero end
velocities, but its acceleration at the ends cannot also be set to zero, so a move from rest would
start with a step in the commanded acceleration (a torque step). The quintic segments keep the
cubic spline's interior velocities and accelerations (its smoothness, no overshoot beyond what
the cubic has) and add the free end and stop accelerations.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError, ParameterError
from ..validation import strict_keywords
from .trajectories import Trajectory

__all__ = ["PiecewiseQuintic", "knot_derivatives"]


def check_times(what: str, times: ArrayLike) -> np.ndarray:
    """``times`` (K,) [s] as floats, finite and strictly increasing, K ≥ 2 (names the first bad one)."""
    t = np.asarray(times, dtype=float).ravel()
    if t.size < 2:
        raise ParameterError(f"{what}: needs at least 2 times, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ParameterError(f"{what}: time #{bad[0]} is {t[bad[0]]} (must be finite)")
    step = np.flatnonzero(np.diff(t) <= 0)
    if step.size:
        i = step[0]
        raise ParameterError(f"{what}: times must increase strictly; t[{i + 1}] = {t[i + 1]:g} s "
                             f"after t[{i}] = {t[i]:g} s")
    return t


def _clamped_slopes(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Knot slopes (K, n) of the C² cubic spline through ``p`` (K, n) with zero end slopes.

    The C² condition on the Hermite cubic's slopes m_k, for each interior knot k:
    m_{k-1}/h_{k-1} + 2 (1/h_{k-1} + 1/h_k) m_k + m_{k+1}/h_k
    = 3 ((p_k − p_{k-1})/h_{k-1}² + (p_{k+1} − p_k)/h_k²); solved by the Thomas algorithm (O(K)).
    """
    k = t.size
    m = np.zeros_like(p)
    if k < 3:
        return m
    h = np.diff(t)
    inv = 1.0 / h
    d = np.diff(p, axis=0) * (inv * inv)[:, None]
    rhs = 3.0 * (d[:-1] + d[1:])  # (K-2, n), the interior knots
    diag = 2.0 * (inv[:-1] + inv[1:])
    lower, upper = inv[:-1], inv[1:]  # coefficients of m_{k-1} and m_{k+1}
    n = k - 2
    c = np.empty(n)
    r = np.empty_like(rhs)
    c[0] = upper[0] / diag[0]
    r[0] = rhs[0] / diag[0]
    for i in range(1, n):
        den = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / den
        r[i] = (rhs[i] - lower[i] * r[i - 1]) / den
    x = np.empty_like(rhs)
    x[-1] = r[-1]
    for i in range(n - 2, -1, -1):
        x[i] = r[i] - c[i] * x[i + 1]
    m[1:-1] = x
    return m


def knot_derivatives(times: np.ndarray, positions: np.ndarray,
                     stops: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (K, n) at the knots: the clamped C² cubic spline's.

    Velocity and acceleration are zero at the first and last knot and at every index in
    ``stops``; between two stops the spline is clamped at both. Interior accelerations are the
    cubic's (equal from both sides: it is C²).
    """
    t = np.asarray(times, float)
    p = np.asarray(positions, float)
    cuts = sorted({0, t.size - 1, *(int(i) for i in np.atleast_1d(stops if stops is not None
                                                                  else []))})
    v = np.zeros_like(p)
    a = np.zeros_like(p)
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        tt, pp = t[lo:hi + 1], p[lo:hi + 1]
        m = _clamped_slopes(tt, pp)
        h = np.diff(tt)[:, None]
        # the cubic's acceleration at the left end of each segment
        left = 6.0 * np.diff(pp, axis=0) / h**2 - (4.0 * m[:-1] + 2.0 * m[1:]) / h
        v[lo:hi + 1] = m
        a[lo + 1:hi] = left[1:]  # interior knots only: the ends of a run are rest points
    return v, a


@strict_keywords
@dataclass(frozen=True)
class PiecewiseQuintic(Trajectory):
    """C² path through knots: quintic Hermite segments (see the module docstring).

    Before the first knot and after the last the path holds that knot's position (velocity
    and acceleration zero there).

    Attributes:
        times: (K,) [s], strictly increasing.
        positions, velocities, accelerations: (K, nv) [rad, rad/s, rad/s²] at the knots.

    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    _coef: np.ndarray = field(init=False, repr=False, compare=False)  # (K-1, 6, nv)

    def __post_init__(self) -> None:
        t = check_times("knots", self.times)
        arrays = []
        for name in ("positions", "velocities", "accelerations"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2 or arr.shape[0] != t.size:
                raise DimensionError(f"knot {name} must have shape ({t.size}, nv), got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                k = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
                raise ParameterError(f"knot {name} at t = {t[k]:g} s are not finite: "
                                     f"{arr[k].tolist()}")
            arr.setflags(write=False)
            arrays.append(arr)
        p, v, a = arrays
        if not p.shape == v.shape == a.shape:
            raise DimensionError(f"knot positions, velocities, accelerations differ in shape: "
                                 f"{p.shape}, {v.shape}, {a.shape}")
        t.setflags(write=False)
        for name, arr in zip(("times", "positions", "velocities", "accelerations"), (t, p, v, a)):
            object.__setattr__(self, name, arr)
        h = np.diff(t)[:, None]
        dp = p[1:] - p[:-1] - v[:-1] * h - 0.5 * a[:-1] * h**2
        dv = (v[1:] - v[:-1] - a[:-1] * h) * h
        da = (a[1:] - a[:-1]) * h**2
        coef = np.stack([p[:-1], v[:-1], 0.5 * a[:-1],
                         (10 * dp - 4 * dv + 0.5 * da) / h**3,
                         (-15 * dp + 7 * dv - da) / h**4,
                         (6 * dp - 3 * dv + 0.5 * da) / h**5], axis=1)
        object.__setattr__(self, "_coef", coef)
        object.__setattr__(self, "_knots", t.tolist())  # bisect on floats: the scalar path

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.positions.shape[1]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s], each (nv,) (the control loop's call:
        one bisection and one (3, 6) × (6, nv) product).
        """
        t = float(t)
        knots = self._knots  # type: ignore[attr-defined]
        if not knots[0] <= t < knots[-1]:
            k = 0 if t < knots[0] else -1
            zero = np.zeros(self.nv)
            if t == knots[-1]:
                return (self.positions[-1].copy(), self.velocities[-1].copy(),
                        self.accelerations[-1].copy())
            return self.positions[k].copy(), zero, zero.copy()
        k = bisect_right(knots, t) - 1
        x = t - knots[k]
        x2 = x * x
        x3 = x2 * x
        powers = np.array([[1.0, x, x2, x3, x3 * x, x3 * x2],
                           [0.0, 1.0, 2 * x, 3 * x2, 4 * x3, 5 * x3 * x],
                           [0.0, 0.0, 2.0, 6 * x, 12 * x2, 20 * x3]])
        q, v, a = powers @ self._coef[k]
        return q, v, a

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at each of ``times`` (T,) [s], each (T, nv)."""
        t = np.asarray(times, dtype=float).ravel()
        knots = self.times
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
        tau = (t - knots[seg])[:, None]
        c = self._coef[seg]  # (T, 6, nv)
        q = c[:, 0] + tau * (c[:, 1] + tau * (c[:, 2] + tau * (c[:, 3] + tau * (c[:, 4]
                                                                            + tau * c[:, 5]))))
        v = c[:, 1] + tau * (2 * c[:, 2] + tau * (3 * c[:, 3] + tau * (4 * c[:, 4]
                                                                      + tau * 5 * c[:, 5])))
        a = 2 * c[:, 2] + tau * (6 * c[:, 3] + tau * (12 * c[:, 4] + tau * 20 * c[:, 5]))
        before, after = t < knots[0], t >= knots[-1]
        if before.any() or after.any():
            for mask, k in ((before, 0), (after, -1)):
                q[mask] = self.positions[k]
                v[mask] = 0.0
                a[mask] = 0.0
            last = t == knots[-1]  # the last knot itself: its own values, exactly
            v[last], a[last] = self.velocities[-1], self.accelerations[-1]
        return q, v, a
