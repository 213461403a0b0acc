"""Visual geometry from the URDF: mesh files resolved (``package://``, ``file://``, relative paths),
the ``<visual>`` elements whose meshes are missing dropped and reported; primitives always kept.
"""

from __future__ import annotations

import math
import os
import urllib.parse
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import MissingMeshWarning, UrdfError
from ..robot import Robot
from ..validation import strict_keywords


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
    directories (which covers example-robot-data's own URDFs). Only existing directories. The
    same path as xacro's ``$(find pkg)`` (:func:`ftnn.robot.packages.package_roots`).
    """
    from ..robot.packages import package_roots as roots_of

    return roots_of(robot.urdf_path, extra)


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


def search_hint(filename: str, urdf_dir: Path) -> str:
    """How a mesh ``filename`` of a URDF in ``urdf_dir`` is looked up, and how to add a folder."""
    if filename.startswith("package://"):
        return ("package:// paths are looked up in each --package-dir DIR (package_dirs= in "
                "Python), ROS_PACKAGE_PATH, AMENT_PREFIX_PATH/share, the URDF's parent folders, "
                "then example-robot-data: add a folder with --package-dir DIR or "
                "ROS_PACKAGE_PATH")
    if "://" in filename and not filename.startswith("file://"):
        return "only package://, file:// and file paths are read"
    if Path(urllib.parse.urlparse(filename).path if "://" in filename else filename).is_absolute():
        return "no such file"
    return f"a relative path is taken from the URDF's folder {urdf_dir}"


def missing_meshes_line(name: str, missing: list[tuple[str, str]], urdf_dir: Path) -> str:
    """The one warning of a robot's missing meshes: each ``(link, filename)``, then how each
    kind of path is looked up, said once.
    """
    hints = list(dict.fromkeys(search_hint(f, urdf_dir) for _, f in missing))
    n = len(missing)
    listed = "; ".join(f"link '{link}': '{f}'" for link, f in missing)
    return (f"{name}: {n} mesh{'es' * (n > 1)} not found, drawn otherwise: {listed} "
            f"({'; '.join(hints)})")


#: Colours (RGBA) of a link drawn from the kinematic tree: its segments, and its joint spheres.
TREE_COLOR = (0.85, 0.5, 0.15, 1.0)
JOINT_COLOR = (0.25, 0.27, 0.32, 1.0)
#: Every other link drawn as a box or sphere (:func:`_tree_objects`) takes this darker orange, so
#: that links stacked at one place (a gantry's carriages) can be told apart.
BODY_COLOR = (0.7, 0.36, 0.08, 1.0)
#: Opacity of a link drawn as a box or sphere: links, joints and capsules inside it stay visible.
BODY_ALPHA = 0.6

#: The URDF primitives a link's ``<collision>`` may hold to be drawn in place of its visual.
_PRIMITIVES = ("box", "cylinder", "sphere")


@strict_keywords
@dataclass(frozen=True)
class VisualGeometry:
    """What the viewer draws of a robot (:func:`scene_geometry`).

    ``model``: the geometry; ``skipped``: one line per ``<visual>`` dropped for a missing mesh;
    ``from_collision``: links drawn by their primitive ``<collision>`` shapes instead;
    ``from_tree``: links drawn from the kinematic tree (a sphere at the link's origin, a capsule to
    each child joint, or to the centre of mass of a last link); ``links``: the URDF's link count.
    """

    model: pin.GeometryModel
    skipped: tuple[str, ...] = ()
    from_collision: tuple[str, ...] = ()
    from_tree: tuple[str, ...] = ()
    links: int = 0

    def note(self) -> str:
        """One line for a caption: how many links had no mesh and how they are drawn ('' if none)."""
        n = len(self.from_collision) + len(self.from_tree)
        if n == 0:
            return ""
        k = len(self.from_collision)
        by = f" ({k} of them by {'its' if k == 1 else 'their'} collision shapes)" if k else ""
        return (f"drawn from the kinematic tree: {n} of {self.links} link{'s' * (self.links != 1)} "
                f"had no mesh{by}")


def _vec(text: str | None) -> np.ndarray:
    """A URDF ``xyz`` attribute as a vector (zeros if absent or unreadable)."""
    try:
        v = np.array([float(x) for x in (text or "").split()])
    except ValueError:
        return np.zeros(3)
    return v if v.shape == (3,) and np.isfinite(v).all() else np.zeros(3)


def _inertial(link: ET.Element) -> tuple[float, pin.SE3, np.ndarray]:
    """A link's ``<inertial>``: mass [kg], the placement of its frame in the link frame, and its
    rotational inertia (3, 3) [kg·m²] about the centre of mass (zeros where absent).
    """
    origin = link.find("inertial/origin")
    xyz = _vec(origin.get("xyz") if origin is not None else None)
    rpy = _vec(origin.get("rpy") if origin is not None else None)
    mass_el, tensor = link.find("inertial/mass"), link.find("inertial/inertia")
    try:
        mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
        c = {k: float(tensor.get(k, "0")) if tensor is not None else 0.0
             for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
    except ValueError:
        return 0.0, pin.SE3.Identity(), np.zeros((3, 3))
    inertia = np.array([[c["ixx"], c["ixy"], c["ixz"]], [c["ixy"], c["iyy"], c["iyz"]],
                        [c["ixz"], c["iyz"], c["izz"]]])
    if not (math.isfinite(mass) and np.isfinite(inertia).all()):
        return 0.0, pin.SE3.Identity(), np.zeros((3, 3))
    return mass, pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz), inertia


def inertia_box(mass: float, inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The uniform box of ``mass`` [kg] whose rotational inertia about its centre is ``inertia``
    (3, 3) [kg·m²]: its side lengths (3,) [m] along the columns of a rotation (3, 3), the tensor's
    principal axes; None for no mass or no positive side.

    A box of sides a, b, c has principal moments m(b² + c²)/12, ...; so
    a² = 6 (I₂ + I₃ − I₁)/m, and likewise for b, c (a negative square, off the triangle
    inequality, is read as 0).
    """
    if mass <= 0:
        return None
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    sides = np.sqrt(np.clip(6.0 / mass * (moments.sum() - 2 * moments), 0.0, None))
    if not np.isfinite(sides).all() or sides.max() <= 0:
        return None
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    return sides, axes


def _tree_objects(model: pin.Model, root: ET.Element, links: list[str]) -> list[pin.GeometryObject]:
    """Spheres, capsules and boxes drawing ``links`` from the kinematic tree of ``model`` (the full
    model the URDF ``root`` built): each in its link's parent-joint frame.

    A link is a sphere at its origin and a capsule to each child link's origin (a last link: to its
    centre of mass), one radius for all: 6 % of the median capsule (4 mm to 4 cm), at least 2 cm
    when fewer than half the links have a capsule of some length. A link all of whose capsules
    have zero length (its children's joints at its own origin, as on a cart-pole or a gantry) is
    drawn instead by the box of its mass and inertia (:func:`inertia_box`, no side thinner than a
    capsule) at its centre of mass, or a sphere there twice a joint's if that box has no size (a
    massless link keeps its joint sphere only).
    """
    import coal  # type: ignore[import-untyped]

    children: dict[str, list[str]] = {}
    for element in root.iter("joint"):
        up, down = element.find("parent"), element.find("child")
        if up is not None and down is not None:
            children.setdefault(up.get("link", ""), []).append(down.get("link", ""))
    inertials = {str(link.get("name")): _inertial(link) for link in root.iter("link")}
    segments: list[tuple[str, int, int, np.ndarray, np.ndarray | None]] = []  # None: sphere
    for name in links:
        if not model.existBodyName(name):
            continue
        fid = model.getBodyId(name)
        frame = model.frames[fid]
        start = frame.placement.translation
        points = [_origin_in(model, frame.parentJoint, c) for c in children.get(name, [])
                  if model.existBodyName(c)]
        if not points and name in inertials:  # a last link: towards its centre of mass
            points = [frame.placement.act(inertials[name][1].translation)]
        segments += [(name, frame.parentJoint, fid, start, end) for end in points]
        segments.append((name, frame.parentJoint, fid, start, None))  # its joint sphere
    lengths = [0.0 if b is None else float(np.linalg.norm(b - a)) for *_, a, b in segments]
    real = [x for x in lengths if x > 1e-6]
    radius = float(np.clip(0.06 * np.median(real), 0.004, 0.04)) if real else 0.02
    if 2 * len(real) < len(links):  # mostly links without length (a gantry): their joints seen
        radius = max(radius, 0.02)
    out: list[pin.GeometryObject] = []
    drawn: set[str] = set()  # links with a capsule of some length
    for k, ((name, parent, fid, a, b), length) in enumerate(zip(segments, lengths, strict=True)):
        if b is None:
            shape, place, color = coal.Sphere(1.5 * radius), pin.SE3(np.eye(3), a), JOINT_COLOR
        elif length > 1e-6:
            rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), (b - a) / length)
            shape, color = coal.Capsule(radius, length), TREE_COLOR
            place = pin.SE3(rot.matrix(), (a + b) / 2)
            drawn.add(name)
        else:
            continue
        obj = pin.GeometryObject(f"{name}_tree_{k}", parent, fid, place, shape)
        obj.meshColor = np.array(color)
        out.append(obj)
    for k, name in enumerate(n for n in links if model.existBodyName(n) and n not in drawn):
        fid = model.getBodyId(name)
        frame = model.frames[fid]
        mass, com, inertia = inertials.get(name, (0.0, pin.SE3.Identity(), np.zeros((3, 3))))
        box = inertia_box(mass, inertia)
        if mass <= 0:  # a frame: its joint sphere says where it is
            continue
        if box is None:
            shape, rot = coal.Sphere(3 * radius), np.eye(3)
        else:
            sides, axes = box
            shape, rot = coal.Box(*np.maximum(sides, 2 * radius)), axes
        place = frame.placement * com * pin.SE3(rot, np.zeros(3))
        obj = pin.GeometryObject(f"{name}_body", frame.parentJoint, fid, place, shape)
        color = TREE_COLOR if k % 2 == 0 else BODY_COLOR
        obj.meshColor = np.array([*color[:3], BODY_ALPHA])  # what it holds shows through
        out.append(obj)
    return out


def _origin_in(model: pin.Model, joint: int, link: str) -> np.ndarray:
    """The origin of ``link`` in the frame of ``joint``, its parent link's joint: its body frame's
    placement when a fixed joint attaches it, else its own joint's placement.
    """
    frame = model.frames[model.getBodyId(link)]
    if frame.parentJoint == joint:
        return np.array(frame.placement.translation)
    return np.array(model.jointPlacements[frame.parentJoint].translation)


def _collision_as_visual(link: ET.Element) -> bool:
    """Give ``link`` (no ``<visual>`` left) its ``<collision>`` shapes as visuals, if they are all
    primitives; returns whether it did.
    """
    shapes = link.findall("collision")
    if not shapes or not all(c.find("geometry") is not None and len(c.find("geometry")) == 1  # type: ignore[arg-type]
                             and c.find("geometry")[0].tag in _PRIMITIVES  # type: ignore[index]
                             for c in shapes):
        return False
    for c in shapes:
        visual = ET.SubElement(link, "visual")
        visual.extend(list(c))
    return True


def scene_geometry(
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None
) -> VisualGeometry:
    """What the viewer draws of ``robot.full_model``: the URDF's ``<visual>`` geometry minus the
    meshes that cannot be found (one :class:`~ftnn.errors.MissingMeshWarning` each, saying how
    ``package://`` paths are looked up); a link left without a visual is drawn by its primitive
    ``<collision>`` shapes, else from the kinematic tree. The links drawn so are every link when
    no visual is left (the URDF has none, or all its meshes are missing), else those that lost
    their meshes or have mass but no visual (a massless link a URDF leaves invisible, like a tool
    frame, stays so).

    Args:
        robot: A loaded robot (its ``urdf_path`` is parsed again).
        package_dirs: Extra directories containing ROS packages (see :func:`package_roots`).

    Raises:
        UrdfError: the URDF is not readable XML, or Pinocchio cannot build the geometry.

    """
    if robot.report.source_format == "mjcf":  # its geoms, by Pinocchio's MJCF reader
        from .mjcf_geometry import mjcf_geometry

        geom, bodies = mjcf_geometry(robot)
        return VisualGeometry(model=geom, links=bodies)
    path = Path(robot.urdf_path)
    try:  # the text the model was built from (xacro rendered, inertials added)
        tree: ET.ElementTree[ET.Element] = ET.ElementTree(ET.fromstring(robot.urdf_text))
    except (OSError, ET.ParseError) as exc:
        raise UrdfError(f"{path}: cannot read the URDF for its visual geometry: {exc}") from exc
    roots = package_roots(robot, package_dirs)
    urdf_dir = path.resolve().parent
    skipped: list[str] = []
    missing: list[tuple[str, str]] = []  # (link, filename): said in one warning
    lost: set[str] = set()
    all_links = list(tree.getroot().iter("link"))
    for link in all_links:
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, urdf_dir, roots) if filename else None
            if found is None:
                link.remove(visual)
                line = f"link '{link.get('name')}': mesh '{filename}' not found"
                skipped.append(line)
                missing.append((str(link.get("name")), filename))
                lost.add(str(link.get("name")))
            else:
                mesh.set("filename", str(found))
    if missing:
        warnings.warn(missing_meshes_line(path.name, missing, urdf_dir), MissingMeshWarning,
                      stacklevel=3)
    bare = not any(link.find("visual") is not None for link in all_links)  # what is left
    undrawn = [str(link.get("name")) for link in all_links if link.find("visual") is None
               and (bare or link.get("name") in lost or _inertial(link)[0] > 0)]
    by_name = {str(link.get("name")): link for link in all_links}
    from_collision = [name for name in undrawn if _collision_as_visual(by_name[name])]
    xml = ET.tostring(tree.getroot(), encoding="unicode")
    try:
        geom = pin.buildGeomFromUrdfString(
            robot.full_model, xml, pin.GeometryType.VISUAL, package_dirs=[str(r) for r in roots]
        )
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build the visual geometry: {exc}") from exc
    from_tree = [n for n in undrawn if n not in from_collision]
    for obj in _tree_objects(robot.full_model, tree.getroot(), from_tree):
        geom.addGeometryObject(obj)
    return VisualGeometry(model=geom, skipped=tuple(skipped), from_collision=tuple(from_collision),
                          from_tree=tuple(from_tree), links=len(all_links))


def visual_model(
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None
) -> tuple[pin.GeometryModel, list[str]]:
    """:func:`scene_geometry`'s ``(model, skipped)``: ``skipped`` has one line per dropped visual,
    ``"link 'X': mesh 'filename' not found"``.
    """
    g = scene_geometry(robot, package_dirs)
    return g.model, list(g.skipped)
