"""Visual geometry from the URDF: mesh files resolved (``package://``, ``file://``, relative paths)
under one policy (:func:`find_mesh`: the robot's folder, the package search path, folders allowed
explicitly; mesh files of a bounded size only), the ``<visual>`` elements whose meshes are missing
or refused dropped and reported; primitives always kept.
"""

from __future__ import annotations

import math
import os
import re
import urllib.parse
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import MeshRefusedWarning, MissingMeshWarning, UrdfError
from ..robot import Robot
from ..validation import strict_keywords

#: Mesh formats the viewer reads, by the file's extension (any case): what meshcat shows from
#: the file (Collada, OBJ, STL) and what Pinocchio's mesh loader turns into triangles.
MESH_SUFFIXES = (".dae", ".stl", ".obj", ".ply", ".off", ".3ds", ".glb", ".gltf")
#: Image formats a Collada mesh may name as textures (embedded in the page with it).
TEXTURE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tga")
#: The largest mesh (or texture) file the viewer reads [bytes]: 32 MiB (example-robot-data's
#: largest mesh has 28 MB). A larger one is refused, its link drawn from the kinematic tree.
MAX_MESH_BYTES = 32 * 2**20
#: The most the viewer reads of the mesh and texture files of one robot [bytes]: 128 MiB
#: (example-robot-data's heaviest robot has 88 MB); the meshes past it are refused.
MAX_SCENE_BYTES = 128 * 2**20
#: Folder names that hold a robot's URDF beside its ``meshes/``: the robot's folder is then the
#: one above (``PKG/urdf/arm.urdf`` naming ``../meshes/base.stl``).
DESCRIPTION_FOLDERS = ("urdf", "robots", "xacro")
#: How far above the URDF's folder a ``package.xml`` makes that folder the robot's.
PACKAGE_DEPTH = 3

#: A ROS package name (``package://NAME/...``): letters, digits, ``_ . + -``, not starting
#: with a dot or a dash, so never ``.`` or ``..``, never a separator.
_PACKAGE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")

#: URDF copies ftnn wrote itself (a replay from the text a run saved) → the folder of the file
#: the text came from: their relative meshes and the policy are taken from there.
_ORIGINS: dict[Path, Path] = {}


def register_copy(copy: Path, origin: Path) -> None:
    """Say that the URDF ``copy`` (a file ftnn wrote) holds the text of a URDF that was in the
    folder ``origin``: its meshes are looked up and confined as if it were there.
    """
    _ORIGINS[Path(copy).resolve()] = Path(origin)


def _inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` is ``folder`` or below it, compared as written (both absolute)."""
    return path == folder or folder in path.parents


def _lexical(path: Path) -> Path:
    """``path`` made absolute with ``.`` and ``..`` removed as written (symlinks are not
    followed: a link in your own tree is yours).
    """
    return Path(os.path.normpath(os.path.abspath(path)))


def robot_folder(urdf_dir: Path) -> Path:
    """The robot's folder tree for a URDF in ``urdf_dir``: the nearest folder at most
    :data:`PACKAGE_DEPTH` levels up holding a ``package.xml`` (the ROS package the URDF is
    in); else the folder above when ``urdf_dir`` is named as in :data:`DESCRIPTION_FOLDERS`;
    else ``urdf_dir`` itself.
    """
    urdf_dir = _lexical(urdf_dir)
    for folder in [urdf_dir, *urdf_dir.parents][:PACKAGE_DEPTH + 1]:
        if (folder / "package.xml").is_file():
            return folder
    if urdf_dir.name.lower() in DESCRIPTION_FOLDERS and urdf_dir.parent != urdf_dir:
        return urdf_dir.parent
    return urdf_dir


def _erd_dirs(sub: str) -> list[Path]:
    """example-robot-data's folder that holds ``sub`` (its own lookup), if installed."""
    try:
        from example_robot_data.utils import getModelPath

        return [_lexical(Path(getModelPath(sub)))]
    except (ImportError, OSError):
        return []


def _erd_lookup(pkg: str, rest: str) -> Path | None:
    """A ``package://pkg/rest`` file shipped by example-robot-data, found by its own lookup
    (``pkg`` a package name and ``rest`` without ``..``: checked before).
    """
    if pkg == "example-robot-data" and rest.startswith("robots/"):
        sub = rest[len("robots/"):]
    else:  # some URDFs name the robot's package directly (package://ur_description/...)
        sub = f"{pkg}/{rest}"
    found = _erd_dirs(sub)
    return found[0] / sub if found else None


def package_roots(robot: Robot, extra: list[str | os.PathLike] | None = None) -> list[Path]:
    """Candidate directories that contain ROS packages, for ``package://pkg/...`` URIs.

    In order: ``extra``, ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``/share, the URDF's ancestor
    directories. Only existing directories. In an ancestor directory only the robot's folder
    (:func:`robot_folder`) or a folder with a ``package.xml`` is a package (:func:`find_mesh`).
    """
    here = _urdf_dir(robot)
    candidates: list[Path] = [*_search_path(extra), here, *here.parents]
    roots: list[Path] = []
    for c in candidates:
        if c.is_dir() and c not in roots:
            roots.append(c)
    return roots


def _search_path(extra: list[str | os.PathLike] | None) -> list[Path]:
    """The package search path: ``extra``, ``ROS_PACKAGE_PATH``, ``AMENT_PREFIX_PATH``/share."""
    found = [_lexical(Path(p).expanduser()) for p in extra or ()]
    for var, suffix in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        found += [_lexical(Path(p) / suffix) for p in os.environ.get(var, "").split(os.pathsep)
                  if p]
    return found


def _urdf_dir(robot: Robot) -> Path:
    """The folder of the robot's URDF, or of the file its text came from (a replay's copy)."""
    path = Path(robot.urdf_path).resolve()
    return _ORIGINS.get(path, path.parent)


@strict_keywords
@dataclass(frozen=True)
class MeshPlaces:
    """Where the viewer looks for a robot's mesh files and where it may read them
    (:func:`mesh_places`; docs/viewer.md, "Mesh files").

    ``urdf_dir``: relative paths are taken from here; ``robot``: the robot's folder tree
    (:func:`robot_folder`), which relative paths may not leave; ``roots``: the package roots in
    lookup order (:func:`package_roots`); ``allowed``: the folders an absolute path or a
    ``file://`` URI may name: the robot's, the package search path, example-robot-data's and
    those allowed explicitly.
    """

    urdf_dir: Path
    robot: Path
    roots: tuple[Path, ...] = ()
    search: tuple[Path, ...] = ()
    allowed: tuple[Path, ...] = ()


def mesh_places(robot: Robot, package_dirs: list[str | os.PathLike] | None = None,
                mesh_dirs: list[str | os.PathLike] | None = None) -> MeshPlaces:
    """The :class:`MeshPlaces` of ``robot``: ``package_dirs`` are extra package roots (``--package-dir``),
    ``mesh_dirs`` extra folders meshes may be read from (``--allow-mesh-path``).
    """
    urdf_dir = _urdf_dir(robot)
    home = robot_folder(urdf_dir)
    search = tuple(_search_path(package_dirs))
    extra = [_lexical(Path(p).expanduser()) for p in mesh_dirs or ()]
    roots = [*search, urdf_dir, *urdf_dir.parents]
    return MeshPlaces(urdf_dir=urdf_dir, robot=home,
                      roots=tuple(dict.fromkeys(r for r in roots if r.is_dir())), search=search,
                      allowed=tuple(dict.fromkeys([home, *search, *extra])))


def _package_candidates(pkg: str, rest: str, places: MeshPlaces) -> list[tuple[Path, Path]]:
    """(file, its package's folder) for ``package://pkg/rest`` in each root, then in
    example-robot-data. In a folder above the URDF, only the robot's folder and a folder with
    a ``package.xml`` are packages (else ``package://home/...`` would read a home folder).
    """
    out: list[tuple[Path, Path]] = []
    for root in places.roots:
        given = root in places.search
        for folder in (root / pkg, *([root] if root.name == pkg else [])):
            if given or folder == places.robot or (folder / "package.xml").is_file():
                out.append((folder / rest, folder))
    sub = rest[len("robots/"):] if pkg == "example-robot-data" and rest.startswith("robots/") \
        else f"{pkg}/{rest}"
    out += [(d / sub, d) for d in _erd_dirs(sub)]
    return out


def find_mesh(filename: str, places: MeshPlaces) -> tuple[Path | None, str]:
    """Where the URDF mesh ``filename`` is, under the viewer's policy (docs/viewer.md):
    ``(path, "")`` for a file the viewer may read, ``(None, "not found")``, or
    ``(None, "refused: why")``.

    ``package://pkg/rest``: ``pkg`` must be a package name and ``rest`` must stay inside it
    (no ``..``); looked up as ``root/pkg/rest`` in each root (and ``A/rest`` for a root ``A``
    named ``pkg``), then in example-robot-data. A relative path (also after ``file://``) is
    taken from the URDF's folder and must stay in the robot's folder tree; an absolute one
    must be in one of ``places.allowed``. The file must have a mesh extension
    (:data:`MESH_SUFFIXES`) and at most :data:`MAX_MESH_BYTES`.
    """
    path, _, why = _locate(filename, places)
    return path, why


def _locate(filename: str, places: MeshPlaces) -> tuple[Path | None, Path | None, str]:
    """:func:`find_mesh` with the folder the file was allowed in (its package, the robot's
    folder, or the allowed folder it is in): ``(path, folder, why)``.
    """
    candidates: list[tuple[Path, Path]] = []
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        rest = urllib.parse.unquote(rest)
        if not _PACKAGE_NAME.fullmatch(pkg):
            return None, None, f"refused: {pkg!r} is not a package name (package://NAME/PATH)"
        if not rest or rest.startswith("/") or ".." in rest.split("/") or "\\" in rest \
                or "\0" in rest:
            return None, None, f"refused: the path {rest!r} leaves package {pkg!r} or is empty"
        candidates = _package_candidates(pkg, rest, places)
    elif "://" in filename and not filename.startswith("file://"):
        return None, None, "not found"  # http://, model://, ...: not read
    else:
        raw = (urllib.parse.unquote(filename[len("file://"):].removeprefix("localhost"))
               if filename.startswith("file://") else filename)
        if "\0" in raw or not raw:
            return None, None, "refused: not a file name"
        path = Path(raw).expanduser()
        if path.is_absolute():
            path = _lexical(path)
            folder = next((d for d in places.allowed if _inside(path, d)), None)
            if folder is None:
                return None, None, (
                    f"refused: {path} is outside the robot's folder {places.robot} and the "
                    "package search path (allow its folder with --allow-mesh-path DIR, "
                    "mesh_dirs= in Python)")
        else:
            path, folder = _lexical(places.urdf_dir / path), places.robot
            if not _inside(path, folder):
                return None, None, (f"refused: {path} is outside the robot's folder {folder} "
                                    "(a relative path may not leave it)")
        candidates = [(path, folder)]
    for c, folder in candidates:
        if not c.exists():
            continue
        why = _file_problem(c, MESH_SUFFIXES, "a mesh file")
        return (None, None, f"refused: {why}") if why else (c.resolve(), folder, "")
    return None, None, "not found"


def _file_problem(path: Path, suffixes: tuple[str, ...], what: str) -> str:
    """Why the viewer will not read ``path`` as ``what`` (a regular file with one of
    ``suffixes``, at most :data:`MAX_MESH_BYTES`), or ''.
    """
    if not path.is_file():
        return f"{path} is not a regular file"
    if path.suffix.lower() not in suffixes or path.resolve().suffix.lower() not in suffixes:
        return f"{path} is not {what} (the viewer reads {', '.join(suffixes)})"  # a link's too
    size = path.stat().st_size
    if size > MAX_MESH_BYTES:
        return (f"{path} has {size / 2**20:.1f} MiB, more than the {MAX_MESH_BYTES / 2**20:g} "
                "MiB a mesh or texture file may have")
    return ""


#: Collada 1.4's namespace, where Pinocchio's viewer looks for a mesh's textures.
_COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


def _textures(dae: Path) -> list[Path]:
    """The image files a Collada mesh names, as Pinocchio's viewer reads and embeds them
    (``library_images``' ``init_from``, relative to the mesh's folder), unresolved.
    """
    try:
        images = ET.parse(dae).find(f"{_COLLADA}library_images")
    except (OSError, ET.ParseError):
        return []  # the mesh loader says what is wrong with it
    if images is None:
        return []
    return [Path(os.path.normpath(p if p.is_absolute() else dae.parent / p))
            for e in images.iter() if "init_from" in e.tag and (e.text or "").strip()
            for p in (Path(str(e.text).strip()),)]


def _unreadable(path: Path, folder: Path, scale: np.ndarray, loader: Any) -> tuple[str, int]:
    """Why the viewer cannot use the mesh ``path`` (found in ``folder``), in one line, or
    ''; with the bytes it and its textures take in the page. The mesh is loaded with
    ``loader`` (the scene's, which keeps it for the geometry: no file is read twice).
    """
    size = path.stat().st_size
    if path.suffix.lower() == ".dae":
        for texture in _textures(path):
            if not _inside(texture, folder):
                return f"its texture {texture} is outside {folder}", size
            if not texture.exists():
                return f"its texture {texture} is not found", size
            why = _file_problem(texture, TEXTURE_SUFFIXES, "an image")
            if why:
                return f"its texture {why}", size
            size += texture.stat().st_size
    try:
        loader.load(str(path), scale)
    except (RuntimeError, ValueError) as exc:  # assimp: "message: Could not load ..." lines
        said = [line.removeprefix("message: ") for line in str(exc).splitlines()
                if line.strip() and not line.startswith(("From file", "in function", "at line",
                                                          "Hint", "message: Could not load"))]
        return f"a mesh loader cannot read it ({'; '.join(said) or 'no reason given'})", size
    return "", size


def _scale(mesh: ET.Element) -> np.ndarray:
    """A ``<mesh>``'s ``scale`` (3,) as Pinocchio reads it (ones if absent or unreadable)."""
    try:
        v = np.array([float(x) for x in (mesh.get("scale") or "1 1 1").split()])
    except ValueError:
        return np.ones(3)
    return v if v.shape == (3,) and np.isfinite(v).all() else np.ones(3)


def resolve_mesh(filename: str, urdf_dir: Path, roots: list[Path]) -> Path | None:
    """Absolute path of a URDF mesh ``filename`` the viewer may read, or None (missing or
    refused: :func:`find_mesh`, with ``urdf_dir``'s robot folder and ``roots`` as the
    package search path).
    """
    urdf_dir = _lexical(urdf_dir)
    roots_t = tuple(_lexical(r) for r in roots)
    home = robot_folder(urdf_dir)
    ancestors = {urdf_dir, *urdf_dir.parents}
    search = tuple(r for r in roots_t if r not in ancestors)
    places = MeshPlaces(urdf_dir=urdf_dir, robot=home, roots=roots_t, search=search,
                        allowed=(home, *search))
    return find_mesh(filename, places)[0]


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
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None,
    mesh_dirs: list[str | os.PathLike] | None = None,
) -> VisualGeometry:
    """What the viewer draws of ``robot.full_model``: the URDF's ``<visual>`` geometry minus the
    meshes that cannot be found (one :class:`~ftnn.errors.MissingMeshWarning` listing them,
    saying once how ``package://`` paths are looked up) or that the mesh policy refuses (:func:`find_mesh`; a
    mesh or texture no loader reads, or past :data:`MAX_SCENE_BYTES`: one
    :class:`~ftnn.errors.MeshRefusedWarning` each, naming the file and why); a link left
    without a visual is drawn by its primitive ``<collision>`` shapes, else from the kinematic
    tree. The links drawn so are every link when no visual is left (the URDF has none, or all
    its meshes are missing), else those that lost their meshes or have mass but no visual (a
    massless link a URDF leaves invisible, like a tool frame, stays so).

    Args:
        robot: A loaded robot (its ``urdf_path`` is parsed again).
        package_dirs: Extra directories containing ROS packages (see :func:`package_roots`).
        mesh_dirs: Extra folders whose meshes may be read wherever they are
            (``--allow-mesh-path``; :func:`mesh_places`).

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
    import coal

    places = mesh_places(robot, package_dirs, mesh_dirs)
    loader = coal.CachedMeshLoader()
    skipped: list[str] = []
    missing: list[tuple[str, str]] = []  # (link, filename): said in one warning
    lost: set[str] = set()
    read: dict[Path, int] = {}  # bytes of each mesh (with its textures) the page embeds
    all_links = list(tree.getroot().iter("link"))
    for link in all_links:
        for visual in list(link.findall("visual")):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found, folder, why = _locate(filename, places) if filename else (None, None,
                                                                              "not found")
            if found is not None and folder is not None and found not in read:
                problem, size = _unreadable(found, folder, _scale(mesh), loader)
                if not problem and sum(read.values()) + size > MAX_SCENE_BYTES:
                    problem = (f"the robot's meshes pass the {MAX_SCENE_BYTES / 2**20:g} MiB "
                               "the viewer reads of one robot")
                if problem:
                    found, why = None, f"refused: {found}: {problem}"
                else:
                    read[found] = size
            if found is None:
                link.remove(visual)
                line = f"link '{link.get('name')}': mesh '{filename}' {why}"
                skipped.append(line)
                lost.add(str(link.get("name")))
                if why == "not found":  # said together, below
                    missing.append((str(link.get("name")), filename))
                else:
                    warnings.warn(f"{path.name}: {line}", MeshRefusedWarning, stacklevel=3)
            else:
                mesh.set("filename", str(found))
    if missing:
        warnings.warn(missing_meshes_line(path.name, missing, places.urdf_dir), MissingMeshWarning,
                      stacklevel=3)
    bare = not any(link.find("visual") is not None for link in all_links)  # what is left
    undrawn = [str(link.get("name")) for link in all_links if link.find("visual") is None
               and (bare or link.get("name") in lost or _inertial(link)[0] > 0)]
    by_name = {str(link.get("name")): link for link in all_links}
    from_collision = [name for name in undrawn if _collision_as_visual(by_name[name])]
    xml = ET.tostring(tree.getroot(), encoding="unicode")
    try:
        geom = pin.buildGeomFromUrdfString(  # every mesh left is an absolute path, loaded
            robot.full_model, xml, pin.GeometryType.VISUAL, package_dirs=[],
            mesh_loader=loader)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build the visual geometry: {exc}") from exc
    from_tree = [n for n in undrawn if n not in from_collision]
    for obj in _tree_objects(robot.full_model, tree.getroot(), from_tree):
        geom.addGeometryObject(obj)
    return VisualGeometry(model=geom, skipped=tuple(skipped), from_collision=tuple(from_collision),
                          from_tree=tuple(from_tree), links=len(all_links))


def visual_model(
    robot: Robot, package_dirs: list[str | os.PathLike] | None = None,
    mesh_dirs: list[str | os.PathLike] | None = None,
) -> tuple[pin.GeometryModel, list[str]]:
    """:func:`scene_geometry`'s ``(model, skipped)``: ``skipped`` has one line per dropped visual,
    ``"link 'X': mesh 'filename' not found"``.
    """
    g = scene_geometry(robot, package_dirs, mesh_dirs)
    return g.model, list(g.skipped)
