"""The ``ftnn`` command: a thin layer over the library. ``main(argv) -> exit code``, tested in-process.

Errors are one line (exit 2); ``--traceback`` (before or after the command) shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn, TypeVar

import numpy as np

from . import __version__
from .controllers import CONTROLLERS
from .disturbances import DISTURBANCES
from .errors import FtnnError, FtnnWarning, ParameterError, SimulationDiverged
from .scenario.record import FRICTIONS, Scenario, spec_type
from .sensor_flags import sensor_changes, sensor_flags
from .simulation import SimulationResult
from .validation import check_name, did_you_mean
from .viz.command import add_view_flags

#: Controllers compared by ``ftnn compare`` by default.
COMPARE_DEFAULT = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")

DESCRIPTION = """\
Control any URDF manipulator with Liu & Zhang's adaptive neural-network finite-time controller
(NNFTC) and compare it with its baselines; Pinocchio supplies every dynamics term.
"""

EPILOG = """\
examples:
  ftnn paper                                  reproduce the paper's Section 5.1 (Table 1, Figs. 3-4)
  ftnn run --robot ur5 --controller nnftc --perturb 0.3 --disturbance sine
  ftnn run --scenario s.toml --duration 10    a TOML scenario; flags given override its keys
  ftnn compare --robot panda --perturb 0.3 --param nnftc.leakage=0.01
  ftnn sweep --paper --seeds 25 --perturb 0,0.1,0.2,0.3   Monte Carlo on a process pool
  ftnn robots | ftnn controllers              what can be loaded, and the controllers
  ftnn inspect arm.urdf --lock joint7         what loading a robot did: joints, locks, repairs

'ftnn COMMAND --help' shows a command's options. Errors are one line (exit 2); add --traceback
for the full traceback. A run that diverges exits 3 and still writes what it computed.
"""


class _UsageError(Exception):
    """A command-line error found by argparse (reported as one line by :func:`main`)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are raised (one line, exit 2 from :func:`main`) instead of exiting."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(f"{message} (see '{self.prog} --help')")


def _parser() -> _Parser:
    p = _Parser(prog="ftnn", description=DESCRIPTION, epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"ftnn {__version__}")
    p.add_argument("--traceback", action="store_true", help="show the full traceback on errors")
    common = _Parser(add_help=False)  # accepted after the command too
    common.add_argument("--traceback", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback on errors")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="simulate one controller on one robot", parents=[common])
    run.add_argument("--controller", metavar="NAME",  # checked by Scenario, with "did you mean"
                     help=f"one of {', '.join(sorted(CONTROLLERS))} (default: the scenario's, "
                          f"else {Scenario.controller})")
    _scenario_flags(run)
    run.add_argument("--save", metavar="FILE.npz", help="write the result arrays")
    run.add_argument("--html", metavar="FILE.html",
                     help="write a standalone meshcat animation of the run (shareable; open it "
                          "as FILE.html#t=SECONDS for one instant)")
    run.add_argument("--meshcat", action="store_true",
                     help="replay the run live in meshcat (on 127.0.0.1; prints the URL, plays, "
                          "then ends)")
    run.add_argument("--out", metavar="DIR",
                     help="write the per-joint table (Markdown, CSV) and the figures (error, "
                          "torque, nnftc's network) into DIR")
    add_view_flags(run)
    run.add_argument("--network-plot", metavar="FILE.png",
                     help="nnftc: write the network's estimate ŵ against the true w per joint "
                          "and ‖θ̂‖ (PNG)")

    compare = sub.add_parser("compare", help="run several controllers on the same scenario",
                             parents=[common])
    compare.add_argument("--controllers", default=",".join(COMPARE_DEFAULT),
                         help=f"comma-separated (default {','.join(COMPARE_DEFAULT)})")
    compare.add_argument("--settle", type=float, default=1.0,
                         help="RMS error window starts here [s] (default 1)")
    compare.add_argument("--out", metavar="DIR",
                         help="write the summary with the effective gains (summary.md), the "
                              "per-joint table (table.md, table.csv) and the figures (error, "
                              "torque, nnftc's network) into DIR; a FILE.md writes the summary "
                              "only")
    compare.add_argument("--network-plot", metavar="FILE.png",
                         help="write nnftc's estimate ŵ against the true w per joint and ‖θ̂‖ "
                              "(PNG; needs nnftc among the controllers)")
    _scenario_flags(compare)

    paper = sub.add_parser("paper", help="reproduce Liu & Zhang's Section 5.1 (or 5.2) run",
                           parents=[common])
    paper.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    paper.add_argument("--experiment", action="store_true",
                       help="the Section 5.2 setting: q_d = sin πt, 2 ms control period")
    paper.add_argument("--controllers", default="nnftc,nnftc-state,fidc",
                       help="comma-separated runs: nnftc (the printed reading, network on [e; ė]),"
                            " nnftc-state (network on [q; q̇]), ftc, fidc, or any controller "
                            "(default nnftc,nnftc-state,fidc)")
    paper.add_argument("--sensitivity", action="store_true",
                       help="also rerun Section 5.1 under each variation of our choices "
                            "(about 2 minutes) and write sensitivity.md")

    sub.add_parser("robots", help="list the robot names, their controlled joints, and why a "
                   "name is not a controllable arm", parents=[common])
    inspect = sub.add_parser("inspect", help="print the load report of one robot: joints kept "
                             "and locked, repairs, masses, limits, friction, meshes",
                             parents=[common])
    inspect.add_argument("robot", help="bundled or example-robot-data name, or URDF")
    _lock_flags(inspect)
    inspect.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                         help="a directory holding ROS packages, for package:// meshes "
                              "(repeatable)")
    inspect.add_argument("--json", action="store_true", help="print one JSON object")
    sub.add_parser("controllers", help="list the controllers", parents=[common])
    bench = sub.add_parser("bench", help="time the control step of every controller and the "
                           "closed loop against a bare Pinocchio loop, in one run",
                           parents=[common])
    bench.add_argument("--quick", action="store_true",
                       help="a tiny bench (two-link arm, a few calls) to check that it runs")
    bench.add_argument("--robots", help="comma-separated robots (default two_link_planar,ur5,"
                                        "panda,baxter); the Panda, whose loop is broken down "
                                        "and whose nodes are swept, is added (with --quick: "
                                        "the first robot is)")
    bench.add_argument("--calls", type=int, help="timed control steps per row (default 2000)")
    bench.add_argument("--duration", type=float, help="simulated seconds per loop run "
                                                      "(default 1)")
    bench.add_argument("--repeats", type=int, help="runs of each loop (default 5)")
    bench.add_argument("--nodes", help="NNFTC nodes per axis to sweep, comma-separated "
                                       "(default 3,5,7,9; '' for none)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    replay = sub.add_parser("replay", help="replay a saved run (--save) live in meshcat, or "
                            "write it as a standalone HTML animation", parents=[common])
    add_view_flags(replay, replay_command=True)
    from .cli_sweep import add_parser as add_sweep_parser

    add_sweep_parser(sub, common, _scenario_flags)
    return p


def _scenario_flags(p: argparse.ArgumentParser) -> None:
    """The options shared by ``run`` and ``compare``; each given overrides the --scenario file's key."""
    p.add_argument("--robot", default=None,
                   help="bundled or example-robot-data name, or URDF (default panda)")
    _lock_flags(p)
    p.add_argument("--scenario", help="TOML scenario file (flags given explicitly override it)")
    p.add_argument("--duration", type=float, help="simulated time [s] (default 5)")
    p.add_argument("--control-dt", type=float, help="control period [s] (default 0.001)")
    p.add_argument("--physics-dt", type=float, help="physics step [s] (default: control period)")
    p.add_argument("--bandwidth", type=float, metavar="OMEGA",
                   help="closed-loop bandwidth ω [rad/s] of every controller's default gains "
                        "(default 0.1/control-dt, 100 at 1 kHz; docs/tuning.md)")
    p.add_argument("--perturb", type=float, help="relative error of the nominal inertias")
    p.add_argument("--seed", type=int, help="seed of the perturbation and noise")
    p.add_argument("--nominal", help="URDF of the nominal model (instead of --perturb)")
    p.add_argument("--friction", choices=[f for f in FRICTIONS if f != "explicit"],
                   help="plant friction (default urdf; --viscous or --coulomb make it explicit)")
    p.add_argument("--viscous", type=float,
                   help="viscous friction on every joint [N·m·s/rad] (Coulomb stays the URDF's)")
    p.add_argument("--coulomb", type=float,
                   help="Coulomb friction on every joint [N·m] (viscous stays the URDF's)")
    p.add_argument("--disturbance", choices=list(DISTURBANCES),
                   help="external torque disturbance τd(t) (default none)")
    p.add_argument("--disturbance-amplitude", type=float, default=None,
                   help="amplitude (or noise std) of the disturbance [N·m] (default 0.1)")
    p.add_argument("--saturate", action="store_true", default=None,
                   help="clip torques at the URDF effort limits")
    sensor_flags(p)
    p.add_argument("--param", action="append", default=[], metavar="[CONTROLLER.]KEY=VALUE",
                   help="controller parameter, e.g. --param kp=50, or for one controller only "
                        "--param nnftc.leakage=0.01 (repeatable; JSON values)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _lock_flags(p: argparse.ArgumentParser) -> None:
    """The options of every command that loads a robot: what to lock, how strictly to load."""
    p.add_argument("--keep-grippers", action="store_true",
                   help="do not lock finger/gripper/jaw joints (e.g. for a robot hand)")
    p.add_argument("--lock", action="append", default=[], metavar="JOINT",
                   help="lock this joint too (repeatable; adds to the scenario's lock)")
    p.add_argument("--strict-urdf", action="store_true",
                   help="refuse the small URDF defects that are repaired by default "
                        "(docs/urdf.md)")


#: Scenario keys set by a flag of the same meaning: (argparse dest, Scenario field).
_FLAG_KEYS = (("robot", "robot"), ("duration", "duration"), ("control_dt", "control_dt"),
              ("physics_dt", "physics_dt"), ("perturb", "perturb"), ("seed", "seed"),
              ("nominal", "nominal_urdf"), ("friction", "friction"), ("saturate", "saturate"),
              ("bandwidth", "bandwidth"))


def _params(items: list[str], controller: str, names: Sequence[str]) -> dict[str, Any]:
    """The ``--param`` values for ``controller``: unscoped ones, and those scoped to it.

    ``names`` are the controllers of the command; a scope must be one of them.
    """
    params: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ParameterError(f"--param expects [CONTROLLER.]KEY=VALUE, got {item!r}")
        scope, dot, key = key.rpartition(".")
        if dot:
            if scope not in names:
                raise ParameterError(f"--param {item!r}: {scope!r} is not a controller of this "
                                     f"command; they are {list(names)}{did_you_mean(scope, names)}")
            if scope != controller:
                continue
        try:
            params[key] = json.loads(value)
        except json.JSONDecodeError:
            params[key] = value
    return params


def _scenario(args: argparse.Namespace, controller: str | None = None,
              controllers: Sequence[str] = ()) -> Scenario:
    """The scenario of ``--scenario`` (or the defaults) with the flags given explicitly applied.

    ``controller`` overrides ``--controller`` (compare); ``controllers`` are the command's
    controllers, the valid scopes of ``--param``.
    """
    base = Scenario.from_toml(args.scenario) if args.scenario else Scenario()
    changes: dict[str, Any] = {}
    controller = controller or getattr(args, "controller", None)
    if controller is not None:
        changes["controller"] = controller
    for flag, key in _FLAG_KEYS:
        if getattr(args, flag) is not None:
            changes[key] = getattr(args, flag)
    if args.keep_grippers:
        changes["lock_grippers"] = False
    if args.lock:
        changes["lock"] = (*base.lock, *args.lock)
    if args.strict_urdf:
        changes["strict_urdf"] = True
    if args.viscous is not None or args.coulomb is not None:
        # The part not given stays as the file has it if explicit there, else the URDF's (None).
        keep = base.friction == "explicit"
        changes["friction"] = "explicit"
        for part in ("viscous", "coulomb"):
            given = getattr(args, part)
            changes[part] = given if given is not None else getattr(base, part) if keep else None
    kind = args.disturbance or spec_type("disturbance", base.disturbance)
    if kind != spec_type("disturbance", base.disturbance):  # the same type keeps the file's keys
        changes["disturbance"] = {"type": kind}
    if args.disturbance_amplitude is not None:
        if kind == "none":
            raise ParameterError("--disturbance-amplitude needs --disturbance sine, step or noise "
                                 "(or a disturbance in the scenario)")
        spec = dict(changes.get("disturbance", base.disturbance))
        spec["std" if kind == "noise" else "amplitude"] = args.disturbance_amplitude
        changes["disturbance"] = spec
    name = changes.get("controller", base.controller)
    # The file's controller_params are its controller's; another controller starts from none.
    own = base.controller_params if name == base.controller else {}
    params = _params(args.param, name, controllers or [name])
    if params or own is not base.controller_params:
        changes["controller_params"] = {**own, **params}
    sensors = sensor_changes(args)
    if sensors:
        changes["sensors"] = {**base.sensors, **sensors}
    return base.replace(**changes)


def _json(obj: Any) -> str:
    """JSON text with non-finite floats as null (strict JSON has no NaN or Infinity)."""
    from .io import json_ready

    return json.dumps(json_ready(obj), indent=2, allow_nan=False)


def _cmd_run(args: argparse.Namespace) -> int:
    from . import metrics
    from .io import check_writable
    from .scenario import build, simulate_setup

    scenario = _scenario(args)
    if args.network_plot and scenario.controller != "nnftc":
        raise ParameterError(f"--network-plot needs --controller nnftc (the network's estimate), "
                             f"got {scenario.controller!r}")
    for path in (args.save, args.html, args.network_plot):
        if path:
            check_writable(path)  # before the run, not after it
    if args.out:
        check_writable(args.out, folder=True)
    if args.html or args.meshcat:
        from .viz.command import check_view_flags

        check_view_flags(args)
    setup = build(scenario)
    status = 0
    bars = _bars(args)
    try:
        with bars:
            result = simulate_setup(setup, progress=bars.task(scenario.controller))
    except SimulationDiverged as exc:
        result = exc.result
        print(f"ftnn: {exc}", file=sys.stderr)
        status = 3
    if args.save and result is not None:
        print(f"ftnn: wrote {result.save(args.save)}", file=sys.stderr)
    if (args.html or args.meshcat) and result is not None and result.steps >= 1:
        from .viz.command import show

        with bars:
            show(result, setup.robot, args, html=args.html, live=args.meshcat,
                 progress=bars.task("viewer", unit="frame"))
    if result is None or result.steps < 1:
        return status or 1
    if args.network_plot:
        _write_network_plot(result, args.network_plot)
    settle = metrics.settle_window(result.duration)
    if args.out:
        _write_report(args.out, {scenario.controller: result}, setup.robot, settle)
    m = metrics.summary(result, settle=settle)
    finite_time = None
    from .controllers.ftc import FTC
    from .metrics import settling_report

    if isinstance(setup.controller, FTC) and "z" in result.diagnostics:
        c = setup.controller
        finite_time = settling_report(result, c.k1, c.k2, c.alpha)
    if args.json:
        out = {
            "robot": setup.robot.name,
            "controller": scenario.controller,
            "joints": list(result.joint_names),
            "locked_joints": dict(setup.robot.locked_joints),
            "warnings": list(args.urdf_warnings),
            "load_report": setup.robot.report.as_dict(),
            "duration": result.duration,
            "control_dt": result.control_dt,
            "physics_dt": result.physics_dt,
            "perturb": scenario.perturb,
            "seed": scenario.seed,
            "status": result.status,
            "steps": result.steps,
            "sim_wall_s": result.wall_time,
            "metrics": m,
            "settle_window_s": settle,
            "bandwidth": setup.controller.bandwidth,
            "gains": controller_gains(setup.controller),
        }
        if finite_time is not None:
            out["finite_time"] = finite_time
        print(_json(out))
    else:
        print(setup.robot.summary())
        print(f"{scenario.controller}: {result.steps} steps in {result.wall_time:.3f} s wall "
              f"({1e6 * result.wall_time / max(result.steps, 1):.1f} µs/step), status "
              f"{result.status}")
        if result.sensors != "exact sensing":
            print(f"sensors: {result.sensors}")
        width = max(len(n) for n in result.joint_names)
        print(f"{'joint':<{width}}  {'IAE':>10} {'ITAE':>10} {'ISV':>10} "
              f"{'RMS>' + format(settle, 'g') + 's':>10} {'max|e|':>10}")
        print(f"{'':<{width}}  {'[rad·s]':>10} {'[rad·s²]':>10} {'[N²m²s]':>10} {'[rad]':>10} "
              f"{'[rad]':>10}")
        for i, name in enumerate(result.joint_names):
            print(f"{name:<{width}}  {m['iae'][i]:10.4g} {m['itae'][i]:10.4g} {m['isv'][i]:10.4g} "
                  f"{m['rms_error'][i]:10.4g} {m['max_error'][i]:10.4g}")
        if "residual_ratio_all" in m:
            print(_residual_line(m))
        if finite_time is not None:
            def when(times: Sequence[float]) -> str:  # inf: never within the band in this run
                return ", ".join(f"{x:.3g} s" if np.isfinite(x) else "never" for x in times)

            print(f"eq. (23) settling bound {finite_time['bound_s']:.4g} s (holds for an exact "
                  "nominal model without disturbance); measured: e within "
                  f"{finite_time['tol_e']:g} after {when(finite_time['settling_e_s'])}, z within "
                  f"{finite_time['tol_z']:g} after {when(finite_time['settling_z_s'])}")
    return status


def _residual_line(m: dict[str, Any]) -> str:
    """What the network learned, from a summary's ``residual_ratio_all`` (nnftc runs)."""
    ratio = m["residual_ratio_all"]
    if ratio is None or not np.isfinite(ratio):
        return (f"network: no uncertainty to learn over the last {m['residual_window_s']:g} s "
                "(w of eq. 45 is round-off: the nominal model matches the plant)")
    return (f"network: RMS(w − ŵ)/RMS(w) = {ratio:.3g} over the last "
            f"{m['residual_window_s']:g} s (0: the lumped uncertainty w of eq. 45 estimated "
            "exactly, 1: ŵ no better than 0, above 1: worse)")


def _bars(args: argparse.Namespace) -> Any:
    """Progress bars on stderr, unless ``--json`` or stderr is not a terminal."""
    from .progress import Bars, wanted

    return Bars(wanted(getattr(args, "json", False)))


def _write_report(out: str, results: dict[str, SimulationResult], robot: Any,
                  settle: float) -> None:
    from .report import write_report

    files = write_report(out, results, robot.model.effortLimit, settle, title=robot.name)
    print("ftnn: wrote " + ", ".join(str(p) for p in files.values()), file=sys.stderr)


def _write_network_plot(result: SimulationResult, path: str) -> None:
    from .plotting import plot_network

    print(f"ftnn: wrote {plot_network(result, path)}", file=sys.stderr)


T = TypeVar("T", str, int, float)

#: How the error of a comma-separated flag of numbers reads: item type -> (verb, noun).
_LIST_WORDS: dict[type, tuple[str, str]] = {int: ("takes", "integers"),
                                            float: ("expects", "numbers")}


def comma_list(flag: str, text: str, kind: type[T], *, empty: str | None = None) -> list[T]:
    """The items of the comma-separated value ``text`` of ``flag`` (``--robots a,b``,
    ``--nodes 3,5``, ``--perturb 0,0.1``), each stripped and read as ``kind`` (str, int or
    float); empty items are skipped.

    Raises :class:`ParameterError` naming the flag and the value: an item that is not a
    ``kind``, or no item at all when ``empty`` is given (the noun of the message, e.g.
    ``"--controllers names no controller: ''"``); without ``empty`` an empty list is returned.
    """
    try:
        items = [kind(x.strip()) for x in text.split(",") if x.strip()]
    except ValueError:
        verb, noun = _LIST_WORDS[kind]
        raise ParameterError(f"{flag} {verb} comma-separated {noun}, got {text!r}") from None
    if not items and empty is not None:
        raise ParameterError(f"{flag} names no {empty}: {text!r}")
    return items


def comma_type(flag: str, kind: type[T], *, empty: str | None = None) -> Callable[[str], list[T]]:
    """:func:`comma_list` as an argparse ``type=``: its error becomes argparse's usage error."""
    def parse(text: str) -> list[T]:
        try:
            return comma_list(flag, text, kind, empty=empty)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return parse


def _names(text: str, extra: Sequence[str] = ()) -> list[str]:
    """Controller names (or ``extra`` labels) from a comma-separated ``--controllers``, each checked."""
    valid = {**CONTROLLERS, **dict.fromkeys(extra)}
    return [check_name("controller", c, valid)
            for c in comma_list("--controllers", text, str, empty="controller")]


def _cmd_paper(args: argparse.Namespace) -> int:
    from . import paper
    from .io import check_writable

    controllers = tuple(_names(args.controllers, extra=tuple(paper.VARIANTS)))
    check_writable(args.out, folder=True)
    with _bars(args) as bars:
        study = (paper.sensing_study(controllers, progress=bars.task) if args.experiment
                 else None)
        result = (study[(paper.PERIODS[0], "stated")] if study is not None
                  else paper.run_paper(controllers, progress=bars.task))
    files = paper.write_outputs(result, args.out)
    rows = paper.table1(result.results)
    setting = "Section 5.2 experiment setting" if args.experiment else "Section 5.1 simulation"
    print(f"Liu & Zhang (2013), {setting}: two-link arm, estimated arm as nominal model")
    print(paper.table1_markdown(rows))
    for name, why in result.diverged.items():
        print(f"{name}: {why}")
    if study is not None:
        print(paper.experiment_summary(result.results))
        sensing = paper.sensing_markdown(study)
        print(sensing)
        files["sensing"] = paper.write_sensing(sensing, args.out)
    if "fidc" in controllers and not args.experiment:
        for name in controllers:
            if name != "fidc" and paper.scenario(name).controller == "nnftc":
                print(paper.ordering_line(rows, name))
    print("wall time: " + ", ".join(f"{k} {v:.2f} s" for k, v in result.wall.items()))
    if args.sensitivity:
        from pathlib import Path

        from .io import write_text

        with _bars(args) as bars:
            table = paper.sensitivity_markdown(paper.sensitivity(progress=bars.task))
        path = write_text(Path(args.out) / "sensitivity.md", table)
        print("Sensitivity (NNFTC / FIDC), Section 5.1:")
        print(table)
        files["sensitivity"] = path
    print("wrote: " + ", ".join(str(p) for p in files.values()))
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from .robot import catalogue

    entries = catalogue()
    width = max(len(e.name) for e in entries)
    source = None
    for e in entries:
        if e.source != source:
            source = e.source
            print(f"{source}:")
        if e.controllable:
            print(f"  {e.name:<{width}}  {e.joints:2d} joints  arm" + (f" ({e.why})" if e.why else ""))
        else:
            print(f"  {e.name:<{width}}  {'-':>9}  not an arm: {e.why}")
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    from .robot import load_robot
    from .viz.meshes import package_roots, resolve_mesh

    robot = load_robot(args.robot, lock=args.lock, lock_grippers=not args.keep_grippers,
                       strict=args.strict_urdf)
    report = robot.report
    roots = package_roots(robot, args.package_dir)
    urdf_dir = Path(robot.urdf_path).resolve().parent
    found = {f: resolve_mesh(f, urdf_dir, roots) if f else None for _, f in report.meshes}
    if args.json:
        out = {"robot": robot.name, **report.as_dict()}
        out["meshes"] = [{"link": link, "filename": f,
                          "found": None if found[f] is None else str(found[f])}
                         for link, f in report.meshes]
        print(_json(out))
    else:
        print(f"robot: {robot.name}")
        print(report.format(found))
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from .viz.command import replay_command

    with _bars(args) as bars:
        return replay_command(args, progress=bars.task("viewer", unit="frame"))


def _cmd_controllers(args: argparse.Namespace) -> int:
    for name, cls in sorted(CONTROLLERS.items()):
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        print(f"{name:18s} {doc}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_bench, run_bench
    from .bench.suite import bench_settings

    robots = comma_list("--robots", args.robots, str) if args.robots else None
    given = {"robots": robots, "calls": args.calls,
             "duration": args.duration, "repeats": args.repeats,
             "nodes": None if args.nodes is None else comma_list("--nodes", args.nodes, int)}
    with _bars(args) as bars:
        result = run_bench(**bench_settings(args.quick, **given),
                           progress=bars.task("bench", unit="robot"))
    print(_json(result.as_dict()) if args.json else format_bench(result))
    return 0


def controller_gains(controller: Any) -> dict[str, Any]:
    """The effective gains a controller reports (``gains()``), as JSON values (lists)."""
    gains = getattr(controller, "gains", None)
    if not callable(gains):
        return {}
    return {k: (np.asarray(v).tolist() if np.ndim(v) else float(v)) for k, v in gains().items()}


def format_gain(value: Any) -> str:
    """One gain, short: a scalar; one value if all joints share it; a list; a matrix's diagonal."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return f"{float(arr):.4g}"
    if arr.ndim == 2:
        return f"M: diag [{', '.join(f'{x:.3g}' for x in np.diag(arr))}]"
    if arr.size and np.all(arr == arr.flat[0]):
        return f"{arr.flat[0]:.4g}"
    if arr.size <= 8:
        return f"[{', '.join(f'{x:.3g}' for x in arr)}]"
    return f"{arr.size} values in [{arr.min():.3g}, {arr.max():.3g}]"


def _cmd_compare(args: argparse.Namespace) -> int:
    from . import metrics
    from .io import check_writable, write_text
    from .scenario import build, simulate_setup

    names = _names(args.controllers)
    scenarios = [_scenario(args, controller=name, controllers=names) for name in names]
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
    bars = _bars(args)
    for name, scenario in zip(names, scenarios):
        setup = build(scenario)
        try:
            with bars:
                res, state = simulate_setup(setup, progress=bars.task(name)), "ok"
        except SimulationDiverged as exc:
            res, state, status = exc.result, f"diverged at t = {exc.time:.3f} s", 3
        results[name] = res
        settle = metrics.settle_window(res.duration, args.settle) if res.steps else 0.0
        m = metrics.summary(res, settle=settle) if res.steps else {}
        if name == "nnftc" and args.network_plot and res.steps:
            _write_network_plot(res, args.network_plot)
        rows.append({"controller": name, "status": state, "wall_s": res.wall_time,
                     "us_per_step": 1e6 * res.wall_time / max(res.steps, 1),
                     "bandwidth": setup.controller.bandwidth,
                     "gains": controller_gains(setup.controller), "metrics": m})
    if args.json:
        print(_json({"robot": scenario.robot, "warnings": list(args.urdf_warnings),
                     "controllers": rows}))
        return status
    lines = [f"robot {scenario.robot}, perturb {scenario.perturb}, friction {scenario.friction}, "
             f"disturbance {dict(scenario.disturbance)}, {scenario.duration} s, "
             f"{scenario.sensor_model().describe()}; sums over joints",
             f"| controller | status | IAE [rad·s] | ITAE [rad·s²] | ISV [N²m²s] | RMS e after "
             f"{args.settle:g} s [rad] | chattering [N·m/s] | max abs τ [N·m] | µs/step |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m = r["metrics"]
        if r["status"] != "ok":
            lines.append(f"| {r['controller']} | {r['status']} |" + " – |" * 7)
            continue
        rms = float(np.sqrt(np.mean(np.square(m["rms_error"]))))
        lines.append(f"| {r['controller']} | ok | {sum(m['iae']):.4g} | {sum(m['itae']):.4g} | "
                     f"{sum(m['isv']):.4g} | {rms:.3g} | {sum(m['chattering']):.4g} | "
                     f"{max(m['max_torque']):.4g} | {r['us_per_step']:.0f} |")
    lines += [f"{r['controller']} {_residual_line(r['metrics'])}" for r in rows
              if "residual_ratio_all" in r["metrics"]]
    lines += ["", "Effective gains (docs/tuning.md; M: a matrix in torque units, its diagonal "
                  "shown, in full with --json):", "",
              "| controller | bandwidth ω [rad/s] | gains |", "|---|---|---|"]
    for r in rows:
        gains = "; ".join(f"{k} = {format_gain(v)}" for k, v in r["gains"].items()) or "–"
        lines.append(f"| {r['controller']} | {r['bandwidth']:.4g} | {gains} |")
    text = "\n".join(lines)
    print(text)
    if summary_only:
        write_text(args.out, text + "\n")
        print(f"wrote: {args.out}")
    elif args.out:
        write_text(Path(args.out) / "summary.md", text + "\n")
        print(f"wrote: {Path(args.out) / 'summary.md'}")
        _write_report(args.out, results, setup.robot, args.settle)
    return status


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .cli_sweep import cmd_sweep

    return cmd_sweep(args, _scenario)


COMMANDS = {
    "run": _cmd_run,
    "compare": _cmd_compare,
    "paper": _cmd_paper,
    "robots": _cmd_robots,
    "inspect": _cmd_inspect,
    "controllers": _cmd_controllers,
    "bench": _cmd_bench,
    "replay": _cmd_replay,
    "sweep": _cmd_sweep,
}


def _unknown_options(parser: _Parser, command: str | None, extra: list[str]) -> str:
    """The message for arguments no option takes: each named, with "did you mean" and the valid ones."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    target = sub.choices[command] if command in sub.choices else parser
    valid = sorted({o for a in target._actions for o in a.option_strings if o.startswith("--")})
    flag = next((x.partition("=")[0] for x in extra if x.startswith("-")), extra[0])
    return (f"unrecognized argument(s) {extra}; valid options of '{target.prog}': "
            f"{' '.join(valid)}{did_you_mean(flag, valid)}")


@contextlib.contextmanager
def _warnings_to_stderr() -> Iterator[list[str]]:
    """Show ftnn's warnings (URDF repairs) as one ``ftnn: warning: ...`` line each on stderr, once.

    Yields the list of the messages shown so far (the JSON outputs carry it).
    """
    shown: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("always", FtnnWarning)
        default = warnings.showwarning

        def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
                 file: Any = None, line: str | None = None) -> None:
            if not issubclass(category, FtnnWarning):
                default(message, category, filename, lineno, file, line)
            elif str(message) not in shown:
                shown.append(str(message))
                print(f"ftnn: warning: {message}", file=sys.stderr)

        warnings.showwarning = show
        yield shown


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``ftnn`` command; returns the exit status."""
    parser = _parser()
    traceback = "--traceback" in (sys.argv[1:] if argv is None else argv)
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:
            raise _UsageError(_unknown_options(parser, getattr(args, "command", None), extra))
        with _warnings_to_stderr() as args.urdf_warnings:
            return COMMANDS[args.command](args)
    except (FtnnError, _UsageError) as exc:
        if traceback:
            raise
        print(f"ftnn: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (``ftnn robots | head``): not an error of ours. Point stdout at
        # devnull so that the interpreter's final flush does not raise a second time.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
