"""One job of a sweep, run inside a worker: a group of runs, batched where possible.

Each run is reduced to a row of scalar metrics (:data:`METRICS`) at once, so a worker's memory
does not grow with the number of runs; a run's arrays are written only when asked
(``save_dir``), and then the run is simulated alone so that the file is a complete
:class:`~ftnn.simulation.SimulationResult`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import metrics
from ..errors import EffortLimitWarning, PositionLimitWarning, SimulationDiverged
from ..model.units import KIND, METRIC_UNITS, JointUnits
from ..plants.effort import effort_units, warn_runs_excess
from ..plants.limits_check import batch_passes, plant_passes, warn_runs_passes
from ..scenario import Setup, build, simulate_setup
from ..simulation import Divergence, simulate_batch
from ..validation import strict_keywords
from .engines import report, reporting
from .plan import RunSpec

#: The metrics of a run's row: name → meaning (joint values reduced as stated; the unit is
#: the joints', :func:`metric_units`). On a robot mixing units each is given per unit, as
#: ``<name>_revolute`` and ``<name>_prismatic`` (:func:`metric_columns`): nothing adds m to rad.
METRICS: dict[str, str] = {
    "rms_error": "RMS tracking error over every joint after the settling window",
    "max_error": "largest |e| of any joint after the settling window",
    "iae": "IAE, eq. (48), summed over joints",
    "itae": "ITAE, eq. (49), summed over joints",
    "isv": "ISV, eq. (50), summed over joints",
    "chattering": "total variation of τ per second, summed over joints",
    "max_torque": "largest |τ| applied to any joint",
}


#: The task columns of a run whose reference is a task path (docs/tasks.md): name → (unit,
#: meaning), after the same settling window as :data:`METRICS`.
TASK_METRICS: dict[str, tuple[str, str]] = {
    "task_position_error_rms": ("m", "RMS distance of the frame from its target"),
    "task_position_error_max": ("m", "largest distance of the frame from its target"),
    "task_orientation_error_max": ("rad", "largest angle between the frame's orientation and "
                                          "its target's (NaN when the orientation is free)"),
}


def task_units() -> dict[str, str]:
    """Each task column of :data:`TASK_METRICS` → its unit (m, rad)."""
    return {column: unit for column, (unit, _) in TASK_METRICS.items()}


def task_values(setup: Setup, trace: Any) -> dict[str, float] | None:
    """The :data:`TASK_METRICS` of a run of ``setup`` (None: its reference is no task path):
    from the run's task diagnostics where it has them, else from the joint error of a batched
    run's trace (q = q_ref + e, the frame placed by Pinocchio); NaN for a run that did not finish.
    """
    from ..references.task_metrics import frame_errors, task_indices, task_of

    task = task_of(setup.reference)
    if task is None:
        return None
    nan = dict.fromkeys(TASK_METRICS, float("nan"))
    if trace is None or not len(trace.t):
        return nan
    d = getattr(trace, "diagnostics", {})
    if "task_position_error" in d:
        distance, angle = d["task_position_error"], d.get("task_orientation_error")
    else:
        coords = setup.reference.sample(trace.t)[0] + trace.error
        q = np.stack([setup.robot.configuration(c) for c in coords])
        _, _, distance, angle = frame_errors(task, setup.robot.model, trace.t, q)
    found = task_indices(trace.t, distance, angle, metrics.settle_window(trace.duration))
    return {f"task_{k}": float("nan") if v is None else v for k, v in found.items()}


def metric_columns(units: JointUnits | None = None) -> dict[str, tuple[str, str, list[int] | None]]:
    """A row's metric columns for joints in ``units`` (default: one unit): column → (metric,
    position unit, the joints it reduces over; None: all). One column per metric where the
    joints share a unit, else one per metric and unit, named ``<metric>_<joint kind>``.
    """
    if units is None or units.uniform:
        unit = units.position[0] if units is not None and units.position else "rad"
        return {m: (m, unit, None) for m in METRICS}
    return {f"{m}_{KIND[u]}": (m, u, idx) for m in METRICS for u, idx in units.groups().items()}


def metric_units(units: JointUnits | None = None) -> dict[str, str]:
    """Each metric column of :func:`metric_columns` → its unit (``rms_error`` → ``rad``...)."""
    return {col: METRIC_UNITS[unit][m] for col, (m, unit, _) in metric_columns(units).items()}


def is_metric(column: str) -> bool:
    """True for a metric column of any robot (``iae``, ``iae_prismatic``, ...)."""
    base, _, kind = column.rpartition("_")
    return column in METRICS or column in TASK_METRICS or (base in METRICS
                                                           and kind in KIND.values())


def trace_metrics(trace: metrics.Trace, units: JointUnits | None = None) -> dict[str, float]:
    """The :data:`METRICS` of one run, from :mod:`ftnn.analysis.metrics`, per unit of ``units``
    (:func:`metric_columns`).
    """
    settle = metrics.settle_window(trace.duration)
    per_joint = {"rms_error": metrics.rms_error(trace, settle),
                 "max_error": metrics.max_error(trace, settle), "iae": metrics.iae(trace),
                 "itae": metrics.itae(trace), "isv": metrics.isv(trace),
                 "chattering": metrics.chattering(trace),
                 "max_torque": np.abs(trace.tau_applied).max(axis=0)}
    out = {}
    for col, (m, _, idx) in metric_columns(units).items():
        x = per_joint[m] if idx is None else per_joint[m][idx]
        out[col] = float(np.sqrt(np.mean(x**2)) if m == "rms_error" else
                         x.max() if m.startswith("max") else x.sum())
    return out


@strict_keywords
class Clock:
    """Wall and CPU time of this process since it was made [s] (``time.process_time``: the
    time the run had a core, which a loaded machine does not inflate as it does wall time).
    """

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def split(self, runs: int = 1) -> tuple[float, float]:
        """(wall, CPU) per run of ``runs`` sharing the time since the clock was made [s]."""
        return ((time.perf_counter() - self.wall) / runs, (time.process_time() - self.cpu) / runs)


def row(spec: RunSpec, trace: metrics.Trace | None, mode: str, times: tuple[float, float], *,
        divergence: Divergence | None = None, message: str = "",
        units: JointUnits | None = None, task: dict[str, float] | None = None) -> dict[str, Any]:
    """The table row of a run: its parameters, status, metrics per unit of ``units`` (NaN
    unless the run went to its end: ``trace`` given without a ``divergence``), for a task
    reference the ``task`` columns (:func:`task_values`), wall and CPU time (for a batched run:
    its share of the batch's); ``message`` defaults to the divergence's.
    """
    ok = trace is not None and divergence is None
    values = trace_metrics(trace, units) if ok and trace is not None else dict.fromkeys(
        metric_columns(units), float("nan"))
    if task is not None:
        values.update(task if ok else dict.fromkeys(TASK_METRICS, float("nan")))
    return {"index": spec.index, "controller": spec.label, "perturb": spec.perturb,
            "amplitude": spec.amplitude, "seed": spec.seed,
            "status": "ok" if ok else "diverged",
            "diverged_at": None if divergence is None else divergence.time,
            "message": message or ("" if divergence is None else divergence.describe()),
            **values, "mode": mode, "wall_s": times[0], "cpu_s": times[1]}


def steps(spec: RunSpec) -> int:
    """The control steps of a run: its unit of work in a sweep's progress."""
    return int(round(spec.scenario.duration / spec.scenario.control_dt))


class _Progress:
    """Reports a job's control steps done to the pool's progress queue (see ``engines``)."""

    def __init__(self, runs: int) -> None:
        self.runs, self.done = runs, 0

    def callback(self) -> Callable[[int, int], None] | None:
        """The ``progress`` callback of :func:`ftnn.simulate` (None where nobody listens)."""
        return self.update if reporting() else None

    def update(self, done: int, total: int) -> None:
        report((done - self.done) * self.runs)
        self.done = done

    def finish(self, total: int) -> None:
        """The run is over (or diverged): the steps not yet reported count as done."""
        self.update(total, total)
        self.done = 0


@strict_keywords
@dataclass(eq=False)
class Said:
    """What a job's runs warned, kept to be said once for a whole sweep: the warnings as they
    were (``notes``: (category, message), each once), and, per controller label, each run's
    effort excess (:func:`ftnn.plants.effort.excess`, the runs on plants that do not clip, with the
    effort ``units`` and joint ``names``) and position passes (:func:`ftnn.plants.limits_check.passes`,
    the runs checked), which :meth:`warn` merges into one line per kind and controller.
    """

    notes: dict[tuple[type[Warning], str], None] = field(default_factory=dict)
    effort: dict[str, list[list[dict[str, Any]]]] = field(default_factory=dict)
    effort_units: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = field(
        default_factory=dict)
    passes: dict[str, list[list[dict[str, Any]]]] = field(default_factory=dict)

    def run(self, label: str, plant: Any, trace: Any, passed: list[dict[str, Any]] | None) -> None:
        """One run of ``label`` on ``plant``: its trace (a result with ``effort_excess``) and
        its passes report (None: not checked).
        """
        if plant.effort_limit is None:  # a plant that clips is not checked (as in simulate)
            self.effort.setdefault(label, []).append(trace.effort_excess)
            self.effort_units[label] = (effort_units(getattr(plant, "model", None), plant.nv),
                                        tuple(trace.joint_names))
        if passed is not None:
            self.passes.setdefault(label, []).append(passed)

    def merge(self, other: Said) -> None:
        """Add what ``other`` (another job's) said."""
        self.notes.update(other.notes)
        self.effort_units.update(other.effort_units)
        for mine, theirs in ((self.effort, other.effort), (self.passes, other.passes)):
            for label, reports in theirs.items():
                mine.setdefault(label, []).extend(reports)

    def warn(self) -> None:
        """Say it: each note once, then per controller one effort line and one position line
        over all its runs (:func:`ftnn.plants.effort.warn_runs_excess`,
        :func:`ftnn.plants.limits_check.warn_runs_passes`).
        """
        for category, message in self.notes:
            warnings.warn(message, category, stacklevel=2)
        for label, reports in self.effort.items():
            warn_runs_excess(reports, label, *self.effort_units[label])
        for label, reports in self.passes.items():
            warn_runs_passes(reports, label, "runs")


@contextmanager
def _unsaid() -> Iterator[None]:
    """A run's effort and position warnings left to :class:`Said` (which measures them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", EffortLimitWarning)
        warnings.simplefilter("ignore", PositionLimitWarning)
        yield


def run_single(spec: RunSpec, save_dir: str | None = None, said: Said | None = None,
               ) -> dict[str, Any]:
    """Build and simulate one run alone (``ftnn.scenario``), optionally saving its arrays;
    with ``said``, its effort and position warnings are kept there instead of warned.
    """
    clock = Clock()
    setup = build(spec.scenario)
    progress = _Progress(1)
    divergence = None
    with _unsaid() if said is not None else nullcontext():
        try:
            result = simulate_setup(setup, progress=progress.callback())
        except SimulationDiverged as exc:
            result, divergence = exc.result, exc.divergence
    if said is not None and result is not None:
        said.run(spec.label, setup.plant, result, None if divergence is not None else
                 plant_passes(setup.plant, result.t, result.q))
    progress.finish(steps(spec))
    if save_dir is not None and result is not None:
        result.save(Path(save_dir) / f"run{spec.index:05d}.npz")
    return row(spec, result, "single", clock.split(), divergence=divergence,
               units=JointUnits.of_model(setup.robot.model),
               task=task_values(setup, result if divergence is None else None))


@strict_keywords
@dataclass(frozen=True)
class Job:
    """A group of runs for one worker: batched together if ``batch`` and they can be."""

    specs: tuple[RunSpec, ...]
    batch: bool = True
    save_dir: str | None = None


def lockstep_obstacle(setups: Sequence[Setup]) -> str | None:
    """Why these runs cannot step together in one :func:`ftnn.simulate_batch`, or None.

    Lockstep runs share the robot, the reference, the time steps and the controller's name;
    they may differ in the nominal model (perturbation, seed) and the disturbance. Runs that
    model sensors run alone (the batch feeds each law the true state).
    """
    s0 = setups[0].scenario
    if not s0.sensor_model().exact:
        return "the runs model sensors (encoder, noise, velocity estimate or delay)"
    common = s0.replace(perturb=0.0, seed=0)
    for s in setups[1:]:
        if s.scenario.replace(perturb=0.0, seed=0, disturbance=s0.disturbance) != common:
            return "the runs differ in more than the nominal model and the disturbance"
    return None


def run_job(job: Job) -> list[dict[str, Any]]:
    """The rows of a job's runs: :func:`job_rows`, its warnings said (:meth:`Said.warn`)."""
    rows, said = job_rows(job)
    said.warn()
    return rows


def job_rows(job: Job) -> tuple[list[dict[str, Any]], Said]:
    """The rows of a job's runs (a sweep's worker function) and what they warned (:class:`Said`,
    for the sweep to say once): one lockstep batch (:func:`ftnn.simulate_batch`) where the runs
    allow it, else each run alone.
    """
    said = Said()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rows = _job_rows(job, said)
    for w in caught:
        said.notes.setdefault((w.category, str(w.message)), None)
    return rows, said


def _job_rows(job: Job, said: Said) -> list[dict[str, Any]]:
    why = ("not asked" if not job.batch else "--save-runs writes each run's full result"
           if job.save_dir is not None else "a job of one run has nothing to step in lockstep with"
           if len(job.specs) < 2 else None)
    if why is None:
        clock = Clock()
        setups = [build(s.scenario) for s in job.specs]
        why = lockstep_obstacle(setups)
        if why is None:
            s0 = setups[0].scenario
            progress = _Progress(len(setups))
            with _unsaid():
                traces = simulate_batch(
                    [s.plant for s in setups], [s.controller for s in setups],
                    setups[0].reference, s0.duration, control_dt=s0.control_dt,
                    physics_dt=s0.physics_dt, q0=np.stack([s.q0 for s in setups]),
                    v0=np.stack([s.v0 for s in setups]), progress=progress.callback(),
                    beyond_limits=s0.beyond_limits, log_every=s0.log_every)
            progress.finish(steps(job.specs[0]))
            whole = [t for t in traces if t.divergence is None]
            reports = iter(batch_passes(setups[0].plant, whole[0].t, setups[0].reference,
                                        [t.error for t in whole]) or () if whole else ())
            for spec, setup, trace in zip(job.specs, setups, traces):
                said.run(spec.label, setup.plant, trace,
                         next(reports, None) if trace.divergence is None else None)
            times = clock.split(len(job.specs))
            units = JointUnits.of_model(setups[0].robot.model)
            return [row(s, t, "batched", times, divergence=t.divergence, units=units,
                        task=task_values(setup, t if t.divergence is None else None))
                    for s, setup, t in zip(job.specs, setups, traces)]
    return [{**run_single(s, job.save_dir, said), "single_because": why} for s in job.specs]


def jobs(specs: Sequence[RunSpec], workers: int, batch: bool = True, max_batch: int = 128,
         save_dir: str | None = None) -> list[Job]:
    """Split the runs into jobs: runs of one label together (they can step in lockstep), in
    jobs of at most ``max_batch`` runs, and at least ``workers`` jobs in all (equal shares of
    each label), so that every worker has one; fewer, larger batches step faster per run.
    """
    by_label: dict[str, list[RunSpec]] = {}
    for s in specs:
        by_label.setdefault(s.label, []).append(s)
    per_label = -(-workers // max(len(by_label), 1))
    out = []
    for group in by_label.values():
        n_jobs = max(min(per_label, len(group)), -(-len(group) // max_batch))
        size = -(-len(group) // n_jobs)
        out += [Job(specs=tuple(group[i:i + size]), batch=batch, save_dir=save_dir)
                for i in range(0, len(group), size)]
    return out
