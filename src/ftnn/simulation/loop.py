"""Closed loop: a controller at a control period (zero-order hold) driving the plant's physics steps.

The controller and the plant never share state: the controller sees only (t, q, v, reference) and
its own nominal model; the plant sees only the applied torque. Samples are taken at the control
instants ``t_k = k·control_dt``, k = 0..N; ``tau[k]`` is held over [t_k, t_k+1). The last sample
(t = duration) carries the torque the controller would command there (not applied). The true
q̈, the friction and τd of every sample are computed from the log once the loop ends
(:meth:`ftnn.plants.Plant.accelerations`, one batched ABA): nothing in the loop needs them.

One loop, :func:`closed_loop`, runs every simulation over a leading batch axis: a single run
(:func:`simulate`) is a batch of one, a sweep's group of runs (:func:`simulate_batch`) a batch
of B stepped in lockstep.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from ..controllers import Controller
from ..errors import LogTooLargeError, ParameterError, SimulationDiverged
from ..io.files import available_memory
from ..kernels.checks import within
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
from ..validation import check_steps, positive, signal, strict_keywords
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


def log_size(samples: int, nq: int, nv: int, measured: bool = False) -> int:
    """Bytes of the arrays :func:`simulate` logs for ``samples`` samples (diagnostics not counted);
    ``measured``: the sensors' ``q_measured`` and ``v_measured`` are logged too.
    """
    values = 1 + 2 * nq + (len(ARRAYS) - 3) * nv + (nq + nv if measured else 0)
    return samples * values * _VALUE_BYTES


def check_log_fits(samples: int, nq: int, nv: int, control_dt: float,
                   measured: bool = False) -> None:
    """Refuse a run whose log cannot fit in the available memory, saying how big it is.

    Raises:
        LogTooLargeError: with the size, the memory available and the way out.

    """
    need, free = log_size(samples, nq, nv, measured), available_memory()
    if free is not None and need > free:
        raise LogTooLargeError(
            f"the run's log needs {need / 1e9:.3g} GB ({samples} samples, one per control "
            f"period, × {need // (samples * _VALUE_BYTES)} values × {_VALUE_BYTES} bytes), but "
            f"{free / 1e9:.3g} GB of memory is available: shorten the duration or lengthen "
            f"control_dt (now {control_dt:g} s); the physics step can stay small"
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

    A plant whose ``position_limits`` is ``"warn"`` (the default) gets one
    :class:`ftnn.errors.PositionLimitWarning` listing the joints that passed a position limit.

    Raises:
        ReferenceLimitError: the reference, sampled at every control instant, leaves a joint's
            position range or exceeds its velocity limit, or the start (``q0``, ``v0``) does
            (:mod:`ftnn.plants.limits_check`; checked before the run starts, unless ``beyond_limits``).
        SimulationDiverged: NaN/inf or a bound exceeded; carries time, joint and the partial
            result (whose ``status`` is ``"diverged"``).
        LogTooLargeError: the log of the run would not fit in the available memory (checked
            before the run starts).

    """
    space = plant.joint_space
    n, substeps, h = _samples(duration, control_dt, physics_dt)
    nq, nv = plant.nq, plant.nv
    if reference.nv != nv:
        raise ParameterError(f"reference has {reference.nv} joints, the robot has {nv}")
    q = space.configuration(reference.evaluate(0.0)[0]) if q0 is None else np.array(q0, float)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
    if q.shape != (nq,) or v.shape != (nv,):
        raise ParameterError(f"q0 must have shape ({nq},) and v0 ({nv},), got {q.shape}, {v.shape}")
    check_log_fits(n, nq, nv, control_dt, measured=sensors is not None and not sensors.exact)
    bounds = plant_bounds(plant)
    # the start first: a blend from it (a scenario's) would otherwise be named as the reference
    check_start(space.coordinates(q), v, bounds, beyond_limits=beyond_limits)
    check_reference(reference, n, control_dt, bounds, beyond_limits=beyond_limits)
    if hasattr(controller, "plan"):  # a duck-typed controller may have none
        controller.plan(reference, duration)
    controller.reset()
    sensing = None if sensors is None or sensors.exact else Sensing(sensors, space, control_dt, n)
    compute = controller.compute if sensing is None else partial(sensing.compute, controller)
    log = closed_loop(plant, compute, reference, n, control_dt, substeps, h, q, v, limits, space,
                      plant.joint_names, ARRAYS[1:], diagnostics=controller.diagnostics,
                      progress=progress, who=getattr(controller, "name", "the controller"))
    rec, diags, recorded = log.arrays, log.diagnostics, log.recorded[0]
    rec["t"] = log.t
    # q̈, friction and τd of every sample, from the log (one batched ABA, Plant.accelerations)
    rec["a"][:recorded], rec["tau_friction"][:recorded], rec["tau_disturbance"][:recorded] = (
        plant.accelerations(log.t[:recorded], rec["q"][:recorded], rec["v"][:recorded],
                            rec["tau_applied"][:recorded]))
    if "a_cmd" in diags:  # eq. (45): w = q̈ − a_cmd, from the plant's q̈
        diags["w"] = rec["a"] - diags["a_cmd"]
    if sensing is not None:
        rec["q_measured"], rec["v_measured"] = sensing.q_measured, sensing.v_measured
    if effort_limit is None:
        effort_limit = model_limits(plant)
    fault = log.faults.get(0)
    result = _freeze(rec, diags, recorded, plant, controller, control_dt, h,
                     model_name(plant) if robot_name is None else robot_name, log.wall, fault,
                     effort_limit, sensors)
    if plant.effort_limit is None:
        warn_excess(result.effort_excess, result.controller,
                    effort_units(getattr(plant, "model", None), nv), result.joint_names)
    if not fault:  # a diverged run's passes are its divergence's
        warn_plant_passes(plant, result.t, result.q, result.controller)
    if fault:
        hint = getattr(controller, "divergence_hint", None)  # a duck-typed controller may have none
        msg = (f"{fault.describe()}; the result up to t = {result.duration:.4f} s is kept "
               f"(exception.result)" + (f"; {hint()}" if callable(hint) else ""))
        raise SimulationDiverged(msg, divergence=fault, result=result)
    return result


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
    """
    if len(plants) != len(controllers) or not plants:
        raise ParameterError(f"simulate_batch needs one controller per plant, got {len(plants)} "
                             f"plants and {len(controllers)} controllers")
    n, substeps, h = _samples(duration, control_dt, physics_dt)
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
    log = closed_loop(plant, law.compute, reference, n, control_dt, substeps, h, q, v, limits,
                      space, plants[0].joint_names, ("error", "tau", "tau_applied"),
                      progress=progress)
    out = []
    for i in range(batch):
        k = log.recorded[i]
        error, tau, applied = (_read_only(log.arrays[name][:k, i])
                               for name in ("error", "tau", "tau_applied"))
        fault = log.faults.get(i)
        run = plants[i]
        limit = model_limits(run) if effort_limit is None else np.asarray(effort_limit, float)
        trace = RunTrace(t=_read_only(log.t[:k]), error=error, tau=tau, tau_applied=applied,
                         control_dt=control_dt, divergence=fault,
                         effort_limit=None if limit is None else _read_only(limit),
                         joint_names=tuple(run.joint_names))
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
    """The arrays :func:`closed_loop` logged: ``t`` (N+1,), ``arrays`` name → (N+1, …) with
    the state's shape ((B, …) for a batch), ``diagnostics`` name → (N+1, …); run i's samples
    are the first ``recorded[i]``; ``faults`` run → (time, joint, quantity, value); ``wall``
    the loop's wall time [s].
    """

    t: np.ndarray
    arrays: dict[str, np.ndarray]
    diagnostics: dict[str, np.ndarray]
    recorded: list[int]
    faults: dict[int, Divergence]
    wall: float


def closed_loop(plant: Stepper, compute: Callable[[float, np.ndarray, np.ndarray, TrajectoryPoint],
                                                  np.ndarray],
                reference: Trajectory, n: int, control_dt: float, substeps: int, h: float,
                q: np.ndarray, v: np.ndarray, limits: DivergenceLimits, space: JointSpace,
                names: Sequence[str], record: Sequence[str], *,
                diagnostics: Callable[[], dict[str, Any]] | None = None,
                progress: Callable[[int, int], None] | None = None,
                who: str = "the controller") -> LoopLog:
    """The closed loop of one run (q (nq,), v (nv,)) or of B runs in lockstep (q (B, nq),
    v (B, nv)), ``n`` samples.

    At each control instant ``t_k = k·control_dt`` the reference is evaluated once (shared by
    every run), ``compute(t, q, v, reference)`` gives τ (the state's shape), the plant saturates
    it and advances ``substeps`` physics steps of ``h`` holding it (zero-order hold); the last
    sample only computes τ. ``record`` names the arrays of :data:`ARRAYS` to log (``error`` is
    ``q ⊖ q_ref``, ``error_rate`` ``v − v_ref``, both taken over the log after the loop);
    ``diagnostics()`` is logged after each ``compute``. A run whose τ, v or q is not finite or
    leaves ``limits`` is a fault: a single run stops there; in a batch it is held at its last
    good state and ignored, and the loop ends when no run is left. ``who`` names the source of
    τ in messages.
    """
    single = q.ndim == 1
    batch, lead = (1, ()) if single else (q.shape[0], (q.shape[0],))
    nq, nv = q.shape[-1], v.shape[-1]
    need = set(record) | ({"q", "q_ref"} if "error" in record else set()) | (
        {"v", "v_ref"} if "error_rate" in record else set())
    arrays = {name: np.zeros((n, *lead, nq if name in ("q", "q_ref") else nv))
              for name in ARRAYS[1:] if name in need and name not in _DERIVED}
    diags: dict[str, np.ndarray] = {}
    recorded = [n] * batch
    faults: dict[int, Divergence] = {}
    alive = np.ones(batch, dtype=bool)
    safe_q, safe_v = q, v
    # the logged rows of each sample, in the order the loop has them (None: not recorded)
    logs = [arrays.get(name) for name in ("q", "v", "q_ref", "v_ref", "a_ref", "tau", "tau_applied")]
    configuration, coordinates = space.configuration, space.coordinates
    saturate, step = plant.saturate, plant.step
    v_shape = v.shape
    last = n  # samples logged
    held: np.ndarray | None = None  # (B, 1): the runs still alive, once one has diverged
    start = _time.perf_counter()
    for k in range(n):
        t = k * control_dt
        qd_c, vd, ad = reference.evaluate(t)
        qd = configuration(qd_c)
        tau = compute(t, q, v, TrajectoryPoint(qd, vd, ad))
        if not (type(tau) is np.ndarray and tau.shape == v_shape):
            tau = signal(f"the torque {who} returned", tau, nv)
            tau = tau if single else tau.reshape(v_shape)
        if not within(tau, limits.torque) and _faults(
                t, tau, "tau", limits.torque, names, alive, faults, recorded, k):
            if not alive.any():
                last = k
                break
            held = alive[:, None]
        if held is not None:  # runs that diverged get no torque
            tau = np.where(held, tau, 0.0)
        tau_app = saturate(tau)
        for log, value in zip(logs, (q, v, qd, vd, ad, tau, tau_app)):
            if log is not None:
                log[k] = value
        if diagnostics is not None:
            for key, val in diagnostics().items():
                logged = diags.get(key)
                if logged is None:
                    logged = diags[key] = np.zeros((n, *np.shape(val)))
                logged[k] = val
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(k, n - 1)
        if k == n - 1:  # final sample: nothing more to apply
            break
        for s in range(substeps):
            q, v = step(t + s * h, q, v, tau_app, h)
        t_next = t + control_dt
        if not (within(v, limits.velocity) and within(q, limits.position)) and (
                _faults(t_next, v, "v", limits.velocity, names, alive, faults, recorded, k + 1)
                | _faults(t_next, q, "q", limits.position, names, alive, faults, recorded, k + 1,
                          coordinates)):
            if not alive.any():
                last = k + 1
                break
            held = alive[:, None]
        if held is not None:  # a diverged run is held at its last good state, ignored
            q, v = np.where(held, q, safe_q), np.where(held, v, safe_v)
        safe_q, safe_v = q, v
    wall = _time.perf_counter() - start
    for i in range(batch):
        recorded[i] = min(recorded[i], last)
    if "error_rate" in record:
        arrays["error_rate"] = arrays["v"] - arrays["v_ref"]
    if "error" in record:
        qs, qds = arrays["q"].reshape(-1, nq), arrays["q_ref"].reshape(-1, nq)
        arrays["error"] = space.difference(qds, qs).reshape(n, *lead, nv)
    return LoopLog(np.arange(n) * control_dt, {k: a for k, a in arrays.items() if k in record},
                   diags, recorded, faults, wall)


#: Arrays :func:`closed_loop` takes from the others after the loop (never logged in it).
_DERIVED = ("error", "error_rate")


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


def _samples(duration: float, control_dt: float, physics_dt: float | None,
             ) -> tuple[int, int, float]:
    """(samples N+1, physics steps per control period, physics step [s]), checked."""
    positive("duration", duration)
    h = control_dt if physics_dt is None else physics_dt
    substeps = check_steps(control_dt, h)
    n_steps = int(round(duration / control_dt))
    if n_steps < 1 or abs(n_steps * control_dt - duration) > 1e-9 * duration:
        raise ParameterError(f"duration ({duration:g} s) must be a whole number (≥ 1) of "
                             f"control periods ({control_dt:g} s)")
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


def _freeze(rec: dict[str, np.ndarray], diags: dict[str, np.ndarray], recorded: int, plant: Plant,
            controller: Controller, control_dt: float, physics_dt: float, robot_name: str,
            wall: float, fault: Divergence | None, effort_limit: np.ndarray | None,
            sensors: SensorModel | None) -> SimulationResult:
    arrays: dict[str, Any] = {name: _read_only(arr[:recorded]) for name, arr in rec.items()}
    origin = _provenance(plant)
    frozen = {name: _read_only(arr[:recorded]) for name, arr in diags.items()}
    return SimulationResult(
        robot=robot_name,
        controller=getattr(controller, "name", type(controller).__name__),
        joint_names=tuple(plant.joint_names),
        control_dt=control_dt,
        physics_dt=physics_dt,
        diagnostics=MappingProxyType(frozen),
        wall_time=wall,
        status="diverged" if fault else "ok",
        message="" if not fault else f"diverged at t = {fault.time:.4f} s, joint {fault.joint!r}",
        divergence=fault,
        effort_limit=None if effort_limit is None else _read_only(np.array(effort_limit)),
        sensors="exact sensing" if sensors is None else sensors.describe(
            origin.get("joint_units", ())),
        provenance=origin,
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


