"""Where robots come from: bundled URDFs, example-robot-data names, or a path to a URDF file."""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

from ..errors import RobotNotFoundError, UnknownRobotError
from ..validation import did_you_mean


def bundled_robots_dir() -> Path:
    """Directory of the URDFs shipped with ftnn (inside the wheel, or ``robots/`` in a checkout)."""
    here = Path(__file__).resolve().parent.parent
    for candidate in (here / "robots", here.parents[1] / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotNotFoundError(f"bundled robots directory not found next to {here}")


def bundled_robots() -> dict[str, Path]:
    """Bundled robot names mapped to their URDF paths."""
    return {p.stem: p for p in sorted(bundled_robots_dir().glob("*.urdf"))}


def erd_loaders() -> dict[str, Any]:
    """example-robot-data's loaders by robot name (floating-base robots included)."""
    from example_robot_data.robots_loader import ROBOTS

    return dict(ROBOTS)


def example_robot_data_urdf(name: str) -> Path:
    """URDF path of an example-robot-data robot, without loading it (so meshes are not needed)."""
    from example_robot_data.utils import getModelPath

    loader = erd_loaders()[name]
    if not getattr(loader, "urdf_filename", ""):  # e.g. cassie: shipped as SDF only
        sdf = getattr(loader, "sdf_filename", "")
        raise RobotNotFoundError(
            f"example-robot-data ships {name!r} without a URDF"
            + (f" (only {sdf}, an SDF file, which this Pinocchio cannot read: convert it to URDF "
               "or MJCF)" if sdf else ""))
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        root = getModelPath(sub)
    except OSError as exc:
        raise RobotNotFoundError(f"example-robot-data has no file {sub} installed") from exc
    return (Path(root) / sub).resolve()  # getModelPath's root holds "site-packages/../../.."


@functools.cache
def erd_free_flyer_urdfs() -> frozenset[Path]:
    """The URDF files example-robot-data loads with a free-flyer base (resolved paths), so that
    the file given by path is told the same as by name.
    """
    out = set()
    for name, loader in erd_loaders().items():
        if loader.free_flyer:
            try:
                out.add(example_robot_data_urdf(name).resolve())
            except RobotNotFoundError:
                continue
    return frozenset(out)


def available_robots() -> dict[str, list[str]]:
    """Names that :func:`load_robot` accepts, by source (``bundled`` and ``example-robot-data``;
    the robots example-robot-data gives a floating base load with it fixed).
    """
    erd = sorted(erd_loaders())
    return {"bundled": sorted(bundled_robots()), "example-robot-data": erd}


#: The file names taken for a path even when no such file exists (to say it is missing).
DESCRIPTION_SUFFIXES = (".urdf", ".xacro", ".xml", ".mjcf", ".sdf")


def robot_name(path: Path) -> str:
    """The robot's name from its file: the name without ``.urdf``/``.xacro``/``.xml``
    (``wx250.urdf.xacro`` is ``wx250``).
    """
    name = path.name
    for suffix in (".xacro", ".urdf", ".xml", ".mjcf", ".sdf"):
        name = name.removesuffix(suffix)
    return name or path.stem


def resolve(spec: str | os.PathLike[str]) -> tuple[str, Path]:
    """Map a robot spec (bundled name, example-robot-data name or path) to (name, URDF path)."""
    text = os.fspath(spec)
    bundled = bundled_robots()
    if text in bundled:
        return text, bundled[text]
    looks_like_path = (isinstance(spec, os.PathLike) or text.endswith(DESCRIPTION_SUFFIXES)
                       or os.sep in text)
    if not looks_like_path and text in erd_loaders():
        return text, example_robot_data_urdf(text)
    if looks_like_path or os.path.exists(text):
        path = Path(text).expanduser()
        if not path.exists():
            raise RobotNotFoundError(f"URDF file not found: {path}")
        if path.is_dir():
            raise RobotNotFoundError(f"URDF path is a directory, not a file: {path}")
        return robot_name(path), path.resolve()
    names = available_robots()
    raise UnknownRobotError(
        f"unknown robot {text!r}: not a file, and not one of the bundled robots "
        f"{names['bundled']} or example-robot-data robots {names['example-robot-data']}"
        f"{did_you_mean(text, [n for group in names.values() for n in group])}"
    )
