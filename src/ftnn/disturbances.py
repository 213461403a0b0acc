"""External torque disturbances τd(t), entering the plant as in eq. (40): ``M q̈ + C q̇ + G + τd = τ``.

Every disturbance is a deterministic function of time (noise is drawn once from its seed), so the
RK4 stages of the plant see a smooth, reproducible signal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ParameterError
from .validation import check_keys, check_name, keyword_names, per_joint, positive, strict_keywords


class Disturbance:
    """Base: ``d(t) -> τd`` of shape (nv,) [N·m]."""

    @property
    def nv(self) -> int:
        """Number of joints."""
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        raise NotImplementedError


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
        """τd(t), shape (nv,) [N·m]."""
        return self._zero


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
        return self.amplitude * np.sin(self.omega * t + self.phase)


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

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.std.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        # Each sinusoid has RMS 1/√2, so the sum of n has RMS √(n/2).
        scale = self.std * np.sqrt(2.0 / self.n_components)
        return scale * np.sin(self._omega * t + self._phase).sum(axis=0)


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
