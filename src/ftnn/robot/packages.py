"""The ROS package search path: where ``package://pkg/...`` and xacro's ``$(find pkg)`` are looked up.

One order for both, so that a description renders and its meshes resolve from the same folders:
the extra folders given (``--package-dir``, ``package_dirs=``), ``ROS_PACKAGE_PATH``,
``AMENT_PREFIX_PATH``/share, the description's parent folders, then example-robot-data's own
lookup. A folder *is* package ``pkg`` when it is named ``pkg`` or its ``package.xml`` says
``<name>pkg</name>`` (ROS packages whose folder has another name, like many in
Robotics Toolbox's data).
"""

from __future__ import annotations

import functools
import os
import re
import urllib.parse
from collections.abc import Iterable
from pathlib import Path

__all__ = ["SEARCH_ORDER", "find_package", "package_roots", "resolve_package_file"]

#: The search order, as messages say it.
SEARCH_ORDER = ("each --package-dir DIR (package_dirs= in Python), ROS_PACKAGE_PATH, "
                "AMENT_PREFIX_PATH/share, the description's parent folders, then "
                "example-robot-data")


def package_roots(description: str | os.PathLike[str],
                  extra: Iterable[str | os.PathLike[str]] | None = None) -> list[Path]:
    """Existing folders that may contain ROS packages, in search order (:data:`SEARCH_ORDER`)."""
    candidates: list[Path] = [Path(p).expanduser() for p in extra or ()]
    for var, suffix in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        candidates += [Path(p) / suffix for p in os.environ.get(var, "").split(os.pathsep) if p]
    candidates += list(Path(description).resolve().parents)
    roots: list[Path] = []
    for c in candidates:
        if c.is_dir() and c not in roots:
            roots.append(c)
    return roots


_NAME = re.compile(rb"<name>\s*([^<\s]+)\s*</name>")


@functools.cache
def _declared_name(folder: Path) -> str | None:
    """The ``<name>`` of ``folder/package.xml``, or None."""
    try:
        found = _NAME.search((folder / "package.xml").read_bytes())
    except OSError:
        return None
    return found.group(1).decode("utf-8", "replace") if found else None


def _erd_package(pkg: str) -> Path | None:
    """The folder of ``pkg`` shipped by example-robot-data (``example-robot-data`` is its robots)."""
    try:
        from example_robot_data.utils import getModelPath
    except ImportError:
        return None
    sub = "robots" if pkg == "example-robot-data" else pkg
    try:
        root = Path(getModelPath(sub)) / sub
    except OSError:
        return None
    return root.resolve() if root.is_dir() else None


def find_package(pkg: str, roots: Iterable[Path]) -> Path | None:
    """The folder of ROS package ``pkg``: the first ``root/pkg`` or ``root`` that is the package
    (by folder name or ``package.xml``), a child of a root whose ``package.xml`` names it, else
    example-robot-data's; None if none.
    """
    roots = list(roots)
    for root in roots:
        if root.name == pkg or _declared_name(root) == pkg:
            return root
        if (root / pkg).is_dir():
            return root / pkg
    for root in roots:  # folders named otherwise than their package
        try:
            children = sorted(c for c in root.iterdir() if c.is_dir())
        except OSError:
            continue
        for child in children:
            if _declared_name(child) == pkg:
                return child
    return _erd_package(pkg)


def resolve_package_file(filename: str, description_dir: Path, roots: list[Path]) -> Path | None:
    """Absolute path of a file a description names (``package://pkg/rest``, ``file://``, a plain
    path relative to ``description_dir``), or None if no such file exists.
    """
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        folder = find_package(pkg, roots)
        found = None if folder is None else folder / urllib.parse.unquote(rest)
    elif filename.startswith("file://"):
        path = Path(urllib.parse.unquote(urllib.parse.urlparse(filename).path or
                                        filename[len("file://"):]))
        found = path if path.is_absolute() else description_dir / path
    elif "://" in filename:  # http://, model://, ...: not read
        return None
    else:
        path = Path(filename).expanduser()
        found = path if path.is_absolute() else description_dir / path
    return found.resolve() if found is not None and found.is_file() else None
