"""Load a manipulator: a bundled robot, an example-robot-data name or a URDF path.

The dynamics are built from the URDF alone (``pin.buildModelFromUrdf``): meshes are never needed
here, only by the viewer. The model is reduced to the actuated arm: mimic joints and gripper/finger
joints are locked at a reference configuration, and what was locked is reported.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .dynamics import joint_limits
from .errors import RobotNotFoundError, UnknownRobotError, UrdfError
from .urdf_check import check_mass_matrix, inspect_urdf

#: Joint names matching this pattern are locked by default (end-effector fingers, not arm joints).
GRIPPER_PATTERN = re.compile(r"finger|gripper|jaw", re.IGNORECASE)


def bundled_robots_dir() -> Path:
    """Directory of the URDFs shipped with ftnn (inside the wheel, or ``robots/`` in a checkout)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "robots", here.parents[1] / "robots"):
        if candidate.is_dir():
            return candidate
    raise RobotNotFoundError(f"bundled robots directory not found next to {here}")


def bundled_robots() -> dict[str, Path]:
    """Bundled robot names mapped to their URDF paths."""
    return {p.stem: p for p in sorted(bundled_robots_dir().glob("*.urdf"))}


def _erd_loaders() -> dict:
    from example_robot_data.robots_loader import ROBOTS

    return dict(ROBOTS)


def example_robot_data_urdf(name: str) -> Path:
    """URDF path of an example-robot-data robot, without loading it (so meshes are not needed)."""
    from example_robot_data.utils import getModelPath

    loader = _erd_loaders()[name]
    if loader.free_flyer:
        raise UrdfError(
            f"robot {name!r} has a floating base: ftnn controls fixed-base manipulators "
            "(pick an arm such as 'panda', 'ur5' or 'kinova')"
        )
    sub = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        root = getModelPath(sub)
    except OSError as exc:
        raise RobotNotFoundError(f"example-robot-data has no file {sub} installed") from exc
    return Path(root) / sub


def available_robots() -> dict[str, list[str]]:
    """Names that :func:`load_robot` accepts, by source (``bundled`` and ``example-robot-data``)."""
    erd = sorted(n for n, loader in _erd_loaders().items() if not loader.free_flyer)
    return {"bundled": sorted(bundled_robots()), "example-robot-data": erd}


def _resolve(spec: str | os.PathLike) -> tuple[str, Path]:
    """Map a robot spec to (name, URDF path)."""
    text = os.fspath(spec)
    bundled = bundled_robots()
    if text in bundled:
        return text, bundled[text]
    looks_like_path = isinstance(spec, os.PathLike) or text.endswith(".urdf") or os.sep in text
    if not looks_like_path and text in _erd_loaders():
        return text, example_robot_data_urdf(text)
    if looks_like_path or os.path.exists(text):
        path = Path(text).expanduser()
        if not path.exists():
            raise RobotNotFoundError(f"URDF file not found: {path}")
        if path.is_dir():
            raise RobotNotFoundError(f"URDF path is a directory, not a file: {path}")
        return path.stem, path.resolve()
    names = available_robots()
    raise UnknownRobotError(
        f"unknown robot {text!r}: not a file, and not one of the bundled robots "
        f"{names['bundled']} or example-robot-data arms {names['example-robot-data']}"
    )


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base manipulator reduced to its actuated joints.

    Attributes:
        name: Robot name (bundled/example-robot-data name, or the URDF file stem).
        urdf_path: The URDF the model was built from.
        model: Reduced Pinocchio model of the arm (exact dynamics as described by the URDF).
        joint_names: Names of the model's joints, in order (length ``model.njoints - 1``).
        locked_joints: Joints of the URDF that were locked, with the position they were locked at.
        full_model: The model before reduction (for visualisation of the whole robot).
        q_full_locked: Full-model configuration used for the locked joints, shape (full nq,).

    """

    name: str
    urdf_path: Path
    model: pin.Model
    joint_names: tuple[str, ...]
    locked_joints: tuple[tuple[str, float], ...]
    full_model: pin.Model
    q_full_locked: np.ndarray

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

    def home(self) -> np.ndarray:
        """Mid-range joint coordinates, shape (nv,): limit midpoints, 0 where a joint is unbounded."""
        lo, hi = joint_limits(self.model)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        return 0.5 * (np.where(bounded, lo, 0.0) + np.where(bounded, hi, 0.0))

    def joint_range(self) -> np.ndarray:
        """Width of each joint's range in joint coordinates, shape (nv,); inf where unbounded."""
        lo, hi = joint_limits(self.model)
        return hi - lo

    def configuration(self, coordinates: np.ndarray) -> np.ndarray:
        """Configuration ``q`` (nq,) of joint coordinates (nv,): angles/positions from neutral."""
        return pin.integrate(self.model, pin.neutral(self.model), np.asarray(coordinates, float))

    def coordinates(self, q: np.ndarray) -> np.ndarray:
        """Joint coordinates (nv,) of a configuration ``q`` (nq,); inverse of :meth:`configuration`."""
        return pin.difference(self.model, pin.neutral(self.model), np.asarray(q, float))

    def summary(self) -> str:
        """One line: name, DoF, locked joints."""
        locked = ", ".join(f"{n}={v:g}" for n, v in self.locked_joints) or "none"
        return (
            f"{self.name}: {self.nv} actuated joints ({', '.join(self.joint_names)}); "
            f"locked: {locked}"
        )


def _build(path: Path) -> pin.Model:
    try:
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:  # inspect_urdf caught the common causes already
        raise UrdfError(f"{path}: Pinocchio could not build a model: {exc}") from exc


def load_robot(
    spec: str | os.PathLike,
    *,
    lock: Iterable[str] | None = None,
    lock_grippers: bool = True,
    locked_positions: dict[str, float] | None = None,
) -> Robot:
    """Load a manipulator and reduce it to its actuated arm.

    Args:
        spec: A bundled robot name (``ftnn robots`` lists them), an example-robot-data name
            (``"panda"``, ``"ur5"``, ...) or a path to a URDF file.
        lock: Extra joint names to lock.
        lock_grippers: Lock joints whose names match finger/gripper/jaw (default True).
        locked_positions: Position [rad or m] for locked joints; default: neutral, clipped to limits.

    Mimic joints are always locked (their driving joint too when it is a gripper joint): simulating
    them as independent joints would be wrong. Raises :class:`UrdfError` for a floating base or an
    unusable URDF, :class:`RobotNotFoundError` / :class:`UnknownRobotError` for a bad spec.

    """
    name, path = _resolve(spec)
    info = inspect_urdf(path)
    full = _build(path)
    names = list(full.names)[1:]
    to_lock: list[str] = [j.name for j in info.joints if j.mimic is not None and j.name in names]
    if lock_grippers:
        to_lock += [n for n in names if GRIPPER_PATTERN.search(n)]
    for extra in lock or ():
        if extra not in names:
            raise UrdfError(f"{path}: cannot lock joint {extra!r}: no such moving joint in {names}")
        to_lock.append(extra)
    to_lock = list(dict.fromkeys(to_lock))
    # A mimic joint whose leader stays free would be simulated as an independent joint: refuse.
    for j in info.joints:
        if j.mimic is not None and j.mimic in names and j.mimic not in to_lock:
            raise UrdfError(
                f"{path}: joint {j.name!r} mimics {j.mimic!r}, which is not locked; ftnn does not "
                f"simulate mimic constraints: lock {j.mimic!r} too (lock=[{j.mimic!r}])"
            )
    q_full = np.clip(pin.neutral(full), full.lowerPositionLimit, full.upperPositionLimit)
    for jname, value in (locked_positions or {}).items():
        if jname not in to_lock:
            raise UrdfError(f"{path}: locked_positions names {jname!r}, which is not locked")
        joint = full.joints[full.getJointId(jname)]
        if joint.nq != 1:
            raise UrdfError(f"{path}: joint {jname!r} has nq={joint.nq}; give a 1-dof joint")
        q_full[joint.idx_q] = value
    locked_ids = [full.getJointId(n) for n in to_lock]
    model = pin.buildReducedModel(full, locked_ids, q_full) if locked_ids else pin.Model(full)
    if model.nv == 0:
        hint = (" (joints named finger/gripper/jaw are locked by default: pass "
                "lock_grippers=False, or --keep-grippers, to keep them)") if lock_grippers else ""
        raise UrdfError(f"{path}: no actuated joint left after locking {to_lock}{hint}")
    joint_names = tuple(list(model.names)[1:])
    check_mass_matrix(model, path)
    locked = tuple(
        (n, float(q_full[full.joints[full.getJointId(n)].idx_q])) for n in to_lock
    )
    return Robot(
        name=name,
        urdf_path=path,
        model=model,
        joint_names=joint_names,
        locked_joints=locked,
        full_model=full,
        q_full_locked=q_full,
    )


def load_nominal_urdf(robot: Robot, spec: str | os.PathLike) -> pin.Model:
    """Nominal model from a second URDF (e.g. the paper's estimated arm), reduced like ``robot``.

    The second URDF must have the same moving joints (names and types) as ``robot``'s model;
    its kinematics (placements, axes) are its own, so a mismatch there is the user's model error.
    """
    nominal = load_robot(
        spec,
        lock=[n for n, _ in robot.locked_joints],
        lock_grippers=False,
        locked_positions=dict(robot.locked_joints),
    )
    def kinds(r: Robot) -> list[str]:
        return [f"{n} ({j.shortname()})" for n, j in zip(r.joint_names, r.model.joints[1:])]

    if kinds(nominal) != kinds(robot):
        raise UrdfError(
            f"{nominal.urdf_path}: nominal joints {kinds(nominal)} do not match the robot's "
            f"{kinds(robot)}"
        )
    return nominal.model

