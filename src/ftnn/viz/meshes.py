"""Visual geometry from the URDF: mesh files resolved (``package://``, ``file://``, relative paths),
the ``<visual>`` elements whose meshes are missing dropped and reported; primitives always kept.
"""

from __future__ import annotations

import logging
import os
import urllib.parse
import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin

from ..errors import UrdfError
from ..robot import Robot

log = logging.getLogger(__name__)


def _erd_lookup(pkg: str, rest: str) -> Path | None:
    """A ``package://pkg/rest`` file shipped by example-robot-data, found by its own lookup."""
    if pkg == "example-robot-data" and rest.startswith("robots/"):
        sub = rest[len("robots/"):]
    else:  # some URDFs name the robot's package directly (package://ur_description/...)
        sub = f"{pkg}/{rest}"
    try:
        from example_robot_data.utils import getModelPath

        return (Path(getModelPath(sub)) / sub).resolve()
    except (ImportError, OSError):
        return None


def package_roots(robot: Robot, extra: list[str | os.PathLike] | None = None) -> list[Path]:
    """Candidate directories that contain ROS packages, for ``package://pkg/...`` URIs.

    In order: ``extra``, ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``/share, the URDF's ancestor
    directories (which covers example-robot-data's own URDFs). Only existing directories.
    """
    candidates: list[Path] = [Path(p).expanduser() for p in extra or ()]
    for var, suffix in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        candidates += [Path(p) / suffix for p in os.environ.get(var, "").split(os.pathsep) if p]
    candidates += list(Path(robot.urdf_path).resolve().parents)
    roots: list[Path] = []
    for c in candidates:
        if c.is_dir() and c not in roots:
            roots.append(c)
    return roots


def resolve_mesh(filename: str, urdf_dir: Path, roots: list[Path]) -> Path | None:
    """Absolute path of a URDF mesh ``filename``, or None if no such file exists.

    ``package://pkg/rest`` is looked up as ``root/pkg/rest`` for each root (and as ``A/rest`` for
    a root ``A`` named ``pkg``), then in example-robot-data (``getModelPath``); ``file://`` URIs
    and plain paths are taken relative to the URDF.
    """
    candidates: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        rest = urllib.parse.unquote(rest)
        for root in roots:
            candidates.append(root / pkg / rest)
            if root.name == pkg:
                candidates.append(root / rest)
        erd = _erd_lookup(pkg, rest)
        if erd is not None:
            candidates.append(erd)
    elif filename.startswith("file://"):
        path = Path(urllib.parse.unquote(urllib.parse.urlparse(filename).path or
                                        filename[len("file://"):]))
        candidates.append(path if path.is_absolute() else urdf_dir / path)
    elif "://" in filename:  # http://, model://, ...: not supported
        return None
    else:
        path = Path(filename).expanduser()
        candidates.append(path if path.is_absolute() else urdf_dir / path)
    for c in candidates:
        if c.is_file():
            return c.resolve()
    return None


def visual_model(
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None
) -> tuple[pin.GeometryModel, list[str]]:
    """Visual geometry of ``robot.full_model``, minus the ``<visual>`` elements with missing meshes.

    Args:
        robot: A loaded robot (its ``urdf_path`` is parsed again).
        package_dirs: Extra directories containing ROS packages (see :func:`package_roots`).

    Returns:
        ``(geometry_model, skipped)``: ``skipped`` has one line per dropped visual,
        ``"link 'X': mesh 'filename' not found"``. Primitives (box, cylinder, sphere) are kept.

    Raises:
        UrdfError: the URDF is not readable XML, or Pinocchio cannot build the geometry.

    """
    path = Path(robot.urdf_path)
    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError) as exc:
        raise UrdfError(f"{path}: cannot read the URDF for its visual geometry: {exc}") from exc
    roots = package_roots(robot, package_dirs)
    urdf_dir = path.resolve().parent
    skipped: list[str] = []
    for link in tree.getroot().iter("link"):
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, urdf_dir, roots) if filename else None
            if found is None:
                link.remove(visual)
                skipped.append(f"link '{link.get('name')}': mesh '{filename}' not found")
            else:
                mesh.set("filename", str(found))
    xml = ET.tostring(tree.getroot(), encoding="unicode")
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.full_model, xml, pin.GeometryType.VISUAL, package_dirs=[str(r) for r in roots]
        )
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build the visual geometry: {exc}") from exc
    for line in skipped:
        log.warning("%s: %s", path.name, line)
    return geom, skipped
