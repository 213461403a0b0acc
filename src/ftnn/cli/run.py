"""``ftnn run``: simulate one controller on one robot; the per-joint table, or one JSON object."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..controllers import CONTROLLERS
from ..errors import ParameterError, SimulationDiverged, SimulationInterrupted
from ..io.escape import terminal_text
from ..scenario.record import Scenario
from .parsing import (
    Stop,
    bars,
    failure,
    interrupted,
    json_text,
    scenario,
    scenario_flags,
    stop_requests,
    view_flags,
    view_options,
    write_network_plot,
    write_report,
)


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``run`` on the subcommands ``sub``."""
    p = sub.add_parser("run", help="simulate one controller on one robot", parents=[common])
    p.add_argument("--controller", metavar="NAME",  # checked by Scenario, with "did you mean"
                   help=f"one of {', '.join(sorted(CONTROLLERS))} (default: the scenario's, "
                        f"else {Scenario.controller})")
    scenario_flags(p)
    p.add_argument("--save", metavar="FILE.npz", help="write the result arrays (streamed "
                                                      "as the run goes if they would not fit "
                                                      "in memory)")
    p.add_argument("--stream", action="store_true",
                   help="with --save: write the samples to FILE.npz.partial/ as the run goes, "
                        "so that an interrupted run keeps what it computed (load FILE.npz)")
    p.add_argument("--html", metavar="FILE.html",
                   help="write a standalone meshcat animation of the run (shareable; open it "
                        "as FILE.html#t=SECONDS for one instant)")
    p.add_argument("--meshcat", action="store_true",
                   help="replay the run live in meshcat (on 127.0.0.1; prints the URL, plays, "
                        "then ends)")
    p.add_argument("--out", metavar="DIR",
                   help="write the per-joint table (Markdown, CSV) and the figures (error, "
                        "torque, nnftc's network) into DIR")
    view_flags(p)
    p.add_argument("--network-plot", metavar="FILE.png",
                   help="nnftc: write the network's estimate ŵ against the true w per joint "
                        "and ‖θ̂‖ (PNG)")


def command(args: argparse.Namespace) -> int:
    """Run the scenario; print the table (or JSON); exit 3 if it diverged. Ctrl-C or SIGTERM
    ends the run keeping its steps (saved with ``--save``, status ``interrupted``): exit 130 or
    143.
    """
    from ..sweep.engines import Interrupted

    with stop_requests() as stop:
        try:
            return _run(args, stop)
        except Interrupted as exc:  # before the run (loading) or after it: nothing to keep
            return interrupted(args, exc.signum, "run", fields={"steps": 0, "saved": None})


def _run(args: argparse.Namespace, stop: Stop) -> int:
    """:func:`command`, with the signals noted on ``stop``."""
    from ..analysis import metrics
    from ..analysis.tables import (
        controller_gains,
        residual_line,
        run_table,
        scenario_words,
        settling_line,
    )
    from ..analysis.task_report import task_section
    from ..controllers.ftc import FTC
    from ..io.files import check_writable
    from ..scenario import build, simulate_setup

    s = scenario(args)
    if args.stream and not args.save:
        raise ParameterError("--stream writes the run to its --save file as it goes: give "
                             "--save FILE.npz")
    if args.network_plot and s.controller != "nnftc":
        raise ParameterError(f"--network-plot needs --controller nnftc (the network's estimate), "
                             f"got {s.controller!r}")
    for path in (args.save, args.html, args.network_plot):
        if path:
            check_writable(path)  # before the run, not after it
    if args.out:
        check_writable(args.out, folder=True)
    if args.html or args.meshcat:
        from ..viz.playback import check_view_options

        check_view_options(args.fps, args.speed, args.hold)
    setup = build(s)
    status = 0
    diverged: SimulationDiverged | None = None
    progress = bars(args)
    try:
        with progress, stop.asking():
            result = simulate_setup(setup, progress=progress.task(s.controller), stop=stop,
                                    save=args.save, stream=True if args.stream else None)
    except SimulationDiverged as exc:
        result, diverged = exc.result, exc
        print(f"ftnn: {terminal_text(exc.command_message())}", file=sys.stderr)
        status = 3
    except SimulationInterrupted as exc:
        result = exc.result
    if stop.signum is not None:  # the steps computed are kept, nothing else is made
        saved = str(Path(args.save)) if args.save and result is not None else None  # saved
        if saved:
            print(f"ftnn: wrote {saved} (status {result.status})", file=sys.stderr)
        reached = "" if result is None else (f" at t = {result.duration:g} s of {s.duration:g} s"
                                             f" ({result.steps} control steps)")
        return interrupted(args, stop.signum, "run", reached, fields={
            "robot": setup.robot.name, "controller": s.controller,
            "joints": list(setup.robot.joint_names),
            "steps": 0 if result is None else result.steps,
            "duration": 0.0 if result is None else result.duration, "saved": saved})
    if args.save and result is not None:
        print(f"ftnn: wrote {Path(args.save)}", file=sys.stderr)
    if (args.html or args.meshcat) and result is not None and result.steps >= 1:
        from ..viz.playback import show

        with progress:
            show(result, setup.robot, html=args.html, live=args.meshcat, **view_options(args),
                 progress=progress.task("viewer", unit="frame"))
    if result is None or result.steps < 1:
        if args.json:
            print(json_text({"robot": setup.robot.name, "controller": s.controller,
                             "joints": list(setup.robot.joint_names),
                             "warnings": list(args.urdf_warnings),
                             "status": "diverged" if diverged else "empty",
                             "steps": 0 if result is None else max(result.steps, 0),
                             **({"failure": failure(diverged)} if diverged else {})}))
        return status or 1
    if args.network_plot:
        write_network_plot(result, args.network_plot)
    settle = metrics.settle_window(result.duration)
    if args.out:
        write_report(args.out, {s.controller: result}, setup.robot, settle)
    m = metrics.summary(result, settle=settle)
    finite_time = None
    if isinstance(setup.controller, FTC) and "z" in result.diagnostics:
        c = setup.controller
        finite_time = metrics.settling_report(result, c.k1, c.k2, c.alpha)
    if args.json:
        out = {
            "robot": setup.robot.name,
            "controller": s.controller,
            "plant": s.plant,
            "joints": list(result.joint_names),
            "locked_joints": dict(setup.robot.locked_joints),
            "warnings": list(args.urdf_warnings),
            "load_report": setup.robot.report.as_dict(),
            "duration": result.duration,
            "control_dt": result.control_dt,
            "physics_dt": result.physics_dt,
            "log_every": result.log_every,
            "perturb": s.perturb,
            "seed": s.seed,
            "status": result.status,
            "steps": result.steps,
            "sim_wall_s": result.wall_time,
            "metrics": m,
            "settle_window_s": settle,
            "bandwidth": setup.controller.bandwidth,
            "notes": list(setup.notes),
            "gains": controller_gains(setup.controller),
            "units": m.unit_lists(),
        }
        if diverged is not None:
            out["failure"] = failure(diverged)
        if finite_time is not None:
            out["finite_time"] = finite_time
        print(json_text(out))
    else:
        print(setup.robot.summary())
        print(f"scenario: {scenario_words(s, m.units)}")
        for note in setup.notes:
            print(note)
        print(f"{s.controller} on the {setup.plant.describe()}: {result.steps} steps in "
              f"{result.wall_time:.3f} s wall "
              f"({1e6 * result.wall_time / max(result.steps, 1):.1f} µs/step), status "
              f"{result.status}"
              + (f"; logged every {result.log_every} steps ({len(result.t)} samples, the "
                 f"metrics from every step)" if result.log_every > 1 else ""))
        if result.sensors != "exact sensing":
            print(f"sensors: {result.sensors}")
        print(run_table(result, m, settle))
        if "residual_ratio" in m:
            print(residual_line(m))
        if finite_time is not None:
            print(settling_line(finite_time, m.units))
        if m.get("task"):
            print("\n".join(task_section([{"label": s.controller, **m["task"]}])))
    return status
