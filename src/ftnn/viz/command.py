"""``ftnn replay RUN.npz`` and the viewer options of ``ftnn run`` (``--html``, ``--meshcat``):
a saved run's robot rebuilt from its provenance, then a live replay or an HTML export.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ..errors import ResultFileError
from ..robot import Robot, load_robot
from ..simulation import SimulationResult
from ..validation import positive
from .scene import MAX_FPS, Progress, display_rate, export_html, replay

#: Seconds the live viewer stays up after playing, unless ``--keep-open`` or ``--hold``.
DEFAULT_HOLD = 2.0


def load_run(path: str | os.PathLike) -> tuple[SimulationResult, Robot]:
    """A result saved by ``ftnn run --save`` and its robot, rebuilt as the run loaded it.

    Raises:
        ResultFileError: the file is not a saved result, or lacks the robot's source (saved by
            an older ftnn or outside a scenario: replay it from Python, ``viz.replay``).

    """
    result = SimulationResult.load(path)
    origin = result.provenance
    if "robot_source" not in origin:
        raise ResultFileError(f"{path}: the run was saved without its robot's source (an older "
                              "ftnn, or not from a scenario); replay it from Python: "
                              "ftnn.viz.replay(SimulationResult.load(path), robot)")
    robot = load_robot(origin["robot_source"], lock=origin.get("lock", ()),
                       lock_grippers=bool(origin.get("lock_grippers", True)),
                       strict=bool(origin.get("strict_urdf", False)))
    if tuple(robot.joint_names) != tuple(result.joint_names):
        raise ResultFileError(f"{path}: robot {origin['robot_source']!r} now loads the joints "
                              f"{list(robot.joint_names)}, the run has {list(result.joint_names)}")
    return result, robot


def add_view_flags(p: argparse.ArgumentParser, *, replay_command: bool = False) -> None:
    """The viewer options (``ftnn replay``; ``ftnn run`` takes them with ``--html``/``--meshcat``)."""
    if replay_command:
        p.add_argument("run", metavar="RUN.npz", help="a run saved by 'ftnn run --save'")
        p.add_argument("--html", metavar="FILE.html",
                       help="write a standalone animation instead of replaying live "
                            "(open it as FILE.html#t=SECONDS to show one instant)")
    p.add_argument("--fps", type=float, default=30.0,
                   help=f"display rate of the animation [frames/s], at most {MAX_FPS:g} "
                        "(default 30)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="live replay: playback speed (2 = twice real time; default 1)")
    p.add_argument("--keep-open", action="store_true",
                   help="live replay: keep the viewer up after playing, until Ctrl-C")
    p.add_argument("--hold", type=float, default=DEFAULT_HOLD, metavar="SECONDS",
                   help=f"live replay: seconds the viewer stays up after playing (default "
                        f"{DEFAULT_HOLD:g})")
    p.add_argument("--open", action="store_true",
                   help="live replay: open the viewer in a web browser (and wait for it)")


def check_view_flags(args: argparse.Namespace) -> None:
    """Check ``--fps``, ``--speed`` and ``--hold`` before a run (not after it).

    Raises:
        ParameterError: naming the option and its value.

    """
    display_rate(args.fps)
    positive("--speed", args.speed)
    positive("--hold", args.hold, allow_zero=True)


def show(result: SimulationResult, robot: Robot, args: argparse.Namespace, *,
         html: str | None = None, live: bool = False, progress: Progress | None = None) -> None:
    """Export ``result`` to ``html`` and/or replay it live, as the viewer options ask.

    Messages (URL, files written, skipped meshes) go to stderr, so stdout stays the command's.
    """
    if html:
        export = export_html(result, robot, html, fps=args.fps, show_reference=True,
                             progress=progress)
        for line in export.skipped:
            print(f"ftnn: viewer skipped {line}", file=sys.stderr)
        print(f"ftnn: wrote {export.path} ({export.frames} frames at {export.fps:g} fps; open "
              f"{Path(export.path).name}#t=SECONDS for one instant)", file=sys.stderr)
    if live:
        replay(result, robot, speed=args.speed, open_browser=args.open, fps=args.fps,
               show_reference=True, hold=None if args.keep_open else args.hold,
               stream=sys.stderr)


def replay_command(args: argparse.Namespace, progress: Progress | None = None) -> int:
    """``ftnn replay RUN.npz [--html FILE]``: the saved run live, or as an HTML file."""
    from ..io import check_writable

    if args.html:
        check_writable(args.html)
    check_view_flags(args)
    result, robot = load_run(args.run)
    if result.steps < 1:
        raise ResultFileError(f"{args.run}: the run has no step to show")
    show(result, robot, args, html=args.html, live=not args.html, progress=progress)
    return 0
