"""A saved run shown again: its robot rebuilt from its provenance (:func:`load_run`), then an
HTML export and/or a live replay (:func:`show`), with the viewer options checked up front
(:func:`check_view_options`). ``ftnn replay`` and ``ftnn run --html/--meshcat`` call these.
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import FtnnError, ResultFileError, SavedUrdfWarning
from ..robot import Robot, load_robot
from ..robot.sources import resolve
from ..simulation import SimulationResult
from ..validation import positive
from .meshes import register_copy
from .scene import Progress, display_rate, export_html, replay

#: Seconds the live viewer stays up after playing, unless kept open.
DEFAULT_HOLD = 2.0


def load_run(path: str | os.PathLike,
             robot: str | os.PathLike | None = None) -> tuple[SimulationResult, Robot]:
    """A result saved by ``ftnn run --save`` and its robot, rebuilt as the run loaded it.

    The robot is, in order: ``robot`` (a name or URDF path, loaded with the run's locks: it
    overrides what the run saved), else the run's ``robot_source`` when that file still holds
    the URDF text the run saved, else that saved text (``provenance["urdf_text"]``: the file
    moved, changed or was deleted; a :class:`~ftnn.errors.SavedUrdfWarning` says so), else the
    ``robot_source`` as it loads now (a run saved before the text was).

    Raises:
        ResultFileError: the file is not a saved result, lacks the robot's source (saved by
            an older ftnn or outside a scenario: replay it from Python, ``viz.replay``), or the
            robot loaded has other joints than the run.

    """
    result = SimulationResult.load(path)
    origin = result.provenance
    if robot is None and "robot_source" not in origin:
        raise ResultFileError(f"{path}: the run was saved without its robot's source (an older "
                              "ftnn, or not from a scenario); pass the robot (ftnn replay "
                              "--robot PATH) or replay it from Python: "
                              "ftnn.viz.replay(SimulationResult.load(path), robot)")
    options = {"lock": origin.get("lock", ()),
               "lock_grippers": bool(origin.get("lock_grippers", True)),
               "strict": bool(origin.get("strict_urdf", False)),
               "repair_inertia": bool(origin.get("repair_inertia", False)),
               "inertia_from_geometry": origin.get("inertia_from_geometry"),
               "package_dirs": list(origin.get("package_dirs") or ())}
    if robot is not None:
        source, what = robot, f"robot {os.fspath(robot)!r} (--robot)"
    else:
        source, what = _saved_source(path, origin), f"robot {origin['robot_source']!r}"
    if source == origin.get("robot_source"):  # the file as the run rendered it
        options["xacro_args"] = origin.get("xacro_args") or {}
    loaded = load_robot(source, **options)
    if tuple(loaded.joint_names) != tuple(result.joint_names):
        raise ResultFileError(f"{path}: {what} loads the joints {list(loaded.joint_names)}, "
                              f"the run has {list(result.joint_names)}")
    return result, loaded


#: Folders holding the saved URDF copies of this process's replays (removed at exit).
_COPIES: list[tempfile.TemporaryDirectory[str]] = []


def _saved_source(path: str | os.PathLike, origin: Mapping[str, Any]) -> str | Path:
    """What to load for a run's robot: its ``robot_source`` if that still resolves to the
    URDF text saved in the run (or no text was saved), else a copy of the saved text.
    """
    source = str(origin["robot_source"])
    text = origin.get("urdf_text")
    if text is None:
        return source
    try:
        name, found = resolve(source)
        if _source_text(found, origin) == text:
            return source
        why = f"{found} has changed since the run"
    except (FtnnError, OSError, UnicodeDecodeError) as exc:
        name, why = Path(source).stem, str(exc)
    warnings.warn(f"{path}: {why}; the URDF saved in the run is used (meshes given by a "
                  "path relative to the old file are looked up beside it)", SavedUrdfWarning,
                  stacklevel=3)
    folder = tempfile.TemporaryDirectory(prefix="ftnn-replay-")
    _COPIES.append(folder)
    copy = Path(folder.name) / f"{name}.urdf"
    copy.write_text(text, encoding="utf-8")
    old = Path(source)
    if old.is_absolute():  # its meshes are looked up, and confined, as beside the old file
        register_copy(copy, old.parent)
    return copy


def _source_text(found: Path, origin: Mapping[str, Any]) -> str:
    """The text a run saves of ``found`` now: xacro's output with the run's arguments, else
    the file's own text.
    """
    from ..robot.description import read_description

    described = read_description(found, xacro_args=origin.get("xacro_args") or {},
                                 package_dirs=origin.get("package_dirs") or ())
    return described.rendered or found.read_text(encoding="utf-8")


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
         hold: float | None = DEFAULT_HOLD, progress: Progress | None = None,
         package_dirs: list[str | os.PathLike] | None = None,
         mesh_dirs: list[str | os.PathLike] | None = None) -> None:
    """Export ``result`` to ``html`` and/or replay it ``live`` in meshcat.

    ``fps`` is the display rate [frames/s]; ``speed``, ``open_browser`` and ``hold`` (seconds
    the viewer stays up after playing, None: until Ctrl-C) are the live replay's;
    ``package_dirs`` are extra folders of ROS packages for the meshes, ``mesh_dirs`` folders
    whose meshes may be read wherever they are (docs/viewer.md, "Mesh files"). Messages (URL, files
    written, links drawn without a mesh) go to stderr, so stdout stays the caller's; the missing
    meshes are one :class:`~ftnn.errors.MissingMeshWarning`.
    """
    if html:
        export = export_html(result, robot, html, fps=fps, show_reference=True,
                             progress=progress, package_dirs=package_dirs, mesh_dirs=mesh_dirs)
        note = f"; {export.note}" if export.note else ""
        print(f"ftnn: wrote {export.path} ({export.frames} frames at {export.fps:g} fps; open "
              f"{Path(export.path).name}#t=SECONDS for one instant{note})", file=sys.stderr)
    if live:
        replay(result, robot, speed=speed, open_browser=open_browser, fps=fps,
               show_reference=True, hold=hold, stream=sys.stderr, package_dirs=package_dirs,
               mesh_dirs=mesh_dirs)
