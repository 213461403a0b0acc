"""Load a manipulator: a bundled robot, an example-robot-data name or a URDF path.

The dynamics are built from the URDF alone (``pin.buildModelFromXML``): meshes are never needed
here, only by the viewer. The steps, one module each: the file is checked and its small defects
planned as repairs (:mod:`.checks`, :mod:`.repair`), the repaired XML is built by Pinocchio, the
model is reduced to the actuated arm (:mod:`.lock`), M(q) is checked (:mod:`.mass_matrix`), and
what was done is recorded on ``Robot.report`` (:mod:`.report`).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import sys
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import (
    DescriptionWarning,
    FixedBaseWarning,
    ParameterError,
    UrdfError,
    UrdfRepairWarning,
)
from ..validation import strict_keywords
from .base import base_report
from .checks import UrdfInfo, inspect_urdf, parse_urdf
from .description import Description, read_description
from .geometry_inertia import point_mass
from .limits import joint_limits
from .lock import plan_locks
from .mass_matrix import check_mass_matrix
from .mjcf import build_mjcf, mjcf_left_out
from .repair import repaired_xml
from .report import JointReport, LoadReport
from .sources import erd_free_flyer_urdfs, resolve

__all__ = ["Robot", "load_nominal_urdf", "load_robot"]


@strict_keywords
@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base manipulator reduced to its actuated joints.

    Attributes:
        name: Robot name (bundled/example-robot-data name, or the URDF file stem).
        urdf_path: The URDF the model was built from.
        model: Reduced Pinocchio model of the arm (exact dynamics as described by the URDF, after
            the repairs listed in ``report``).
        joint_names: Names of the model's joints, in order (length ``model.njoints - 1``).
        locked_joints: ``(joint, position [rad or m])`` of each locked joint, read-only: the
            ``report.locked`` entries without their reasons.
        full_model: The model before reduction (for visualisation of the whole robot).
        q_full_locked: Full-model configuration used for the locked joints, shape (full nq,).
        report: What loading did: joints kept and locked (and why), repairs, masses, meshes.
        description: What the file became: its format and the text the model was built from
            (xacro's output, inertials inferred from geometry added); None only for a robot
            built by hand.

    """

    name: str
    urdf_path: Path
    model: pin.Model
    joint_names: tuple[str, ...]
    full_model: pin.Model
    q_full_locked: np.ndarray
    report: LoadReport
    description: Description | None = None

    @property
    def urdf_text(self) -> str:
        """The URDF text the model was built from (xacro rendered, inertials added)."""
        if self.description is None:
            return self.urdf_path.read_text(encoding="utf-8")
        return self.description.text

    @property
    def saved_text(self) -> str:
        """The text a saved run keeps to replay the robot: xacro's output for a xacro file,
        else the file's own text (the load options redo the rest).
        """
        if self.description is not None and self.description.rendered:
            return self.description.rendered
        return self.urdf_path.read_text(encoding="utf-8")

    @property
    def locked_joints(self) -> tuple[tuple[str, float], ...]:
        """``(joint, position [rad or m])`` of each locked joint (``report.locked`` without reasons)."""
        return tuple((name, position) for name, position, _ in self.report.locked)

    def __repr__(self) -> str:  # the models are Pinocchio's long dumps: leave them out
        locked = [n for n, _ in self.locked_joints]
        return (f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, joints={list(self.joint_names)}, "
                f"locked={locked}, repairs={len(self.report.repairs)}, urdf={self.urdf_path.name!r})")

    @property
    def nq(self) -> int:
        """Configuration dimension (continuous joints count 2)."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Velocity dimension = number of actuated degrees of freedom."""
        return self.model.nv

    @property
    def viscous_friction(self) -> np.ndarray:
        """URDF ``<dynamics damping>`` per joint [N·m·s/rad], shape (nv,)."""
        return np.array(self.model.damping, dtype=float)

    @property
    def coulomb_friction(self) -> np.ndarray:
        """URDF ``<dynamics friction>`` per joint [N·m], shape (nv,)."""
        return np.array(self.model.friction, dtype=float)

    @property
    def effort_limit(self) -> np.ndarray:
        """URDF ``<limit effort>`` per joint [N·m], shape (nv,)."""
        return np.array(self.model.effortLimit, dtype=float)

    @property
    def warnings(self) -> tuple[str, ...]:
        """The repair warnings of the load (one line each; also issued as UrdfRepairWarning)."""
        return self.report.warnings

    def home(self) -> np.ndarray:
        """Mid-range joint coordinates, shape (nv,): limit midpoints, 0 where a joint is unbounded."""
        lo, hi = joint_limits(self.model)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        return 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0))

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Position limits ``(lower, upper)`` in joint coordinates, each (nv,) [rad or m].

        ``-inf``/``inf`` where a joint is unbounded (continuous joints, missing limits). For the
        widths ``upper - lower`` see :meth:`joint_range`.
        """
        return joint_limits(self.model)

    def joint_range(self) -> np.ndarray:
        """Width ``upper - lower`` of each joint's range, shape (nv,) [rad or m]; inf where unbounded.

        One array, not a pair: for the limits themselves use :meth:`joint_limits`.
        """
        lo, hi = joint_limits(self.model)
        return hi - lo

    def configuration(self, coordinates: np.ndarray) -> np.ndarray:
        """Configuration ``q`` (nq,) of joint coordinates (nv,): angles/positions from neutral."""
        return pin.integrate(self.model, pin.neutral(self.model), np.asarray(coordinates, float))

    def coordinates(self, q: np.ndarray) -> np.ndarray:
        """Joint coordinates (nv,) of a configuration ``q`` (nq,); inverse of :meth:`configuration`."""
        return pin.difference(self.model, pin.neutral(self.model), np.asarray(q, float))

    def summary(self) -> str:
        """One line: name, DoF, the joints without a URDF effort limit
        (:meth:`LoadReport.describe_effort`), locked joints, number of repairs, the base
        (:meth:`LoadReport.describe_base`).
        """
        locked = ", ".join(f"{n}={v:g}" for n, v in self.locked_joints) or "none"
        repairs = len(self.report.repairs)
        tail = f"; {repairs} inertial repair{'s' if repairs != 1 else ''}" if repairs else ""
        effort = self.report.describe_effort()
        return (
            f"{self.name}: {self.nv} actuated joints ({', '.join(self.joint_names)}"
            f"{'; ' + effort if effort else ''}); locked: {locked}{tail}; "
            f"{self.report.describe_base()}"
        )


@contextlib.contextmanager
def _parser_messages() -> Iterator[list[str]]:
    """Collect what C++ code writes on file descriptor 2 (urdfdom's complaints) in the block,
    one line each, instead of leaving it on the terminal.
    """
    lines: list[str] = []
    sys.stderr.flush()
    with tempfile.TemporaryFile() as sink:
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", "replace")
            lines.extend(" ".join(line.split()) for line in text.splitlines()
                         if line.strip() and not _SOURCE_LINE.match(line.strip()))


#: urdfdom's second line of each message ("at line 380 in /project/urdfdom/...").
_SOURCE_LINE = re.compile(r"at line \d+ in ")


def build_model(info: UrdfInfo, data: bytes | None = None) -> pin.Model:
    """Pinocchio model of a checked URDF, with ``info.repairs`` applied to the XML first.

    ``data`` is the URDF text when it is not the file's own (a rendered xacro, inertials added).

    The repair happens before Pinocchio merges fixed links into their parent body, so a dropped
    or projected tensor never reaches the parent. Without repairs the file is built as is. Any
    complaint of the URDF parser is an error (it drops what it cannot read and goes on), and
    the built model must carry the joints and masses the XML says (:func:`_check_built`).
    """
    with _parser_messages() as complaints:
        try:
            if info.repairs:
                model = pin.buildModelFromXML(repaired_xml(parse_urdf(info.path, data),
                                                           info.repairs))
            elif data is not None:
                model = pin.buildModelFromXML(data.decode("utf-8"))
            else:
                model = pin.buildModelFromUrdf(str(info.path))
        except (RuntimeError, ValueError) as exc:  # inspect_urdf caught the common causes
            model, failure = None, str(exc)
    said = "; ".join(complaints)
    if model is None:
        raise UrdfError(f"{info.path}: Pinocchio could not build a model: "
                        f"{' '.join(failure.split())}{f' ({said})' if said else ''}")
    if said:
        raise UrdfError(f"{info.path}: the URDF parser refused part of the file: {said}")
    _check_built(model, info)
    return model


def _check_built(model: pin.Model, info: UrdfInfo) -> None:
    """Refuse a model whose joints or body masses differ from the checked XML's (a reading the
    checks did not foresee: the model would be silently other than the file).
    """
    moving = sorted(j.name for j in info.joints if j.is_moving)
    built = sorted(list(model.names)[1:])
    if built != moving:
        raise UrdfError(f"{info.path}: the model's joints {built} differ from the file's moving "
                        f"joints {moving}")
    expected = dict.fromkeys(["universe", *built], 0.0)
    for link, mass in info.masses:
        expected[info.carrier(link) or "universe"] += mass
    for name, mass in expected.items():
        got = float(model.inertias[model.getJointId(name) if name != "universe" else 0].mass)
        if not math.isclose(got, mass, rel_tol=1e-9, abs_tol=1e-12):
            raise UrdfError(f"{info.path}: the model's body of {name!r} has a mass of {got:g} kg "
                            f"where the file's links give {mass:g} kg")


def _coordinate(model: pin.Model, q: np.ndarray, joint: str) -> float:
    """The coordinate [rad or m] of a 1-dof ``joint`` in configuration ``q``: a continuous
    joint's angle (its q holds cos and sin), else its q.
    """
    jm = model.joints[model.getJointId(joint)]
    if jm.nq == 2:
        return math.atan2(float(q[jm.idx_q + 1]), float(q[jm.idx_q]))
    return float(q[jm.idx_q])


#: What a link frame named like a locked joint is called while the joint is locked.
_RENAMED = " (link)"


@contextlib.contextmanager
def _unique_frame_names(model: pin.Model, joints: Iterable[str]
                        ) -> Iterator[Callable[[pin.Model], None]]:
    """Rename for the block the frames that share a locked joint's name (so100's link and
    joint ``gripper``: Pinocchio cannot lock a joint whose name matches several frames); the
    names are given back in ``model`` after it, and in the models passed to the yielded call.
    """
    names = set(joints)
    renamed = [i for i, f in enumerate(model.frames)
               if f.name in names and f.type != pin.FrameType.JOINT]
    for i in renamed:
        model.frames[i].name += _RENAMED

    def restore(other: pin.Model) -> None:
        for f in other.frames:
            if f.name.endswith(_RENAMED) and f.name[:-len(_RENAMED)] in names:
                f.name = f.name[:-len(_RENAMED)]

    try:
        yield restore
    finally:
        restore(model)


def _joint_reports(model: pin.Model, info: UrdfInfo) -> tuple[JointReport, ...]:
    lo, hi = joint_limits(model)
    out = []
    for k, (name, jm) in enumerate(zip(list(model.names)[1:], model.joints[1:], strict=True)):
        j = info.joint(name)
        iv = jm.idx_v
        out.append(JointReport(
            name=name, type=j.type, lower=float(lo[k]), upper=float(hi[k]),
            effort=float(model.effortLimit[iv]), velocity=float(model.velocityLimit[iv]),
            damping=float(model.damping[iv]), friction=float(model.friction[iv]),
        ))
    return tuple(out)


def _no_joint_left(path: Path, info: UrdfInfo, plan_reasons: dict[str, str],
                   lock_grippers: bool) -> UrdfError:
    """The refusal of a robot with nothing left to control, with the hint that fits the cause."""
    if not info.moving_joints and not info.mimic_joints:
        fixed = sum(1 for j in info.joints if j.type == "fixed")
        which = ("the file has no joint" if fixed == 0 else
                 f"the file's {fixed} joint{'s are' if fixed != 1 else ' is'} fixed")
        return UrdfError(f"{path}: no movable joint: {which}, so there is nothing to "
                         "control (a controlled joint is revolute, continuous or prismatic)")
    gripper = [n for n, why in plan_reasons.items() if "gripper" in why]
    requested = [n for n, why in plan_reasons.items() if why == "requested"]
    hint = ""
    if lock_grippers and gripper:
        hint = (f" (joints named finger/gripper/jaw are locked by default: pass "
                f"lock_grippers=False, or --keep-grippers, to keep {', '.join(gripper)})")
    elif requested:
        hint = f" (locked on request: {', '.join(requested)}; lock fewer joints)"
    return UrdfError(f"{path}: no actuated joint left after locking {list(plan_reasons)}{hint}")


def load_robot(
    spec: str | os.PathLike[str],
    *,
    lock: Iterable[str] | None = None,
    lock_grippers: bool = True,
    locked_positions: dict[str, float] | None = None,
    strict: bool = False,
    repair_inertia: bool = False,
    xacro_args: Mapping[str, Any] | None = None,
    inertia_from_geometry: float | None = None,
    package_dirs: Iterable[str | os.PathLike[str]] | None = None,
) -> Robot:
    """Load a manipulator and reduce it to its actuated arm.

    Args:
        spec: A bundled robot name (``ftnn robots`` lists them), an example-robot-data name
            (``"panda"``, ``"ur5"``, ...) or a path to a URDF, xacro (``.xacro``, or a URDF
            declaring the xacro namespace) or MJCF file (docs/urdf.md).
        lock: Extra joint names to lock.
        lock_grippers: Lock joints whose names match finger/gripper/jaw, and the driver of a
            gripper mimic group (default True).
        locked_positions: Position [rad or m] for locked joints; default: neutral, clipped to limits.
        strict: Refuse the small defects the default repairs (docs/urdf.md has the policy).
        repair_inertia: Replace *any* non-physical rotational inertia by the nearest physical
            tensor (Frobenius norm), not only those within 1 % (with a warning giving the
            relative change). Contradicts ``strict`` (a ParameterError names both).
        xacro_args: ``{name: value}`` of a xacro file's ``<xacro:arg>`` (``--xacro-arg
            NAME:=VALUE``); a name the file does not declare is refused.
        inertia_from_geometry: Density [kg/m³] (MuJoCo's default is 1000): every link without
            ``<inertial>`` gets the mass, centre and inertia of its collision geometry (else
            visual) as a uniform solid (:mod:`ftnn.robot.geometry_inertia`); listed in
            ``robot.report.inferred``. None (default): such links are massless.
        package_dirs: Extra folders of ROS packages, searched first for xacro's ``$(find pkg)``
            and for ``package://`` meshes (:mod:`ftnn.robot.packages`).

    Every robot is loaded with its root link fixed to the world (``robot.report.base`` names
    it); a robot that looks mobile or legged is warned about once
    (:class:`~ftnn.errors.FixedBaseWarning`, :mod:`ftnn.robot.base`). Mimic joints are always
    locked (their driver too when the group is a gripper): simulating them as independent joints
    would be wrong. Each repair is issued as a
    :class:`~ftnn.errors.UrdfRepairWarning` and listed on ``robot.report.warnings``. Raises
    :class:`UrdfError` for a floating or planar joint or an unusable URDF (every refused item of
    the file at once), :class:`RobotNotFoundError` / :class:`UnknownRobotError` for a bad spec.

    """
    return _load(spec, lock=lock, lock_grippers=lock_grippers, locked_positions=locked_positions,
                 strict=strict, repair_inertia=repair_inertia, warn_base=True,
                 xacro_args=xacro_args, inertia_from_geometry=inertia_from_geometry,
                 package_dirs=package_dirs)


def _load(
    spec: str | os.PathLike[str],
    *,
    lock: Iterable[str] | None,
    lock_grippers: bool,
    locked_positions: dict[str, float] | None,
    strict: bool,
    repair_inertia: bool,
    warn_base: bool,
    xacro_args: Mapping[str, Any] | None = None,
    inertia_from_geometry: float | None = None,
    package_dirs: Iterable[str | os.PathLike[str]] | None = None,
) -> Robot:
    """:func:`load_robot`; ``warn_base=False`` leaves the base warning out (a nominal model)."""
    if strict and repair_inertia:
        raise ParameterError("strict (--strict-urdf) refuses every repair and repair_inertia "
                             "(--repair-inertia) asks for more of them: give one of the two")
    name, path = resolve(spec)
    description = read_description(path, xacro_args=xacro_args,
                                   inertia_from_geometry=inertia_from_geometry,
                                   package_dirs=package_dirs)
    data = None if description.is_file_text else description.data
    mjcf = build_mjcf(path) if description.format == "mjcf" else None
    if mjcf is not None:
        info, full = mjcf.info, mjcf.model
        _check_built(full, info)
        if mjcf.left_out:
            warnings.warn(mjcf_left_out(path, mjcf), DescriptionWarning, stacklevel=3)
    else:
        info = inspect_urdf(path, strict=strict, repair_inertia=repair_inertia, data=data)
        full = build_model(info, data)
    names = list(full.names)[1:]
    plan = plan_locks(info, names, lock or (), lock_grippers)
    to_lock = list(plan.joints)
    q_full = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    for jname, value in (locked_positions or {}).items():
        if jname not in to_lock:
            raise UrdfError(f"{path}: locked_positions names {jname!r}, which is not locked")
        joint = full.joints[full.getJointId(jname)]
        if joint.nv != 1:
            raise UrdfError(f"{path}: joint {jname!r} has nv={joint.nv}; give a 1-dof joint")
        if joint.nq == 2:  # continuous: the angle as (cos, sin)
            q_full[joint.idx_q:joint.idx_q + 2] = (math.cos(value), math.sin(value))
        else:
            q_full[joint.idx_q] = value
    locked_ids = [full.getJointId(n) for n in to_lock]
    try:
        with _unique_frame_names(full, to_lock) as restore:
            model = pin.buildReducedModel(full, locked_ids, q_full) if locked_ids \
                else pin.Model(full)
            restore(model)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not lock {to_lock}: "
                        f"{' '.join(str(exc).split())}") from None
    if model.nv == 0:
        raise _no_joint_left(path, info, dict(zip(plan.joints, plan.reasons, strict=True)),
                             lock_grippers)
    joint_names = tuple(list(model.names)[1:])
    check_mass_matrix(model, path, hint=_massless_hint(description, info,
                                                       None if mjcf else parse_urdf(path, data)))
    positions = [_coordinate(full, q_full, n) for n in to_lock]
    report = LoadReport(
        path=path,
        strict=strict,
        joints=_joint_reports(model, info),
        locked=tuple(zip(to_lock, positions, plan.reasons, strict=True)),
        mimic_groups=plan.groups,
        repairs=info.repairs,
        total_mass=float(sum(m for _, m in info.masses)),
        moving_mass=float(sum(full.inertias[i].mass for i in range(1, full.njoints))),
        meshes=info.meshes,
        base=base_report(info, ET.Element("robot") if mjcf else parse_urdf(path, data),
                         free_flyer=path.resolve() in erd_free_flyer_urdfs()),
        repair_inertia=repair_inertia,
        unchecked=info.unchecked,
        zero_effort=tuple(n for n in joint_names if info.joint(n).effort == 0),
        no_range=tuple(n for n in joint_names if info.joint(n).type in ("revolute", "prismatic")
                       and info.joint(n).lower == info.joint(n).upper),
        source_format=description.format,
        inferred=description.inferred,
        inertia_from_geometry=inertia_from_geometry,
    )
    for line in report.warnings:
        warnings.warn(line, UrdfRepairWarning, stacklevel=3)
    said = report.base.warning(path, to_lock) if report.base is not None else None
    if said and warn_base:
        warnings.warn(said, FixedBaseWarning, stacklevel=3)
    return Robot(
        name=name,
        urdf_path=path,
        model=model,
        joint_names=joint_names,
        full_model=full,
        q_full_locked=q_full,
        report=report,
        description=description,
    )


def _massless_hint(description: Description, info: UrdfInfo, root: ET.Element | None) -> str:
    """The way forward for a singular M(q) when links lack ``<inertial>`` or are point masses
    ('' otherwise).
    """
    if description.format == "mjcf":
        return ""
    left = [i for i in description.inferred if i.mass <= 0]
    if left:
        shown = "; ".join(f"link '{i.link}': {i.note.removeprefix('left out: ')}"
                          for i in left[:3]) + (f"; {len(left) - 3} more" if len(left) > 3 else "")
        return (f" (--inertia-from-geometry left {len(left)} link{'s' * (len(left) > 1)} "
                f"massless: {shown}; meshes are looked up as the viewer's: add the folder of "
                "their package with --package-dir DIR or ROS_PACKAGE_PATH)")
    if description.inferred:
        return ""
    bare = [lk for lk in info.links if lk not in {name for name, _ in info.masses}]
    points = [str(lk.get("name")) for lk in (root.findall("link") if root is not None else ())
              if point_mass(lk.find("inertial")) is not None]
    def listed(names: list[str], what: str) -> str:
        shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
        return f"{len(names)} link{'s' * (len(names) > 1)} {what}: {shown}"

    if not bare and not points:
        return ""
    if not points:
        return (f" ({listed(bare, 'without <inertial>')}; --inertia-from-geometry [DENSITY], or "
                "inertia_from_geometry=1000.0, gives each the mass of its collision or visual "
                "geometry)")
    clauses = ([listed(bare, "without <inertial>")] if bare else []) + [
        listed(points, "with a mass but no rotational inertia")]
    return (f" ({'; '.join(clauses)}; --inertia-from-geometry [DENSITY] gives each the "
            f"{'mass or ' if bare else ''}inertia of its collision or visual geometry"
            f"{' (a point mass keeps its mass)' if bare else ', keeping its mass'})")


def load_nominal_urdf(
    robot: Robot, spec: str | os.PathLike[str], *, strict: bool | None = None,
    repair_inertia: bool | None = None,
) -> pin.Model:
    """Nominal model from a second URDF (e.g. the paper's estimated arm), reduced like ``robot``.

    The second URDF must have the same moving joints (names and types) as ``robot``'s model;
    its kinematics (placements, axes) are its own, so a mismatch there is the user's model error.
    ``strict`` and ``repair_inertia`` default to the robot's own (``robot.report.strict``,
    ``robot.report.repair_inertia``). The robot's base warning is not repeated for its nominal model.
    """
    nominal = _load(
        spec,
        lock=[n for n, _ in robot.locked_joints],
        lock_grippers=False,
        locked_positions=dict(robot.locked_joints),
        strict=robot.report.strict if strict is None else strict,
        repair_inertia=robot.report.repair_inertia if repair_inertia is None else repair_inertia,
        warn_base=False,
        inertia_from_geometry=robot.report.inertia_from_geometry,
    )

    def kinds(r: Robot) -> list[str]:
        return [f"{n} ({j.shortname()})" for n, j in zip(r.joint_names, r.model.joints[1:])]

    if kinds(nominal) != kinds(robot):
        raise UrdfError(
            f"{nominal.urdf_path}: nominal joints {kinds(nominal)} do not match the robot's "
            f"{kinds(robot)}"
        )
    return nominal.model
