"""MJCF (MuJoCo's format) to a checked Pinocchio model with what MuJoCo means.

The kinematic tree comes from Pinocchio's MJCF parser (``pin.buildModelFromMJCF``). What MuJoCo
*compiles* from the file is read from MuJoCo itself (``mujoco.MjModel``, the ``ftnn[mujoco]``
extra), so that defaults classes, ``inertiafromgeom``, ``settotalmass`` and geometry densities
mean what they mean to MuJoCo:

* each body's mass, centre and rotational inertia (``body_mass``, ``body_ipos``,
  ``body_iquat``, ``body_inertia``), summed onto the Pinocchio joint that carries the body;
* joint ranges as position limits (``jnt_limited``, ``jnt_range``; an unlimited hinge has no
  range), ``damping`` as viscous and ``frictionloss`` as Coulomb friction, ``armature`` as the
  rotor inertia;
* each joint's effort limit from its actuators: ``forcerange`` when force-limited, else
  ``ctrlrange`` × ``gear`` × gain for a motor; a joint without an actuator has none.

Refused, one line each: ``free`` and ``ball`` joints (no single actuator), a body with several
joints (Pinocchio joins them into one composite joint), equality constraints (ftnn does not
simulate them). Bodies Pinocchio's parser leaves out (a second tree under ``<worldbody>``: a
target, an object) are said in a :class:`~ftnn.errors.DescriptionWarning`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import UrdfError
from ..validation import strict_keywords
from .checks import JointInfo, UrdfInfo

__all__ = ["MjcfModel", "build_mjcf", "compile_mjcf", "mjcf_left_out"]

#: MuJoCo's joint types (``mjtJoint``): free, ball, slide, hinge.
_FREE, _BALL, _SLIDE, _HINGE = 0, 1, 2, 3


@strict_keywords
@dataclass(frozen=True, eq=False)
class MjcfModel:
    """What an MJCF file became.

    Attributes:
        model: The full Pinocchio model, with MuJoCo's compiled values.
        info: The file summarised as the URDF checks summarise one (bodies as links, joints,
            masses), for the locks and the load report.
        left_out: ``(body, joints)`` of each body with mass or joints that Pinocchio's parser
            left out.
        mujoco_mass: MuJoCo's total mass of the file [kg] (``body_mass`` summed).

    """

    model: pin.Model
    info: UrdfInfo
    left_out: tuple[tuple[str, tuple[str, ...]], ...]
    mujoco_mass: float


def compile_mjcf(path: Path) -> Any:
    """``mujoco.MjModel`` of ``path``; its errors as one :class:`UrdfError` line."""
    try:
        import mujoco
    except ImportError:
        raise UrdfError(f"{path}: an MJCF file (<mujoco>); reading what MuJoCo compiles from "
                        "it needs mujoco: pip install 'ftnn[mujoco]'") from None
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise UrdfError(f"{path}: MuJoCo could not compile it: {' '.join(str(exc).split())}"
                        ) from None


def _effort_limits(mj: Any) -> dict[int, float]:
    """MuJoCo joint id → effort limit [N·m or N] from the actuators driving it."""
    out: dict[int, float] = {}
    for a in range(mj.nu):
        if int(mj.actuator_trntype[a]) != 0:  # mjTRN_JOINT only
            continue
        j = int(mj.actuator_trnid[a, 0])
        gear = abs(float(mj.actuator_gear[a, 0]))
        if mj.actuator_forcelimited[a]:
            limit = float(np.max(np.abs(mj.actuator_forcerange[a])))
        elif mj.actuator_ctrllimited[a] and int(mj.actuator_biastype[a]) == 0:  # a motor
            limit = float(np.max(np.abs(mj.actuator_ctrlrange[a]))) * gear * abs(
                float(mj.actuator_gainprm[a, 0]))
        else:
            limit = math.inf
        out[j] = out.get(j, 0.0) + limit
    return out


def _body_inertia(mj: Any, b: int) -> pin.Inertia:
    """Body ``b``'s compiled inertia in its own frame."""
    w, x, y, z = (float(c) for c in mj.body_iquat[b])
    rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
    principal = np.diag(np.asarray(mj.body_inertia[b], dtype=float))
    return pin.Inertia(float(mj.body_mass[b]), np.asarray(mj.body_ipos[b], dtype=float),
                       rotation @ principal @ rotation.T)


def build_mjcf(path: Path) -> MjcfModel:
    """The full model of an MJCF file (module docstring), checked.

    Raises:
        UrdfError: MuJoCo or Pinocchio cannot read it, or it has a free or ball joint, a body
            with several joints, or equality constraints (each naming the element).

    """
    mj = compile_mjcf(path)
    names = [mj.joint(j).name or f"joint {j}" for j in range(mj.njnt)]
    bodies = [mj.body(b).name or f"body {b}" for b in range(mj.nbody)]
    try:
        model = pin.buildModelFromMJCF(str(path))
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build a model: "
                        f"{' '.join(str(exc).split())}") from None
    read = {f.name for f in model.frames if f.type == pin.FrameType.BODY}
    per_body: dict[int, list[str]] = {}
    for j in range(mj.njnt):
        per_body.setdefault(int(mj.jnt_bodyid[j]), []).append(names[j])
    defects = []
    for j in range(mj.njnt):
        if bodies[int(mj.jnt_bodyid[j])] not in read and int(mj.jnt_type[j]) != _FREE:
            continue  # a body Pinocchio leaves out: said in the warning
        if int(mj.jnt_type[j]) == _FREE:
            defects.append(f"joint '{names[j]}' is free: a floating base is not supported (ftnn "
                           "controls robots whose root is fixed to the world): remove the "
                           "<freejoint> to fix the body to the world")
        elif int(mj.jnt_type[j]) == _BALL:
            defects.append(f"joint '{names[j]}' is a ball joint: ftnn controls one coordinate "
                           "per joint: replace it by three hinges, or remove it to hold the body")
    for b, joints in per_body.items():
        if len(joints) > 1 and bodies[b] in read and not defects:
            defects.append(f"body '{bodies[b]}' has {len(joints)} joints ({', '.join(joints)}): "
                           "ftnn takes one joint per body (Pinocchio joins them into one "
                           "composite joint): give each its own body")
    if mj.neq:
        defects.append(f"{mj.neq} equality constraint{'s' * (mj.neq > 1)} (<equality>): ftnn "
                       "does not simulate them: remove them, or lock the joints they couple")
    if defects:
        raise UrdfError(f"{path}: " + "; ".join(defects), [f"{path}: {d}" for d in defects])
    by_name = {n: j for j, n in enumerate(names)}
    efforts = _effort_limits(mj)
    kept_joints = list(model.names)[1:]
    for jid, name in enumerate(kept_joints, start=1):
        jm, j = model.joints[jid], by_name[name]
        iv, iq = jm.idx_v, jm.idx_q
        dof = int(mj.jnt_dofadr[j])
        if mj.jnt_limited[j]:
            model.lowerPositionLimit[iq], model.upperPositionLimit[iq] = mj.jnt_range[j]
        else:
            model.lowerPositionLimit[iq], model.upperPositionLimit[iq] = -np.inf, np.inf
        model.damping[iv] = float(mj.dof_damping[dof])
        model.friction[iv] = float(mj.dof_frictionloss[dof])
        model.armature[iv] = float(mj.dof_armature[dof])
        model.effortLimit[iv] = efforts.get(j, math.inf)
        model.velocityLimit[iv] = math.inf
    frames = {f.name: f for f in model.frames if f.type == pin.FrameType.BODY}
    totals = [pin.Inertia.Zero() for _ in range(model.njoints)]
    kept_bodies = []
    for b in range(1, mj.nbody):
        frame = frames.get(bodies[b])
        if frame is None:
            continue
        kept_bodies.append(b)
        totals[frame.parentJoint] += frame.placement.act(_body_inertia(mj, b))
    for jid in range(model.njoints):
        model.inertias[jid] = totals[jid]
    left_out = tuple((bodies[b], tuple(per_body.get(b, ())))
                     for b in range(1, mj.nbody)
                     if b not in kept_bodies and (mj.body_mass[b] > 0 or b in per_body))
    info = _info(path, mj, model, bodies, names, kept_bodies, efforts)
    return MjcfModel(model=model, info=info, left_out=left_out,
                     mujoco_mass=float(np.sum(mj.body_mass)))


def mjcf_left_out(path: Path, mjcf: MjcfModel) -> str:
    """The one warning line of the bodies Pinocchio's parser left out."""
    parts = [f"{body}" + (f" (joints {', '.join(joints)})" if joints else "")
             for body, joints in mjcf.left_out]
    kept = sum(m for _, m in mjcf.info.masses)
    return (f"{path}: Pinocchio's MJCF parser reads the first tree under <worldbody> only: "
            f"{len(parts)} bod{'ies' if len(parts) > 1 else 'y'} left out of the model: "
            f"{', '.join(parts)} ({kept:.6g} kg kept of MuJoCo's {mjcf.mujoco_mass:.6g} kg)")


def _info(path: Path, mj: Any, model: pin.Model, bodies: list[str], names: list[str],
          kept: list[int], efforts: dict[int, float]) -> UrdfInfo:
    """The :class:`UrdfInfo` of the kept bodies: a joint per body (its own, or a weld)."""
    joints = []
    by_body = {int(mj.jnt_bodyid[j]): j for j in range(mj.njnt)}
    for b in kept:
        parent = bodies[int(mj.body_parentid[b])]
        j = by_body.get(b)
        if j is None:
            joints.append(JointInfo(f"(weld of {bodies[b]})", "fixed", parent, bodies[b], None,
                                    None, None, None, None, None))
            continue
        slide = int(mj.jnt_type[j]) == _SLIDE
        limited = bool(mj.jnt_limited[j])
        lower, upper = (float(v) for v in mj.jnt_range[j]) if limited else (None, None)
        axis = tuple(float(c) for c in mj.jnt_axis[j])
        joints.append(JointInfo(names[j], "prismatic" if slide else "revolute", parent,
                                bodies[b], None, (axis[0], axis[1], axis[2]), lower, upper,
                                efforts.get(j), None))
    links = ["world", *(bodies[b] for b in kept)]
    masses = tuple((bodies[b], float(mj.body_mass[b])) for b in kept)
    return UrdfInfo(path, "", "world", tuple(links), tuple(joints), masses)
