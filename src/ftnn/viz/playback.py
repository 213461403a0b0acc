"""A saved run shown again: its robot rebuilt from its provenance (:func:`load_run`), then an
HTML export and/or a live replay (:func:`show`), with the viewer options checked up front
(:func:`check_view_options`). ``ftnn replay`` and ``ftnn run --html/--meshcat`` call these.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from ..errors import ResultFileError
from ..robot import Robot, load_robot
from ..simulation import SimulationResult
from ..validation import positive
from .scene import Progress, display_rate, export_html, replay

#: Seconds the live viewer stays up after playing, unless kept open.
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
                       strict=bool(origin.get("strict_urdf", False)),
                       repair_inertia=bool(origin.get("repair_inertia", False)))
    if tuple(robot.joint_names) != tuple(result.joint_names):
        raise ResultFileError(f"{path}: robot {origin['robot_source']!r} now loads the joints "
                              f"{list(robot.joint_names)}, the run has {list(result.joint_names)}")
    return result, robot


def check_view_options(fps: float, speed: float, hold: float) -> None:
    """Check the display rate ``fps`` [frames/s], the playback ``speed`` and the ``hold`` [s]
    before a run (not after it).

    Raises:
        ParameterError: naming the option (``--fps``, ``--speed``, ``--hold``) and its value.

    """
    display_rate(fps)
    positive("--speed", speed)
    positive("--hold", hold, allow_zero=True)


def show(result: SimulationResult, robot: Robot, *, html: str | None = None, live: bool = False,
         fps: float = 30.0, speed: float = 1.0, open_browser: bool = False,
         hold: float | None = DEFAULT_HOLD, progress: Progress | None = None) -> None:
    """Export ``result`` to ``html`` and/or replay it ``live`` in meshcat.

    ``fps`` is the display rate [frames/s]; ``speed``, ``open_browser`` and ``hold`` (seconds
    the viewer stays up after playing, None: until Ctrl-C) are the live replay's. Messages (URL,
    files written, skipped meshes) go to stderr, so stdout stays the caller's.
    """
    if html:
        export = export_html(result, robot, html, fps=fps, show_reference=True,
                             progress=progress)
        for line in export.skipped:
            print(f"ftnn: viewer skipped {line}", file=sys.stderr)
        print(f"ftnn: wrote {export.path} ({export.frames} frames at {export.fps:g} fps; open "
              f"{Path(export.path).name}#t=SECONDS for one instant)", file=sys.stderr)
    if live:
        replay(result, robot, speed=speed, open_browser=open_browser, fps=fps,
               show_reference=True, hold=hold, stream=sys.stderr)
