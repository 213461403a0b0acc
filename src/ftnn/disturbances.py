"""External torque disturbances τd(t), entering the plant as in eq. (40): ``M q̈ + C q̇ + G + τd = τ``.

Every disturbance is a deterministic function of time (noise is drawn once from its seed), so the
RK4 stages of the plant see a smooth, reproducible signal. ``d(t)`` is one instant,
``d.at_times(ts)`` several at once (the plant step's three RK4 times, a whole log): the same values,
row by row, bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np

from .errors import ParameterError
from .kernels.plant import sine_sum_values, sine_values
from .validation import check_keys, check_name, keyword_names, per_joint, positive, strict_keywords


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

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A subclass that redefines ``__call__`` but not ``at_times`` gets the base class's
        ``at_times`` (which calls it), never an inherited one computing another τd.
        """
        super().__init_subclass__(**kwargs)
        if "__call__" in vars(cls) and "at_times" not in vars(cls):
            cls.at_times = Disturbance.at_times  # type: ignore[method-assign]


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
        amp = np.asarray(self.amplitude, float)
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


@strict_keywords
@dataclass(frozen=True)
class StepDisturbance(Disturbance):
    """``τd = A`` for ``t ≥ t_start``, else 0 (a sudden payload or contact)."""

    amplitude: np.ndarray
    t_start: float = 1.0

    def __post_init__(self) -> None:
        amp = np.asarray(self.amplitude, float)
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
        rng = np.random.default_rng(self.seed)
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
# A scenario's ``disturbance = {"type": name, key = value, ...}`` is built by DISTURBANCES[name]:
# a factory ``(nv, seed, **keys)`` whose keyword-only parameters are that type's keys and defaults.
# Per-joint keys take a scalar (every joint) or one value per joint.


def _none(nv: int, seed: int) -> Disturbance:
    return NoDisturbance(nv)


def _sine(nv: int, seed: int, *, amplitude: Any = 0.1, omega: float = SinusoidalDisturbance.omega,
          phase: Any = SinusoidalDisturbance.phase) -> Disturbance:
    return SinusoidalDisturbance(per_joint("disturbance amplitude", amplitude, nv), omega, phase)


def _step(nv: int, seed: int, *, amplitude: Any = 0.1,
          t_start: float = StepDisturbance.t_start) -> Disturbance:
    return StepDisturbance(per_joint("disturbance amplitude", amplitude, nv), t_start)


def _noise(nv: int, seed: int, *, std: Any = 0.1, cutoff_hz: float = BandLimitedNoise.cutoff_hz,
           n_components: int = BandLimitedNoise.n_components) -> Disturbance:
    return BandLimitedNoise(per_joint("noise std", std, nv, minimum=0.0), cutoff_hz, seed,
                            n_components)


#: Registry: disturbance type → factory ``(nv, seed, **keys)``; its keyword-only parameters are
#: the type's keys (amplitude and std [N·m], omega [rad/s], phase [rad], t_start [s], cutoff_hz [Hz]).
DISTURBANCES: dict[str, Callable[..., Disturbance]] = {
    "none": _none, "sine": _sine, "step": _step, "noise": _noise,
}


def disturbance_keys(kind: str) -> tuple[str, ...]:
    """The keys a disturbance of type ``kind`` accepts (unknown types list the valid ones)."""
    return keyword_names(DISTURBANCES[check_name("disturbance type", kind, DISTURBANCES)])


def make_disturbance(kind: str, nv: int, seed: int = 0, **params: Any) -> Disturbance:
    """The disturbance of type ``kind`` (a :data:`DISTURBANCES` name) on ``nv`` joints.

    ``seed`` seeds the noise. Unknown types and keys raise errors that list the valid ones.
    """
    check_keys(f"disturbance {kind!r}", params, disturbance_keys(kind))
    return DISTURBANCES[kind](nv, seed, **params)
