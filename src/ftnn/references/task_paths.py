"""Target paths of one frame in the world: position p(t) [m] and, unless free, rotation R(t),
with their first and second derivatives (ṗ, p̈ [m/s, m/s²]; ω, ω̇ in the world frame [rad/s,
rad/s²]). Each starts from the frame's pose at t = 0 at rest, so a robot standing still follows
it without a step; :mod:`.task_space` turns one into a joint-space reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..validation import strict_keywords
from .spline import PiecewiseQuintic, check_times, knot_derivatives

__all__ = ["Circle", "Segments", "Sequence", "TaskPath", "TaskSample", "rpy_matrix"]


@strict_keywords
class TaskSample(NamedTuple):
    """A path at T instants: ``p``, ``v``, ``a`` (T, 3) [m, m/s, m/s²]; ``R`` (T, 3, 3) or None
    (orientation free); ``w``, ``dw`` (T, 3) [rad/s, rad/s²] world-frame angular velocity and
    acceleration (zeros when free).
    """

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    R: np.ndarray | None
    w: np.ndarray
    dw: np.ndarray


class TaskPath:
    """Base class of the target paths: :meth:`sample` at times (T,) [s]."""

    def sample(self, times: ArrayLike) -> TaskSample:
        """The path at ``times`` (T,) [s]."""
        raise NotImplementedError


def _vec3(what: str, value: ArrayLike) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{what} must be 3 finite numbers [x, y, z], got "
                             f"{np.asarray(value).tolist()}")
    return arr


def rpy_matrix(what: str, rpy: ArrayLike) -> np.ndarray:
    """Rotation (3, 3) of roll, pitch, yaw [rad] (Pinocchio's convention: R = Rz(y) Ry(p) Rx(r))."""
    r = _vec3(what, rpy)
    return np.asarray(pin.rpy.rpyToMatrix(*r), dtype=float)


def smoothstep(t: np.ndarray, t0: float, duration: float) -> tuple[np.ndarray, ...]:
    """Quintic time scaling s(t) from 0 at t0 to 1 at t0 + duration, with ṡ, s̈ (zero at both ends)."""
    x = np.clip((t - t0) / duration, 0.0, 1.0)
    inside = (t > t0) & (t < t0 + duration)
    s = x**3 * (10 - 15 * x + 6 * x * x)
    ds = np.where(inside, 30 * x * x * (1 - x) ** 2 / duration, 0.0)
    dds = np.where(inside, 60 * x * (1 - x) * (1 - 2 * x) / duration**2, 0.0)
    return s, ds, dds


@strict_keywords
@dataclass(frozen=True)
class Segments(TaskPath):
    """Timed poses: positions through a C² spline (:mod:`.spline`), rotations by segment.

    Positions pass through every pose at its time (velocity and acceleration zero at the first
    and last, continuous between). Each rotation segment is R_k exp(s(t) log(R_kᵀ R_{k+1})), with
    s the quintic time scaling of the segment, so the frame turns about one fixed axis per
    segment and its angular velocity is zero at every pose. ``rotations`` None: orientation free.
    """

    times: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray | None

    def __post_init__(self) -> None:
        check_times("poses times", self.times)
        v, a = knot_derivatives(self.times, self.positions)
        object.__setattr__(self, "_spline", PiecewiseQuintic(
            times=self.times, positions=self.positions, velocities=v, accelerations=a))

    def sample(self, times: ArrayLike) -> TaskSample:
        """The path at ``times`` (T,) [s]."""
        t = np.asarray(times, dtype=float).ravel()
        p, v, a = self._spline.sample(t)  # type: ignore[attr-defined]
        zeros = np.zeros((t.size, 3))
        if self.rotations is None:
            return TaskSample(p, v, a, None, zeros, zeros.copy())
        knots = self.times
        seg = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, knots.size - 2)
        R = np.empty((t.size, 3, 3))
        w, dw = zeros.copy(), zeros.copy()
        for k in np.unique(seg):
            idx = np.flatnonzero(seg == k)
            R0, R1 = self.rotations[k], self.rotations[k + 1]
            phi = np.asarray(pin.log3(R0.T @ R1))
            s, ds, dds = smoothstep(t[idx], knots[k], knots[k + 1] - knots[k])
            axis = R0 @ phi  # ω = R0 φ ṡ in the world frame (φ is constant on the segment)
            for j, i in enumerate(idx):
                R[i] = R0 @ pin.exp3(s[j] * phi)
            w[idx], dw[idx] = ds[:, None] * axis, dds[:, None] * axis
        return TaskSample(p, v, a, R, w, dw)


def _ramped_phase(t: np.ndarray, omega: float, ramp: float,
                  end: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Phase θ, θ̇, θ̈ at ``t`` of a turn whose rate rises from 0 to ``omega`` [rad/s] over
    ``ramp`` [s] by a quintic time scaling, stays there and, with ``end`` [s], falls back to 0
    over the last ``ramp`` seconds (the mirror image), the phase then held.
    """
    if ramp <= 0:
        t_end = np.inf if end is None else end
        tc = np.minimum(t, t_end)
        inside = t < t_end
        return omega * tc, np.where(inside, omega, 0.0), np.zeros(t.shape)

    def up(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x = np.clip(tt / ramp, 0.0, 1.0)
        # θ̇ = ω s(t/ramp): θ = ω ramp ∫ s, ∫₀ˣ s = 2.5x⁴ − 3x⁵ + x⁶ (= 1/2 at x = 1)
        theta = np.where(tt < ramp, omega * ramp * x**4 * (2.5 - 3 * x + x * x),
                         omega * (0.5 * ramp + (tt - ramp)))
        s, ds, _ = smoothstep(tt, 0.0, ramp)
        return theta, omega * s, omega * ds

    theta, dtheta, ddtheta = up(t)
    if end is not None:
        down = t > end - ramp
        total = omega * (end - ramp)  # the phase at the end: ramp/2 + cruise + ramp/2
        th, dth, ddth = up(np.maximum(end - t[down], 0.0))
        theta[down], dtheta[down], ddtheta[down] = total - th, dth, -ddth
    return theta, dtheta, ddtheta


@strict_keywords
@dataclass(frozen=True)
class Circle(TaskPath):
    """A circle of ``radius`` [m] about ``center`` in the plane of unit ``normal``, starting at
    ``start`` (on the circle) at rest: the phase θ speeds up over ``ramp`` [s] by a quintic time
    scaling of its rate, then turns at 2π/``period`` (counter-clockwise about ``normal``); with
    ``turns``, it slows down over the last ``ramp`` seconds and stops after that many turns (at
    t = turns · period + ramp), else it turns on. The rotation ``R`` is held (or free, None).
    """

    center: np.ndarray
    normal: np.ndarray
    start: np.ndarray
    period: float
    ramp: float
    R: np.ndarray | None
    turns: float | None = None

    @property
    def duration(self) -> float | None:
        """When the circle stops [s] (None: it turns on)."""
        return None if self.turns is None else self.turns * self.period + self.ramp

    def sample(self, times: ArrayLike) -> TaskSample:
        """The path at ``times`` (T,) [s]."""
        t = np.asarray(times, dtype=float).ravel()
        e1 = self.start - self.center
        r = float(np.linalg.norm(e1))
        e1 = e1 / r
        e2 = np.cross(self.normal, e1)
        omega = 2 * np.pi / self.period
        theta, dtheta, ddtheta = _ramped_phase(t, omega, self.ramp, self.duration)
        c, s_ = np.cos(theta)[:, None], np.sin(theta)[:, None]
        radial = c * e1 + s_ * e2
        tangent = -s_ * e1 + c * e2
        p = self.center + r * radial
        v = r * dtheta[:, None] * tangent
        a = r * (ddtheta[:, None] * tangent - (dtheta**2)[:, None] * radial)
        zeros = np.zeros((t.size, 3))
        R = None if self.R is None else np.broadcast_to(self.R, (t.size, 3, 3)).copy()
        return TaskSample(p, v, a, R, zeros, zeros.copy())


@strict_keywords
@dataclass(frozen=True)
class Sequence(TaskPath):
    """Paths one after another: path k runs from ``starts[k]`` [s] (its own time 0 there), each
    starting where and as the one before ended (at rest: every segment starts and ends at rest),
    the last held after its end. ``durations`` (K,) [s] of the segments.
    """

    starts: np.ndarray
    durations: np.ndarray
    paths: tuple[TaskPath, ...]

    @property
    def duration(self) -> float:
        """The end of the last segment [s]."""
        return float(self.starts[-1] + self.durations[-1])

    def segment_at(self, times: ArrayLike) -> np.ndarray:
        """The index of the segment running at each of ``times`` (T,) [s]."""
        t = np.asarray(times, dtype=float).ravel()
        return np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0, len(self.paths) - 1)

    def sample(self, times: ArrayLike) -> TaskSample:
        """The path at ``times`` (T,) [s]."""
        t = np.asarray(times, dtype=float).ravel()
        seg = self.segment_at(t)
        out = [np.zeros((t.size, 3)) for _ in range(5)]
        R: np.ndarray | None = np.empty((t.size, 3, 3))
        for k in np.unique(seg):
            idx = np.flatnonzero(seg == k)
            x = self.paths[k].sample(t[idx] - self.starts[k])
            for arr, part in zip(out, (x.p, x.v, x.a, x.w, x.dw)):
                arr[idx] = part
            if x.R is None or R is None:
                R = None
            else:
                R[idx] = x.R
        p, v, a, w, dw = out
        return TaskSample(p, v, a, R, w, dw)
