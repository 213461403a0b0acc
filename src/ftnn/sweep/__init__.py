"""Monte Carlo sweeps: many runs of a scenario over perturbation seeds and levels, disturbance
amplitudes and controllers, on a process pool or a Dask cluster, batched inside each worker.

- :mod:`.plan` — the runs (:class:`RunSpec`, :func:`plan`), each seeded from its own parameters;
- :mod:`.engines` — :func:`run_jobs` / :func:`map_jobs` on ``"process"`` or ``"dask"``,
  surviving dead workers; :func:`stop_on_signals`;
- :mod:`.store` — rows on disk as they finish (``--resume``), the size check;
- :mod:`.runs` — a worker's job: build, simulate (in lockstep with :func:`ftnn.simulate_batch`
  or alone), reduce to a metrics row;
- :mod:`.summary`, :mod:`.figure` — the tables and the robustness figure;
- :mod:`.bare` — the bare Pinocchio computed-torque loop the wall times are compared with.

``docs/sweep.md`` shows a sweep of the paper's scenario.

May import: paper, bench, analysis, scenario and below.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from .. import kernels
from ..scenario import Scenario
from ..validation import strict_keywords
from .engines import (
    ENGINES,
    Engine,
    Interrupted,
    WorkerLostError,
    default_workers,
    map_jobs,
    run_jobs,
    stop_on_signals,
)
from .figure import robustness_figure
from .plan import Plan, RunSpec, plan, with_amplitude
from .runs import METRICS, Job, Said, job_rows, jobs, row, run_job, steps
from .store import RunStore, check_sweep_fits
from .summary import summarize, summary_markdown, write_tables


@strict_keywords
@dataclass(frozen=True, eq=False)
class SweepResult:
    """A sweep, finished or interrupted: one row per finished run (in plan order), the summary,
    and how it ran.

    ``wall_s`` is this session's wall time [s]; ``simulated_s`` the simulated time of the runs
    this session ran [s]; ``planned`` the runs of the whole plan; ``interrupted`` the signal
    that stopped the sweep (None: it ran to the end); ``kept`` the rows an earlier session of
    a resumed sweep had written.
    """

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    engine: str
    workers: int
    wall_s: float
    simulated_s: float
    modes: dict[str, int] = field(default_factory=dict)
    planned: int = 0
    interrupted: int | None = None
    kept: int = 0

    @property
    def missing(self) -> int:
        """Runs of the plan without a row (an interrupted sweep's)."""
        return self.planned - len(self.rows)


def failed_row(spec: RunSpec, reason: str) -> dict[str, Any]:
    """The row of a run lost with its worker twice: status ``failed``, the reason, no metrics."""
    out = row(spec, None, "failed", (math.nan, math.nan), message=f"failed: {reason}")
    return {**out, "status": "failed", "wall_s": None, "cpu_s": None}


def run_sweep(bases: Mapping[str, Scenario], seeds: int, levels: Sequence[float],
              amplitudes: Sequence[float] | None = None, *, engine: str = "process",
              workers: int | None = None, address: str | None = None, batch: bool = True,
              max_batch: int = 128, save_dir: str | None = None,
              progress: Callable[[int, int], None] | None = None,
              store: RunStore | None = None) -> SweepResult:
    """Plan, run on ``engine`` and summarise a sweep (arguments of :func:`plan`, :func:`map_jobs`
    and :func:`jobs`; ``save_dir`` writes each run's arrays and runs them alone).

    The plan is read lazily, a job at a time. With a ``store`` each job's rows are on disk as
    soon as it finishes, the runs the store kept from an earlier session are not run again,
    and the rest are split into jobs as the store's ``layout`` says. A job whose worker dies
    twice gives ``failed`` rows (see :func:`run_jobs`). The warnings of the runs are said once
    for the whole sweep, when it ends (each kind of run outcome in one line per controller,
    counted over all its runs: :class:`Said`), not once per job or per worker. An interrupt
    (Ctrl-C, or SIGTERM inside :func:`stop_on_signals`) stops the workers and returns what
    finished, with ``interrupted`` set.

    ``progress(control steps done, in all)``, summed over the runs, is called as they advance
    (e.g. a progress bar's callback, :class:`ftnn.progress.Bars`). The kernels run compiled
    (:func:`ftnn.kernels.compile_now`): a row never depends on the state of numba's cache.
    """
    kernels.compile_now()
    specs = plan(bases, seeds, levels, amplitudes)
    n = workers or default_workers()
    rows: dict[int, dict[str, Any]] = dict(store.kept) if store is not None else {}
    kept = len(rows)
    layout = store.layout if store is not None else {}
    chunks = specs.chunks(layout.get("workers", n), layout.get("max_batch", max_batch),
                          skip=rows)
    work = (Job(specs=tuple(specs[i] for i in chunk), batch=batch, save_dir=save_dir)
            for chunk in chunks)
    simulated = 0.0

    said = Said()  # the jobs' warnings, said once for the sweep when it ends

    def done(job: Job, out: tuple[list[dict[str, Any]], Said]) -> None:
        nonlocal simulated
        if store is not None:
            store.append(out[0])
        rows.update((r["index"], r) for r in out[0])
        said.merge(out[1])
        simulated += sum(s.scenario.duration for s in job.specs)

    def failed(job: Job, reason: str) -> None:
        done(job, ([failed_row(s, reason) for s in job.specs], Said()))

    tally = None
    if progress is not None:
        total, count = 0, 0
        for label in specs.labels:
            span = specs.label_range(label)
            total += steps(specs[span.start]) * (len(span) - sum(i in span for i in rows))

        def tally(units: int) -> None:
            nonlocal count
            count += units
            progress(count, total)

        progress(0, total)
    start = time.perf_counter()
    interrupted = None
    try:
        run_jobs(job_rows, work, engine, done=done, failed=failed, workers=workers,
                 address=address, progress=tally,
                 units=lambda job: sum(steps(s) for s in job.specs))
    except KeyboardInterrupt as exc:
        interrupted = getattr(exc, "signum", signal.SIGINT)
    said.warn()
    wall = time.perf_counter() - start
    ordered = [rows[i] for i in sorted(rows)]
    modes: dict[str, int] = {}
    for r in ordered:
        modes[r["mode"]] = modes.get(r["mode"], 0) + 1
    return SweepResult(rows=ordered, summary=summarize(ordered), engine=engine, workers=n,
                       wall_s=wall, simulated_s=simulated, modes=modes, planned=len(specs),
                       interrupted=interrupted, kept=kept)


__all__ = [
    "ENGINES", "METRICS", "Engine", "Interrupted", "Job", "Plan", "RunSpec", "RunStore", "Said",
    "SweepResult", "WorkerLostError", "check_sweep_fits", "failed_row", "jobs", "map_jobs",
    "job_rows", "plan", "robustness_figure", "run_job", "run_jobs", "run_sweep", "stop_on_signals",
    "summarize", "summary_markdown", "with_amplitude", "write_tables",
]
