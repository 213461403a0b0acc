"""``ftnn sweep``: the command-line face of :mod:`ftnn.sweep`.

The base scenario of each controller is what ``ftnn run`` would build from the same flags
(:func:`.parsing.scenario`), or the paper's Section 5.1 setting with ``--paper``; the sweep then
sets the perturbation level, the seed and the disturbance amplitude of every run.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..scenario import Scenario
from ..sweep.engines import DEFAULT_STALL, ENGINES
from .flag_types import count_type, number_type
from .parsing import bars, comma_list, comma_type, controller_names, json_text, scenario, scenario_flags

#: Defaults of the swept values.
DEFAULT_LEVELS = "0,0.1,0.2,0.3"
DEFAULT_SEEDS = 10
DEFAULT_CONTROLLERS = "nnftc,fidc"
DEFAULT_MAX_HOURS = 72.0
#: The exit status of a sweep that ran to its end with failed runs (lost with their worker
#: twice, or stalled twice): its tables are written, its failed runs are left to --resume.
FAILED_STATUS = 4

#: Bounds of the count flags: ``--seeds`` and ``--max-batch`` (runs), ``--workers`` (processes).
MAX_SEEDS = 10**9  # a sweep this large is refused by its size, with the size (SweepTooLargeError)
MAX_WORKERS = 1024


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``sweep`` on the subcommands ``sub``: the scenario flags of ``run`` (with
    ``--perturb`` and ``--disturbance-amplitude`` taking lists) and the sweep's own.
    """
    p = sub.add_parser("sweep", help="Monte Carlo over perturbation seeds and levels, disturbance "
                       "amplitudes and controllers (process pool or Dask)", parents=[common],
                       conflict_handler="resolve")
    scenario_flags(p)
    p.add_argument("--controllers", default=DEFAULT_CONTROLLERS,
                   help=f"comma-separated (default {DEFAULT_CONTROLLERS}); with --paper also "
                        "the paper's labels (nnftc-state)")
    p.add_argument("--paper", action="store_true",
                   help="sweep the paper's Section 5.1 scenario (two-link arm, the estimated "
                        "arm as nominal, its gains); --perturb then perturbs the estimated arm")
    p.add_argument("--seeds", type=count_type("--seeds", maximum=MAX_SEEDS),
                   default=DEFAULT_SEEDS,
                   help=f"runs per combination, seeded 0..N-1 (default {DEFAULT_SEEDS})")
    p.add_argument("--perturb", type=comma_type("--perturb", float, empty="value"), default=None,
                   metavar="L1,L2,...",
                   help=f"perturbation levels of the nominal inertias (default {DEFAULT_LEVELS})")
    p.add_argument("--disturbance-amplitude", default=None, metavar="A1,A2,...",
                   type=comma_type("--disturbance-amplitude", float, empty="value"),
                   help="disturbance amplitudes (noise: std) [N·m; N on a prismatic joint] "
                        "(default: the scenario's)")
    p.add_argument("--seed", type=int, help=argparse.SUPPRESS)
    p.add_argument("--engine", default="process", choices=list(ENGINES),
                   help="process: a local process pool (default); dask: dask.distributed "
                        "(pip install 'ftnn[dask]')")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="a running dask scheduler, e.g. tcp://host:8786 (default: a local "
                        "cluster); implies --engine dask")
    p.add_argument("--workers", type=count_type("--workers", maximum=MAX_WORKERS),
                   help="worker processes (default: every core)")
    p.add_argument("--no-batch", action="store_true",
                   help="simulate every run alone (default: lockstep batches where possible)")
    p.add_argument("--max-batch", type=count_type("--max-batch", maximum=MAX_SEEDS), default=128,
                   help="runs per batch (default 128)")
    p.add_argument("--save-runs", action="store_true",
                   help="also write every run's arrays (OUT/runs/runNNNNN.npz; runs unbatched)")
    p.add_argument("--out", default="out/sweep",
                   help="output folder: runs.csv, summary.csv, sweep.json, robustness.png "
                        "(default out/sweep)")
    p.add_argument("--resume", action="store_true",
                   help="continue the interrupted sweep in --out: run only the runs it lacks "
                        "(the flags must define the same sweep)")
    p.add_argument("--max-hours", type=number_type("--max-hours", minimum=0.0),
                   default=DEFAULT_MAX_HOURS,
                   help="refuse a sweep estimated (from the bare loop) to take longer [h] "
                        f"(default {DEFAULT_MAX_HOURS:g}; 0: no bound)")
    p.add_argument("--stall-timeout", type=number_type("--stall-timeout", minimum=0.0),
                   default=DEFAULT_STALL, metavar="S",
                   help="a job that makes no progress for S seconds (its worker stopped or "
                        "hung) is lost like a dead worker's: run again once, then failed "
                        f"(default {DEFAULT_STALL:g}; 0: never)")
    p.add_argument("--no-bare", action="store_true",
                   help="do not time the bare Pinocchio loop the wall time is compared with")


def bases(args: argparse.Namespace) -> dict[str, Scenario]:
    """Controller label → base scenario, from the flags."""
    if args.seed is not None:
        raise ParameterError("ftnn sweep seeds its runs 0..N-1 itself: use --seeds N, not --seed")
    if args.paper:
        from .. import paper

        given = [flag for flag in ("scenario", "robot", "nominal", "control_dt", "physics_dt",
                                   "friction", "viscous", "coulomb", "bandwidth", "disturbance")
                 if getattr(args, flag) is not None] + (["param"] if args.param else [])
        if given:
            raise ParameterError(f"--paper fixes the scenario; it cannot be combined with "
                                 f"{', '.join('--' + g.replace('_', '-') for g in given)}")
        labels = controller_names(args.controllers, extra=tuple(paper.VARIANTS))
        changes = {} if args.duration is None else {"duration": args.duration}
        return {label: paper.scenario(label, **changes) for label in labels}
    names = controller_names(args.controllers)
    one = argparse.Namespace(**{**vars(args), "perturb": None, "disturbance_amplitude": None})
    return {name: scenario(one, controller=name, controllers=names) for name in names}


def command(args: argparse.Namespace) -> int:
    """Run the sweep (rows on disk as they finish), write its tables and figure, print the
    summary (or JSON). SIGINT and SIGTERM stop it, keeping what finished: exit 128 + signal;
    a sweep with failed runs exits :data:`FAILED_STATUS`, saying how many.
    """
    from ..sweep import Interrupted, stop_on_signals

    with stop_on_signals(ignore_after=True):
        try:
            return _sweep(args)
        except Interrupted as exc:  # before or after the runs: nothing of theirs to keep
            if args.json:
                print(json_text({"status": "interrupted", "signal": exc.signum}))
            print(f"ftnn: sweep {exc}", file=sys.stderr)
            return 128 + exc.signum


def _count(n: int, noun: str) -> str:
    """``1 run``, ``2 runs``: a count with its noun in the right number."""
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _metric_units(base: Scenario) -> dict[str, str]:
    """Each metric column of the sweep's rows → its unit, from the robot's joint types."""
    from ..model.units import JointUnits
    from ..references.types import is_task_type
    from ..robot import load_robot
    from ..scenario.record import spec_type
    from ..sweep.runs import metric_units, task_units

    robot = load_robot(base.robot, lock=base.lock, lock_grippers=base.lock_grippers,
                       strict=base.strict_urdf, xacro_args=base.xacro_args,
                       inertia_from_geometry=base.inertia_from_geometry)
    task = task_units() if is_task_type(spec_type("reference", base.reference)) else {}
    return {**metric_units(JointUnits.of_model(robot.model)), **task}


def _sweep(args: argparse.Namespace) -> int:
    from ..io.files import available_memory, check_writable
    from ..sweep import RunStore, check_sweep_fits, plan, run_sweep
    from ..sweep.bare import bare_rate
    from ..sweep.engines import default_workers

    base = bases(args)
    levels = args.perturb or comma_list("--perturb", DEFAULT_LEVELS, float)
    engine = "dask" if args.dask else args.engine
    out = Path(args.out)
    check_writable(out, folder=True)
    if args.max_batch < 1:
        raise ParameterError(f"--max-batch must be ≥ 1, got {args.max_batch}")
    if args.max_hours < 0:
        raise ParameterError(f"--max-hours must be ≥ 0, got {args.max_hours:g}")
    specs = plan(base, args.seeds, levels, args.disturbance_amplitude)
    run_seconds = sum(s.duration for s in base.values()) * specs.per_label
    check_sweep_fits(len(specs), out, run_seconds=run_seconds, free_memory=available_memory())
    first = next(iter(base.values()))
    before = None if args.no_bare else bare_rate(first)
    check_sweep_fits(len(specs), out, run_seconds=run_seconds,
                     cost=None if before is None else before[1],
                     workers=args.workers or default_workers(), max_hours=args.max_hours)
    save_dir = None
    if args.save_runs:
        save_dir = str(out / "runs")
        Path(save_dir).mkdir(parents=True, exist_ok=True)
    with RunStore(out, {**specs.key(), "batch": not args.no_batch,
                        "save_runs": bool(args.save_runs)}, args.resume,
                  layout={"workers": args.workers or default_workers(),
                          "max_batch": args.max_batch}, plan=specs) as store:
        # the folder stays locked until its tables are written
        with bars(args) as progress:
            result = run_sweep(base, args.seeds, levels, args.disturbance_amplitude,
                               engine=engine, workers=args.workers, address=args.dask,
                               batch=not args.no_batch, max_batch=args.max_batch,
                               save_dir=save_dir, progress=progress.task("sweep", unit="step"),
                               store=store, stall=args.stall_timeout or None)
        return _report(args, result, base, levels, out, set(store.kept), before, save_dir)


def _report(args: argparse.Namespace, result: Any, base: dict[str, Scenario],
            levels: list[float], out: Path, kept: set[int], before: Any,
            save_dir: str | None) -> int:
    """Write the tables and figure of a sweep's ``result``, print its summary; the exit
    status (:data:`FAILED_STATUS` if runs failed, 128 + signal if interrupted, else 0).
    """
    from ..sweep import robustness_figure, summary_markdown, write_tables
    from ..sweep.bare import bare_rate
    from ..sweep.summary import diverged_note
    from ..sweep.timing import timing

    first = next(iter(base.values()))
    after = None if args.no_bare or result.interrupted else bare_rate(first)
    n = len(result.rows)
    singles = sorted({str(r["single_because"]) for r in result.rows if r.get("single_because")})
    cpu = sum(r["cpu_s"] or 0.0 for r in result.rows if r["index"] not in kept)
    meta: dict[str, Any] = {
        "robot": first.robot, "controllers": list(base), "levels": levels,
        "amplitudes": args.disturbance_amplitude, "seeds": args.seeds, "runs": n,
        "planned": result.planned, "missing": result.missing,
        "interrupted": None if result.interrupted is None else
        signal.Signals(result.interrupted).name, "resumed_from": result.kept,
        "duration_s": first.duration, "control_dt": first.control_dt,
        "physics_dt": first.physics_dt or first.control_dt, "engine": result.engine,
        "workers": result.workers, "modes": result.modes, "single_because": singles,
        "wall_s": result.wall_s, **timing(result.wall_s, cpu, result.simulated_s, before, after),
    }
    failed = sum(r["status"] == "failed" for r in result.rows)
    meta["failed"] = failed
    units = _metric_units(first)
    meta["units"] = units
    files = write_tables(result.rows, result.summary, out, meta)
    if result.rows:
        files["figure"] = robustness_figure(
            result.rows, out / "robustness.png", units=units,
            title=f"{first.robot}, {n} runs of {first.duration:g} s: dots runs, line mean, "
                  "band ±1 std, dashed worst")
    note = diverged_note(result.summary)
    status = (128 + result.interrupted if result.interrupted is not None else
              FAILED_STATUS if failed else 0)
    stopped = "" if result.interrupted is None else (
        f"interrupted by {signal.Signals(result.interrupted).name}: {n} of {result.planned} "
        f"runs finished, {result.missing} missing; continue with the same command and --resume")
    if failed:
        stopped = "; ".join(filter(None, [stopped, (
            f"{failed} of {result.planned} runs failed (their worker process died or made no "
            "progress, twice; the rows' message says which): run them again with the same "
            "command and --resume")]))
    if args.json:
        print(json_text({"status": "interrupted" if result.interrupted is not None else
                         "failed" if failed else "ok", **meta,
                         "summary": result.summary,
                         "files": {k: str(v) for k, v in files.items()}}))
        if stopped:
            print(f"ftnn: {stopped}", file=sys.stderr)
        return status
    amplitudes = (_count(len(args.disturbance_amplitude), "disturbance amplitude")
                  if args.disturbance_amplitude else "the scenario's disturbance")
    print(f"sweep of {first.robot}: {_count(result.planned, 'run')} ({_count(len(base), 'controller')}"
          f" × {_count(len(levels), 'level')} × {amplitudes} × {_count(args.seeds, 'seed')}), "
          f"{first.duration:g} s each, engine {result.engine} with "
          f"{_count(result.workers, 'worker')}"
          + (f"; {result.kept} kept from the earlier session" if result.kept else ""))
    how = {"batched": "stepped together in lockstep batches", "single": "run one at a time",
           "failed": "lost with their worker twice"}
    if result.rows:
        print("runs: " + ", ".join(f"{v} {how.get(k, k)}" for k, v in result.modes.items())
              + (f" (why: {'; '.join(singles)})" if singles else ""))
        print(summary_markdown(result.summary, units=units))
        same = sum(bool(e.get("identical")) for e in result.summary)
        if same:
            print(f"{same} of {len(result.summary)} groups: every seed gave the same run "
                  "(nothing random differs there, e.g. perturbation 0 without noise): one "
                  "value, not a sample")
    if note:
        print(note)
    if meta["wall_per_run_s"] is not None:
        print(f"wall time {result.wall_s:.1f} s for {result.simulated_s:g} simulated s: "
              f"{meta['wall_per_run_s']:.4g} s per simulated second per run (CPU "
              f"{meta['cpu_per_run_s']:.4g} s)")
    if meta["bare_wall_s"] is not None:
        print(f"bare Pinocchio loop ({first.robot}, computed torque, RK4 at "
              f"{first.control_dt:g} s, no friction; timed before and after in this process): "
              f"{meta['bare_wall_s']:.4g} s wall, {meta['bare_cpu_s']:.4g} s CPU per simulated "
              f"second; ratio per run: wall {meta['ratio_wall']:.3g}, CPU "
              f"{meta['ratio_cpu']:.3g}")
    print("ftnn: wrote " + ", ".join(str(p) for p in files.values())
          + (f", {save_dir}/run*.npz" if save_dir else ""), file=sys.stderr)
    if stopped:
        print(f"ftnn: {stopped}", file=sys.stderr)
    return status
