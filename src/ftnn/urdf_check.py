"""Static and dynamic sanity checks for URDF manipulators.

Pinocchio 4.1 accepts many broken URDFs silently (NaN inertias, massless moving links, missing
limits) and reports real parse errors only as "does not contain a valid URDF model" with the reason
on C++ stderr. :func:`inspect_urdf` parses the file itself (stdlib ``xml.etree``) and raises
:class:`~ftnn.errors.UrdfError` with a message that starts with the file path and names the link,
joint, attribute and offending value. :func:`check_mass_matrix` then checks the built model's joint
space inertia matrix M(q) for symmetry and positive definiteness.

Policies adopted so that real robots (example-robot-data) pass:

* ``mass="0"`` with an all-zero inertia tensor is accepted as a *massless frame link*
  (Panda ``panda_link8``/``panda_hand_tcp``, UR ``ee_link``/``base``/``tool0``, Kinova ``base``).
  Negative mass, or zero mass with a non-zero inertia tensor, is rejected. A moving joint that only
  carries massless links is caught later by :func:`check_mass_matrix`.
* The rotational inertia must be physically realisable: positive *semi*-definite and satisfying the
  triangle inequality on its principal moments, both up to :data:`INERTIA_RTOL` times the largest
  principal moment. Point masses (all-zero tensor, e.g. Talos ``wrist_left_ft_link``) and thin rods
  (one zero moment) are legal rigid bodies and are accepted.
* Axes and ``<limit>`` are only checked on moving joints; fixed joints often carry dummy
  ``axis="0 0 0"`` or limits (Kinova, Talos), which the URDF spec says are ignored.
* ``lower == upper`` is accepted (the double pendulum ships ``lower="0" upper="0"``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast
from xml.parsers.expat import ErrorString

import numpy as np

from ftnn.errors import RobotNotFoundError, UrdfError

__all__ = [
    "INERTIA_RTOL",
    "JointInfo",
    "UrdfInfo",
    "VALID_JOINT_TYPES",
    "check_mass_matrix",
    "inspect_urdf",
]

VALID_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")
#: Relative tolerance (w.r.t. the largest principal moment) for the inertia PSD/triangle checks;
#: absorbs rounding of URDF values printed with about four or more significant digits.
INERTIA_RTOL = 1e-4
_XACRO_NS = "{http://www.ros.org/wiki/xacro}"


@dataclass(frozen=True)
class JointInfo:
    """One ``<joint>`` of a URDF.

    ``axis`` is ``None`` for fixed joints (URDF default ``(1, 0, 0)`` otherwise);
    ``lower``/``upper`` are ``None`` unless the joint is revolute or prismatic (continuous limits
    are ignored, as in the URDF spec); ``effort``/``velocity`` are ``None`` when absent or on
    non-moving joints; ``mimic`` is the name of the mimicked joint.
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


@dataclass(frozen=True)
class UrdfInfo:
    """Summary of a URDF that passed :func:`inspect_urdf` (links and joints in file order)."""

    path: Path
    robot_name: str
    root_link: str
    links: tuple[str, ...]
    joints: tuple[JointInfo, ...]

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
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)


def _floats(text: str | None, n: int, where: str, attr: str, err: Any) -> tuple[float, ...] | None:
    """Parse ``n`` finite floats from ``text`` (``None`` -> ``None``), else ``err(message)``."""
    if text is None:
        return None
    parts = text.split()
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise err(
            f"{where}: {attr}={text!r} must be "
            + ("a finite number" if n == 1 else f"{n} finite numbers")
        )
    return vals


def _float(text: str | None, where: str, attr: str, err: Any) -> float | None:
    vals = _floats(text, 1, where, attr, err)
    return None if vals is None else vals[0]


def inspect_urdf(path: str | Path) -> UrdfInfo:
    """Parse and validate a URDF file, returning its :class:`UrdfInfo`.

    Raises:
        RobotNotFoundError: ``path`` does not exist or is not a file.
        UrdfError: malformed XML, not a URDF, broken kinematic tree, invalid joint (type, limits,
            axis, mimic), floating/planar joint, or unphysical inertial values. The message starts
            with the path and names the offending link/joint, attribute and value.

    """
    path = Path(path)
    if not path.exists():
        raise RobotNotFoundError(f"{path}: URDF file not found")
    if not path.is_file():
        raise RobotNotFoundError(f"{path}: is a directory, not a URDF file")

    def err(msg: str) -> UrdfError:
        return UrdfError(f"{path}: {msg}")

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        line, col = e.position
        raise err(
            f"malformed XML at line {line}, column {col + 1}: {ErrorString(e.code)}"
        ) from None
    if root.tag != "robot":
        raise err(f"not a URDF: root element is <{root.tag}>, expected <robot>")
    if any(el.tag.startswith(_XACRO_NS) for el in root.iter()):
        raise err("this is an unprocessed xacro file; run `xacro` on it first to get a URDF")

    links: list[str] = []
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise err("a <link> has no name attribute")
        if name in links:
            raise err(f"duplicate link name '{name}'")
        links.append(name)
        _check_inertial(link, f"link '{name}'", err)
    if not links:
        raise err("no <link> elements")

    joints = [_parse_joint(j, err) for j in root.findall("joint")]
    _check_tree(links, joints, err)
    names = [j.name for j in joints]
    for j in joints:
        if j.mimic is not None and j.mimic not in names:
            raise err(f"joint '{j.name}': <mimic joint='{j.mimic}'> refers to a missing joint")
        if j.mimic == j.name:
            raise err(f"joint '{j.name}': mimics itself")
    children = {j.child for j in joints}
    root_link = next(lk for lk in links if lk not in children)
    return UrdfInfo(path, root.get("name", ""), root_link, tuple(links), tuple(joints))


def _parse_joint(el: ET.Element, err: Any) -> JointInfo:
    name = el.get("name")
    if not name:
        raise err("a <joint> has no name attribute")
    where = f"joint '{name}'"
    jtype = el.get("type")
    if jtype not in VALID_JOINT_TYPES:
        raise err(
            f"{where}: unknown joint type {jtype!r}; valid types: {', '.join(VALID_JOINT_TYPES)}"
        )
    if jtype in ("floating", "planar"):
        raise err(
            f"floating base not supported: ftnn controls fixed-base manipulators; "
            f"{where} is {jtype}"
        )
    ends: dict[str, str] = {}
    for tag in ("parent", "child"):
        sub = el.find(tag)
        link = None if sub is None else sub.get("link")
        if not link:
            raise err(f"{where}: missing <{tag} link='...'>")
        ends[tag] = link
    origin = el.find("origin")
    if origin is not None:
        _floats(origin.get("xyz"), 3, f"{where}: <origin>", "xyz", err)
        _floats(origin.get("rpy"), 3, f"{where}: <origin>", "rpy", err)

    moving = jtype in MOVING_JOINT_TYPES
    axis: tuple[float, float, float] | None = None
    if moving:
        ax = el.find("axis")
        text = "1 0 0" if ax is None else ax.get("xyz", "1 0 0")
        axis = cast("tuple[float, float, float]", _floats(text, 3, f"{where}: <axis>", "xyz", err))
        if math.hypot(*axis) < 1e-12:
            raise err(f"{where}: zero axis xyz={text!r}; a {jtype} joint needs a direction")

    lim = el.find("limit")
    lower = upper = effort = velocity = None
    if lim is not None and moving:
        effort = _float(lim.get("effort"), f"{where}: <limit>", "effort", err)
        velocity = _float(lim.get("velocity"), f"{where}: <limit>", "velocity", err)
    if jtype in ("revolute", "prismatic"):
        hint = (
            "; use type='continuous' for an unlimited revolute joint" if jtype == "revolute" else ""
        )
        if lim is None:
            raise err(f"{where}: {jtype} joint without <limit> (URDF requires lower/upper){hint}")
        if lim.get("lower") is None or lim.get("upper") is None:
            raise err(f"{where}: <limit> without lower/upper (would lock the joint at 0){hint}")
        lower = _float(lim.get("lower"), f"{where}: <limit>", "lower", err)
        upper = _float(lim.get("upper"), f"{where}: <limit>", "upper", err)
        assert lower is not None and upper is not None
        if lower > upper:
            raise err(f"{where}: lower limit {lower} > upper limit {upper}")

    mim = el.find("mimic")
    mimic = None
    if mim is not None:
        mimic = mim.get("joint")
        if not mimic:
            raise err(f"{where}: <mimic> without joint attribute")
        for attr in ("multiplier", "offset"):
            _float(mim.get(attr), f"{where}: <mimic>", attr, err)
    return JointInfo(
        name, jtype, ends["parent"], ends["child"], mimic, axis, lower, upper, effort, velocity
    )


def _check_tree(links: list[str], joints: list[JointInfo], err: Any) -> None:
    """Check unique joint names, existing endpoints, one parent per link, one root, no loops."""
    seen: set[str] = set()
    parent_of: dict[str, str] = {}
    for j in joints:
        if j.name in seen:
            raise err(f"duplicate joint name '{j.name}'")
        seen.add(j.name)
        for role, link in (("parent", j.parent), ("child", j.child)):
            if link not in links:
                raise err(f"joint '{j.name}': {role} link '{link}' does not exist")
        if j.child in parent_of:
            raise err(
                f"link '{j.child}' is the child of two joints "
                f"('{parent_of[j.child]}' and '{j.name}')"
            )
        parent_of[j.child] = j.name
    roots = [lk for lk in links if lk not in parent_of]
    if len(roots) > 1:
        raise err(f"more than one root link (links with no parent joint): {', '.join(roots)}")
    if not roots:
        raise err("no root link: every link is the child of a joint (the joints form a cycle)")
    reached, frontier = {roots[0]}, [roots[0]]
    while frontier:
        cur = frontier.pop()
        for j in joints:
            if j.parent == cur and j.child not in reached:
                reached.add(j.child)
                frontier.append(j.child)
    loose = [lk for lk in links if lk not in reached]
    if loose:
        raise err(f"links not connected to root '{roots[0]}' (kinematic loop): {', '.join(loose)}")


def _check_inertial(link: ET.Element, where: str, err: Any) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    origin = inertial.find("origin")
    if origin is not None:
        _floats(origin.get("xyz"), 3, f"{where}: <inertial><origin>", "xyz", err)
        _floats(origin.get("rpy"), 3, f"{where}: <inertial><origin>", "rpy", err)
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise err(f"{where}: <inertial> without <mass value='...'>")
    mass = _float(mass_el.get("value"), f"{where}: <mass>", "value", err)
    assert mass is not None
    inertia = inertial.find("inertia")
    if inertia is None:
        raise err(f"{where}: <inertial> without <inertia>")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {}
    for k in keys:
        if inertia.get(k) is None:
            raise err(f"{where}: <inertia> is missing attribute {k}")
        vals[k] = _float(inertia.get(k), f"{where}: <inertia>", k, err)
    inertia_matrix = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    zero_inertia = not inertia_matrix.any()
    if mass < 0 or (mass == 0 and not zero_inertia):
        raise err(
            f"{where}: mass {mass} must be > 0 (mass 0 is only accepted with an all-zero inertia, "
            "as a massless frame link)"
        )
    if zero_inertia:
        return
    moments = np.linalg.eigvalsh(inertia_matrix)
    tol = INERTIA_RTOL * max(abs(moments).max(), 1e-300)
    pm = ", ".join(f"{m:.6g}" for m in moments)
    if moments[0] < -tol:
        raise err(f"{where}: rotational inertia is not positive definite (principal moments {pm})")
    a, b, c = moments
    if a + b < c - tol:
        raise err(
            f"{where}: rotational inertia violates the triangle inequality "
            f"(principal moments {pm}: {a:.6g} + {b:.6g} < {c:.6g})"
        )


def _sample_configurations(model: Any, samples: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Neutral configuration plus ``samples`` random ones within the model's position limits."""
    import pinocchio as pin

    q0 = pin.neutral(model)
    lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    qs = [q0]  # sampled with numpy: never touch Pinocchio's global random generator
    for _ in range(samples):
        q, v = q0.copy(), np.zeros(model.nv)
        for jm in model.joints[1:]:
            iq, iv, nq, nv = jm.idx_q, jm.idx_v, jm.nq, jm.nv
            if nv == 0:
                continue
            sl = slice(iq, iq + nq)
            bounded = np.all(np.isfinite(lo[sl])) and np.all(np.isfinite(hi[sl])) and np.all(
                hi[sl] - lo[sl] < 1e10)
            if nq == nv and bounded:
                q[sl] = rng.uniform(lo[sl], hi[sl])
            else:  # unbounded or Lie-group joint: random tangent step from neutral
                v[iv : iv + nv] = rng.uniform(-math.pi, math.pi, nv)
        qs.append(np.asarray(pin.integrate(model, q, v)))
    return qs


def check_mass_matrix(
    model: Any,
    path: str | Path,
    joint_names: Sequence[str] | None = None,
    samples: int = 5,
    seed: int = 0,
) -> None:
    """Raise :class:`UrdfError` unless M(q) is finite, symmetric and positive definite.

    M is evaluated with ``pin.crba`` at the neutral configuration and ``samples`` random
    configurations within the position limits. ``joint_names`` (one per velocity index) overrides
    the names taken from ``model``. M counts as singular when its smallest eigenvalue is
    ``<= 1e-12`` times its largest; the message names the joints whose column of M is (near) zero
    (a moving joint carrying only massless links) or, failing that, the joints in the null
    direction.
    """
    import pinocchio as pin

    if joint_names is None:
        joint_names = [""] * model.nv
        for name, jm in zip(model.names[1:], model.joints[1:], strict=True):
            for k in range(jm.idx_v, jm.idx_v + jm.nv):
                joint_names[k] = name if jm.nv == 1 else f"{name}[{k - jm.idx_v}]"
    elif len(joint_names) != model.nv:
        raise ValueError(f"joint_names has {len(joint_names)} entries, model.nv is {model.nv}")
    if model.nv == 0:
        raise UrdfError(f"{path}: the model has no moving joints")
    data = model.createData()
    rng = np.random.default_rng(seed)
    for q in _sample_configurations(model, samples, rng):
        M = np.array(pin.crba(model, data, q))
        qs = np.array2string(np.asarray(q), precision=3, separator=", ")
        if not np.all(np.isfinite(M)):
            bad = sorted({joint_names[i] for i in np.argwhere(~np.isfinite(M))[:, 0]})
            raise UrdfError(f"{path}: M(q) is not finite at q={qs} (joints {bad})")
        scale = max(np.abs(M).max(), 1e-300)
        if not np.allclose(M, M.T, rtol=0, atol=1e-9 * scale):
            raise UrdfError(f"{path}: M(q) is not symmetric at q={qs}")
        ev, vecs = np.linalg.eigh(0.5 * (M + M.T))
        if ev[-1] > 0 and ev[0] > 1e-12 * ev[-1]:
            continue
        zero_cols = [
            joint_names[i] for i in range(model.nv) if np.abs(M[:, i]).max() <= 1e-12 * scale
        ]
        if zero_cols:
            js = ", ".join(f"'{n}'" for n in zero_cols)
            raise UrdfError(
                f"{path}: a moving link with no <inertial>: joint {js} moves only massless links; "
                f"M(q) is singular at q={qs}"
            )
        null = np.abs(vecs[:, 0])
        js = ", ".join(f"'{joint_names[int(i)]}'" for i in np.flatnonzero(null > 0.1 * null.max()))
        raise UrdfError(
            f"{path}: M(q) is singular at q={qs} (min/max eigenvalue {ev[0]:.3g}/{ev[-1]:.3g}); "
            f"joints {js} move together without independent inertia (e.g. coincident axes "
            "separated only by massless links)"
        )
