"""Monte Carlo sweeps: many runs of a scenario over perturbation seeds and levels, disturbance
amplitudes and controllers, on a process pool or a Dask cluster, batched inside each worker.

- :mod:`.plan` — the runs (:class:`RunSpec`, :func:`plan`), each seeded from its own parameters;
- :mod:`.engines` — :func:`map_jobs` on ``"process"`` or ``"dask"``;
- :mod:`.runs` — a worker's job: build, simulate (in lockstep with :func:`ftnn.simulate_batch`
  or alone), reduce to a metrics row;
- :mod:`.summary`, :mod:`.figure` — the tables and the robustness figure;
- :mod:`.bare` — the bare Pinocchio computed-torque loop the wall times are compared with.

``docs/sweep.md`` shows a sweep of the paper's scenario.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..scenario import Scenario
from ..validation import strict_keywords
from .engines import ENGINES, Engine, default_workers, map_jobs
from .figure import robustness_figure
from .plan import RunSpec, plan, with_amplitude
from .runs import METRICS, Job, jobs, run_job, steps
from .summary import summarize, summary_markdown, write_tables


@strict_keywords
@dataclass(frozen=True, eq=False)
class SweepResult:
    """A finished sweep: one row per run (in plan order), the summary, and how it ran.

    ``wall_s`` is the sweep's wall time [s]; ``simulated_s`` the simulated time of all runs [s].
    """

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    engine: str
    workers: int
    wall_s: float
    simulated_s: float
    modes: dict[str, int] = field(default_factory=dict)


def run_sweep(bases: Mapping[str, Scenario], seeds: int, levels: Sequence[float],
              amplitudes: Sequence[float] | None = None, *, engine: str = "process",
              workers: int | None = None, address: str | None = None, batch: bool = True,
              max_batch: int = 128, save_dir: str | None = None,
              progress: Callable[[int, int], None] | None = None) -> SweepResult:
    """Plan, run on ``engine`` and summarise a sweep (arguments of :func:`plan`, :func:`map_jobs`
    and :func:`jobs`; ``save_dir`` writes each run's arrays and runs them alone).

    ``progress(control steps done, in all)``, summed over the runs, is called as they advance
    (e.g. a progress bar's callback, :class:`ftnn.progress.Bars`).
    """
    specs = plan(bases, seeds, levels, amplitudes)
    n = workers or default_workers()
    work = jobs(specs, n, batch, max_batch, save_dir)
    tally = None
    if progress is not None:
        total, done = sum(steps(s) for s in specs), 0

        def tally(units: int) -> None:
            nonlocal done
            done += units
            progress(done, total)

        progress(0, total)
    start = time.perf_counter()
    parts = map_jobs(run_job, work, engine, workers=workers, address=address, progress=tally,
                     units=lambda job: sum(steps(s) for s in job.specs))
    wall = time.perf_counter() - start
    rows = sorted((r for part in parts for r in part), key=lambda r: r["index"])
    modes: dict[str, int] = {}
    for r in rows:
        modes[r["mode"]] = modes.get(r["mode"], 0) + 1
    return SweepResult(rows=rows, summary=summarize(rows), engine=engine, workers=n, wall_s=wall,
                       simulated_s=sum(s.scenario.duration for s in specs), modes=modes)


__all__ = [
    "ENGINES", "METRICS", "Engine", "Job", "RunSpec", "SweepResult", "jobs", "map_jobs", "plan",
    "robustness_figure", "run_job", "run_sweep", "summarize", "summary_markdown", "with_amplitude",
    "write_tables",
]
