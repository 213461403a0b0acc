"""The runs of a sweep: every combination of controller, perturbation level, disturbance
amplitude and seed, each a complete :class:`~ftnn.scenario.Scenario`.

A run is seeded from its own parameters only (``seed`` seeds the perturbed nominal model and any
noise disturbance), so its result does not depend on the engine, the worker or the order in
which runs are taken. The same seed at every level and for every controller perturbs along the
same random direction (common random numbers: differences between controllers or levels are not
sampling noise of the models).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..scenario import Scenario
from ..scenario.record import spec_type
from ..validation import integer, strict_keywords


@strict_keywords
@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes:
        index: Position in the sweep (0-based); names the run's files.
        label: The controller label (a key of the sweep's base scenarios).
        perturb: Relative perturbation level of the nominal model, in [0, 1).
        amplitude: Disturbance amplitude (noise: std) [N·m], or None (the scenario's).
        seed: Seed of the perturbation and of noise.
        scenario: The complete scenario of the run.

    """

    index: int
    label: str
    perturb: float
    amplitude: float | None
    seed: int
    scenario: Scenario


def with_amplitude(scenario: Scenario, amplitude: float) -> Scenario:
    """``scenario`` with its disturbance's amplitude (a noise disturbance: its std) [N·m].

    Raises:
        ParameterError: the scenario has no disturbance to scale.

    """
    kind = spec_type("disturbance", scenario.disturbance)
    if kind == "none":
        raise ParameterError("a disturbance amplitude needs a disturbance (sine, step or noise) "
                             "in the scenario or --disturbance")
    spec = dict(scenario.disturbance)
    spec["std" if kind == "noise" else "amplitude"] = float(amplitude)
    return scenario.replace(disturbance=spec)


def plan(bases: Mapping[str, Scenario], seeds: int, levels: Sequence[float],
         amplitudes: Sequence[float] | None = None) -> list[RunSpec]:
    """Every (label, level, amplitude, seed) run, in that nesting order.

    Args:
        bases: Controller label → its base scenario (perturb, seed and amplitude are set here).
        seeds: Number of seeds per combination, ≥ 1 (seeds 0 … seeds − 1).
        levels: Perturbation levels, each in [0, 1).
        amplitudes: Disturbance amplitudes [N·m]; None keeps each scenario's.

    """
    if not bases:
        raise ParameterError("a sweep needs at least one controller")
    integer("seeds", seeds)
    if not levels:
        raise ParameterError("a sweep needs at least one perturbation level")
    for level in levels:
        if not np.isfinite(level) or not 0.0 <= level < 1.0:
            raise ParameterError(f"perturbation level must lie in [0, 1), got {level!r}")
    for a in amplitudes or ():
        if not np.isfinite(a) or a < 0:
            raise ParameterError(f"disturbance amplitude must be finite and ≥ 0, got {a!r}")
    runs: list[RunSpec] = []
    for label, base in bases.items():
        for level in levels:
            for amplitude in amplitudes if amplitudes else (None,):
                scaled = base if amplitude is None else with_amplitude(base, amplitude)
                for seed in range(int(seeds)):
                    s = scaled.replace(perturb=float(level), seed=seed)
                    runs.append(RunSpec(index=len(runs), label=label, perturb=float(level),
                                        amplitude=amplitude, seed=seed, scenario=s))
    return runs
