"""``run_bench``: the control step of every controller, the closed loop against the bare loop, and
how both grow with the number of joints and of RBF nodes — one process, one run.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import CONTROLLERS, Controller, make_controller
from ..errors import EffortLimitWarning
from ..kernels.checks import state_within, within
from ..references.trajectories import TrajectoryPoint
from ..scenario import Setup, build, simulate_setup
from ..simulation import DivergenceLimits, SimulationResult
from ..simulation.loop import reference_points
from ..simulation.recorder import FIELDS, MemorySink, Recorder
from ..validation import check_keywords, integer, keyword_names, positive, strict_keywords
from .measure import CONTROL_DT, bare_loop, bare_scenario, bench_scenario, interleaved, step_inputs

#: Default robots: 2, 6, 7 and 15 joints (baxter: a tree, two arms and the head).
ROBOTS = ("two_link_planar", "ur5", "panda", "baxter")
#: RBF nodes per axis of NNFTC's per-joint grid in the node sweep (k² nodes per joint).
NODES = (3, 5, 7, 9)
#: The robot of the main loop figure and of the node sweep.
MAIN_ROBOT = "panda"
#: The row with Pinocchio's own calls inside a control step (one crba, one nonLinearEffects).
PINOCCHIO = "pinocchio crba+nle"
#: NNFTC with the paper's network (one network on [e; ė], 5 diagonal nodes).
PAPER_NET = "nnftc (paper net)"
#: NNFTC's diagnostics() after its step (what simulate() logs each step).
DIAGNOSTICS = "nnftc diagnostics()"
#: The logged q̈, friction and τd, which simulate() computes for each chunk of kept rows
#: (:mod:`ftnn.simulation.recorder`): timed on blocks of ``BLOCK`` samples (fewer in a short
#: run), per sample.
ACCELERATIONS, BLOCK = "plant.accelerations (per logged sample)", 64
#: The reference as the loop takes it, one ``sample()`` per recorder chunk: timed on blocks of
#: ``BLOCK`` instants (a chunk holds up to :data:`ftnn.simulation.recorder.CHUNK`, so the loop's
#: cost per instant is a little lower; a whole chunk per call would evict the other rows'
#: data between their calls), per instant.
REFERENCE = "reference.sample (per instant, by chunk)"
#: The recorder's call per instant: the state, the torques and (at a kept instant) one copy of
#: the controller's diagnostic rows.
PUT = "recorder.put (+ the diagnostic rows)"
#: The NNFTC loops of the bench: every instant logged, and every :data:`LOG_EVERY`-th.
NNFTC_LOOP = "nnftc, friction + disturbance (simulate)"
#: The logging period of the decimated NNFTC loop [control periods] (10 if 100 does not divide
#: the run).
LOG_EVERY = 100
#: The part rows before :data:`REST` (what the loop calls, and diagnostics() for reference).
MADE = 7
#: The parts row of what a loop step costs beyond the calls above it: (loop per step) − (their
#: sum); about 0 (or below: each call timed alone carries the clock's own cost) on an idle machine.
REST = "rest of the loop (per step − the above)"


def decimated_loop(every: int) -> str:
    """The name of the NNFTC loop that logs every ``every``-th instant."""
    return f"nnftc, the same, logged every {every}"


#: ``--quick``: a tiny bench on the two-link arm, enough to check that everything runs.
QUICK: dict[str, Any] = {"robots": ("two_link_planar",), "main_robot": "two_link_planar",
                         "calls": 100, "duration": 0.05, "repeats": 1, "nodes": (3,)}


def bench_settings(quick: bool = False, **given: Any) -> dict[str, Any]:
    """Keyword arguments of :func:`run_bench`: the ``QUICK`` ones if ``quick``, then every
    value of ``given`` that is not None (a ``robots`` given without ``main_robot`` in quick
    mode makes its first robot the main one).
    """
    check_keywords("bench_settings", given, keyword_names(run_bench))
    out = dict(QUICK) if quick else {}
    chosen = {k: v for k, v in given.items() if v is not None}
    if quick and "robots" in chosen and "main_robot" not in chosen:
        out["main_robot"] = chosen["robots"][0]
    return {**out, **chosen}


@strict_keywords
@dataclass(frozen=True)
class StepTiming:
    """One row of control-step timings on one robot: median, 10th and 90th percentile [µs]."""

    robot: str
    nv: int
    name: str
    nodes: int
    median_us: float
    p10_us: float
    p90_us: float


@strict_keywords
@dataclass(frozen=True)
class LoopTiming:
    """Wall seconds per simulated second of closed loops on one robot, interleaved run by run.

    ``bare`` is :func:`ftnn.bench.measure.bare_loop`; ``loops`` maps a loop's name to its median
    [s/s]; ``ratios`` each loop's median over the repeats of (its time / the bare loop's time in
    the same repeat); ``final_error`` max ``|e(T)|`` of each loop [rad] (the bare loop's included).
    """

    robot: str
    nv: int
    duration: float
    repeats: int
    bare: float
    loops: dict[str, float]
    ratios: dict[str, float]
    final_error: dict[str, float]


@strict_keywords
@dataclass(frozen=True)
class BenchResult:
    """Everything ``ftnn bench`` measured, and where (machine, versions, settings).

    ``steps``: control steps per robot; ``loops``: closed loops per robot; ``nodes``: NNFTC's
    step against its RBF nodes; ``parts``: the calls of one NNFTC loop step on the main robot.
    """

    machine: dict[str, Any]
    settings: dict[str, Any]
    steps: tuple[StepTiming, ...]
    loops: tuple[LoopTiming, ...]
    nodes: tuple[StepTiming, ...]
    parts: tuple[StepTiming, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready values."""
        return asdict(self)

    def loop(self, robot: str) -> LoopTiming:
        """The loop timing of ``robot`` (KeyError if it was not benched)."""
        for row in self.loops:
            if row.robot == robot:
                return row
        raise KeyError(robot)

    def step(self, robot: str, name: str) -> StepTiming:
        """The control-step row ``name`` on ``robot`` (KeyError if absent)."""
        for row in self.steps:
            if (row.robot, row.name) == (robot, name):
                return row
        raise KeyError((robot, name))


def machine() -> dict[str, Any]:
    """Where the bench ran: CPU, cores, load, versions, date (UTC)."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f
                        if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "load_average": list(os.getloadavg()),
            "platform": platform.platform(), "python": platform.python_version(),
            "numpy": np.__version__, "pinocchio": pin.__version__,
            "ftnn": importlib.metadata.version("ftnn"),
            "date_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M")}


def _nodes(c: Controller) -> int:
    """RBF nodes of an NNFTC in all (0 for other controllers)."""
    m = getattr(c, "m", 0)
    return m * c.nv if getattr(c, "jointwise", None) is not None else m


def _step_rows(setup: Setup, controllers: dict[str, Controller], calls: int) -> list[StepTiming]:
    """Interleaved control-step timings of ``controllers`` and Pinocchio's calls on ``setup``."""
    qs, vs, refs = step_inputs(setup, calls)
    model, data = setup.nominal_model, setup.nominal_model.createData()
    for c in controllers.values():
        c.plan(setup.reference, calls * CONTROL_DT)
        c.reset()

    def pinocchio(k: int) -> None:
        pin.crba(model, data, qs[k])
        pin.nonLinearEffects(model, data, qs[k], vs[k])

    def stepper(c: Controller) -> Callable[[int], object]:
        return lambda k: c.compute(k * CONTROL_DT, qs[k], vs[k], refs[k])

    def diagnostics(c: Controller) -> Callable[[int], object]:
        return lambda k: c.diagnostics()

    names: list[str] = [PINOCCHIO]
    calls_: list[Callable[[int], object]] = [pinocchio]
    for name, c in controllers.items():
        names.append(name)
        calls_.append(stepper(c))
        if name == "nnftc":
            names.append(DIAGNOSTICS)
            calls_.append(diagnostics(c))
    times = interleaved(calls_, calls)
    return [_timing(setup, name, _nodes(controllers[name]) if name in controllers else 0, x)
            for name, x in zip(names, times)]


def _part_rows(setup: Setup, result: SimulationResult, calls: int,
               loop_us: float | None = None) -> list[StepTiming]:
    """Where a step of the NNFTC loop goes: each call simulate() makes per control period, on
    the states of ``result`` (a run of ``setup``), then (given ``loop_us``, the loop's median
    µs per step in the same run) :data:`REST`, then single Pinocchio and NumPy calls.
    """
    plant, c, traj = setup.plant, setup.controller, setup.reference
    model = setup.robot.model
    data = model.createData()
    nominal, ndata = setup.nominal_model, setup.nominal_model.createData()
    t, q, v, tau, h = result.t, result.q, result.v, result.tau_applied, CONTROL_DT
    space = plant.joint_space
    configuration = None if space.flat else space.configuration
    block = min(BLOCK, max(1, result.steps // 2))
    refs = [TrajectoryPoint(*x) for x in zip(result.q_ref, result.v_ref, result.a_ref)]
    c.reset()
    n = len(t)
    shapes = {name: (q.shape[1] if name in ("q", "q_ref") else v.shape[1],) for name in FIELDS}
    recorder = Recorder(n, 1, h, shapes, FIELDS, lambda a, b: b - a, MemorySink(n),
                        indices=False)
    diagnostic_rows = c.diagnostic_rows()
    assert diagnostic_rows is not None  # NNFTC's
    recorder.diagnostic_rows(*diagnostic_rows)  # put() copies them, as in the loop
    limits = DivergenceLimits()

    def checks(k: int) -> object:  # the loop's: τ, then q and v
        return (within(tau[k], limits.torque)
                and state_within(q[k], limits.position, v[k], limits.velocity))

    parts: dict[str, Callable[[int], object]] = {
        REFERENCE: lambda k: reference_points(traj, k, block, h, configuration, recorder),
        "controller.compute": lambda k: c.compute(k * h, q[k], v[k], refs[k]),
        "controller.diagnostics": lambda k: c.diagnostics(),
        PUT: lambda k: recorder.put(k, q[k], v[k], tau[k], tau[k]),
        "divergence checks (τ; q and v)": checks,
        ACCELERATIONS: lambda k: plant.accelerations(t[k:k + block], q[k:k + block],
                                                     v[k:k + block], tau[k:k + block]),
        "plant.step (RK4 + implicit friction)": lambda k: plant.step(k * h, q[k], v[k], tau[k], h),
        "one pin.aba": lambda k: pin.aba(model, data, q[k], v[k], tau[k]),
        PINOCCHIO: lambda k: (pin.crba(nominal, ndata, q[k]),
                              pin.nonLinearEffects(nominal, ndata, q[k], v[k])),
        "one pin.computeMinverse": lambda k: pin.computeMinverse(model, data, q[k]),
        "one NumPy call (q + v)": lambda k: q[k] + v[k],
    }
    times = interleaved(list(parts.values()), min(calls, result.steps - block))
    times[list(parts).index(ACCELERATIONS)] /= block
    times[list(parts).index(REFERENCE)] /= block
    rows = [_timing(setup, name, 0, x) for name, x in zip(parts, times)]
    if loop_us is None:
        return rows
    # what the loop makes each step: all but diagnostics() (put copies the controller's rows)
    made = [r.median_us for r in rows[:MADE] if r.name != "controller.diagnostics"]
    rest = loop_us - sum(made)
    rest_row = StepTiming(robot=setup.robot.name, nv=setup.robot.nv, name=REST, nodes=0,
                          median_us=rest, p10_us=rest, p90_us=rest)
    return [*rows[:MADE], rest_row, *rows[MADE:]]


def _timing(setup: Setup, name: str, nodes: int, seconds: np.ndarray) -> StepTiming:
    p10, med, p90 = np.percentile(1e6 * seconds, [10, 50, 90])
    return StepTiming(robot=setup.robot.name, nv=setup.robot.nv, name=name, nodes=nodes,
                      median_us=float(med), p10_us=float(p10), p90_us=float(p90))


def _loop_row(robot: str, duration: float, repeats: int,
              ) -> tuple[LoopTiming, Setup, SimulationResult]:
    """The bare loop, computed-torque and NNFTC through :func:`ftnn.simulate`, run by run;
    with the NNFTC setup and its last result.
    """
    bare = build(bare_scenario(bench_scenario(robot, "computed-torque", duration)))
    nnftc = build(bench_scenario(robot, "nnftc", duration))
    runs = {"computed-torque, no friction (simulate)": bare, NNFTC_LOOP: nnftc}
    steps = int(round(duration / CONTROL_DT))
    every = next((n for n in (LOG_EVERY, 10) if steps % n == 0), None)
    if every is not None:
        runs[decimated_loop(every)] = build(
            bench_scenario(robot, "nnftc", duration).replace(log_every=every))
    walls: dict[str, list[float]] = {"bare": [], **{name: [] for name in runs}}
    errors: dict[str, float] = {}
    bare_loop(bare)  # warm-up (caches, lazy set-up), not timed
    with warnings.catch_warnings():
        # the bench times loops; their torques pass the URDF limits on purpose (one fixed
        # high-gain scenario on every robot, no saturation), which is not news to the reader
        warnings.simplefilter("ignore", EffortLimitWarning)
        for setup in runs.values():
            simulate_setup(setup)
        for _ in range(repeats):
            e, wall = bare_loop(bare)
            walls["bare"].append(wall)
            errors["bare"] = float(np.abs(e).max())
            for name, setup in runs.items():
                result = simulate_setup(setup)
                walls[name].append(result.wall_time)
                errors[name] = float(np.abs(result.error[-1]).max())
                if name == NNFTC_LOOP:
                    nnftc_result = result
    base = np.array(walls["bare"])
    return (LoopTiming(
        robot=bare.robot.name, nv=bare.robot.nv, duration=duration, repeats=repeats,
        bare=float(np.median(base)) / duration,
        loops={name: float(np.median(walls[name])) / duration for name in runs},
        ratios={name: float(np.median(np.array(walls[name]) / base)) for name in runs},
        final_error=errors), nnftc, nnftc_result)


def run_bench(*, robots: Sequence[str] = ROBOTS, calls: int = 2000, duration: float = 1.0,
              repeats: int = 5, nodes: Sequence[int] = NODES, main_robot: str = MAIN_ROBOT,
              loops: bool = True,
              progress: Callable[[int, int], None] | None = None) -> BenchResult:
    """Measure the control step of every controller and the closed loop on each of ``robots``.

    Args:
        robots: Robot names (each: every controller's step, NNFTC with the paper's network, and
            the loops); ``main_robot`` is added if missing.
        calls: Timed control steps per row (interleaved call by call).
        duration: Simulated time of each loop run [s].
        repeats: Runs of each loop (interleaved run by run).
        nodes: NNFTC's nodes per axis for the node sweep on ``main_robot`` (empty: no sweep).
        main_robot: The robot of the node sweep.
        loops: Time the closed loops too (False: the control steps only).
        progress: Called as ``progress(robots done, robots in all)`` between robots (a progress
            bar; nothing is called while a measurement runs).

    """
    integer("calls", calls)
    integer("repeats", repeats)
    positive("duration", duration)
    robots = list(dict.fromkeys([*robots, main_robot]))
    settings = {"robots": robots, "calls": int(calls), "duration_s": duration,
                "repeats": int(repeats), "nodes_per_axis": list(nodes), "main_robot": main_robot,
                "control_dt_s": CONTROL_DT}
    info = machine()
    start = time.perf_counter()
    steps: list[StepTiming] = []
    loop_rows: list[LoopTiming] = []
    node_rows: list[StepTiming] = []
    part_rows: list[StepTiming] = []
    for i, robot in enumerate(robots):
        if progress is not None:
            progress(i, len(robots))
        setup = build(bench_scenario(robot, "nnftc", calls * CONTROL_DT))
        model = setup.nominal_model
        controllers = {name: make_controller(name, model) for name in sorted(CONTROLLERS)}
        controllers[PAPER_NET] = make_controller("nnftc", model, network="paper")
        steps += _step_rows(setup, controllers, int(calls))
        if robot == main_robot and nodes:
            sweep = {f"nnftc, {k}x{k} nodes per joint": make_controller("nnftc", model, nodes=k)
                     for k in nodes}
            node_rows = _step_rows(setup, sweep, int(calls))
        if loops:
            row, nnftc, result = _loop_row(robot, duration, int(repeats))
            loop_rows.append(row)
            if robot == main_robot:
                part_rows = _part_rows(nnftc, result, int(calls),
                                       1e6 * row.loops[NNFTC_LOOP] * CONTROL_DT)
    info["bench_wall_s"] = time.perf_counter() - start
    if progress is not None:
        progress(len(robots), len(robots))
    return BenchResult(machine=info, settings=settings, steps=tuple(steps),
                       loops=tuple(loop_rows), nodes=tuple(node_rows), parts=tuple(part_rows))
