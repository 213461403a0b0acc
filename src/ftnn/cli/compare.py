"""``ftnn compare``: several controllers on the same scenario, or saved runs
(``ftnn compare a.npz b.npz ...``, :func:`ftnn.analysis.comparison.compare_runs`); the per-controller
table (with the effective gains of live runs), or one JSON object.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..analysis.comparison import COMPARE_DEFAULT
from ..errors import ParameterError, SimulationDiverged, SimulationInterrupted
from ..plants import DEFAULT_PLANT
from ..scenario import Scenario
from ..simulation import SimulationResult
from .parsing import (
    Stop,
    bars,
    controller_names,
    failure,
    flag_dests,
    interrupted,
    json_text,
    number_type,
    scenario,
    scenario_flags,
    stop_requests,
    write_network_plot,
    write_report,
)


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``compare`` on the subcommands ``sub``."""
    p = sub.add_parser("compare", help="run several controllers on the same scenario, or "
                       "compare saved runs", parents=[common])
    p.add_argument("runs", nargs="*", metavar="RUN.npz",
                   help="runs saved by 'ftnn run --save', of one robot: compare these instead "
                        "of running controllers (with --out, --settle, --json only)")
    p.add_argument("--controllers", default=None,
                   help=f"comma-separated (default {','.join(COMPARE_DEFAULT)})")
    p.add_argument("--settle", type=number_type("--settle", minimum=0.0), default=1.0,
                   help="RMS error window starts here [s] (default 1; at most half the run)")
    p.add_argument("--out", metavar="DIR",
                   help="write the summary with the effective gains (summary.md), the "
                        "per-joint table (table.md, table.csv) and the figures (error, "
                        "torque, nnftc's network) into DIR; a FILE.md writes the summary "
                        "only")
    p.add_argument("--network-plot", metavar="FILE.png",
                   help="write nnftc's estimate ŵ against the true w per joint and ‖θ̂‖ "
                        "(PNG; needs nnftc among the controllers)")
    scenario_flags(p)


#: The flags of a comparison of live runs (argparse dests), refused with saved runs.
_LIVE_ONLY = ("controllers", "network_plot", *(d for d in flag_dests(scenario_flags) if d != "json"))


def command(args: argparse.Namespace) -> int:
    """Run each controller, or read the saved runs; print the table (or JSON). Exit 3 if a
    controller run now diverged; a saved run that had diverged is a row like any other (exit 0).
    """
    if args.runs:
        return _saved(args)
    from ..sweep.engines import Interrupted

    with stop_requests() as stop:
        try:
            return _live(args, stop)
        except Interrupted as exc:  # while loading or building: no row to show
            return interrupted(args, exc.signum, "compare", fields={"controllers": []})


def _saved(args: argparse.Namespace) -> int:
    """``ftnn compare RUN.npz RUN.npz ...``: the saved runs side by side."""
    from ..analysis.comparison import compare_runs
    from ..analysis.metrics import SUMMARY_UNITS
    from ..io.files import check_writable, write_text

    given = [d for d in _LIVE_ONLY if getattr(args, d) not in (None, False, [])]
    if given:
        raise ParameterError("a comparison of saved runs takes --out, --settle and --json only, "
                             f"not {', '.join('--' + g.replace('_', '-') for g in given)}")
    if args.out:
        check_writable(args.out, folder=not args.out.endswith(".md"))
    comparison = compare_runs(args.runs, settle=args.settle)
    rows = comparison.rows()
    text = comparison.text(rows)
    if args.json:  # a run saved after diverging is a row like any other: status ok, exit 0
        print(json_text({"status": "ok", "robot": comparison.robot,
                         "warnings": list(args.urdf_warnings), "runs": rows,
                         "units": comparison.units.metrics(SUMMARY_UNITS)}))
    else:
        print(text)
    if args.out:  # named on stderr: stdout is the table (or the JSON object)
        files = ([write_text(args.out, text + "\n")] if args.out.endswith(".md")
                 else list(comparison.write(args.out, text).values()))
        print("ftnn: wrote " + ", ".join(str(p) for p in files), file=sys.stderr)
    return 0


def _live(args: argparse.Namespace, stop: Stop) -> int:
    """The controllers run on the scenario of the flags; Ctrl-C or SIGTERM (noted on
    ``stop``) ends the running one, keeping its steps, and skips the others: the rows so far
    are printed (nothing is written), exit 130 or 143.
    """
    from ..analysis import metrics
    from ..analysis.tables import compare_table, controller_gains, scenario_words, sums_heading
    from ..io.escape import markdown_text
    from ..io.files import check_writable, write_text
    from ..model.units import JointUnits
    from ..scenario import build, simulate_setup

    # '' names no controller (an error), unlike the flag not given
    names = controller_names(",".join(COMPARE_DEFAULT) if args.controllers is None
                             else args.controllers)
    scenarios = [scenario(args, controller=name, controllers=names) for name in names]
    if args.network_plot and "nnftc" not in names:
        raise ParameterError(f"--network-plot needs nnftc among --controllers, got {names}")
    if args.network_plot:
        check_writable(args.network_plot)  # before the runs, not after them
    summary_only = bool(args.out) and args.out.endswith(".md")
    if args.out:
        check_writable(args.out, folder=not summary_only)
    rows: list[dict[str, Any]] = []
    results: dict[str, SimulationResult] = {}
    status = 0
    progress = bars(args)
    for name, s in zip(names, scenarios):
        setup = build(s)
        fault: dict[str, Any] | None = None
        try:
            with progress, stop.asking():
                res = simulate_setup(setup, progress=progress.task(name), stop=stop)
                state = "ok"
        except SimulationDiverged as exc:
            res, state, status = exc.result, f"diverged at t = {exc.time:.3f} s", 3
            fault = failure(exc)
        except SimulationInterrupted as exc:
            res, state = exc.result, f"interrupted at t = {exc.result.duration:.3f} s"
        steps = res.steps if res is not None else 0
        if res is not None:
            results[name] = res
        settle = metrics.settle_window(res.duration, args.settle) if steps > 0 else 0.0
        m = metrics.summary(res, settle=settle) if steps > 0 else {}
        if name == "nnftc" and args.network_plot and steps > 0:
            write_network_plot(res, args.network_plot)
        wall = res.wall_time if res is not None else 0.0
        rows.append({"controller": name, "status": state, "wall_s": wall,
                     "us_per_step": 1e6 * wall / max(steps, 1),
                     "bandwidth": setup.controller.bandwidth,
                     "gains": controller_gains(setup.controller), "metrics": m,
                     **({"failure": fault} if fault else {})})
        if stop.signum is not None:
            break
    if stop.signum is not None:  # the rows so far; the controllers not run are named
        left = names[len(rows):]
        detail = f" during {rows[-1]['controller']}" + (f"; not run: {', '.join(left)}"
                                                         if left else "")
        if not args.json:
            units = JointUnits.of_model(setup.robot.model)
            print(compare_table(f"robot {s.robot} (interrupted); " + sums_heading(units), rows,
                                metrics.settle_window(s.duration, args.settle), units))
        return interrupted(args, stop.signum, "compare", detail, fields={
            "robot": s.robot, "plant": s.plant, "controllers": rows, "not_run": left})
    if args.json:
        print(json_text({"status": "diverged" if status else "ok", "robot": s.robot,
                         "plant": s.plant, "warnings": list(args.urdf_warnings),
                         "controllers": rows,
                         "units": JointUnits.of_model(setup.robot.model).metrics(
                             metrics.SUMMARY_UNITS)}))
        return status
    units = JointUnits.of_model(setup.robot.model)
    window = metrics.settle_window(s.duration, args.settle)  # what the rows' RMS e started at
    text = compare_table(
        f"robot {markdown_text(s.robot)}, {setup.plant.describe()}, {scenario_words(s, units)}, "
        f"{s.sensor_model().describe(units.position)}; " + sums_heading(units),
        rows, window, units)
    if s.plant != DEFAULT_PLANT:
        text += "\n\n" + _plant_note(scenarios, rows, args.settle)
    print(text)
    if summary_only:
        write_text(args.out, text + "\n")
        print(f"ftnn: wrote {args.out}", file=sys.stderr)
    elif args.out:
        write_text(Path(args.out) / "summary.md", text + "\n")
        print(f"ftnn: wrote {Path(args.out) / 'summary.md'}", file=sys.stderr)
        write_report(args.out, results, setup.robot, args.settle)
    return status


def _plant_note(scenarios: list[Scenario], rows: list[dict[str, Any]], settle: float) -> str:
    """The closing note of a compare on another plant: each controller's RMS error there
    against the same scenario on ftnn's own plant (run here, without a progress bar); per unit
    on a robot mixing units.
    """
    import numpy as np

    from ..analysis import metrics
    from ..model.units import JointUnits
    from ..scenario import run

    parts = []
    units = JointUnits(position=("rad",))
    window = metrics.settle_window(scenarios[0].duration, settle)
    for s, row in zip(scenarios, rows):
        if row["status"] != "ok":
            continue
        try:
            native = run(s.replace(plant=DEFAULT_PLANT))
        except SimulationDiverged:
            parts.append(f"{row['controller']} diverged there")
            continue
        window = metrics.settle_window(native.duration, settle)
        units = JointUnits.of_result(native)
        ours = units.by_group(metrics.rms_error(native, window))
        theirs = units.by_group(row["metrics"]["rms_error"])
        said = []
        for u in ours:
            mine, other = (float(np.sqrt(np.mean(np.square(x[u])))) for x in (ours, theirs))
            said.append(f"{mine:.3g}" + ("" if units.uniform else f" {u}")
                        + f" ({other / mine:.3f}x here)")
        parts.append(f"{row['controller']} {', '.join(said)}")
    unit = "" if not parts or not units.uniform else f" [{units.position[0]}]"
    return (f"On ftnn's own plant ({DEFAULT_PLANT}) the same scenarios give RMS e after "
            f"{window:g} s{unit}: " + ", ".join(parts) + " (docs/external_loop.md lists where "
            "the plants differ)")
