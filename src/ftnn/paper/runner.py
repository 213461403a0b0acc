"""Run the paper's setting for several controllers on the same plant and nominal model."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .. import kernels
from ..errors import SimulationDiverged
from ..scenario import build, simulate_setup
from ..simulation import SimulationResult
from ..validation import strict_keywords
from .presets import scenario


@strict_keywords
@dataclass(frozen=True)
class PaperRun:
    """Results of one paper setting.

    Attributes:
        results: Controller → result (for a diverged run, the partial result up to the fault).
        wall: Controller → wall time of the run [s].
        diverged: Controller → the divergence message, for runs that blew up.
        experiment: True for the Section 5.2 setting.

    """

    results: Mapping[str, SimulationResult]
    wall: Mapping[str, float]
    diverged: Mapping[str, str]
    experiment: bool


def run_paper(controllers: tuple[str, ...] = ("nnftc", "nnftc-state", "fidc"), *,
              experiment: bool = False,
              progress: Callable[[str], Callable[[int, int], None] | None] | None = None,
              **changes: Any) -> PaperRun:
    """Simulate the paper's setting for each run (same plant, same nominal model).

    ``controllers`` are labels of :data:`ftnn.paper.presets.VARIANTS` (the printed and the
    state-input reading of NNFTC, FTC, FIDC) or controller names.

    A run that diverges does not stop the others: its partial result is kept and the reason
    recorded in :attr:`PaperRun.diverged`. ``progress(label)`` gives each run's progress
    callback (see :func:`ftnn.simulation.simulate`), or None. The kernels run compiled
    (:func:`ftnn.kernels.compile_now`): the reproduction never depends on numba's cache.
    """
    kernels.compile_now()
    results, wall, diverged = {}, {}, {}
    for name in controllers:
        start = time.perf_counter()
        try:
            setup = build(scenario(name, experiment=experiment, **dict(changes)))
            results[name] = simulate_setup(setup, progress=progress(name) if progress else None)
        except SimulationDiverged as exc:
            results[name], diverged[name] = exc.result, str(exc)
        wall[name] = time.perf_counter() - start
    return PaperRun(results, wall, diverged, experiment)
