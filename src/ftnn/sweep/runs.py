"""One job of a sweep, run inside a worker: a group of runs, batched where possible.

Each run is reduced to a row of scalar metrics (:data:`METRICS`) at once, so a worker's memory
does not grow with the number of runs; a run's arrays are written only when asked
(``save_dir``), and then the run is simulated alone so that the file is a complete
:class:`~ftnn.simulation.SimulationResult`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics
from ..errors import SimulationDiverged
from ..scenario import Setup, build, simulate_setup
from ..simulation import Divergence, simulate_batch
from ..validation import strict_keywords
from .engines import report, reporting
from .plan import RunSpec

#: The metrics of a run's row: name → meaning and unit (joint values reduced as stated).
METRICS: dict[str, str] = {
    "rms_error": "RMS tracking error over every joint after the settling window [rad]",
    "max_error": "largest |e| of any joint after the settling window [rad]",
    "iae": "IAE, eq. (48), summed over joints [rad·s]",
    "itae": "ITAE, eq. (49), summed over joints [rad·s²]",
    "isv": "ISV, eq. (50), summed over joints [N²·m²·s]",
    "chattering": "total variation of τ per second, summed over joints [N·m/s]",
    "max_torque": "largest |τ| applied to any joint [N·m]",
}


def trace_metrics(trace: metrics.Trace) -> dict[str, float]:
    """The :data:`METRICS` of one run, from :mod:`ftnn.metrics`."""
    settle = metrics.settle_window(trace.duration)
    rms = metrics.rms_error(trace, settle)
    return {
        "rms_error": float(np.sqrt(np.mean(rms**2))),
        "max_error": float(metrics.max_error(trace, settle).max()),
        "iae": float(metrics.iae(trace).sum()),
        "itae": float(metrics.itae(trace).sum()),
        "isv": float(metrics.isv(trace).sum()),
        "chattering": float(metrics.chattering(trace).sum()),
        "max_torque": float(np.abs(trace.tau_applied).max()),
    }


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
        divergence: Divergence | None = None, message: str = "") -> dict[str, Any]:
    """The table row of a run: its parameters, status, metrics (NaN unless the run went to its
    end: ``trace`` given without a ``divergence``), wall and CPU time (for a batched run: its
    share of the batch's); ``message`` defaults to the divergence's.
    """
    ok = trace is not None and divergence is None
    values = trace_metrics(trace) if ok and trace is not None else dict.fromkeys(
        METRICS, float("nan"))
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


def run_single(spec: RunSpec, save_dir: str | None = None) -> dict[str, Any]:
    """Build and simulate one run alone (``ftnn.scenario``), optionally saving its arrays."""
    clock = Clock()
    setup = build(spec.scenario)
    progress = _Progress(1)
    divergence = None
    try:
        result = simulate_setup(setup, progress=progress.callback())
    except SimulationDiverged as exc:
        result, divergence = exc.result, exc.divergence
    progress.finish(steps(spec))
    if save_dir is not None and result is not None:
        result.save(Path(save_dir) / f"run{spec.index:05d}.npz")
    return row(spec, result, "single", clock.split(), divergence=divergence)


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
    """The rows of a job's runs (the engines' worker function): one lockstep batch
    (:func:`ftnn.simulate_batch`) where the runs allow it, else each run alone.
    """
    why = ("not asked" if not job.batch else "--save-runs writes each run's full result"
           if job.save_dir is not None else "one run" if len(job.specs) < 2 else None)
    if why is None:
        clock = Clock()
        setups = [build(s.scenario) for s in job.specs]
        why = lockstep_obstacle(setups)
        if why is None:
            s0 = setups[0].scenario
            progress = _Progress(len(setups))
            traces = simulate_batch(
                [s.plant for s in setups], [s.controller for s in setups], setups[0].reference,
                s0.duration, control_dt=s0.control_dt, physics_dt=s0.physics_dt,
                q0=np.stack([s.q0 for s in setups]), v0=np.stack([s.v0 for s in setups]),
                progress=progress.callback(), beyond_limits=s0.beyond_limits)
            progress.finish(steps(job.specs[0]))
            times = clock.split(len(job.specs))
            return [row(s, t, "batched", times, divergence=t.divergence)
                    for s, t in zip(job.specs, traces)]
    return [{**run_single(s, job.save_dir), "single_because": why} for s in job.specs]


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
