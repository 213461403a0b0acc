"""Static checks of a URDF file: XML, kinematic tree, joints and inertial values.

Pinocchio 4.1 accepts many broken URDFs silently (NaN inertias, massless moving links, missing
limits) and reports real parse errors only as "does not contain a valid URDF model" with the reason
on C++ stderr. :func:`inspect_urdf` parses the file itself (stdlib ``xml.etree``), checks every
link and joint, and raises one :class:`~ftnn.errors.UrdfError` listing *every* refused item (each
naming the link or joint, the attribute and the offending value; ``.defects`` holds them apart).
Small inertial defects are not refused but planned as repairs (:mod:`ftnn.robot.repair`), unless
``strict=True``.

Policies adopted so that real robots (example-robot-data) pass:

* ``mass="0"`` with an all-zero inertia tensor is a *massless frame link* (Panda
  ``panda_link8``/``panda_hand_tcp``, UR ``ee_link``/``base``/``tool0``, Kinova ``base``);
  ``mass="0"`` with a non-zero tensor is repaired to that (strict: refused). Negative mass is
  refused. A moving joint that only carries massless links is caught by
  :func:`~ftnn.robot.mass_matrix.check_mass_matrix`.
* The rotational inertia must be physically realisable: triangle inequality on its principal
  moments (which implies positive semi-definiteness), up to :data:`INERTIA_RTOL` of the largest
  moment unchanged, up to :data:`INERTIA_REPAIR_RTOL` repaired. Point masses (all-zero tensor,
  e.g. Talos ``wrist_left_ft_link``) and thin rods (one zero moment) are legal rigid bodies.
* A tensor beyond the repair tolerance on a link *fixed to the world* (joined to the root link
  by fixed joints only: go1's ``base``, TIAGo's antenna links) is not refused: ftnn fixes the
  root to the world, so the tensor never enters the dynamics. It is left as in the file and
  listed as not checked (``UrdfInfo.unchecked``); ``strict`` refuses it as before. A link behind a
  *locked* joint is still checked: locking is a choice of the run, the file's tensor stays wrong.
* Axes and ``<limit>`` are only checked on moving joints; fixed joints often carry dummy
  ``axis="0 0 0"`` or limits (Kinova, Talos), which the URDF spec says are ignored.
* ``lower == upper`` is accepted (the double pendulum ships ``lower="0" upper="0"``), and so
  is a ``<limit>`` without ``lower`` and ``upper`` (the URDF default is 0 for both): either is a
  range of zero width, read as no range (:func:`ftnn.robot.limits.joint_limits`) and said in
  the load report. A revolute or prismatic joint without ``<limit>`` is refused (the URDF
  parser refuses it) with the element to add.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import cast
from xml.parsers.expat import ErrorString

import numpy as np

from ..errors import RobotNotFoundError, UrdfError
from ..io.files import has_dtd
from ..validation import did_you_mean, path_kind, shown, strict_keywords
from .repair import (
    INERTIA_REPAIR_RTOL,
    INERTIA_RTOL,
    Repair,
    inertia_violation,
    nearest_physical_inertia,
    percent,
    project_moments,
)

__all__ = [
    "INERTIA_REPAIR_RTOL",
    "INERTIA_RTOL",
    "JointInfo",
    "MOVING_JOINT_TYPES",
    "REFUSED_JOINT_TYPES",
    "UrdfInfo",
    "VALID_JOINT_TYPES",
    "inspect_urdf",
    "parse_urdf",
]

#: The joint types ftnn takes (a URDF's ``floating`` and ``planar`` joints are refused).
VALID_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
#: URDF joint types that ftnn refuses: a joint that floats or slides in a plane has no single
#: actuator (the robot's root is always fixed to the world, :mod:`ftnn.robot.base`).
REFUSED_JOINT_TYPES = ("floating", "planar")
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types of URDF extensions (PyBullet's humanoid) with three rotational coordinates.
_BALL_JOINT_TYPES = ("spherical", "ball")
#: The attributes of the joint elements whose values ftnn reads (a close miss of a missing one
#: is a typo: ``uper`` for ``upper``).
_JOINT_ATTRIBUTES = {
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
    "mimic": ("joint", "multiplier", "offset"),
    "axis": ("xyz",),
    "origin": ("xyz", "rpy"),
    "parent": ("link",),
    "child": ("link",),
}
#: The child element of ``<link>`` whose misspelling changes the dynamics (a link without
#: ``<inertial>`` is massless); a misspelt ``<visual>`` or ``<collision>`` only changes a drawing.
_LINK_TAGS = ("inertial",)
#: The child elements of ``<joint>`` in the URDF spec.
_JOINT_TAGS = ("origin", "parent", "child", "axis", "calibration", "dynamics", "limit", "mimic",
               "safety_controller")
#: An element in xacro's namespace, under any of its spellings (``www.`` or not).
_XACRO_NS = re.compile(r"^\{https?://(?:www\.)?(?:ros\.org/wiki|wiki\.ros\.org)/xacro/?\}")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


class _Defect(Exception):
    """One refused item (internal: collected, then raised together as a UrdfError)."""


@strict_keywords
@dataclass(frozen=True)
class JointInfo:
    """One ``<joint>`` of a URDF.

    ``axis`` is ``None`` for fixed joints (URDF default ``(1, 0, 0)`` otherwise);
    ``lower``/``upper`` are ``None`` unless the joint is revolute or prismatic (continuous limits
    are ignored, as in the URDF spec); ``effort`` [N·m or N] / ``velocity`` [rad/s or m/s] are
    ``None`` when absent or on non-moving joints; ``mimic`` is the name of the mimicked joint.
    """

    name: str
    type: str
    parent: str
    child: str
    mimic: str | None
    axis: tuple[float, float, float] | None
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None

    @property
    def is_moving(self) -> bool:
        """True for revolute, continuous and prismatic joints."""
        return self.type in MOVING_JOINT_TYPES


@strict_keywords
@dataclass(frozen=True)
class UrdfInfo:
    """Summary of a URDF that passed :func:`inspect_urdf` (links and joints in file order).

    Attributes:
        path: The file.
        robot_name: ``<robot name>``.
        root_link: The link with no parent joint.
        links: Link names.
        joints: The joints.
        masses: ``(link, mass [kg])`` for each link with an ``<inertial>``.
        meshes: ``(link, filename)`` for each ``<visual>`` mesh, as written in the file.
        repairs: What the default policy changes (empty under ``strict``).
        unchecked: ``(link, what is wrong)`` for each link fixed to the world (joined to the
            root link by fixed joints only) whose rotational inertia would be refused on a
            moving link: its tensor never enters the dynamics, so it is left as in the file
            and said, not refused (under ``strict`` it is refused; empty then).

    """

    path: Path
    robot_name: str
    root_link: str
    links: tuple[str, ...]
    joints: tuple[JointInfo, ...]
    masses: tuple[tuple[str, float], ...] = ()
    meshes: tuple[tuple[str, str], ...] = ()
    repairs: tuple[Repair, ...] = ()
    unchecked: tuple[tuple[str, str], ...] = ()

    @functools.cached_property
    def _parent_joint(self) -> dict[str, JointInfo]:
        return {j.child: j for j in self.joints}

    @property
    def moving_joints(self) -> tuple[JointInfo, ...]:
        """Independent (actuated) degrees of freedom: moving joints without ``<mimic>``."""
        return tuple(j for j in self.joints if j.is_moving and j.mimic is None)

    @property
    def mimic_joints(self) -> tuple[JointInfo, ...]:
        """Moving joints that follow another joint through ``<mimic>``."""
        return tuple(j for j in self.joints if j.is_moving and j.mimic is not None)

    def joint(self, name: str) -> JointInfo:
        """Return the joint called ``name`` (``KeyError`` if absent)."""
        return self._by_name[name]

    @functools.cached_property
    def _by_name(self) -> dict[str, JointInfo]:
        return {j.name: j for j in self.joints}

    def carrier(self, link: str) -> str | None:
        """The moving joint whose body carries ``link`` (through fixed joints), None for the world."""
        parent_joint = self._parent_joint
        while link in parent_joint:
            j = parent_joint[link]
            if j.is_moving:
                return j.name
            link = j.parent
        return None


def _check_origin(origin: ET.Element | None, where: str, defects: list[str]) -> None:
    """Append a defect for each of ``origin``'s ``xyz``/``rpy`` that is not three numbers."""
    if origin is None:
        return
    for attr in ("xyz", "rpy"):
        try:
            _floats(origin.get(attr), 3, where, attr)
        except _Defect as d:
            defects.append(str(d))

#: A number as the URDF parser (urdfdom: a classic-locale stream read that must reach the end of
#: the text) reads it, restricted to forms Python's ``float`` reads to the same double: ASCII
#: digits, one optional point, an optional exponent. Python's ``float`` alone also takes
#: surrounding spaces, ``_`` separators, non-ASCII digits, ``inf``/``nan``: urdfdom refuses
#: those and drops the element.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


def _number(piece: str) -> float | None:
    """``piece`` read as urdfdom reads one number (leading spaces skipped), or None."""
    piece = piece.lstrip(" ")
    return float(piece) if _NUMBER.fullmatch(piece) else None


def _python_reads(piece: str) -> bool:
    """True if Python's ``float`` reads ``piece`` as a finite number."""
    try:
        return math.isfinite(float(piece))
    except ValueError:
        return False


def _check_single(el: ET.Element, tags: tuple[str, ...], where: str, defects: list[str]) -> None:
    """A defect for each of ``tags`` given more than once in ``el`` (the URDF parser reads the
    first and ignores the others: the file would say two things).
    """
    for tag in tags:
        n = len(el.findall(tag))
        if n > 1:
            defects.append(f"{where}: {n} <{tag}> elements; give one")


def _floats(text: str | None, n: int, where: str, attr: str) -> tuple[float, ...] | None:
    """Parse ``n`` finite floats from ``text`` (``None`` -> ``None``), else raise ``_Defect``.

    A scalar (``n == 1``) is one number; a vector is split on spaces only, empty pieces skipped,
    as urdfdom splits it. Each number must be read identically by urdfdom and by Python
    (:data:`_NUMBER`), else it is refused here rather than dropped by the model's parser.
    """
    if text is None:
        return None
    pieces = [text] if n == 1 else [p for p in text.split(" ") if p]
    read = [_number(p) for p in pieces]
    vals = tuple(v for v in read if v is not None)
    if len(vals) == n and len(read) == n and all(math.isfinite(v) for v in vals):
        return vals
    odd = [p for p, v in zip(pieces, read, strict=True) if v is None and _python_reads(p)]
    why = ""
    if odd:  # the dangerous case: a number to Python, not to the model's parser
        why = (f" (the URDF parser does not read {odd[0]!r} as a number: use ASCII digits, "
               "an optional '.', an optional exponent, no other characters)")
    raise _Defect(
        f"{where}: {attr}={text!r} must be "
        + ("a finite number" if n == 1 else f"{n} finite numbers separated by spaces") + why
    )


def _float(text: str | None, where: str, attr: str) -> float | None:
    vals = _floats(text, 1, where, attr)
    return None if vals is None else vals[0]


def _refuse(path: Path, defects: list[str]) -> UrdfError:
    if len(defects) == 1:
        return UrdfError(f"{path}: {defects[0]}", [f"{path}: {defects[0]}"])
    return UrdfError(f"{path}: {len(defects)} defects: " + "; ".join(defects),
                     [f"{path}: {d}" for d in defects])


#: Encodings the URDF parser (TinyXML2, which reads UTF-8 only) and ``xml.etree`` read alike.
_ENCODINGS = ("utf-8", "utf8", "us-ascii", "ascii")
_DECLARED_ENCODING = re.compile(rb"""\A\s*<\?xml[^>]*?encoding\s*=\s*["']([^"']*)["']""")
_COMMENT = re.compile(r"<!--.*?-->|<!\[CDATA\[.*?\]\]>", re.DOTALL)
#: An attribute value holding a raw tab or line break: XML parsers like ``xml.etree`` turn
#: them into spaces, TinyXML2 keeps them (and urdfdom then refuses the number).
_RAW_SPACE = re.compile(r"""=\s*(?:"[^"<]*[\t\r\n][^"<]*"|'[^'<]*[\t\r\n][^'<]*')""")


def _same_text(path: Path, data: bytes) -> None:
    """Refuse what ``xml.etree`` and the URDF parser would read differently: an encoding other
    than UTF-8, a DTD (its entities are expanded by one and not by the other), raw tabs or line
    breaks inside attribute values.
    """
    if data.startswith((b"\xff\xfe", b"\xfe\xff", b"\x00\x00\xfe\xff")):
        raise UrdfError(f"{path}: the file is UTF-16 or UTF-32; the URDF parser reads UTF-8 only")
    declared = _DECLARED_ENCODING.match(data)
    if declared and declared.group(1).decode("ascii", "replace").lower() not in _ENCODINGS:
        raise UrdfError(f"{path}: encoding {declared.group(1).decode('ascii', 'replace')!r} "
                        "declared; the URDF parser reads UTF-8 only: convert the file to UTF-8")
    nul = data.find(b"\x00")
    if nul >= 0:  # XML has no NUL character: PyBullet's humanoid.urdf ends with one
        line = data[:nul].count(b"\n") + 1
        trailing = not data[nul:].strip(b"\x00 \t\r\n")
        raise UrdfError(f"{path}: a NUL byte at line {line} (byte {nul}"
                        f"{', after the last element' if trailing else ''}); XML cannot hold "
                        "one: remove it (e.g. tr -d '\\000' < in.urdf > out.urdf)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise UrdfError(f"{path}: not valid UTF-8 at line {line} (byte {exc.start}); the URDF "
                        "parser reads UTF-8 only") from None
    dtd = has_dtd(data)
    if dtd:
        raise UrdfError(f"{path}: the file has a <!DOCTYPE> (DTD); DTDs and their entities are "
                        "not supported (the URDF parser does not expand them): remove it")
    if dtd is None:
        return  # malformed: ET says where, below
    bare = _COMMENT.sub(lambda m: "\n" * m.group().count("\n"), text)
    raw = _RAW_SPACE.search(bare)
    if raw:
        line = bare[:raw.start()].count("\n") + 1
        raise UrdfError(f"{path}: line {line}: an attribute value holds a tab or line break "
                        f"({raw.group()[:60]!r}); the URDF parser reads it differently: use "
                        "single spaces")


#: Largest URDF file read [bytes]: a file of 20,000 links takes about 0.6 MiB (and Pinocchio 7.4 s to
#: build).
MAX_URDF_BYTES = 64 * 2**20


def read_description_bytes(path: Path) -> bytes:
    """The bytes of a description file, refusing what is not a regular file or is over
    :data:`MAX_URDF_BYTES`, unread.

    Raises:
        RobotNotFoundError: ``path`` is missing or not a regular file.
        UrdfError: the file is too large or cannot be read.

    """
    kind = path_kind(path)
    if kind == "missing":
        raise RobotNotFoundError(f"{path}: URDF file not found")
    if kind != "a file":
        raise RobotNotFoundError(f"{path}: is {kind}, not a URDF file")
    size = path.stat().st_size
    if size > MAX_URDF_BYTES:
        raise UrdfError(f"{path}: the file is {size / 2**20:,.0f} MiB, more than the "
                        f"{MAX_URDF_BYTES // 2**20} MiB a URDF may be (docs/urdf.md)")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise UrdfError(f"{path}: cannot be read: {exc.strerror or exc}") from None


def parse_urdf(path: str | Path, data: bytes | None = None) -> ET.Element:
    """Read a URDF file's XML root, refusing non-files, malformed XML, non-URDF and xacro, and
    any text the URDF parser would read differently (:func:`_same_text`).

    ``data`` is the text to read in place of the file's (a rendered xacro, inertials added:
    :mod:`ftnn.robot.description`); ``path`` then only names it in messages.

    Raises:
        RobotNotFoundError: ``path`` does not exist or is not a file.
        UrdfError: malformed XML (line and column), root not ``<robot>``, unprocessed xacro,
            not UTF-8, a DTD, raw tabs or line breaks in attribute values.

    """
    path = Path(path)
    if data is None:
        data = read_description_bytes(path)
    elif len(data) > MAX_URDF_BYTES:  # a rendered xacro is held to the same size
        raise UrdfError(f"{path}: the URDF it renders to is {len(data) / 2**20:,.0f} MiB, more "
                        f"than the {MAX_URDF_BYTES // 2**20} MiB a URDF may be (docs/urdf.md)")
    _same_text(path, data)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        line, col = e.position
        raise UrdfError(
            f"{path}: malformed XML at line {line}, column {col + 1}: {ErrorString(e.code)}"
        ) from None
    if root.tag != "robot":
        raise UrdfError(f"{path}: not a URDF: root element is <{root.tag}>, expected <robot>")
    xacro = [el.tag for el in root.iter() if _XACRO_NS.match(el.tag)]
    if xacro:
        raise UrdfError(f"{path}: an unprocessed xacro file ({xacro[0].split('}')[1]} in the "
                        f"xacro namespace {xacro[0].split('}')[0][1:]}): load it with "
                        "ftnn.load_robot or ftnn run --robot, which render it with xacro")
    return root


def inspect_urdf(path: str | Path, *, strict: bool = False,
                 repair_inertia: bool = False, data: bytes | None = None) -> UrdfInfo:
    """Parse and validate a URDF file, returning its :class:`UrdfInfo` (with planned repairs).

    Args:
        path: The URDF file.
        strict: Refuse the defects the default policy repairs (mass 0 with inertia, small
            inertia violations) instead of planning their repair.
        repair_inertia: Plan the repair of *every* non-physical rotational inertia (nearest
            physical tensor), not only those within :data:`INERTIA_REPAIR_RTOL`.
        data: The text to check in place of the file's (:func:`parse_urdf`).

    Raises:
        RobotNotFoundError: ``path`` does not exist or is not a file.
        UrdfError: malformed XML, not a URDF, broken kinematic tree, invalid joints (type, limits,
            axis, mimic), floating/planar joints, or unphysical inertial values. The message
            starts with the path and lists every refused item, each naming the link or joint,
            the attribute and the value.

    """
    path = Path(path)
    root = parse_urdf(path, data)
    defects: list[str] = []
    links: list[str] = []
    masses: list[tuple[str, float]] = []
    meshes: list[tuple[str, str]] = []
    pending: list[Repair] = []  # their carrier joint is known once the tree is
    deferred: list[tuple[str, int, str]] = []  # (link, index in defects, problem): unless fixed
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            defects.append("a <link> has no name attribute")
            continue
        if name in links:
            defects.append(f"duplicate link name '{name}'")
            continue
        links.append(name)
        _check_single(link, ("inertial",), f"link '{name}'", defects)
        defects += _element_typos(link, _LINK_TAGS, f"link '{name}'")
        for inertial in link.findall("inertial"):
            _check_single(inertial, ("origin", "mass", "inertia"), f"link '{name}': <inertial>",
                          defects)
        mass, planned = _check_inertial(path, link, f"link '{name}'", strict, defects,
                                        repair_inertia, None if strict else deferred)
        if mass is not None:
            masses.append((name, mass))
        if planned is not None:
            pending.append(planned)
        for mesh in link.findall("visual/geometry/mesh"):
            meshes.append((name, mesh.get("filename", "")))
            defects += _mesh_name_defects(meshes[-1][1], f"link '{name}'")
    if not links and not defects:
        defects.append("no <link> elements")

    joints: list[JointInfo] = []
    complete = True
    for el in root.findall("joint"):
        j = _parse_joint(el, defects)
        if j is None:
            complete = False
        else:
            joints.append(j)
    n_before_tree = len(defects)
    if complete and links:
        _check_tree(links, joints, defects)
    tree = UrdfInfo(path, "", "", tuple(links), tuple(joints))
    tree_ok = complete and bool(links) and len(defects) == n_before_tree  # carrier() terminates
    world = [d for d in deferred if tree_ok and tree.carrier(d[0]) is None]
    for _, index, _ in reversed(world):  # appended in order: the indices descend
        del defects[index]  # fixed to the world: not a defect (said in the report)
    unchecked = [(lk, problem) for lk, _, problem in world]
    names = [j.name for j in joints]
    for j in joints:
        if j.mimic is not None and j.mimic not in names:
            defects.append(f"joint '{j.name}': <mimic joint='{j.mimic}'> refers to a missing joint")
        if j.mimic == j.name:
            defects.append(f"joint '{j.name}': mimics itself")
    defects += _mimic_cycles(joints)
    if defects:
        raise _refuse(path, defects)
    children = {j.child for j in joints}
    root_link = next(lk for lk in links if lk not in children)
    info = UrdfInfo(path, root.get("name", ""), root_link, tuple(links), tuple(joints),
                    tuple(masses), tuple(meshes), unchecked=tuple(unchecked))
    repairs = tuple(dataclasses.replace(p, carrier=info.carrier(p.link)) for p in pending)
    return dataclasses.replace(info, repairs=repairs)


#: Longest file name (one path component) and path that file systems take [bytes]: Linux's
#: NAME_MAX and PATH_MAX. A longer mesh name is no file anywhere (and the lookup fails with
#: ENAMETOOLONG instead of "not found").
NAME_MAX, PATH_MAX = 255, 4096


def _mesh_name_defects(filename: str, where: str) -> list[str]:
    """The defect of a mesh ``filename`` no file system can hold, or none."""
    size = len(filename.encode("utf-8", "surrogatepass"))
    longest = max((len(part.encode("utf-8", "surrogatepass")) for part in filename.split("/")),
                  default=0)
    if size <= PATH_MAX and longest <= NAME_MAX:
        return []
    what = (f"a path of {size:,} bytes (at most {PATH_MAX:,})" if size > PATH_MAX
            else f"a file name of {longest:,} bytes (at most {NAME_MAX})")
    return [f"{where}: <mesh filename={shown(filename, 40)}> gives {what}; no file system holds "
            "it"]


def _mimic_cycles(joints: list[JointInfo]) -> list[str]:
    """One defect per cycle of ``<mimic>`` references longer than one joint (j1 → j3 → j1: no
    joint of it is driven by anything); a joint mimicking itself is said apart.
    """
    follows = {j.name: j.mimic for j in joints if j.mimic is not None and j.mimic != j.name}
    out, seen = [], set()
    for start in follows:
        path: list[str] = []
        name: str | None = start
        while name in follows and name not in seen and name not in path:
            path.append(name)
            name = follows[name]
        if name in path:  # back to a joint of this walk: a cycle from there
            cycle = path[path.index(name):]
            out.append(f"joints {', '.join(repr(n) for n in cycle)} mimic each other in a cycle "
                       f"({' → '.join([*cycle, cycle[0]])}): nothing drives them; make one of "
                       "them a driver (no <mimic>)")
        seen.update(path)
    return out


def _parse_joint(el: ET.Element, defects: list[str]) -> JointInfo | None:
    """The joint's info; its defects appended to ``defects``. None if unusable for the tree."""
    name = el.get("name")
    if not name:
        defects.append("a <joint> has no name attribute")
        return None
    where = f"joint '{name}'"
    _check_single(el, ("parent", "child", "origin", "axis", "limit", "dynamics", "mimic"), where,
                  defects)
    jtype = el.get("type")
    typos = _typos(el, ("name", "type"), where) + _joint_typos(el, where)
    defects.extend(typos)
    said = " ".join(typos)
    if jtype in REFUSED_JOINT_TYPES:
        defects.append(
            f"{where} is {jtype}: a floating base is not supported (ftnn controls robots whose "
            "root link is fixed to the world; it has no actuator for a floating or planar "
            f"joint): to control the robot with that joint held still, make {where} type='fixed'"
        )
    elif jtype in _BALL_JOINT_TYPES:
        defects.append(
            f"{where} is {jtype}: a ball joint turns about three axes at once and ftnn "
            "controls one coordinate per joint: replace it by three revolute joints (axes x, y, "
            "z) chained through two massless links at the same origin, the child keeping the "
            f"inertial (the same motion, each axis actuated), or make {where} type='fixed'")
    elif jtype not in VALID_JOINT_TYPES and not (jtype is None and "of <joint>" in said):
        defects.append(
            f"{where}: unknown joint type {jtype!r}; ftnn takes {', '.join(VALID_JOINT_TYPES)} "
            f"(URDF's {' and '.join(REFUSED_JOINT_TYPES)} are refused)"
            f"{did_you_mean(jtype, VALID_JOINT_TYPES)}"
        )
    ends: dict[str, str] = {}
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = None if sub is None else sub.get("link")
        if link:
            ends[tag] = link
        elif f"of <{tag}> of" not in said:  # (a misspelt link= is said)
            defects.append(f"{where}: missing <{tag} link='...'>")
    _check_origin(el.find("origin"), f"{where}: <origin>", defects)

    moving = jtype in MOVING_JOINT_TYPES
    axis: tuple[float, float, float] | None = None
    if moving:
        ax = el.find("axis")
        text = "1 0 0" if ax is None else ax.get("xyz", "1 0 0")
        try:
            axis = cast("tuple[float, float, float]", _floats(text, 3, f"{where}: <axis>", "xyz"))
            square = sum(c * c for c in axis)  # what the model's builder divides by
            if math.hypot(*axis) < 1e-12:
                defects.append(f"{where}: zero axis xyz={text!r}; a {jtype} joint needs a direction")
            elif not math.isfinite(square) or square < 1e-300:
                defects.append(f"{where}: <axis> xyz={text!r} cannot be normalised (its squared "
                               f"length {'overflows' if square > 1 else 'underflows'}); give a "
                               "unit vector")
        except _Defect as d:
            defects.append(str(d))

    lim = el.find("limit")
    values: dict[str, float | None] = dict.fromkeys(("lower", "upper", "effort", "velocity"))
    if lim is not None and moving:
        for attr in ("effort", "velocity"):
            try:
                values[attr] = _float(lim.get(attr), f"{where}: <limit>", attr)
            except _Defect as d:
                defects.append(str(d))
    limit_typo = "of <limit> of" in said or "did you mean 'limit'?" in said
    if jtype in ("revolute", "prismatic") and not limit_typo:  # a typo is the cause: say it only
        continuous = ", type='continuous' for an unlimited revolute joint" if jtype == "revolute" \
            else ""
        given = [a for a in ("lower", "upper") if lim is not None and lim.get(a) is not None]
        if lim is None:
            defects.append(
                f"{where}: {jtype} joint without <limit> (the URDF format requires one on "
                "revolute and prismatic joints; its parser refuses the file): add <limit "
                "lower='...' upper='...' effort='...' velocity='...'/> (without lower and upper "
                f"the joint has no range){continuous}, or type='fixed' to hold it still (--lock "
                "cannot: the file is checked before any joint is locked)")
        elif len(given) == 1:  # the URDF default 0 for the other: a range nobody wrote
            missing = "upper" if given == ["lower"] else "lower"
            defects.append(f"{where}: <limit> gives {given[0]} but not {missing} (the URDF "
                           f"default {missing}=0 would be a range nobody wrote): give both, or "
                           "neither for no range")
        elif given:
            for attr in ("lower", "upper"):
                try:
                    values[attr] = _float(lim.get(attr), f"{where}: <limit>", attr)
                except _Defect as d:
                    defects.append(str(d))
            lower, upper = values["lower"], values["upper"]
            if lower is not None and upper is not None and lower > upper:
                defects.append(f"{where}: lower limit {lower} > upper limit {upper}")

    dyn = el.find("dynamics")
    if dyn is not None and moving:
        for attr in ("damping", "friction"):
            try:
                value = _float(dyn.get(attr), f"{where}: <dynamics>", attr)
                if value is not None and value < 0:
                    defects.append(f"{where}: <dynamics> {attr}={value:g} must be ≥ 0 (friction "
                                   "takes energy out; it never adds any)")
            except _Defect as d:
                defects.append(str(d))

    mim = el.find("mimic")
    mimic = None
    if mim is not None:
        mimic = mim.get("joint")
        if not mimic and "of <mimic> of" not in said:
            defects.append(f"{where}: <mimic> without joint attribute")
        for attr in ("multiplier", "offset"):
            try:
                _float(mim.get(attr), f"{where}: <mimic>", attr)
            except _Defect as d:
                defects.append(str(d))
    if len(ends) < 2:
        return None
    return JointInfo(name, str(jtype), ends["parent"], ends["child"], mimic or None, axis,
                     values["lower"], values["upper"], values["effort"], values["velocity"])


def _typos(el: ET.Element, known: tuple[str, ...], where: str) -> list[str]:
    """A defect for each unknown attribute of ``el`` close to one of ``known`` that is missing
    (``<limit uper=...>`` without ``upper``): a typo the URDF parser would ignore, taking a default.
    Other unknown attributes are ignored, as the URDF spec says.
    """
    missing = [a for a in known if a not in el.attrib]
    out = []
    for attr in el.attrib:
        near = did_you_mean(attr, missing) if attr not in known and missing else ""
        if near:
            out.append(f"unknown attribute {attr!r} of <{el.tag}> of {where}{near}")
    return out


def _element_typos(el: ET.Element, known: tuple[str, ...], where: str) -> list[str]:
    """A defect for each child element of ``el`` close to one of ``known`` that is missing
    (``<limits>`` in a joint without ``<limit>``, ``<intertial>``); others are ignored.
    """
    missing = [t for t in known if el.find(t) is None]
    out = []
    for child in el:
        near = did_you_mean(child.tag, missing) if child.tag not in known and missing else ""
        if near:
            out.append(f"unknown element <{child.tag}> of {where}{near}")
    return out


def _joint_typos(el: ET.Element, where: str) -> list[str]:
    """:func:`_typos` of a joint's elements, and its misspelt child elements (``<limits>``)."""
    out = _element_typos(el, _JOINT_TAGS, where)
    for child in el:
        if child.tag in _JOINT_ATTRIBUTES:
            out += _typos(child, _JOINT_ATTRIBUTES[child.tag], where)
    return out


def _check_tree(links: list[str], joints: list[JointInfo], defects: list[str]) -> None:
    """Check unique joint names, existing endpoints, one parent per link, one root, no loops."""
    seen: set[str] = set()
    parent_of: dict[str, str] = {}
    n_before = len(defects)
    for j in joints:
        if j.name in seen:
            defects.append(f"duplicate joint name '{j.name}'")
        seen.add(j.name)
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                defects.append(f"joint '{j.name}': {role} link '{link}' does not exist")
        if j.child in parent_of:
            defects.append(
                f"link '{j.child}' is the child of two joints "
                f"('{parent_of[j.child]}' and '{j.name}')"
            )
        else:
            parent_of[j.child] = j.name
    if len(defects) > n_before:  # the root and loop checks below would only repeat these
        return
    roots = [lk for lk in links if lk not in parent_of]
    if len(roots) > 1:
        defects.append(
            f"more than one root link (links with no parent joint): {', '.join(roots)}"
        )
        return
    if not roots:
        defects.append("no root link: every link is the child of a joint (the joints form a cycle)")
        return
    children: dict[str, list[str]] = {}
    for j in joints:
        children.setdefault(j.parent, []).append(j.child)
    depth = {roots[0]: 0}  # links reached, with their depth below the root
    frontier = [roots[0]]
    while frontier:  # linear in the number of joints
        parent = frontier.pop()
        for child in children.get(parent, ()):
            if child not in depth:
                depth[child] = depth[parent] + 1
                frontier.append(child)
    loose = [lk for lk in links if lk not in depth]
    if loose:
        defects.append(
            f"links not connected to root '{roots[0]}' (kinematic loop): {', '.join(loose)}"
        )
        return
    deepest, limit = max(depth.values()), depth_limit()
    if deepest > limit:
        stack = _stack_bytes()
        defects.append(
            f"the kinematic tree is {deepest:,} joints deep (root '{roots[0]}' to link "
            f"'{max(depth, key=depth.__getitem__)}'), more than the {limit:,} allowed: the URDF "
            f"parser recurses once per level and, on this thread's {stack / 2**20:g} MiB stack, "
            f"crashes the process at about {stack // STACK_PER_LEVEL:,} (docs/inputs.md)"
        )


#: Stack one level of the kinematic tree takes in the URDF builder, which recurses down the tree
#: (urdfdom, then Pinocchio) [bytes]: measured 2.2 KiB, a chain of 3,761 joints building and
#: one of 3,774 crashing (SIGSEGV) on an 8 MiB stack, 800/1,000 on 2 MiB and 400/500 on 1 MiB,
#: fixed or moving joints alike (tools/measure_urdf_depth.py, docs/inputs.md).
STACK_PER_LEVEL = 2300

#: Deepest kinematic tree loaded whatever the stack [joints from the root] (real arms are under
#: 100 deep); on a given stack the limit is half of what it holds (:func:`depth_limit`: 1,823
#: on Linux's default 8 MiB, where the builder crashes at 3,774).
MAX_DEPTH = 2000


def _stack_bytes() -> int:
    """The stack of this thread [bytes]: outside the main thread the size threads are made
    with (``threading.stack_size``) where one is set, else the ``RLIMIT_STACK`` soft limit
    (what the main thread and glibc's threads get), else 8 MiB.
    """
    import threading

    fallback = 8 * 2**20
    size = threading.stack_size()  # it also sets the size to 0: put it back
    threading.stack_size(size)
    if size and threading.current_thread() is not threading.main_thread():
        return size
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return fallback
    soft = resource.getrlimit(resource.RLIMIT_STACK)[0]
    return fallback if soft in (resource.RLIM_INFINITY, -1) or soft <= 0 else int(soft)


def depth_limit() -> int:
    """Deepest kinematic tree the URDF builder may be given in this thread [joints]:
    :data:`MAX_DEPTH`, or less on a small stack (half of it at :data:`STACK_PER_LEVEL` per level).
    """
    return min(MAX_DEPTH, _stack_bytes() // (2 * STACK_PER_LEVEL))


def _triple(x: np.ndarray) -> tuple[float, float, float]:
    return (float(x[0]), float(x[1]), float(x[2]))


def _check_inertial(
    path: Path, link: ET.Element, where: str, strict: bool, defects: list[str],
    repair_inertia: bool = False, deferred: list[tuple[str, int, str]] | None = None,
) -> tuple[float | None, Repair | None]:
    """Check one link's ``<inertial>``: returns (mass [kg] or None, planned repair or None).

    A tensor beyond the repair tolerance is a defect; with ``deferred`` given, it is also noted
    there as ``(link, index in defects, problem)``, to be dropped if the link is fixed to the world.
    """
    inertial = link.find("inertial")
    if inertial is None:
        return None, None
    n_before = len(defects)
    _check_origin(inertial.find("origin"), f"{where}: <inertial><origin>", defects)
    typos = _element_typos(inertial, ("origin", "mass", "inertia"), where)
    for el in inertial:
        known = {"origin": ("xyz", "rpy"), "mass": ("value",), "inertia": _INERTIA_KEYS}
        typos += _typos(el, known.get(el.tag, ()), where)
    defects.extend(typos)
    said = " ".join(typos)
    mass_el = inertial.find("mass")
    mass = None
    if mass_el is None or mass_el.get("value") is None:
        if "'mass'?" not in said and "of <mass> of" not in said:  # (a misspelt one is said)
            defects.append(f"{where}: <inertial> without <mass value='...'>")
    else:
        try:
            mass = _float(mass_el.get("value"), f"{where}: <mass>", "value")
        except _Defect as d:
            defects.append(str(d))
    inertia = inertial.find("inertia")
    vals: dict[str, float] = {}
    if inertia is None:
        if "'inertia'?" not in said:
            defects.append(f"{where}: <inertial> without <inertia>")
    else:
        for k in _INERTIA_KEYS:
            if inertia.get(k) is None:
                if f"of <inertia> of {where}; did you mean {k!r}?" not in said:
                    defects.append(f"{where}: <inertia> is missing attribute {k}")
                continue
            try:
                vals[k] = cast(float, _float(inertia.get(k), f"{where}: <inertia>", k))
            except _Defect as d:
                defects.append(str(d))
    if mass is not None and mass < 0:
        defects.append(f"{where}: mass {mass} must be > 0 (or 0 for a massless link)")
    if len(defects) > n_before:
        return mass, None
    assert mass is not None
    tensor = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    if not tensor.any():
        return mass, None
    moments = np.linalg.eigvalsh(tensor)
    pm = ", ".join(f"{m:.6g}" for m in moments)
    if mass == 0:
        if strict:
            defects.append(
                f"{where}: mass 0 with a non-zero rotational inertia (principal moments {pm}); "
                "strict loading refuses it (the default treats the link as massless)"
            )
            return mass, None
        return mass, Repair(path=path, link=link.get("name", ""), kind="massless",
                            problem="mass 0 with a non-zero rotational inertia",
                            before=_triple(moments), after=(0.0, 0.0, 0.0),
                            inertia=((0.0, 0.0, 0.0),) * 3, carrier=None)
    violation = inertia_violation(moments)
    if violation <= INERTIA_RTOL:
        return mass, None
    a, b, c = moments
    pct = percent(violation)
    if a < 0:
        what = f"is not positive definite (principal moments {pm})"
        largest = float(np.abs(moments).max())  # the scale of inertia_violation
        share = percent(-a / largest)
        problem = (f"has a negative principal moment {a:.6g} kg·m² ({share} of the largest in "
                   f"size, {largest:.6g} kg·m²)"
                   + (f", breaking the triangle inequality by {pct} of it" if pct != share else ""))
    else:
        what = (f"violates the triangle inequality (principal moments {pm}: "
                f"{a:.6g} + {b:.6g} < {c:.6g})")
        problem = f"violates the triangle inequality by {pct} ({a:.6g} + {b:.6g} < {c:.6g})"
    beyond = violation > INERTIA_REPAIR_RTOL
    if beyond and not repair_inertia:
        wrong = f"rotational inertia {what}, off by {pct} of the largest moment"
        defect = (f"{where}: {wrong}, beyond the {100 * INERTIA_REPAIR_RTOL:g} % repaired at load "
                  + ("(strict: fix the file)" if strict else
                     "(pass --repair-inertia, or repair_inertia=True, to use the nearest physical "
                     "tensor)"))
        if deferred is not None:
            deferred.append((link.get("name", ""), len(defects), wrong))
        defects.append(defect)
        return mass, None
    if strict:
        defects.append(f"{where}: rotational inertia {what}, off by {pct} of the largest moment; "
                       "strict loading refuses it (the default takes the nearest physical tensor)")
        return mass, None
    fixed = nearest_physical_inertia(tensor)
    return mass, Repair(
        path=path, link=link.get("name", ""), kind="inertia-beyond" if beyond else "inertia",
        problem=problem,
        before=_triple(moments), after=_triple(project_moments(moments)),
        inertia=cast("tuple[tuple[float, float, float], ...]", tuple(_triple(r) for r in fixed)),
        carrier=None,
    )
