"""What every ``ftnn`` command shares: the argument parser whose errors are one line, the
scenario flags (and the sensor, lock and viewer flags among them) turned into a
:class:`~ftnn.scenario.Scenario`, comma-separated lists, JSON output, progress bars, ftnn's
warnings as one stderr line each, and the error → exit code rule (2: bad input; a command
returns 3 itself for a diverged run).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn, TypeVar

from ..controllers import CONTROLLERS
from ..errors import FtnnError, FtnnWarning, ParameterError, SimulationDiverged
from ..io.escape import terminal_text
from ..plants import DEFAULT_PLANT, PLANTS
from ..plants.disturbances import DISTURBANCES
from ..plants.limits_check import POSITION_LIMITS
from ..plants.sensors import VELOCITIES
from ..robot.geometry_inertia import DEFAULT_DENSITY
from ..robot.xacro_render import parse_xacro_arg
from ..scenario.record import FRICTIONS, Scenario, spec_type
from ..simulation import SimulationResult
from ..validation import check_name, did_you_mean, strict_keywords
from ..viz.playback import DEFAULT_HOLD
from ..viz.scene import MAX_FPS
from .flag_types import count_type, number_type
from .references import mark_reference_params, reference_changes, reference_flags


class UsageError(Exception):
    """A command-line error found by argparse (reported as one line by :func:`guarded`)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are raised (one line, exit 2 from :func:`guarded`) instead of exiting."""

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` with argparse's ``message`` and where to get help."""
        raise UsageError(f"{message} (see '{self.prog} --help')")


def make_parser(prog: str | None = None, description: str | None = None,
                epilog: str | None = None, *, add_help: bool = True,
                raw_text: bool = False) -> argparse.ArgumentParser:
    """An :class:`argparse.ArgumentParser` whose errors raise :class:`UsageError` instead of
    exiting; ``raw_text`` keeps the line breaks of ``description`` and ``epilog``.
    """
    return _Parser(prog=prog, description=description, epilog=epilog, add_help=add_help,
                   formatter_class=(argparse.RawDescriptionHelpFormatter if raw_text
                                    else argparse.HelpFormatter))


# ----------------------------------------------------------------------------------- flags

def scenario_flags(p: argparse.ArgumentParser) -> None:
    """The options shared by ``run`` and ``compare``; each given overrides the --scenario file's key."""
    p.add_argument("--robot", default=None,
                   help="bundled or example-robot-data name, or URDF (default panda)")
    lock_flags(p)
    p.add_argument("--scenario", help="TOML scenario file (flags given explicitly override it)")
    p.add_argument("--duration", type=number_type("--duration"),
                   help="simulated time [s] (default 5)")
    p.add_argument("--control-dt", type=number_type("--control-dt"),
                   help="control period [s] (default 0.001)")
    p.add_argument("--physics-dt", type=number_type("--physics-dt"),
                   help="physics step [s] (default: control period)")
    p.add_argument("--log-every", type=count_type("--log-every"), metavar="N",
                   help="log every N-th control instant (default 1); the metrics still see "
                        "every instant (docs/performance.md)")
    p.add_argument("--bandwidth", type=number_type("--bandwidth"), metavar="OMEGA",
                   help="closed-loop bandwidth ω [rad/s] of every controller's default gains "
                        "(default 0.1/control-dt, 100 at 1 kHz; docs/tuning.md)")
    p.add_argument("--perturb", type=number_type("--perturb"),
                   help="relative error of the nominal inertias (default 0.2; 0: the exact model)")
    p.add_argument("--seed", type=int, help="seed of the perturbation and noise")
    p.add_argument("--nominal", help="URDF of the nominal model (instead of --perturb)")
    p.add_argument("--friction", choices=[f for f in FRICTIONS if f != "explicit"],
                   help="plant friction (default urdf; --viscous or --coulomb make it explicit)")
    p.add_argument("--viscous", type=number_type("--viscous"),
                   help="viscous friction on every joint [N·m·s/rad; N·s/m on a prismatic joint] "
                        "(Coulomb stays the URDF's; none with --friction none)")
    p.add_argument("--coulomb", type=number_type("--coulomb"),
                   help="Coulomb friction on every joint [N·m; N on a prismatic joint] (viscous "
                        "stays the URDF's; none with --friction none)")
    p.add_argument("--disturbance", choices=list(DISTURBANCES),
                   help="external torque disturbance τd(t) (default none)")
    p.add_argument("--disturbance-amplitude",
                   type=number_type("--disturbance-amplitude", minimum=0.0), default=None,
                   help="amplitude (or noise std) of the disturbance, ≥ 0 [N·m; N on a prismatic "
                        "joint] (default 0.1; a signed one per joint goes in a --scenario file)")
    p.add_argument("--saturate", action="store_true", default=None,
                   help="clip torques at the URDF effort limits (a joint whose URDF effort is 0 "
                        "or absent is not clipped, and named in a warning)")
    p.add_argument("--plant", choices=list(PLANTS),
                   help="the true plant: ftnn's own (pinocchio, default) or MuJoCo "
                        "(needs ftnn[mujoco]; docs/external_loop.md)")
    sensor_flags(p)
    reference_flags(p)
    p.add_argument("--beyond-limits", action="store_true", default=None,
                   help="run a reference that leaves a joint's URDF position range or exceeds "
                        "its velocity limit anyway, with a warning (default: refused)")
    p.add_argument("--position-limits", choices=list(POSITION_LIMITS),
                   help="what the plant does at a joint's position limit: warn (default: a "
                        "warning lists the joints that passed one), stop (a hard stop: the "
                        "joint stays on the limit, its velocity into it zero) or off")
    p.add_argument("--param", action="append", default=[], metavar="[CONTROLLER.]KEY=VALUE",
                   help="controller parameter, e.g. --param kp=50, or for one controller only "
                        "--param nnftc.leakage=0.01 (repeatable; JSON values)")
    json_flag(p)


def json_flag(p: argparse.ArgumentParser) -> None:
    """``--json``: the command prints one JSON object on stdout instead of its text."""
    p.add_argument("--json", action="store_true", help="print one JSON object")


def flag_dests(add: Callable[[argparse.ArgumentParser], None]) -> tuple[str, ...]:
    """The argparse dests of the options that ``add`` (e.g. :func:`scenario_flags`) defines."""
    p = argparse.ArgumentParser(add_help=False)
    add(p)
    return tuple(a.dest for a in p._actions)


def lock_flags(p: argparse.ArgumentParser) -> None:
    """The options of every command that loads a robot: what to lock, how strictly to load."""
    p.add_argument("--keep-grippers", action="store_true",
                   help="do not lock finger/gripper/jaw joints (e.g. for a robot hand)")
    p.add_argument("--lock", action="append", default=[], metavar="JOINT",
                   help="lock this joint too (repeatable; adds to the scenario's lock)")
    p.add_argument("--strict-urdf", action="store_true",
                   help="refuse the small URDF defects that are repaired by default "
                        "(docs/urdf.md)")
    p.add_argument("--repair-inertia", action="store_true",
                   help="replace any non-physical inertia tensor by the nearest physical one "
                        "(with a warning giving the change), not only those within 1 %% "
                        "(docs/urdf.md)")
    p.add_argument("--xacro-arg", action="append", default=[], metavar="NAME:=VALUE",
                   help="an argument of a xacro robot's <xacro:arg> (repeatable; scenario key "
                        "xacro_args)")
    p.add_argument("--inertia-from-geometry", nargs="?", type=float, const=DEFAULT_DENSITY,
                   default=None, metavar="DENSITY",
                   help="give each link without <inertial> the mass properties of its collision "
                        f"(else visual) geometry, a uniform solid of DENSITY kg/m³ (default "
                        f"{DEFAULT_DENSITY:g}; scenario key inertia_from_geometry)")


def load_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keywords of :func:`ftnn.robot.load_robot` that :func:`lock_flags` gives."""
    return {"lock": args.lock, "lock_grippers": not args.keep_grippers,
            "strict": args.strict_urdf, "repair_inertia": args.repair_inertia,
            "xacro_args": xacro_args(args), "inertia_from_geometry": args.inertia_from_geometry}


def xacro_args(args: argparse.Namespace) -> dict[str, str]:
    """``--xacro-arg NAME:=VALUE`` flags as ``{name: value}`` (the last of a name wins)."""
    return dict(parse_xacro_arg(text) for text in getattr(args, "xacro_arg", []))


#: The measurement model's flags (:mod:`ftnn.plants.sensors`), one per part, each setting the key of
#: the same name in the scenario's ``sensors`` table: (flag, dest = key, type, metavar, help).
_SENSOR_FLAGS: tuple[tuple[str, str, Any, str | None, str], ...] = (
    ("--encoder-resolution", "encoder_resolution", float, "STEP",
     "encoder step the controller's positions are quantised to [rad; m on a prismatic joint] "
     "(default 0: exact)"),
    ("--position-noise", "position_noise", float, "STD",
     "standard deviation of Gaussian noise on the measured positions [rad; m on a prismatic "
     "joint] (seeded by --seed)"),
    ("--velocity", "velocity", str, None,
     "velocity the controller gets: the true one, the backward difference of the measured "
     "positions, or that difference low-passed at --velocity-cutoff (default exact)"),
    ("--velocity-cutoff", "velocity_cutoff", float, "HZ",
     "cutoff of the first-order velocity filter of --velocity filtered [Hz] (default 100)"),
    ("--delay-steps", "delay_steps", int, "N",
     "computation delay: the torque is applied N control periods after its measurement "
     "(default 0)"),
)


def sensor_flags(p: argparse.ArgumentParser) -> None:
    """Add the measurement-model flags to a command's parser."""
    for flag, dest, kind, metavar, text in _SENSOR_FLAGS:
        if dest == "velocity":
            p.add_argument(flag, dest=dest, choices=list(VELOCITIES), help=text)
        else:
            p.add_argument(flag, dest=dest, type=number_type(flag) if kind is float else kind,
                           metavar=metavar, help=text)


def sensor_changes(args: argparse.Namespace) -> dict[str, Any]:
    """The ``sensors`` keys the flags give explicitly (a flag not given leaves the file's)."""
    return {dest: getattr(args, dest) for _, dest, *_ in _SENSOR_FLAGS
            if getattr(args, dest, None) is not None}


#: Slowest display rate of ``--fps`` [frames/s]: a frame every 10 s (``1e-308`` showed one frame).
MIN_FPS = 0.1


def view_flags(p: argparse.ArgumentParser) -> None:
    """The viewer options (``ftnn replay``; ``ftnn run`` takes them with ``--html``/``--meshcat``)."""
    p.add_argument("--fps", type=number_type("--fps", minimum=MIN_FPS, maximum=MAX_FPS),
                   default=30.0,
                   help=f"display rate of the animation [frames/s], from {MIN_FPS:g} to {MAX_FPS:g} "
                        "(default 30)")
    p.add_argument("--speed", type=number_type("--speed"), default=1.0,
                   help="live replay: playback speed (2 = twice real time; default 1)")
    p.add_argument("--keep-open", action="store_true",
                   help="live replay: keep the viewer up after playing, until Ctrl-C")
    p.add_argument("--hold", type=number_type("--hold"), default=DEFAULT_HOLD, metavar="SECONDS",
                   help=f"live replay: seconds the viewer stays up after playing (default "
                        f"{DEFAULT_HOLD:g})")
    p.add_argument("--open", action="store_true",
                   help="live replay: open the viewer in a web browser (and wait for it)")
    p.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                   help="viewer: a folder of ROS packages where package:// meshes are looked up "
                        "(repeatable; also ROS_PACKAGE_PATH)")
    p.add_argument("--allow-mesh-path", action="append", default=[], metavar="DIR",
                   help="viewer: also read meshes that the URDF names by an absolute path or "
                        "file:// URI in DIR, outside the robot's folder (repeatable; "
                        "docs/viewer.md)")


def view_options(args: argparse.Namespace) -> dict[str, Any]:
    """The keywords of :func:`ftnn.viz.playback.show` given by :func:`view_flags`."""
    return {"fps": args.fps, "speed": args.speed, "open_browser": args.open,
            "hold": None if args.keep_open else args.hold,
            "package_dirs": list(getattr(args, "package_dir", [])),
            "mesh_dirs": list(getattr(args, "allow_mesh_path", []))}


# -------------------------------------------------------------------------------- scenario

#: Scenario keys set by a flag of the same meaning: (argparse dest, Scenario field).
_FLAG_KEYS = (("robot", "robot"), ("duration", "duration"), ("control_dt", "control_dt"),
              ("physics_dt", "physics_dt"), ("perturb", "perturb"), ("seed", "seed"),
              ("nominal", "nominal_urdf"), ("friction", "friction"), ("saturate", "saturate"),
              ("bandwidth", "bandwidth"), ("plant", "plant"), ("beyond_limits", "beyond_limits"),
              ("position_limits", "position_limits"), ("log_every", "log_every"))


def params(items: list[str], controller: str, names: Sequence[str]) -> dict[str, Any]:
    """The ``--param`` values for ``controller``: unscoped ones, and those scoped to it.

    ``names`` are the controllers of the command; a scope must be one of them.
    """
    out: dict[str, Any] = {}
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
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
        except RecursionError:
            raise ParameterError(f"--param {key}: the value is nested too deeply to read "
                                 f"({len(value):,} characters)") from None
    return out


def scenario(args: argparse.Namespace, controller: str | None = None,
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
    if args.repair_inertia:
        changes["repair_inertia"] = True
    if args.xacro_arg:
        changes["xacro_args"] = {**base.xacro_args, **xacro_args(args)}
    if args.inertia_from_geometry is not None:
        changes["inertia_from_geometry"] = args.inertia_from_geometry
    if getattr(args, "package_dir", None):  # the viewer's folders: $(find pkg) too
        changes["package_dirs"] = (*base.package_dirs, *args.package_dir)
    if args.viscous is not None or args.coulomb is not None:
        # The part not given stays as the file has it if explicit there, else the URDF's (None);
        # under --friction none (or the file's friction = "none") it is 0: only what was given.
        keep = base.friction == "explicit" and args.friction is None
        nothing = (args.friction or base.friction) == "none"
        changes["friction"] = "explicit"
        for part in ("viscous", "coulomb"):
            given = getattr(args, part)
            changes[part] = (given if given is not None else 0.0 if nothing
                             else getattr(base, part) if keep else None)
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
    given = params(args.param, name, controllers or [name])
    if given or own is not base.controller_params:
        changes["controller_params"] = {**own, **given}
    sensors = sensor_changes(args)
    if sensors:
        changes["sensors"] = {**base.sensors, **sensors}
    changes.update(reference_changes(args, base))
    return mark_reference_params(base.replace(**changes), args)


# ---------------------------------------------------------------------------------- lists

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


def controller_names(text: str, extra: Sequence[str] = ()) -> list[str]:
    """Controller names (or ``extra`` labels) from a comma-separated ``--controllers``, each checked."""
    valid = {**CONTROLLERS, **dict.fromkeys(extra)}
    return [check_name("controller", c, valid)
            for c in comma_list("--controllers", text, str, empty="controller")]


# --------------------------------------------------------------------------------- output

def json_text(obj: Any) -> str:
    """JSON text with non-finite floats as null (strict JSON has no NaN or Infinity)."""
    from ..io.files import json_ready

    return json.dumps(json_ready(obj), indent=2, allow_nan=False)


def failure(exc: BaseException) -> dict[str, Any]:
    """The ``failure`` of a command's JSON object: for a divergence its message, time [s],
    joint, signal (``quantity``) and value; for any other error its class and message.
    """
    if isinstance(exc, SimulationDiverged):
        return {"error": type(exc).__name__, "message": exc.command_message(), "time": exc.time,
                "joint": exc.joint, "quantity": exc.quantity, "value": exc.value}
    return {"error": type(exc).__name__, "message": str(exc)}


def interrupted(args: argparse.Namespace, signum: int, what: str, detail: str = "",
                fields: dict[str, Any] | None = None) -> int:
    """A command stopped by ``signum``: one ``ftnn: <what> interrupted by SIG...<detail>`` line
    on stderr, with ``--json`` one object ``{"status": "interrupted", "signal": ..., **fields}``
    on stdout (``fields``: what the command had done); returns the exit status 128 + signum
    (130 for Ctrl-C, 143 for SIGTERM).
    """
    name = signal.Signals(signum).name
    if getattr(args, "json", False):
        print(json_text({"status": "interrupted", "signal": name, **(fields or {}),
                         "warnings": list(getattr(args, "urdf_warnings", []))}))
    print(f"ftnn: {what} interrupted by {name}{detail}", file=sys.stderr)
    return 128 + signum


def write_report(out: str, results: dict[str, SimulationResult], robot: Any,
                 settle: float) -> None:
    """``--out DIR`` of run and compare: the per-joint tables and figures (titled with the robot,
    and the plant that ran unless it is the default), named on stderr.
    """
    from ..analysis.report import write_report

    plants = {str(r.provenance.get("plant", DEFAULT_PLANT)) for r in results.values()}
    title = ", ".join([robot.name, *(f"{p} plant" for p in sorted(plants - {DEFAULT_PLANT}))])
    files = write_report(out, results, robot.model.effortLimit, settle, title=title)
    print("ftnn: wrote " + ", ".join(str(p) for p in files.values()), file=sys.stderr)


def write_network_plot(result: SimulationResult, path: str) -> None:
    """``--network-plot FILE.png``: nnftc's estimate against the true w, named on stderr."""
    from ..analysis.plotting import plot_network

    print(f"ftnn: wrote {plot_network(result, path)}", file=sys.stderr)


def bars(args: argparse.Namespace) -> Any:
    """Progress bars on stderr, unless ``--json`` or stderr is not a terminal."""
    from ..progress import Bars, wanted

    return Bars(wanted(getattr(args, "json", False)))


@contextlib.contextmanager
def warnings_to_stderr() -> Iterator[list[str]]:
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
                print(f"ftnn: warning: {terminal_text(message)}", file=sys.stderr)

        warnings.showwarning = show
        yield shown


@strict_keywords
class TerminalOut:
    """A text stream that writes through :func:`ftnn.io.escape.terminal_text`: the ``ftnn``
    command's stdout (its tables and header name what a file named), so that an escape sequence
    in a robot's or a joint's name is printed, not acted on. The rest is the wrapped stream's.
    """

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` with its control characters escaped; returns ``len(text)``."""
        self.stream.write(terminal_text(text))
        return len(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


@contextlib.contextmanager
def terminal_stdout() -> Iterator[None]:
    """``sys.stdout`` as a :class:`TerminalOut` for the block (restored after it)."""
    original = sys.stdout
    sys.stdout = TerminalOut(original)  # type: ignore[assignment]
    try:
        yield
    finally:
        sys.stdout = original


@strict_keywords
class Stop:
    """The first SIGINT (Ctrl-C) or SIGTERM a command got (:func:`stop_requests`): ``signum``
    (None: none came). Called, it says whether one came: the ``stop`` of
    :func:`ftnn.simulate`, which then ends the run keeping its steps.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self.soft = False  # inside asking(): the signal only asks the run to stop

    def __call__(self) -> bool:
        """Whether a signal came."""
        return self.signum is not None

    @contextlib.contextmanager
    def asking(self) -> Iterator[None]:
        """In this block a signal is only noted (the run asks :meth:`__call__` and stops, keeping
        its steps); outside it, it raises :class:`~ftnn.sweep.engines.Interrupted` at once.
        """
        self.soft = True
        try:
            yield
        finally:
            self.soft = False

    def name(self) -> str:
        """The signal's name (``SIGINT``, ``SIGTERM``)."""
        return signal.Signals(self.signum).name if self.signum is not None else ""


@contextlib.contextmanager
def stop_requests() -> Iterator[Stop]:
    """SIGINT and SIGTERM during a command (``run``, ``compare``), in the main thread: the first
    is noted on the :class:`Stop` yielded, and raises :class:`~ftnn.sweep.engines.Interrupted`
    unless a run is asking (:meth:`Stop.asking`); any further one is ignored until the block
    ends, so that saving what was computed is not interrupted. The handlers are restored after.
    """
    from ..sweep.engines import Interrupted

    stop = Stop()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handle(signum: int, frame: Any) -> None:
        for s in previous:
            signal.signal(s, signal.SIG_IGN)
        stop.signum = signum
        if not stop.soft:
            raise Interrupted(signum)

    for s in previous:
        signal.signal(s, handle)
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


#: Longest error line printed [characters]; the rest is cut, saying how long it was (a message
#: quoting a file's content stays readable, whatever the file holds).
MAX_ERROR_LINE = 2000


def one_line(message: str) -> str:
    """``message`` on one line (line breaks as spaces), cut to :data:`MAX_ERROR_LINE` characters."""
    flat = " ".join(message.split()) if "\n" in message or "\r" in message else message
    if len(flat) <= MAX_ERROR_LINE:
        return flat
    return f"{flat[:MAX_ERROR_LINE]}… (cut: the message has {len(flat):,} characters)"


def guarded(body: Callable[[], int], *, traceback: bool, json_output: Callable[[], bool]) -> int:
    """Run a command's ``body`` and turn what it raises into the exit status.

    An :class:`~ftnn.errors.FtnnError` or a usage error is one ``ftnn: error: ...`` line on
    stderr and exit 2 (re-raised with ``traceback``); when ``json_output()`` (the command takes
    ``--json`` and was given it) stdout also gets one JSON object, ``{"status": "error",
    "failure": ...}`` (:func:`failure`). A reader that went away (``ftnn robots | head``) is
    exit 1, without a traceback.
    """
    try:
        return body()
    except (FtnnError, UsageError) as exc:
        if traceback:
            raise
        print(f"ftnn: error: {terminal_text(one_line(str(exc)))}", file=sys.stderr)
        if json_output():
            print(json_text({"status": "error", "failure": failure(exc)}))
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C where a command does not handle it itself
        if traceback:
            raise
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"ftnn: interrupted by {signal.Signals(signum).name}", file=sys.stderr)
        return 128 + signum
    except BrokenPipeError:
        # Not an error of ours. Point stdout at devnull so that the interpreter's final flush
        # does not raise a second time.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
