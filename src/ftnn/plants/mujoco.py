"""MuJoCo as the true plant (the optional extra ``ftnn[mujoco]``).

The MuJoCo model is built from the Pinocchio model ftnn loaded, after its repairs, locks and
reduction, so both plants simulate the same arm: one body per Pinocchio joint, placed by the
joint placement, carrying that joint's inertia (mass, centre of mass, rotational inertia:
Pinocchio has already merged fixed links and locked joints into it), the rotor armature, and
gravity as Pinocchio's. Not a URDF import: MuJoCo's importer fuses fixed links, enforces limits,
turns effort into an actuator range and loads meshes; none of that is wanted here.

What the two plants share, and where they differ (docs/external_loop.md lists it too):

- Integrator: MuJoCo's RK4 with timestep = the physics step (changed if a step asks for another).
- Contacts: off (no geometry is built). Joint limits: ``position_limits`` as ftnn's plant
  names it: ``"warn"`` (default: not enforced, :func:`ftnn.simulate` warns of the joints that
  passed a limit), ``"off"`` (not enforced, no warning) or ``"stop"``: each bounded joint gets
  MuJoCo's soft limit constraint with default solver settings (a stiff spring-damper that lets
  the joint a few mrad past the limit and brings it back, where ftnn's plant stops it exactly
  on the limit). ``limits=True`` / ``False`` (the older form) mean ``"stop"`` / ``"off"``.
- Viscous friction: joint ``damping`` (MuJoCo's RK4 includes it in every stage, like ftnn's
  plant for non-stiff joints; MuJoCo has no implicit treatment under RK4, so a stiffly damped
  joint (``h fv / M`` ≳ 2.8) diverges here where ftnn's plant stays stable).
- Coulomb friction: joint ``frictionloss``, a soft constraint. ``coulomb="stiff"`` (default)
  sets ``solreffriction = (2h, 1)`` (the stiffest time constant MuJoCo recommends, 2 steps) and
  ``solimpfriction = (0.99, 0.9999, 0.001)``, with 50 noslip iterations: a joint under a load
  below its Coulomb level creeps at ~1e-4 rad/s instead of 0.08 rad/s with ``"default"``
  (MuJoCo's own (0.02, 1) and (0.9, 0.95, 0.001)). ftnn's plant holds such a joint at exactly 0.
- Effort: ``saturate`` clips as ftnn's plant does (``qfrc_applied`` is never clipped by MuJoCo).
- Disturbance: ``qfrc_applied = τ − τd(t)`` (eq. 40's sign), τd taken at the step's start and
  held over it (ftnn's plant samples it at RK4's instants t, t + h/2, t + h).
- Continuous joints: Pinocchio's (cos θ, sin θ) ↔ MuJoCo's hinge angle θ (``qpos``).

A robot loaded from an MJCF file (``source``) is simulated from *the original file* instead
(:func:`original_model`): its bodies, inertias, armature and gravity as MuJoCo compiles them,
with the same options set (RK4, the physics step, contacts and actuators off, the limits and
friction as above). Its joints are matched to ftnn's by name; the joints ftnn does not control
(a target's slides in a second tree) are held at their ``qpos0``, which is exact only when they
share no tree with the arm, so a file where they do (or a robot with locked joints) is refused.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any, Literal
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from ..errors import DimensionError, ParameterError, PlantUnavailableError, UrdfError
from ..model.friction import Friction
from ..model.joint_space import JointSpace
from ..robot.limits import joint_limits
from ..validation import no_zero_limits, per_joint, signal, strict_keywords
from .base import Instant, Plant
from .disturbances import Disturbance, NoDisturbance
from .limits_check import PositionLimits, check_position_limits

__all__ = ["MujocoPlant", "import_mujoco", "mjcf", "original_model"]

CoulombSetting = Literal["stiff", "default"]

#: Pinocchio joint kinds → (MuJoCo joint type, axis in the joint frame, continuous).
_AXES = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0)}


def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`ftnn.errors.PlantUnavailableError` naming the extra."""
    try:
        import mujoco
    except ImportError as exc:
        raise PlantUnavailableError(
            "plant 'mujoco' needs the optional extra ftnn[mujoco]: pip install 'ftnn[mujoco]' "
            f"({exc})") from exc
    return mujoco


def _joint(model: pin.Model, i: int) -> tuple[str, tuple[float, float, float], bool]:
    """(MuJoCo type, axis, continuous) of Pinocchio joint ``i``; error for other joints."""
    joint = model.joints[i]
    kind = joint.shortname().removeprefix("JointModel")
    continuous = kind.startswith("RUB") or kind == "RevoluteUnboundedUnaligned"
    if kind in ("RevoluteUnaligned", "RevoluteUnboundedUnaligned", "PrismaticUnaligned"):
        axis = tuple(float(x) for x in joint.extract().axis)
        return ("slide" if kind.startswith("Prismatic") else "hinge"), axis, continuous  # type: ignore[return-value]
    for prefix, mj_type in (("RUB", "hinge"), ("R", "hinge"), ("P", "slide")):
        if kind.startswith(prefix) and kind[len(prefix):] in ("X", "Y", "Z"):
            return mj_type, _AXES["R" + kind[len(prefix):]], continuous
    raise ParameterError(f"plant 'mujoco': joint {model.names[i]!r} is a {kind} joint; only "
                         "revolute, continuous and prismatic joints are mapped")


def _setting(limits: bool | None, position_limits: PositionLimits | None) -> PositionLimits:
    """The ``position_limits`` of :class:`MujocoPlant` from it and the older ``limits``."""
    if limits is None:
        return check_position_limits("warn" if position_limits is None else position_limits)
    implied: PositionLimits = "stop" if limits else "off"
    if position_limits is not None and check_position_limits(position_limits) != implied:
        raise ParameterError(f"plant 'mujoco': limits={limits!r} means position_limits="
                             f"{implied!r}, but position_limits={position_limits!r} was given")
    return implied


def _fmt(x: np.ndarray | Sequence[float]) -> str:
    """Space-separated shortest round-trip decimals (MJCF numbers, exact in float64)."""
    return " ".join(repr(float(v)) for v in np.ravel(x))


def mjcf(model: pin.Model, friction: Friction | None = None, h: float = 1e-3, *,
         limits: bool = False, coulomb: CoulombSetting = "stiff") -> str:
    """The MJCF text of ``model`` (a serial or branched chain of 1-DoF joints) for MuJoCo.

    Args:
        model: The Pinocchio model (after ftnn's locks and reduction).
        friction: Joint friction: fv → ``damping``, fc → ``frictionloss``; default none.
        h: Timestep [s].
        limits: Enforce the finite joint limits (``range``); default off, as ftnn's plant.
        coulomb: The frictionloss constraint's settings (module docstring).

    """
    if coulomb not in ("stiff", "default"):
        raise ParameterError(f"coulomb must be 'stiff' or 'default', got {coulomb!r}")
    lower, upper = joint_limits(model)
    friction = friction if friction is not None else Friction.create(model.nv)
    fv, fc = np.asarray(friction.viscous, float), np.asarray(friction.coulomb, float)
    children: dict[int, list[int]] = {}
    for i in range(1, model.njoints):
        children.setdefault(int(model.parents[i]), []).append(i)
    stiff = (f' solreffriction="{float(2 * h)!r} 1" solimpfriction="0.99 0.9999 0.001"'
             if coulomb == "stiff" else "")

    def body(i: int, depth: int) -> list[str]:
        pad = "  " * depth
        placement, inertia = model.jointPlacements[i], model.inertias[i]
        quat = pin.Quaternion(placement.rotation).coeffs()  # x, y, z, w
        mj_type, axis, _ = _joint(model, i)
        v = model.joints[i].idx_v
        bounded = limits and np.isfinite(lower[v]) and np.isfinite(upper[v])
        rng = (f' range="{_fmt(np.array([lower[v], upper[v]]))}" limited="true"' if bounded
               else ' limited="false"')
        rot = inertia.inertia
        moments = np.linalg.eigvalsh(rot)
        if not moments.min() > 0:
            raise UrdfError(
                f"the MuJoCo plant cannot take the body moved by joint '{model.names[i]}': its "
                f"principal moments of inertia are {', '.join(f'{x:.3g}' for x in moments)} kg·m² "
                "and MuJoCo needs every moving body's rotational inertia positive definite (the "
                "Pinocchio plant, the default, accepts it; or give the link a positive inertia)")
        lines = [
            f'{pad}<body name={quoteattr(model.names[i])} pos="{_fmt(placement.translation)}" '
            f'quat="{_fmt(quat[[3, 0, 1, 2]])}">',
            f'{pad}  <inertial pos="{_fmt(inertia.lever)}" mass="{float(inertia.mass)!r}" fullinertia="'
            f'{_fmt([rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]])}"/>',
            f'{pad}  <joint name={quoteattr(model.names[i])} type="{mj_type}" axis="{_fmt(axis)}"'
            f' damping="{float(fv[v])!r}" frictionloss="{float(fc[v])!r}"'
            f' armature="{float(model.armature[v])!r}"'
            f'{rng}{stiff if fc[v] > 0 else ""}/>',
        ]
        for c in children.get(i, []):
            lines += body(c, depth + 1)
        return lines + [f"{pad}</body>"]

    flags = '<flag contact="disable"' + ("" if limits else ' limit="disable"') + "/>"
    noslip = ' noslip_iterations="50"' if coulomb == "stiff" and friction.has_coulomb else ""
    world = [line for c in children.get(0, []) for line in body(c, 2)]
    return "\n".join([
        f"<mujoco model={quoteattr(model.name or 'ftnn')}>",
        '  <compiler angle="radian" autolimits="false"/>',
        f'  <option timestep="{float(h)!r}" integrator="RK4" gravity="{_fmt(model.gravity.linear)}"'
        f"{noslip}>",
        f"    {flags}",
        "  </option>",
        "  <worldbody>",
        *world,
        "  </worldbody>",
        "</mujoco>",
    ])


def original_model(mujoco: Any, source: str | os.PathLike[str], joint_names: Sequence[str],
                   friction: Friction, h: float, *, limits: bool, coulomb: CoulombSetting,
                   ) -> tuple[Any, np.ndarray, np.ndarray]:
    """The MuJoCo model of the MJCF file ``source`` set up as :func:`mjcf`'s, and the qpos
    and dof addresses (nv,) of ``joint_names`` in it.

    Raises:
        ParameterError: a joint missing from the file, or a joint ftnn does not control in the
            same kinematic tree as one it does (it cannot be held exactly).

    """
    m = mujoco.MjModel.from_xml_path(os.fspath(source))
    names = [m.joint(j).name for j in range(m.njnt)]
    missing = [n for n in joint_names if n not in names]
    if missing:
        raise ParameterError(f"{source}: the MuJoCo model has no joint {missing[0]!r}")
    ids = [names.index(n) for n in joint_names]
    qadr = np.array([int(m.jnt_qposadr[j]) for j in ids])
    dadr = np.array([int(m.jnt_dofadr[j]) for j in ids])
    trees = {int(m.body_rootid[m.jnt_bodyid[j]]) for j in ids}
    held = [names[j] for j in range(m.njnt) if j not in ids
            and int(m.body_rootid[m.jnt_bodyid[j]]) in trees]
    if held:
        raise ParameterError(f"{source}: joints {held} move with the controlled ones but are not "
                             "controlled (locked): the original file cannot be simulated; the "
                             "mujoco plant builds its model from ftnn's instead without them")
    fv, fc = np.asarray(friction.viscous, float), np.asarray(friction.coulomb, float)
    m.opt.timestep, m.opt.integrator = h, int(mujoco.mjtIntegrator.mjINT_RK4)
    flags = mujoco.mjtDisableBit
    m.opt.disableflags |= int(flags.mjDSBL_CONTACT) | int(flags.mjDSBL_ACTUATION)
    if not limits:
        m.opt.disableflags |= int(flags.mjDSBL_LIMIT)
    m.dof_damping[dadr], m.dof_frictionloss[dadr] = fv, fc
    if coulomb == "stiff":
        m.dof_solref[dadr] = (2 * h, 1.0)
        m.dof_solimp[dadr, :3] = (0.99, 0.9999, 0.001)
        if np.any(fc > 0):
            m.opt.noslip_iterations = 50
    return m, qadr, dadr


@strict_keywords
class MujocoPlant(Plant):
    """The true plant simulated by MuJoCo (:class:`ftnn.plants.Plant`).

    Args:
        model: The exact Pinocchio model (after ftnn's locks and reduction).
        friction: Joint friction (damping and frictionloss); default none.
        disturbance: External torque τd(t) (nv,), sign as in eq. (40); default none.
        effort_limit: Torques are clipped to ±effort_limit by :meth:`saturate` [N·m]; 0 or None:
            no limit (as ftnn's plant).
        joint_names: Names for messages; default the model's joint names.
        limits: The older form of ``position_limits``: True = ``"stop"``, False = ``"off"``.
        position_limits: ``"warn"`` (default), ``"stop"`` (MuJoCo's soft limit constraint) or
            ``"off"`` (module docstring); given with ``limits``, the two must agree.
        coulomb: ``"stiff"`` or ``"default"`` frictionloss settings (module docstring).
        h: The initial timestep [s] (a step of another length changes it).
        source: The MJCF file the robot was loaded from: simulated as it is
            (:func:`original_model`); None (default) builds the model from ``model``.

    ``step`` and ``accelerations`` take and give Pinocchio's configurations q (nq,) and
    velocities (nv,), so results land in the same :class:`ftnn.simulation.SimulationResult`.

    """

    name = "mujoco"

    def __init__(self, model: pin.Model, friction: Friction | None = None,
                 disturbance: Disturbance | None = None,
                 effort_limit: np.ndarray | float | None = None,
                 joint_names: tuple[str, ...] | None = None, *, limits: bool | None = None,
                 coulomb: CoulombSetting = "stiff", h: float = 1e-3,
                 position_limits: PositionLimits | None = None,
                 source: str | os.PathLike[str] | None = None) -> None:
        self._mj = mujoco = import_mujoco()
        self.model = model
        self.joint_space = JointSpace(model)
        nv = model.nv
        self.friction = friction if friction is not None else Friction.create(nv)
        self.disturbance = disturbance if disturbance is not None else NoDisturbance(nv)
        if self.friction.nv != nv or self.disturbance.nv != nv:
            raise DimensionError(f"friction and disturbance need the model's {nv} joints")
        self.effort_limit = (
            None if effort_limit is None
            else no_zero_limits(per_joint("effort_limit", effort_limit, nv, minimum=0.0)))
        self.joint_names = joint_names or tuple(list(model.names)[1:])
        self.position_limits = _setting(limits, position_limits)
        self.limits, self.coulomb = self.position_limits == "stop", coulomb
        limits = self.limits
        self.source = None if source is None else os.fspath(source)
        if self.source is None:
            self.xml = mjcf(model, self.friction, h, limits=limits, coulomb=coulomb)
            self.mj_model = mujoco.MjModel.from_xml_string(self.xml)
            self._qadr = self._dadr = np.arange(nv)
        else:
            with open(self.source, encoding="utf-8") as f:
                self.xml = f.read()
            self.mj_model, self._qadr, self._dadr = original_model(
                mujoco, self.source, self.joint_names, self.friction, h, limits=limits,
                coulomb=coulomb)
        self.mj_data = mujoco.MjData(self.mj_model)
        self._whole = self.mj_model.nv == nv and self.source is None
        if self.source is None and self.mj_model.nv != nv:
            raise DimensionError(f"the MuJoCo model has {self.mj_model.nv} dofs, Pinocchio {nv}")
        # per joint: (Pinocchio idx_q, MuJoCo qpos address, continuous)
        self._map = []
        for i in range(1, model.njoints):
            continuous = _joint(model, i)[2]
            self._map.append((model.joints[i].idx_q, model.joints[i].idx_v, continuous))
        self._continuous = any(c for _, _, c in self._map)
        self._disturbed = not isinstance(self.disturbance, NoDisturbance)

    def to_qpos(self, q: np.ndarray) -> np.ndarray:
        """MuJoCo's ``qpos`` (nv,) of a Pinocchio configuration (nq,) ((cos, sin) → angle)."""
        if not self._continuous:
            return np.asarray(q, dtype=float)
        out = np.empty(self.nv)
        for iq, iv, continuous in self._map:
            out[iv] = np.arctan2(q[iq + 1], q[iq]) if continuous else q[iq]
        return out

    def from_qpos(self, qpos: np.ndarray) -> np.ndarray:
        """The Pinocchio configuration (nq,) of MuJoCo's ``qpos`` (nv,) (angle → (cos, sin))."""
        if not self._continuous:
            return np.array(qpos, dtype=float)
        out = np.empty(self.nq)
        for iq, iv, continuous in self._map:
            if continuous:
                out[iq], out[iq + 1] = np.cos(qpos[iv]), np.sin(qpos[iv])
            else:
                out[iq] = qpos[iv]
        return out

    def describe(self) -> str:
        """One line for headers and captions: which plant ran, and its settings."""
        origin = f", the original file {os.path.basename(self.source)}" if self.source else ""
        return (f"mujoco plant (RK4, contacts off, position limits {self.position_limits}, "
                f"frictionloss {self.coulomb}{origin})")

    def _load(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> None:
        d = self.mj_data
        d.time = t
        if self._whole:
            d.qpos[:] = self.to_qpos(q)
            d.qvel[:] = v
            d.qfrc_applied[:] = u
            return
        d.qpos[:] = self.mj_model.qpos0  # the joints ftnn does not control: held there
        d.qvel[:] = 0.0
        d.qfrc_applied[:] = 0.0
        d.qpos[self._qadr] = self.to_qpos(q)
        d.qvel[self._dadr] = v
        d.qfrc_applied[self._dadr] = u

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float,
             ) -> tuple[np.ndarray, np.ndarray]:
        """One MuJoCo step of length ``h`` [s] from (q, v) under applied torque ``tau`` (held):
        ``qfrc_applied = tau − τd(t)``. Returns fresh (q (nq,), v (nv,)).
        """
        tau = signal("tau", tau, self.nv)
        if self.mj_model.opt.timestep != h:
            self.mj_model.opt.timestep = h
            if self.coulomb == "stiff":  # the friction time constant follows h
                self.mj_model.dof_solref[self._dadr, 0] = 2 * h
        u = tau - self.disturbance(t) if self._disturbed else tau
        self._load(t, q, v, u)
        self._mj.mj_step(self.mj_model, self.mj_data)
        d = self.mj_data
        if self._whole:
            return self.from_qpos(d.qpos), np.array(d.qvel)
        return self.from_qpos(d.qpos[self._qadr]), np.array(d.qvel[self._dadr])

    def accelerations(self, t: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                      ) -> Instant:
        """q̈, friction and τd (N, nv) at N instants (``mj_forward`` per row): the friction is
        everything MuJoCo adds beyond τ − τd (damping, frictionloss, and the limit forces
        where limits are on): ``f = −(qfrc_passive + qfrc_constraint)``, so that
        ``M a + C v + G + f + τd = tau`` holds.
        """
        t = np.asarray(t, dtype=float)
        q, v, tau = (np.asarray(x, dtype=float) for x in (q, v, tau))
        n, nq, nv = t.shape[0], self.nq, self.nv
        if q.shape != (n, nq) or v.shape != (n, nv) or tau.shape != (n, nv):
            raise DimensionError(f"accelerations needs t (N,), q (N, {nq}), v and tau (N, {nv}); "
                                 f"got {t.shape}, {q.shape}, {v.shape}, {tau.shape}")
        dist = (np.array(self.disturbance.at_times(t), dtype=float) if self._disturbed
                else np.zeros((n, nv)))
        a, friction = np.empty((n, nv)), np.empty((n, nv))
        d = self.mj_data
        for i in range(n):
            self._load(float(t[i]), q[i], v[i], tau[i] - dist[i])
            self._mj.mj_forward(self.mj_model, d)
            a[i] = d.qacc[self._dadr]
            friction[i] = -(d.qfrc_passive + d.qfrc_constraint)[self._dadr]
        return Instant(a, friction, dist)
