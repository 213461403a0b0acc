"""External torque disturbances τd(t), entering the plant as in eq. (40): ``M q̈ + C q̇ + G + τd = τ``.

Every disturbance is a deterministic function of time (noise is drawn once from its seed), so the
RK4 stages of the plant see a smooth, reproducible signal. ``d(t)`` is one instant,
``d.at_times(ts)`` several at once (the plant step's three RK4 times, a whole log): the same values,
row by row, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from ..errors import ParameterError
from ..kernels.plant import sine_sum_values, sine_values
from ..registry import BuildContext, Registry
from ..validation import integer, numeric, per_joint, positive, strict_keywords


class Disturbance:
    """Base: ``d(t) -> τd`` of shape (nv,) [N·m]; a subclass defines ``nv`` and ``__call__``
    (and may define a faster :meth:`at_times`).
    """

    @property
    def nv(self) -> int:
        """Number of joints."""
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        raise NotImplementedError

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """τd at each instant of ``t`` (m,) [s]: a fresh float array (m, nv) [N·m] whose row i
        is ``self(t[i])`` (here by calling it; the built-in types compute all rows at once).
        """
        rows = [np.asarray(self(x), dtype=float) for x in np.asarray(t, dtype=float).tolist()]
        return np.array(rows, dtype=float).reshape(len(rows), self.nv)

    @classmethod
    def stacked(cls, disturbances: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
        """τd(t) of B runs at once, ``t -> (B, nv)`` [N·m], for disturbances of this type (a
        batch of lockstep runs; :func:`stack`). Here each is called; a type may do better.
        """
        return lambda t: np.stack([np.asarray(d(t), dtype=float) for d in disturbances])

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A subclass that redefines ``__call__`` but not ``at_times`` (or ``stacked``) gets the
        base class's (which call it), never an inherited one computing another τd.
        """
        super().__init_subclass__(**kwargs)
        if "__call__" in vars(cls):
            if "at_times" not in vars(cls):
                cls.at_times = Disturbance.at_times  # type: ignore[method-assign]
            if "stacked" not in vars(cls):
                cls.stacked = Disturbance.stacked  # type: ignore[method-assign]


def stack(disturbances: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
    """τd(t) of B runs, ``t -> (B, nv)``: the type's :meth:`Disturbance.stacked` where every run
    has the same type, else each called in turn.
    """
    kinds = {type(d) for d in disturbances}
    kind = kinds.pop() if len(kinds) == 1 else Disturbance
    return kind.stacked(disturbances)


@strict_keywords
class NoDisturbance(Disturbance):
    """τd = 0 on ``nv`` joints."""

    def __init__(self, nv: int) -> None:
        self._zero = np.zeros(int(nv))
        self._zero.setflags(write=False)

    def __repr__(self) -> str:
        return f"NoDisturbance(nv={self.nv})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, NoDisturbance) and other.nv == self.nv

    def __hash__(self) -> int:
        return hash((NoDisturbance, self.nv))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self._zero.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m] (one read-only array of zeros)."""
        return self._zero

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """τd at each instant of ``t`` (m,) [s]: zeros (m, nv) [N·m]."""
        return np.zeros((len(t), self.nv))

    @classmethod
    def stacked(cls, disturbances: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
        """Zeros (B, nv), one read-only array."""
        zero = np.zeros((len(disturbances), disturbances[0].nv))
        zero.setflags(write=False)
        return lambda t: zero


@strict_keywords
@dataclass(frozen=True)
class SinusoidalDisturbance(Disturbance):
    """``τd,i = A_i sin(ω t + φ_i)``; the paper uses A = [0.2, 0.1] N·m, ω = 10 rad/s.

    Attributes:
        amplitude: A, shape (nv,) [N·m].
        omega: ω [rad/s].
        phase: φ, scalar or shape (nv,) [rad].

    """

    amplitude: np.ndarray
    omega: float = 10.0
    phase: np.ndarray | float = 0.0

    def __post_init__(self) -> None:
        amp = numeric("disturbance amplitude", self.amplitude)
        object.__setattr__(self, "amplitude", per_joint("disturbance amplitude", amp, amp.size))
        object.__setattr__(self, "phase", per_joint("disturbance phase", self.phase, amp.size))
        positive("disturbance omega", self.omega, allow_zero=True)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.amplitude.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return sine_values(self.amplitude, float(self.omega), cast(np.ndarray, self.phase),
                           np.array([t], dtype=float))[0]

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """τd at each instant of ``t`` (m,) [s]: (m, nv) [N·m], one compiled call."""
        return sine_values(self.amplitude, float(self.omega), cast(np.ndarray, self.phase),
                           np.asarray(t, dtype=float))

    @classmethod
    def stacked(cls, disturbances: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
        """One compiled call for B runs of one ω (the values of each run's own, bit for bit)."""
        ds = cast("Sequence[SinusoidalDisturbance]", disturbances)
        omegas = {float(d.omega) for d in ds}
        if len(omegas) != 1:
            return Disturbance.stacked(disturbances)
        omega, shape = omegas.pop(), (len(ds), ds[0].nv)
        amp = np.concatenate([d.amplitude for d in ds])
        phase = np.concatenate([cast(np.ndarray, d.phase) for d in ds])
        return lambda t: sine_values(amp, omega, phase, np.array([t], dtype=float)).reshape(shape)


@strict_keywords
@dataclass(frozen=True)
class StepDisturbance(Disturbance):
    """``τd = A`` for ``t ≥ t_start``, else 0 (a sudden payload or contact)."""

    amplitude: np.ndarray
    t_start: float = 1.0

    def __post_init__(self) -> None:
        amp = numeric("disturbance amplitude", self.amplitude)
        object.__setattr__(self, "amplitude", per_joint("disturbance amplitude", amp, amp.size))
        positive("disturbance t_start", self.t_start, allow_zero=True)

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.amplitude.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return self.amplitude if t >= self.t_start else np.zeros_like(self.amplitude)

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """τd at each instant of ``t`` (m,) [s]: (m, nv) [N·m]."""
        on = np.asarray(t, dtype=float)[:, None] >= self.t_start
        return np.where(on, self.amplitude, 0.0)

    @classmethod
    def stacked(cls, disturbances: Sequence[Disturbance]) -> Callable[[float], np.ndarray]:
        """B runs' steps, vectorised: (B, nv)."""
        ds = cast("Sequence[StepDisturbance]", disturbances)
        amp = np.stack([d.amplitude for d in ds])
        start = np.array([[d.t_start] for d in ds])
        return lambda t: np.where(t >= start, amp, 0.0)


@strict_keywords
@dataclass(frozen=True)
class BandLimitedNoise(Disturbance):
    """Seeded band-limited noise: a sum of ``n_components`` sinusoids per joint with random
    frequencies in (0, cutoff_hz], random phases, scaled so each joint's RMS equals ``std``.

    Attributes:
        std: RMS per joint, shape (nv,) [N·m].
        cutoff_hz: Highest frequency [Hz].
        seed: Seed of the draw; the same seed gives the same signal, bit for bit.
        n_components: Number of sinusoids per joint.

    """

    std: np.ndarray
    cutoff_hz: float = 5.0
    seed: int = 0
    n_components: int = 32
    _omega: np.ndarray = field(init=False, repr=False)
    _phase: np.ndarray = field(init=False, repr=False)
    _scale: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        std = np.asarray(self.std, float)
        object.__setattr__(self, "std", per_joint("noise std", std, std.size, minimum=0.0))
        positive("noise cutoff_hz", self.cutoff_hz)
        if int(self.n_components) < 1:
            raise ParameterError(f"noise n_components must be ≥ 1, got {self.n_components}")
        rng = np.random.default_rng(integer("noise seed", self.seed, minimum=0))
        shape = (self.n_components, std.size)
        object.__setattr__(self, "_omega", 2 * np.pi * self.cutoff_hz * rng.uniform(0.0, 1.0, shape))
        object.__setattr__(self, "_phase", rng.uniform(0.0, 2 * np.pi, shape))
        # Each sinusoid has RMS 1/√2, so the sum of n has RMS √(n/2).
        object.__setattr__(self, "_scale", self.std * np.sqrt(2.0 / self.n_components))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.std.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return sine_sum_values(self._scale, self._omega, self._phase, np.array([t], dtype=float))[0]

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """τd at each instant of ``t`` (m,) [s]: (m, nv) [N·m], one compiled call."""
        return sine_sum_values(self._scale, self._omega, self._phase, np.asarray(t, dtype=float))


# --------------------------------------------------------------------------- registry
# A scenario's ``disturbance = {"type": name, key = value, ...}`` is built by
# ``DISTURBANCES.make(name, ctx, **keys)``: a factory ``(ctx, **keys)`` whose keyword-only
# parameters are that type's keys and defaults (``ctx.nv`` joints, ``ctx.seed`` for noise).
# Per-joint keys take a scalar (every joint) or one value per joint.

#: Registry: disturbance type → factory ``(ctx, **keys)``; its keys are amplitude and std [N·m],
#: omega [rad/s], phase [rad], t_start [s], cutoff_hz [Hz].
DISTURBANCES: Registry[Disturbance] = Registry("disturbance type")


@DISTURBANCES.register("none")
def _none(ctx: BuildContext) -> Disturbance:
    """No external torque."""
    return NoDisturbance(ctx.nv)


@DISTURBANCES.register("sine")
def _sine(ctx: BuildContext, *, amplitude: Any = 0.1, omega: float = SinusoidalDisturbance.omega,
          phase: Any = SinusoidalDisturbance.phase) -> Disturbance:
    """τd = amplitude · sin(omega t + phase), per joint."""
    return SinusoidalDisturbance(per_joint("disturbance amplitude", amplitude, ctx.nv), omega, phase)


@DISTURBANCES.register("step")
def _step(ctx: BuildContext, *, amplitude: Any = 0.1,
          t_start: float = StepDisturbance.t_start) -> Disturbance:
    """τd = amplitude from t_start on."""
    return StepDisturbance(per_joint("disturbance amplitude", amplitude, ctx.nv), t_start)


@DISTURBANCES.register("noise")
def _noise(ctx: BuildContext, *, std: Any = 0.1, cutoff_hz: float = BandLimitedNoise.cutoff_hz,
           n_components: int = BandLimitedNoise.n_components) -> Disturbance:
    """Band-limited noise of standard deviation std, seeded by the run's seed."""
    return BandLimitedNoise(per_joint("noise std", std, ctx.nv, minimum=0.0), cutoff_hz, ctx.seed,
                            n_components)


def make_disturbance(kind: str, nv: int, seed: int = 0, **params: Any) -> Disturbance:
    """The disturbance of type ``kind`` (a :data:`DISTURBANCES` name) on ``nv`` joints.

    ``seed`` seeds the noise. Unknown types and keys raise errors that list the valid ones.
    """
    return DISTURBANCES.make(kind, BuildContext(nv=nv, seed=seed), **params)
