"""Reference trajectories in joint coordinates: ``evaluate(t) -> (q_d, q̇_d, q̈_d)``, each (nv,).

Joint coordinates are angles [rad] (or positions [m]) measured from the model's neutral
configuration; :meth:`ftnn.robot.Robot.configuration` maps them to a Pinocchio ``q`` (nq,), which
matters for continuous joints (nq = 2 per joint). All derivatives are analytic.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DimensionError
from ..registry import BuildContext, Registry
from ..validation import per_joint, positive, strict_keywords
from .demonstration import performable_sinusoid


@strict_keywords
class TrajectoryPoint(NamedTuple):
    """A :class:`Trajectory` at one instant, as a controller receives it.

    ``q`` (nq,) configuration, ``v`` (nv,) [rad/s], ``a`` (nv,) [rad/s²]. (A reference, in a
    scenario and on the command line, is the whole trajectory: a :data:`REFERENCES` type makes
    one.)
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


class Trajectory:
    """Base class: ``evaluate(t)`` returns (position, velocity, acceleration), each shape (nv,).

    A subclass that redefines :meth:`evaluate` without :meth:`sample` gets the base
    :meth:`sample` (one ``evaluate`` per instant), not a parent's broadcast over instants.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "evaluate" in cls.__dict__ and "sample" not in cls.__dict__:
            cls.sample = Trajectory.sample  # type: ignore[method-assign]

    @property
    def nv(self) -> int:
        """Number of joints."""
        raise NotImplementedError

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s], each (nv,)."""
        raise NotImplementedError

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate` at each of ``times`` (T,) [s]: position, velocity, acceleration,
        each (T, nv), row i at ``times[i]`` (one evaluation per instant unless a subclass does
        better).
        """
        rows = [self.evaluate(float(t)) for t in np.asarray(times, dtype=float).ravel()]
        if not rows:
            return tuple(np.zeros((0, self.nv)) for _ in range(3))  # type: ignore[return-value]
        q, v, a = (np.array(x) for x in zip(*rows))
        return q, v, a


def _vec(name: str, value: ArrayLike, nv: int | None = None) -> np.ndarray:
    """``value`` per joint (nv,): a scalar for all (when ``nv`` is given) or one per joint."""
    arr = np.asarray(value, dtype=float)
    if nv is None:
        arr = np.atleast_1d(arr)
    return per_joint(name, arr, arr.size if nv is None else nv)


@strict_keywords
@dataclass(frozen=True)
class Sinusoid(Trajectory):
    """``q_d = offset + A sin(ω t + φ)`` per joint; the paper: A = 1 rad, ω = 2π rad/s, offset 0.

    Attributes:
        amplitude: A, shape (nv,) [rad].
        omega: ω, scalar or (nv,) [rad/s].
        offset: shape (nv,) [rad].
        phase: φ, scalar or (nv,) [rad].

    """

    amplitude: np.ndarray
    omega: np.ndarray | float = 2 * np.pi
    offset: np.ndarray | float = 0.0
    phase: np.ndarray | float = 0.0
    _rate: np.ndarray = field(init=False, repr=False, compare=False)  # A ω
    _curvature: np.ndarray = field(init=False, repr=False, compare=False)  # −A ω²

    def __post_init__(self) -> None:
        amp = _vec("sinusoid amplitude", self.amplitude)
        nv = amp.size
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "omega", per_joint("sinusoid omega", self.omega, nv, minimum=0))
        object.__setattr__(self, "offset", per_joint("sinusoid offset", self.offset, nv))
        object.__setattr__(self, "phase", per_joint("sinusoid phase", self.phase, nv))
        w = self.omega
        object.__setattr__(self, "_rate", amp * w)  # the factors of evaluate(), once
        object.__setattr__(self, "_curvature", -amp * w * w)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.amplitude.shape[0]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s]."""
        arg = self.omega * t + self.phase
        s = np.sin(arg)
        return self.offset + self.amplitude * s, self._rate * np.cos(arg), self._curvature * s

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`evaluate` at each of ``times`` (T,) [s], each (T, nv), in one broadcast."""
        return self.evaluate(np.asarray(times, dtype=float).reshape(-1, 1))  # type: ignore[arg-type]


@strict_keywords
@dataclass(frozen=True)
class MultiSine(Trajectory):
    """``q_d = offset + Σ_k A_k sin(ω_k t + φ_k)`` (a richer, persistently exciting reference).

    Attributes:
        amplitudes: shape (K, nv) [rad].
        omegas: shape (K,) [rad/s].
        phases: shape (K, nv) [rad].
        offset: shape (nv,) [rad].

    """

    amplitudes: np.ndarray
    omegas: np.ndarray
    phases: np.ndarray
    offset: np.ndarray

    def __post_init__(self) -> None:
        amps = np.atleast_2d(np.asarray(self.amplitudes, float))
        k, nv = amps.shape
        omegas = np.asarray(self.omegas, float)
        phases = np.asarray(self.phases, float)
        if omegas.shape != (k,):
            raise DimensionError(f"multisine omegas must have shape ({k},), got {omegas.shape}")
        if phases.shape != (k, nv):
            raise DimensionError(f"multisine phases must have shape ({k}, {nv}), got {phases.shape}")
        for name, arr in (("amplitudes", amps), ("omegas", omegas), ("phases", phases)):
            if not np.all(np.isfinite(arr)):
                raise DimensionError(f"multisine {name} must be finite, got {arr.tolist()}")
            arr.setflags(write=False)
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "omegas", omegas)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "offset", per_joint("multisine offset", self.offset, nv))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.amplitudes.shape[1]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s]."""
        arg = self.omegas[:, None] * t + self.phases
        s, c = np.sin(arg), np.cos(arg)
        w = self.omegas[:, None]
        a = self.amplitudes
        return (self.offset + (a * s).sum(0), (a * w * c).sum(0), -(a * w * w * s).sum(0))


@strict_keywords
@dataclass(frozen=True)
class Quintic(Trajectory):
    """Rest-to-rest quintic (minimum-jerk) move from ``start`` to ``goal`` over ``duration``,
    starting at ``t0``; holds ``start`` before and ``goal`` after.

    Attributes:
        start, goal: shape (nv,) [rad].
        duration: Move time T [s] (> 0).
        t0: Start time [s].

    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        start = _vec("quintic start", self.start)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", _vec("quintic goal", self.goal, start.size))
        positive("quintic duration", self.duration)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.start.shape[0]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s]."""
        T = self.duration
        s = min(max((t - self.t0) / T, 0.0), 1.0)
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        ddp = (60 * s - 180 * s**2 + 120 * s**3) / T**2
        d = self.goal - self.start
        return self.start + d * p, d * dp, d * ddp


@strict_keywords
@dataclass(frozen=True)
class DefaultSinusoid(Sinusoid):
    """The ``default`` reference on a robot: a :class:`Sinusoid` with what was changed to make it
    performable (:mod:`ftnn.references.demonstration`).

    Attributes:
        note: One line for the run's header, or ``""`` (the rule's sinusoid as it is).
        weight: One line for the header when the robot cannot hold its own weight within its
            effort limits (:func:`ftnn.references.demonstration.unheld_weight`), or ``""``.

    """

    note: str = field(default="", compare=False)
    weight: str = field(default="", compare=False)


def default_reference(home: np.ndarray, joint_range: np.ndarray,
                      velocity_limit: np.ndarray | None = None) -> Sinusoid:
    """A sinusoid about ``home`` any arm can follow: amplitude min(0.5 rad, range/5), 0.5 Hz;
    where ``velocity_limit`` (nv,) [rad/s or m/s] gives one (> 0, finite), the amplitude is
    also at most what keeps the peak velocity at 80 % of it.
    """
    omega = np.pi
    amplitude = np.minimum(0.5, np.where(np.isfinite(joint_range), joint_range / 5.0, 0.5))
    if velocity_limit is not None:
        vmax = np.asarray(velocity_limit, dtype=float)
        amplitude = np.where((vmax > 0) & np.isfinite(vmax),
                             np.minimum(amplitude, 0.8 * vmax / omega), amplitude)
    return Sinusoid(amplitude=amplitude, omega=omega, offset=home)


# --------------------------------------------------------------------------- registry
# A scenario's ``reference = {"type": name, key = value, ...}`` is built by
# ``REFERENCES.make(name, ctx, **keys)``: a factory ``(ctx, **keys)`` whose keyword-only
# parameters are that type's keys. ``ctx.home`` (nv,) [rad] is the robot's home position,
# ``ctx.joint_range`` (nv,) [rad] its joint ranges (inf where unlimited); keys left out default
# to values relative to them.

#: Registry: reference type → factory ``(ctx, **keys)``; its keys are positions [rad], omega
#: [rad/s], times [s]. ``default`` is :func:`default_reference`; a sinusoid's offset and a
#: quintic's start default to ``home``, its goal to ``home + 0.3``.
REFERENCES: Registry[Trajectory] = Registry("reference type")


@REFERENCES.register("default")
def _default(ctx: BuildContext) -> Trajectory:
    """A sinusoid about home any arm can follow (:func:`default_reference`); on a robot, one its
    actuators can perform too (:func:`ftnn.references.demonstration.performable_sinusoid`).
    """
    if ctx.robot is None:
        return default_reference(ctx.home, ctx.joint_range)
    base = default_reference(ctx.home, ctx.joint_range, ctx.robot.model.velocityLimit)
    amplitude, centre, note, weight = performable_sinusoid(
        ctx.robot, base.amplitude, float(np.max(base.omega)), ctx.plant_friction)
    return DefaultSinusoid(amplitude=amplitude, omega=base.omega, offset=centre, note=note,
                           weight=weight)


@REFERENCES.register("sinusoid")
def _sinusoid(ctx: BuildContext, *, amplitude: Any = 0.2, omega: Any = Sinusoid.omega,
              offset: Any = None, phase: Any = Sinusoid.phase) -> Trajectory:
    """Offset + amplitude · sin(omega t + phase), per joint (offset: home)."""
    home = ctx.home
    return Sinusoid(amplitude=per_joint("sinusoid amplitude", amplitude, home.size), omega=omega,
                    offset=home if offset is None else offset, phase=phase)


@REFERENCES.register("quintic")
def _quintic(ctx: BuildContext, *, start: Any = None, goal: Any = None, duration: float = 2.0,
             t0: float = Quintic.t0) -> Trajectory:
    """A quintic rest-to-rest move from start (home) to goal (home + 0.3) over duration."""
    home = ctx.home
    return Quintic(start=home if start is None else start,
                   goal=home + 0.3 if goal is None else goal, duration=duration, t0=t0)


def make_reference(kind: str, home: np.ndarray, joint_range: np.ndarray, **params: Any) -> Trajectory:
    """The reference of type ``kind`` (a :data:`REFERENCES` name) about ``home`` (nv,) [rad]."""
    return REFERENCES.make(kind, BuildContext.of_joints(home, joint_range), **params)
