"""External torque disturbances τd(t), entering the plant as in eq. (40): ``M q̈ + C q̇ + G + τd = τ``.

Every disturbance is a deterministic function of time (noise is drawn once from its seed), so the
RK4 stages of the plant see a smooth, reproducible signal.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .validation import per_joint, positive


class Disturbance:
    """Base: ``d(t) -> τd`` of shape (nv,) [N·m]."""

    nv: int

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        raise NotImplementedError


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    """τd = 0."""

    nv: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "_zero", np.zeros(self.nv))

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return self._zero  # type: ignore[attr-defined]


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
    def nv(self) -> int:  # type: ignore[override]
        """Number of joints."""
        return self.amplitude.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return self.amplitude * np.sin(self.omega * t + self.phase)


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
    def nv(self) -> int:  # type: ignore[override]
        """Number of joints."""
        return self.amplitude.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return self.amplitude if t >= self.t_start else np.zeros_like(self.amplitude)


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
            raise ValueError(f"noise n_components must be ≥ 1, got {self.n_components}")
        rng = np.random.default_rng(self.seed)
        shape = (self.n_components, std.size)
        object.__setattr__(self, "_omega", 2 * np.pi * self.cutoff_hz * rng.uniform(0.0, 1.0, shape))
        object.__setattr__(self, "_phase", rng.uniform(0.0, 2 * np.pi, shape))

    @property
    def nv(self) -> int:  # type: ignore[override]
        """Number of joints."""
        return self.std.shape[0]

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        # Each sinusoid has RMS 1/√2, so the sum of n has RMS √(n/2).
        scale = self.std * np.sqrt(2.0 / self.n_components)
        return scale * np.sin(self._omega * t + self._phase).sum(axis=0)


@dataclass(frozen=True)
class SumDisturbance(Disturbance):
    """The sum of several disturbances."""

    parts: tuple[Disturbance, ...]

    @property
    def nv(self) -> int:  # type: ignore[override]
        """Number of joints."""
        return self.parts[0].nv

    def __call__(self, t: float) -> np.ndarray:
        """τd(t), shape (nv,) [N·m]."""
        return sum((p(t) for p in self.parts[1:]), self.parts[0](t))
