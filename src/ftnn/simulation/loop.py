"""Closed loop: a controller at a control period (zero-order hold) driving the plant's physics steps.

The controller and the plant never share state: the controller sees only (t, q, v, reference) and
its own nominal model; the plant sees only the applied torque. Samples are taken at the control
instants ``t_k = k·control_dt``, k = 0..N; ``tau[k]`` is held over [t_k, t_k+1). The last sample
(t = duration) carries the torque the controller would command there (not applied). The true
q̈, the friction and τd of the kept samples are computed a recorder chunk at a time
(:meth:`ftnn.plants.Plant.accelerations`, one batched ABA): nothing in the loop needs them.
The reference is sampled a chunk at a time too (one ``sample()`` call), and the rows a
controller writes its diagnostics into (:meth:`~ftnn.controllers.Controller.diagnostic_rows`)
are copied at once: per control instant the loop makes the controller's, the plant's and the
recorder's calls and little else (docs/performance.md).

One loop, :func:`closed_loop`, runs every simulation over a leading batch axis: a single run
(:func:`simulate`) is a batch of one, a sweep's group of runs (:func:`simulate_batch`) a batch
of B stepped in lockstep.
"""

from __future__ import annotations

import os
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from ..controllers import Controller
from ..controllers.base import DiagnosticRows
from ..errors import LogTooLargeError, ParameterError, SimulationDiverged, SimulationInterrupted
from ..io.files import available_memory
from ..io.stream_file import StreamWriter
from ..kernels.checks import state_within, within
from ..model.joint_space import JointSpace
from ..model.units import coordinate_units
from ..plants import Plant
from ..plants.effort import effort_units, model_limits, warn_excess, warn_runs_excess
from ..plants.limits_check import (
    check_reference,
    check_start,
    plant_bounds,
    warn_batch_passes,
    warn_plant_passes,
)
from ..plants.sensors import Sensing, SensorModel
from ..references.trajectories import Trajectory, TrajectoryPoint
from ..validation import check_steps, control_steps, integer, positive, signal, strict_keywords
from .recorder import FIELDS, INDICES, MemorySink, Recorder
from .result import ARRAYS, Divergence, RunTrace, SimulationResult, _read_only


@strict_keywords
@dataclass(frozen=True)
class DivergenceLimits:
    """Bounds beyond which a run is declared diverged (besides NaN/inf).

    Attributes:
        position: max ``|joint coordinate|`` [rad or m].
        velocity: max ``|v|`` [rad/s].
        torque: max ``|τ|`` commanded [N·m].

    """

    position: float = 1e3
    velocity: float = 1e4
    torque: float = 1e7

#: Control steps between two calls of :func:`simulate`'s ``progress`` callback.
PROGRESS_EVERY = 256

#: Bytes of one logged value (float64).
_VALUE_BYTES = 8


def logged_rows(samples: int, every: int = 1) -> int:
    """Rows kept of ``samples`` control instants logged every ``every``-th (k = 0, every, …)."""
    return -(-samples // every)


def log_size(samples: int, nq: int, nv: int, measured: bool = False, every: int = 1) -> int:
    """Bytes of the arrays :func:`simulate` keeps in memory for ``samples`` control instants
    logged every ``every``-th (diagnostics not counted): the kept rows (:data:`ARRAYS`; with
    ``every`` > 1 the running indices too, :data:`ftnn.simulation.recorder.INDICES`), and, with
    ``measured``, the sensors' ``q_measured`` and ``v_measured`` of every instant.

    The bound per simulated second is this with ``samples = 1/control_dt``: on the Panda at
    1 kHz, 85 values × 8 bytes a kept row, 680 kB per second with every instant logged and
    (85 + 63) × 8 × 10 = 11.8 kB with ``every = 100``, besides the controller's diagnostics and
    the :data:`ftnn.simulation.recorder.CHUNK` instants buffered at full rate.
    """
    values = 1 + 2 * nq + (len(ARRAYS) - 3) * nv + (len(INDICES) * nv if every > 1 else 0)
    measured_bytes = samples * (nq + nv) * _VALUE_BYTES if measured else 0
    return logged_rows(samples, every) * values * _VALUE_BYTES + measured_bytes


def log_fits(samples: int, nq: int, nv: int, measured: bool = False, every: int = 1) -> bool:
    """Whether :func:`log_size` fits in the memory available (True where that is unknown)."""
    free = available_memory()
    return free is None or log_size(samples, nq, nv, measured, every) <= free


def check_log_fits(samples: int, nq: int, nv: int, control_dt: float,
                   measured: bool = False, every: int = 1) -> None:
    """Refuse a run whose log cannot fit in the available memory, saying how big it is.

    Raises:
        LogTooLargeError: with the size, the memory available and the ways out.

    """
    need, free = log_size(samples, nq, nv, measured, every), available_memory()
    if free is not None and need > free:
        rows = logged_rows(samples, every)
        period = "one per control period" if every == 1 else f"one every {every} control periods"
        raise LogTooLargeError(
            f"the run's log needs {need / 1e9:.3g} GB ({rows} samples, {period}, × "
            f"{need // (rows * _VALUE_BYTES)} values × {_VALUE_BYTES} bytes), but "
            f"{free / 1e9:.3g} GB of memory is available: log every N-th control period "
            f"(--log-every N, log_every; now {every}), stream the run to its file (--save "
            f"FILE.npz), shorten the duration or lengthen control_dt (now {control_dt:g} s)"
        )


def simulate(
    plant: Plant,
    controller: Controller,
    reference: Trajectory,
    duration: float,
    *,
    control_dt: float = 1e-3,
    physics_dt: float | None = None,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    robot_name: str | None = None,
    limits: DivergenceLimits = DivergenceLimits(),
    sensors: SensorModel | None = None,
    effort_limit: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
    beyond_limits: bool = False,
    log_every: int = 1,
    stream: str | os.PathLike | None = None,
    provenance: Mapping[str, Any] | None = None,
    stop: Callable[[], bool] | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` tracking ``reference`` for ``duration`` seconds.

    The loop is :func:`closed_loop` over a batch of one run (:func:`simulate_batch` runs many
    in lockstep through the same loop).

    Args:
        plant: The true plant (any :class:`ftnn.plants.Plant`).
        controller: A :class:`ftnn.controllers.Controller` (planned on ``reference`` and reset
            here before the run).
        reference: Joint-space trajectory with ``nv`` joints.
        duration: Simulated time [s] (> 0).
        control_dt: Control period [s]; the torque is held between control instants.
        physics_dt: Physics step [s]; must divide ``control_dt``; default ``control_dt``.
        q0: Initial configuration (nq,); default the reference at t = 0.
        v0: Initial velocity (nv,); default zero.
        robot_name: Stored in the result; default the plant model's name (the URDF's robot).
        limits: Divergence bounds.
        sensors: What the controller sees (:class:`ftnn.plants.sensors.SensorModel`); None = the true
            (q, q̇) at once.
        effort_limit: Per-joint limits (nv,) [N·m, N on a prismatic joint] the commanded
            torque is checked against; default the URDF's, the plant model's ``effortLimit``
            (else the plant's clipping limits: :func:`ftnn.plants.effort.model_limits`; 0 or ∞:
            none). Stored as ``result.effort_limit``. Without saturation, a run that commands
            beyond a limit gets one :class:`ftnn.errors.EffortLimitWarning` listing the joints
            (the line the command line prints), whoever built the plant.
        progress: Called as ``progress(steps done, steps in all)`` every
            :data:`PROGRESS_EVERY` control steps (e.g. a progress bar); None: nothing is called.
        beyond_limits: Run a reference that leaves the joint limits anyway, with a
            :class:`ftnn.errors.BeyondLimitsWarning` (default: refused, below).
        log_every: Keep every ``log_every``-th control instant (k = 0, N, 2N, …; the duration
            must be a whole number of them) of every logged signal and diagnostic. The
            metrics still see every instant: the result carries running indices
            (``result.indices``, :mod:`ftnn.simulation.recorder`) from which
            :mod:`ftnn.analysis.metrics` takes IAE, ITAE, ISV, their sums, the RMS and max
            error, the peak torque and the chattering, the same as with every instant logged.
            Memory: :func:`log_size`.
        stream: Save the run to this ``.npz`` as it goes (:mod:`ftnn.io.stream_file`): the kept
            rows are appended to ``<stream>.partial/`` a chunk at a time, and the file is
            written when the run ends (or diverges), so an interrupted run leaves what it
            computed (:meth:`SimulationResult.load` reads it, ``status == "interrupted"``); the
            result's arrays are then read-only memory maps, and no log is held in memory.
        provenance: The result's ``provenance`` (and a streamed file's); default the plant's
            (its name and joint units).
        stop: Asked every :data:`PROGRESS_EVERY` control steps (e.g. whether Ctrl-C came:
            ``ftnn run``); True ends the run there, raising :class:`SimulationInterrupted`.

    A plant whose ``position_limits`` is ``"warn"`` (the default) gets one
    :class:`ftnn.errors.PositionLimitWarning` listing the joints that passed a position limit.

    Raises:
        ReferenceLimitError: the reference, sampled at every control instant, leaves a joint's
            position range or exceeds its velocity limit, or the start (``q0``, ``v0``) does
            (:mod:`ftnn.plants.limits_check`; checked before the run starts, unless ``beyond_limits``).
        SimulationDiverged: NaN/inf or a bound exceeded; carries time, joint and the partial
            result (whose ``status`` is ``"diverged"``).
        LogTooLargeError: the log of the run would not fit in the available memory (checked
            before the run starts; not for a streamed run).
        SimulationInterrupted: ``stop()`` returned True; carries the partial result (status
            ``"interrupted"``, the samples computed), which saves and loads as any result (a
            streamed run's file is written with it).

    """
    space = plant.joint_space
    n, substeps, h = _samples(duration, control_dt, physics_dt, log_every)
    nq, nv = plant.nq, plant.nv
    if reference.nv != nv:
        raise ParameterError(f"reference has {reference.nv} joints, the robot has {nv}")
    q = space.configuration(reference.evaluate(0.0)[0]) if q0 is None else np.array(q0, float)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
    if q.shape != (nq,) or v.shape != (nv,):
        raise ParameterError(f"q0 must have shape ({nq},) and v0 ({nv},), got {q.shape}, {v.shape}")
    measured = sensors is not None and not sensors.exact
    if stream is None:
        check_log_fits(n, nq, nv, control_dt, measured, log_every)
    bounds = plant_bounds(plant)
    # the start first: a blend from it (a scenario's) would otherwise be named as the reference
    check_start(space.coordinates(q), v, bounds, beyond_limits=beyond_limits)
    check_reference(reference, n, control_dt, bounds, beyond_limits=beyond_limits)
    if hasattr(controller, "plan"):  # a duck-typed controller may have none
        controller.plan(reference, duration)
    controller.reset()
    sensing = None if sensors is None or sensors.exact else Sensing(sensors, space, control_dt, n)
    compute = controller.compute if sensing is None else partial(sensing.compute, controller)
    if effort_limit is None:
        effort_limit = model_limits(plant)
    name = getattr(controller, "name", type(controller).__name__)
    own = _provenance(plant)
    origin = own if provenance is None else dict(provenance)
    describe = "exact sensing" if sensors is None else sensors.describe(
        own.get("joint_units", ()))
    meta = {"robot": model_name(plant) if robot_name is None else robot_name, "controller": name,
            "joint_names": list(plant.joint_names), "control_dt": control_dt, "physics_dt": h,
            "log_every": log_every, "sensors": describe, "provenance": origin,
            "effort_limit": None if effort_limit is None else np.asarray(effort_limit,
                                                                         float).tolist()}
    writer = None if stream is None else StreamWriter(stream, meta)
    recorder = Recorder(n, log_every, control_dt, _shapes(nq, nv), (*FIELDS, *_ERRORS),
                        space.difference,
                        MemorySink(logged_rows(n, log_every)) if writer is None else writer,
                        derive=partial(_plant_terms, plant), indices=log_every > 1,
                        limit=None if effort_limit is None else np.asarray(effort_limit, float))
    try:
        log = closed_loop(plant, compute, reference, n, control_dt, substeps, h, q, v, limits,
                          space, plant.joint_names, recorder, diagnostics=controller.diagnostics,
                          rows=getattr(controller, "diagnostic_rows", lambda: None)(),
                          progress=progress, who=name, stop=stop)
        if sensing is not None:
            extra = {"q_measured": sensing.q_measured, "v_measured": sensing.v_measured}
            kept = {k: x[:recorder.recorded[0]:log_every] for k, x in extra.items()}
            if writer is None:
                log.arrays.update(kept)
            else:
                writer.append(kept)
                log.arrays.update({k: writer.arrays()[k] for k in kept})
    except BaseException:
        if writer is not None:
            writer.close()  # the folder stays: what the run computed, read as "interrupted"
        raise
    fault = log.faults.get(0)
    result = _freeze(log, meta, fault)
    if log.stopped:
        result = replace(result, status="interrupted",
                         message=f"interrupted at t = {result.duration:.4f} s")
        if writer is not None and stream is not None:
            result.save(stream)
            writer.remove()
        raise SimulationInterrupted(f"{result.controller} {result.message} ({result.steps} "
                                    "control steps kept: exception.result)", result=result)
    if plant.effort_limit is None:
        warn_excess(result.effort_excess, result.controller,
                    effort_units(getattr(plant, "model", None), nv), result.joint_names)
    if not fault:  # a diverged run's passes are its divergence's
        warn_plant_passes(plant, result.t, result.q, result.controller)
    if writer is not None and stream is not None:
        result.save(stream)
        writer.remove()
    if fault:
        hint = getattr(controller, "divergence_hint", None)  # a duck-typed controller may have none
        msg = (f"{fault.describe()}; the result up to t = {result.duration:.4f} s is kept"
               + SimulationDiverged.KEPT + (f"; {hint()}" if callable(hint) else ""))
        raise SimulationDiverged(msg, divergence=fault, result=result)
    return result


#: The arrays the loop's error gives the log (from q, q_ref and v, v_ref of each kept row).
_ERRORS = ("error", "error_rate")


def _shapes(nq: int, nv: int, lead: tuple[int, ...] = ()) -> dict[str, tuple[int, ...]]:
    """The shape of one instant of each :data:`ftnn.simulation.recorder.FIELDS` entry."""
    return {name: (*lead, nq if name in ("q", "q_ref") else nv) for name in FIELDS}


def _plant_terms(plant: Plant, t: np.ndarray, kept: dict[str, np.ndarray],
                 ) -> dict[str, np.ndarray]:
    """q̈, friction and τd of kept rows (one batched ABA, :meth:`Plant.accelerations`), and
    the network's true target ``w = q̈ − a_cmd`` (eq. 45) where the controller logs ``a_cmd``.
    """
    a, friction, disturbance = plant.accelerations(t, kept["q"], kept["v"], kept["tau_applied"])
    out = {"a": a, "tau_friction": friction, "tau_disturbance": disturbance}
    if "diag_a_cmd" in kept:
        out["diag_w"] = a - kept["diag_a_cmd"]
    return out


def simulate_batch(
    plants: Sequence[Plant],
    controllers: Sequence[Controller],
    reference: Trajectory,
    duration: float,
    *,
    control_dt: float = 1e-3,
    physics_dt: float | None = None,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    limits: DivergenceLimits = DivergenceLimits(),
    effort_limit: np.ndarray | None = None,
    progress: Callable[[int, int], None] | None = None,
    beyond_limits: bool = False,
    log_every: int = 1,
) -> list[RunTrace]:
    """B runs of one robot and one reference in lockstep: :func:`simulate`'s loop over a
    leading batch axis, keeping each run's error and torques (what a sweep's metrics read).

    Run i is ``plants[i]`` driven by ``controllers[i]`` from ``q0[i]``, ``v0[i]`` ((B, nq),
    (B, nv); default the reference at t = 0, at rest). The plants step together through their
    :meth:`~ftnn.plants.Plant.batch` form and the controllers through theirs
    (:meth:`ftnn.controllers.Controller.batch`), which agree with the runs alone to round-off.
    A run that diverges stops there (its trace ends at its last good sample) while the others
    go on; nothing is raised. ``effort_limit`` is :func:`simulate`'s (default each plant's
    model's URDF limits); the runs beyond it on plants that do not clip get one
    :class:`ftnn.errors.EffortLimitWarning` for the batch (:func:`simulate`'s line, each
    joint's worst run, and how many runs passed a limit). The reference is checked against the
    joint limits as by :func:`simulate` (``beyond_limits``); on a ``"warn"`` plant, the runs
    whose joints passed a position limit get one :class:`ftnn.errors.PositionLimitWarning` line.
    ``log_every`` is :func:`simulate`'s: every N-th instant is kept, and each trace carries
    its running indices (``indices``), from which its metrics see every instant.
    """
    if len(plants) != len(controllers) or not plants:
        raise ParameterError(f"simulate_batch needs one controller per plant, got {len(plants)} "
                             f"plants and {len(controllers)} controllers")
    n, substeps, h = _samples(duration, control_dt, physics_dt, log_every)
    space = plants[0].joint_space
    batch = len(plants)
    q = (np.repeat(space.configuration(reference.evaluate(0.0)[0])[None], batch, axis=0)
         if q0 is None else np.array(q0, dtype=float))
    v = np.zeros((batch, space.nv)) if v0 is None else np.array(v0, dtype=float)
    if q.shape != (batch, space.nq) or v.shape != (batch, space.nv):
        raise ParameterError(f"q0 must have shape ({batch}, {space.nq}) and v0 ({batch}, "
                             f"{space.nv}), got {q.shape}, {v.shape}")
    bounds = plant_bounds(plants[0])
    # the start first: a blend from it (a scenario's) would otherwise be named as the reference
    check_start(space.coordinates(q), v, bounds, beyond_limits=beyond_limits)
    check_reference(reference, n, control_dt, bounds, beyond_limits=beyond_limits)
    for c in controllers:
        c.plan(reference, duration)
        c.reset()
    plant = type(plants[0]).batch(plants)
    law = type(controllers[0]).batch(controllers)
    limits_of = [model_limits(run) if effort_limit is None else np.asarray(effort_limit, float)
                 for run in plants]
    limit = (None if any(x is None for x in limits_of)
             else np.stack([np.asarray(x, float) for x in limits_of]))
    recorder = Recorder(n, log_every, control_dt, _shapes(space.nq, space.nv, (batch,)),
                        ("error", "tau", "tau_applied"), space.difference,
                        MemorySink(logged_rows(n, log_every)), indices=log_every > 1,
                        limit=limit, batch=batch)
    log = closed_loop(plant, law.compute, reference, n, control_dt, substeps, h, q, v, limits,
                      space, plants[0].joint_names, recorder, progress=progress)
    out = []
    for i in range(batch):
        k = log.kept[i]
        error, tau, applied = (_read_only(log.arrays[name][:k, i])
                               for name in ("error", "tau", "tau_applied"))
        indices = {name[6:]: _read_only(arr[:k, i]) for name, arr in log.arrays.items()
                   if name.startswith("index_")}
        fault = log.faults.get(i)
        run, run_limit = plants[i], limits_of[i]
        trace = RunTrace(t=_read_only(log.t[:k]), error=error, tau=tau, tau_applied=applied,
                         control_dt=control_dt, divergence=fault,
                         effort_limit=None if run_limit is None else _read_only(run_limit),
                         joint_names=tuple(run.joint_names), log_every=log_every,
                         indices=MappingProxyType(indices))
        out.append(trace)
    checked = [t.effort_excess for t, p in zip(out, plants) if p.effort_limit is None]
    if any(checked):  # one line for the batch: each joint's worst run
        warn_runs_excess(checked, getattr(controllers[0], "name", "the controller"),
                         effort_units(getattr(plants[0], "model", None), space.nv),
                         out[0].joint_names, "lockstep runs")
    warn_batch_passes(plants[0], log.t, reference,
                      [r.error for r in out if r.divergence is None],
                      getattr(controllers[0], "name", "the controller"))
    return out


class Stepper(Protocol):
    """What :func:`closed_loop` steps: a :class:`ftnn.plants.Plant` (one run) or a
    :class:`ftnn.plants.BatchPlant` (B runs, states with a leading batch axis).
    """

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """The applied torque."""

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """The state after one physics step."""


@strict_keywords
@dataclass
class LoopLog:
    """The rows :func:`closed_loop` kept: ``t`` (K,) [s], ``arrays`` name → (K, …) with the
    state's shape ((B, …) for a batch; diagnostics as ``diag_<name>``, running indices as
    ``index_<name>``: :mod:`ftnn.simulation.recorder`); run i's rows are the first
    ``kept[i]``; ``faults`` run → (time, joint, quantity, value); ``wall`` the loop's wall
    time [s].
    """

    t: np.ndarray
    arrays: dict[str, np.ndarray]
    kept: list[int]
    faults: dict[int, Divergence]
    wall: float
    stopped: bool = False  # ended by ``stop()``: the instants before are kept


def closed_loop(plant: Stepper, compute: Callable[[float, np.ndarray, np.ndarray, TrajectoryPoint],
                                                  np.ndarray],
                reference: Trajectory, n: int, control_dt: float, substeps: int, h: float,
                q: np.ndarray, v: np.ndarray, limits: DivergenceLimits, space: JointSpace,
                names: Sequence[str], recorder: Recorder, *,
                diagnostics: Callable[[], dict[str, Any]] | None = None,
                rows: DiagnosticRows | None = None,
                progress: Callable[[int, int], None] | None = None,
                who: str = "the controller", stop: Callable[[], bool] | None = None) -> LoopLog:
    """The closed loop of one run (q (nq,), v (nv,)) or of B runs in lockstep (q (B, nq),
    v (B, nv)), ``n`` samples.

    At each control instant ``t_k = k·control_dt`` the reference (shared by every run, sampled
    a recorder chunk at a time: :func:`reference_points`) goes to ``compute(t, q, v,
    reference)``, which gives τ (the state's shape); the plant saturates it and advances
    ``substeps`` physics steps of ``h`` holding it (zero-order hold); the last sample only
    computes τ. Each instant goes to ``recorder`` (:class:`Recorder`: the one place samples are
    recorded; it keeps every ``recorder.every``-th, and the running indices of all).
    ``diagnostics()`` is logged with each kept instant; given the controller's ``rows``
    (:meth:`ftnn.controllers.Controller.diagnostic_rows`), the recorder copies those instead,
    once the first instant showed that they agree with ``diagnostics()``
    (``_rows_agree``). A run whose τ, v or q is not
    finite or leaves ``limits`` is a fault: a single run stops there; in a batch it is held at
    its last good state and ignored, and the loop ends when no run is left. ``who`` names the
    source of τ in messages. ``stop()``, asked every :data:`PROGRESS_EVERY` control steps, ends
    the loop when it returns True (the instants recorded so far are kept; the log says
    ``stopped``).
    """
    single = q.ndim == 1
    batch = 1 if single else q.shape[0]
    nv = v.shape[-1]
    recorded = recorder.recorded
    faults: dict[int, Divergence] = {}
    alive = np.ones(batch, dtype=bool)
    safe_q, safe_v = q, v
    configuration, coordinates = space.configuration, space.coordinates
    saturate, step, put = plant.saturate, plant.step, recorder.put
    every = recorder.every
    to_configuration = None if space.flat else configuration
    chunk = recorder.chunk
    points: list[TrajectoryPoint] = []
    max_tau, max_q, max_v = limits.torque, limits.position, limits.velocity
    v_shape = v.shape
    last = n  # instants recorded
    held: np.ndarray | None = None  # (B, 1): the runs still alive, once one has diverged
    stopped = False
    final, tick, asks = n - 1, PROGRESS_EVERY, progress is not None or stop is not None
    start = _time.perf_counter()
    for k in range(n):
        t = k * control_dt
        j = k % chunk
        if j == 0:  # the reference of the recorder's next chunk, in one sample() call
            points = reference_points(reference, k, min(chunk, n - k), control_dt,
                                       to_configuration, recorder)
        tau = compute(t, q, v, points[j])
        if not (type(tau) is np.ndarray and tau.shape == v_shape):
            tau = signal(f"the torque {who} returned", tau, nv)
            tau = tau if single else tau.reshape(v_shape)
        if not within(tau, max_tau) and _faults(
                t, tau, "tau", max_tau, names, alive, faults, recorded, k):
            if not alive.any():
                last = k
                break
            held = alive[:, None]
        if held is not None:  # runs that diverged get no torque
            tau = np.where(held, tau, 0.0)
        tau_app = saturate(tau)
        if k == 0 and rows is not None and diagnostics is not None:
            if _rows_agree(rows, diagnostics()):
                recorder.diagnostic_rows(*rows)  # put() copies them
                diagnostics = None
        if diagnostics is not None and k % every == 0:  # before put: it may end a chunk
            recorder.put_diagnostics(diagnostics())
        put(k, q, v, tau, tau_app)
        if asks and k % tick == 0:
            if progress is not None:
                progress(k, final)
            if stop is not None and k < final and stop():
                last, stopped = k + 1, True  # instant k is complete
                break
        if k == final:  # final sample: nothing more to apply
            break
        if substeps == 1:
            q, v = step(t, q, v, tau_app, h)
        else:
            for s in range(substeps):
                q, v = step(t + s * h, q, v, tau_app, h)
        if not state_within(q, max_q, v, max_v) and (
                _faults(t + control_dt, v, "v", max_v, names, alive, faults, recorded, k + 1)
                | _faults(t + control_dt, q, "q", max_q, names, alive, faults, recorded, k + 1,
                          coordinates)):
            if not alive.any():
                last = k + 1
                break
            held = alive[:, None]
        if held is not None:  # a diverged run is held at its last good state, ignored
            q, v = np.where(held, q, safe_q), np.where(held, v, safe_v)
        safe_q, safe_v = q, v
    for i in range(batch):
        recorded[i] = min(recorded[i], last)
    recorder.finish(last)
    wall = _time.perf_counter() - start  # the loop and its record (every chunk reduced)
    arrays = recorder.sink.arrays()
    kept = [-(-r // every) for r in recorded]  # the kept instants before each run's fault
    return LoopLog(arrays.pop("t"), arrays, kept, faults, wall, stopped)


def _rows_agree(rows: DiagnosticRows, diagnostics: Mapping[str, Any]) -> bool:
    """Whether ``rows`` (a controller's :meth:`~ftnn.controllers.Controller.diagnostic_rows`)
    hold ``diagnostics`` (the same names, in order, and values) where their index says: else
    the loop logs the mapping (a subclass that changed ``diagnostics()`` only).
    """
    out, index = rows
    return tuple(index) == tuple(diagnostics) and all(
        np.array_equal(out[index[key]], np.asarray(val, dtype=float), equal_nan=True)
        for key, val in diagnostics.items())


def reference_points(reference: Trajectory, start: int, m: int, control_dt: float,
                      configuration: Callable[[np.ndarray], np.ndarray] | None,
                      recorder: Recorder) -> list[TrajectoryPoint]:
    """The reference at the ``m`` control instants from ``start`` on (one
    :meth:`~ftnn.references.trajectories.Trajectory.sample`, the instants ``k·control_dt`` as
    the loop forms them), given to ``recorder`` and returned as one point per instant (the
    rows of the sampled arrays; ``configuration`` maps coordinates to configurations where
    nq ≠ nv).
    """
    times = (start + np.arange(m)) * control_dt
    # C-contiguous writable float rows, as one evaluate() gave (a kernel compiles its own version
    # for read-only arrays)
    qd, vd, ad = (np.require(x, float, ("C", "W")) for x in reference.sample(times))
    if configuration is not None:
        qd = np.array([configuration(x) for x in qd])
    recorder.put_reference(qd, vd, ad)
    point = tuple.__new__  # TrajectoryPoint(qd, vd, ad) without its Python-level __new__
    return [point(TrajectoryPoint, x) for x in zip(qd, vd, ad)]


def _faults(t: float, x: np.ndarray, quantity: str, bound: float, names: Sequence[str],
            alive: np.ndarray, faults: dict[int, Divergence], recorded: list[int], samples: int,
            to_joints: Callable[[np.ndarray], np.ndarray] | None = None) -> bool:
    """Record a fault (and ``samples`` kept) for each live run whose row of ``x`` fails
    :func:`_check` (``x`` one run's (…,) or a batch's (B, …)); True if any did.
    """
    rows = [(0, x)] if x.ndim == 1 else [(int(i), x[i]) for i in np.flatnonzero(alive)]
    found = False
    for i, row in rows:
        fault = _check(t, row, quantity, bound, names, to_joints)
        if fault is not None:
            faults[i], recorded[i], alive[i] = fault, samples, False
            found = True
    return found


def _samples(duration: float, control_dt: float, physics_dt: float | None, log_every: int = 1,
             ) -> tuple[int, int, float]:
    """(samples N+1, physics steps per control period, physics step [s]), checked; N a
    multiple of ``log_every`` (so that the last instant is logged).
    """
    positive("duration", duration)
    h = control_dt if physics_dt is None else physics_dt
    substeps = check_steps(control_dt, h)
    n_steps = control_steps(duration, control_dt)
    every = integer("log_every", log_every, minimum=1)
    if n_steps % every:
        raise ParameterError(f"log_every = {every}: the duration ({duration:g} s, {n_steps} "
                             f"control periods) must be a whole number of logging periods "
                             f"({every} × {control_dt:g} s = {every * control_dt:g} s)")
    return n_steps + 1, substeps, h


def model_name(plant: Plant) -> str:
    """The robot's name as its plant knows it (the URDF's robot name), or ``"robot"``."""
    model = getattr(plant, "model", None)
    return str(model.name) if model is not None else "robot"


def _check(t: float, x: np.ndarray, quantity: str, bound: float, names: Sequence[str],
           to_joints: Callable[[np.ndarray], np.ndarray] | None = None) -> Divergence | None:
    """None if ``x`` is finite and within ``bound``; else the :class:`Divergence` (t, joint,
    quantity, value).

    ``to_joints`` maps ``x`` to per-joint values for the message (configurations: nq ≠ nv).
    """
    if within(x, bound):  # False for NaN too: one compiled test on the hot path
        return None
    if to_joints is not None:
        x = to_joints(x)
    ok = np.isfinite(x) & (np.abs(x) <= bound)
    if ok.all():  # a configuration entry out of bound but every joint coordinate fine
        return None
    i = int(np.flatnonzero(~ok)[0])
    return Divergence(t, names[i] if i < len(names) else str(i), quantity, float(x[i]))


def _freeze(log: LoopLog, meta: Mapping[str, Any], fault: Divergence | None) -> SimulationResult:
    """The result of a single run's log (its first ``log.kept[0]`` rows) and metadata."""
    k = log.kept[0]
    arrays: dict[str, Any] = {}
    diags: dict[str, np.ndarray] = {}
    indices: dict[str, np.ndarray] = {}
    for name, arr in log.arrays.items():
        part = _read_only(arr[:k])
        if name.startswith("diag_"):
            diags[name[5:]] = part
        elif name.startswith("index_"):
            indices[name[6:]] = part
        else:
            arrays[name] = part
    limit = meta["effort_limit"]
    return SimulationResult(
        robot=meta["robot"],
        controller=meta["controller"],
        joint_names=tuple(meta["joint_names"]),
        control_dt=meta["control_dt"],
        physics_dt=meta["physics_dt"],
        t=_read_only(log.t[:k]),
        diagnostics=MappingProxyType(diags),
        wall_time=log.wall,
        status="diverged" if fault else "ok",
        message="" if not fault else f"diverged at t = {fault.time:.4f} s, joint {fault.joint!r}",
        divergence=fault,
        effort_limit=None if limit is None else _read_only(np.array(limit, dtype=float)),
        sensors=meta["sensors"],
        provenance=meta["provenance"],
        log_every=meta["log_every"],
        indices=MappingProxyType(indices),
        **arrays,
    )


def _provenance(plant: Any) -> dict[str, Any]:
    """What a run records of its plant: ``plant`` (its name) and, where the plant has a
    Pinocchio ``model``, ``joint_units`` (each joint coordinate's unit, :mod:`ftnn.model.units`).
    """
    out: dict[str, Any] = {"plant": getattr(plant, "name", type(plant).__name__)}
    model = getattr(plant, "model", None)
    if model is not None:
        units = coordinate_units(model)
        if len(units) == len(plant.joint_names):
            out["joint_units"] = list(units)
    return out


