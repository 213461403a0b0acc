"""Task-space references: a path of one frame, resolved before the run into joint space.

The resolution samples the target path every ``step`` seconds and, at each sample t_k:

1. solves the closed-loop inverse kinematics x(q_k) = x_d(t_k) by damped least squares
   (``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e``, Newton steps from the previous solution advanced by its own
   velocity and acceleration, until ‖e‖ < ``tol``: to round-off), with ``e`` the position error
   and, unless the orientation is free, the rotation error log(R_d Rᵀ), both in the world frame;
2. takes q̇_k = J⁺ ẋ_d and q̈_k = J⁺ (ẍ_d − J̇ q̇_k) (J⁺ the minimum-norm right inverse, J̇ q̇ from
   Pinocchio's classical frame acceleration at zero joint acceleration), so J q̇ = ẋ and
   J q̈ + J̇ q̇ = ẍ hold to round-off at every sample;
3. refuses, naming the frame and the time, a target the IK cannot reach (with the distance
   left), a Jacobian whose smallest singular value is below ``singular`` (a singularity on the
   path), or a joint beyond its position or velocity limit (naming the joint).

The joint-space reference is the C² quintic spline of :mod:`.spline` through the (q_k, q̇_k, q̈_k),
exact at the samples (the control instants when ``step`` is the control period). It uses the
robot's (true) model: the kinematics are the robot's; a perturbed nominal model differs only in
its inertial parameters, so the path would be the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import ParameterError, UnknownNameError
from ..robot.limits import joint_limits
from ..validation import check_keys, check_name, did_you_mean, positive, strict_keywords
from .spline import PiecewiseQuintic
from .task_paths import Circle, Segments, TaskPath, TaskSample, _vec3, rpy_matrix
from .trajectories import Trajectory

__all__ = ["TaskReference", "TaskSpaceError", "default_frame", "frame_id", "resolve", "task_reference"]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class TaskSpaceError(ParameterError):
    """A task-space target the robot cannot follow (names the frame, the time and why)."""


def default_frame(model: pin.Model) -> str:
    """The chain's last link: the last body frame carried by the model's last joint."""
    last = model.njoints - 1
    bodies = [f.name for f in model.frames
              if f.parentJoint == last and f.type == pin.FrameType.BODY]
    return bodies[-1] if bodies else model.names[last]


def frame_id(model: pin.Model, name: str) -> int:
    """The index of the frame ``name`` (a URDF link or joint frame); unknown: "did you mean"."""
    names = [f.name for f in model.frames][1:]  # 0 is "universe"
    if not isinstance(name, str) or name not in names:
        bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        raise UnknownNameError(f"unknown frame {name!r}{did_you_mean(name, names)}; valid links: "
                               f"{bodies}")
    return int(model.getFrameId(name))


@strict_keywords
@dataclass(frozen=True)
class TaskReference(Trajectory):
    """A joint-space reference resolved from a task-space path, with the path it follows.

    Attributes:
        kind: The reference type (``pose``, ``line``, ``circle``, ``poses``).
        frame: The frame's name. target: The task path (world frame).
        joint: The resolved joint-space reference (joint coordinates [rad]).

    """

    kind: str
    frame: str
    target: TaskPath
    joint: PiecewiseQuintic
    orientation_free: bool = False

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.joint.nv

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at ``t`` [s], each (nv,)."""
        return self.joint.evaluate(t)

    def sample(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at each of ``times`` (T,) [s], each (T, nv)."""
        return self.joint.sample(times)


@dataclass
class _Kinematics:
    """One model's frame kinematics with its own Data."""

    model: pin.Model
    fid: int
    rows: slice
    data: Any = field(init=False)

    def __post_init__(self) -> None:
        self.data = self.model.createData()

    def pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin.framesForwardKinematics(self.model, self.data, q)
        oMf = self.data.oMf[self.fid]
        return oMf.translation.copy(), oMf.rotation.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(pin.computeFrameJacobian(self.model, self.data, q, self.fid, LWA))[self.rows]

    def drift(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """J̇ q̇: the frame's classical acceleration at zero joint acceleration, world-aligned."""
        pin.forwardKinematics(self.model, self.data, q, v, np.zeros(self.model.nv))
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.fid, LWA)
        return np.concatenate([acc.linear, acc.angular])[self.rows]


def _error(p: np.ndarray, R: np.ndarray, pd: np.ndarray, Rd: np.ndarray | None) -> np.ndarray:
    if Rd is None:
        return pd - p
    return np.concatenate([pd - p, np.asarray(pin.log3(Rd @ R.T))])


def _right_inverse(J: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Minimum-norm x with J x = y: J⁺ y (x is exact where y is in the range of J, which
    :func:`resolve` checks).
    """
    if J.shape[0] <= J.shape[1]:  # full row rank (checked): the fast normal equations
        return J.T @ np.linalg.solve(J @ J.T, y)
    return np.linalg.lstsq(J, y, rcond=None)[0]


def _check_singular(where: str, J: np.ndarray, singular: float, t: float, p: np.ndarray) -> None:
    sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
    if sigma < singular:
        raise TaskSpaceError(f"{where} passes through a singularity at t = {t:.3f} s (smallest "
                             f"singular value of its Jacobian {sigma:.2g} < {singular:g}), at "
                             f"{np.round(p, 4).tolist()} m")


def _reach(model: pin.Model, fid: int, q: np.ndarray) -> tuple[np.ndarray, float]:
    """The first joint's origin (3,) [m] and an upper bound of the frame's distance from it [m]:
    the lengths between the successive joint origins of the chain and the frame (rigid links),
    plus the travel of any prismatic joint.
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    chain = []
    j = model.frames[fid].parentJoint
    while j > 0:
        chain.append(j)
        j = model.parents[j]
    chain.reverse()
    points = [data.oMi[i].translation for i in chain] + [data.oMf[fid].translation]
    reach = sum(float(np.linalg.norm(b - a)) for a, b in zip(points[:-1], points[1:]))
    lo, hi = joint_limits(model)
    for i in chain:
        if model.joints[i].shortname().startswith("JointModelP"):
            sl = slice(model.joints[i].idx_v, model.joints[i].idx_v + model.joints[i].nv)
            reach += float(np.sum(np.where(np.isfinite(hi[sl] - lo[sl]), hi[sl] - lo[sl], 1e9)))
    return points[0], reach


def resolve(model: pin.Model, frame: str, target: TaskPath, q_start: np.ndarray, horizon: float,
            *, kind: str, step: float = 1e-3, damping: float = 1e-6, tol: float = 1e-11,
            max_iterations: int = 50, singular: float = 1e-3, joint_names: tuple[str, ...] = (),
            orientation_free: bool = False) -> TaskReference:
    """Resolve ``target`` for ``frame`` over [0, ``horizon``] s from ``q_start`` (nq,) (module doc).

    ``damping`` λ of the least squares; ``tol`` the IK residual [m, rad]; ``singular`` the
    smallest singular value of J allowed [m or rad per rad].
    """
    positive("task step", step)
    positive("task horizon", horizon)
    fid = frame_id(model, frame)
    if not orientation_free and model.nv < 6:
        raise TaskSpaceError(f"task reference {kind!r}: frame {frame!r}: holding a position and "
                             f"an orientation takes 6 joints, this arm has {model.nv}; use "
                             f"orientation = 'free' (position only)")
    kin = _Kinematics(model, fid, slice(0, 3) if orientation_free else slice(0, 6))
    names = joint_names or tuple(model.names[1:])
    lo, hi = joint_limits(model)
    vmax = np.where(np.asarray(model.velocityLimit) > 0, np.asarray(model.velocityLimit), np.inf)
    n = int(np.ceil(horizon / step - 1e-9))
    times = np.minimum(np.arange(n + 1) * step, horizon)
    x = target.sample(times)
    xd = np.concatenate([x.v, x.w], axis=1)[:, kin.rows]
    xdd = np.concatenate([x.a, x.dw], axis=1)[:, kin.rows]
    where = f"task reference {kind!r}: frame {frame!r}"
    origin, reach = _reach(model, fid, np.asarray(q_start, float))
    beyond = np.linalg.norm(x.p - origin, axis=1) - reach
    if beyond.max() > 0:
        k, w = int(np.argmax(beyond > 0)), int(np.argmax(beyond))
        raise TaskSpaceError(f"{where} cannot reach the target from t = {times[k]:.3f} s on (out "
                             f"of reach): up to {beyond[w]:.3g} m beyond its reach of "
                             f"{reach:.3g} m from the first joint, at t = {times[w]:.3f} s, "
                             f"target {np.round(x.p[w], 4).tolist()} m")
    q = np.array(q_start, dtype=float)
    coords = pin.difference(model, pin.neutral(model), q)
    Q = np.empty((n + 1, model.nv))
    V, A = np.empty_like(Q), np.empty_like(Q)
    eye = damping**2 * np.eye(kin.rows.stop)
    q_prev = q
    for k, t in enumerate(times):
        if k:  # warm start: the previous sample advanced by its velocity and acceleration
            h = t - times[k - 1]
            guess = pin.integrate(model, q_prev, V[k - 1] * h + 0.5 * A[k - 1] * h * h)
        else:
            guess = q
        Rd = None if x.R is None else x.R[k]
        qk = guess
        for _ in range(max_iterations):
            p, R = kin.pose(qk)
            e = _error(p, R, x.p[k], Rd)
            if np.linalg.norm(e) < tol:
                break
            J = kin.jacobian(qk)
            qk = pin.integrate(model, qk, J.T @ np.linalg.solve(J @ J.T + eye, e))
        else:
            p, R = kin.pose(qk)
            e = _error(p, R, x.p[k], Rd)
            if np.linalg.norm(e) > 1e3 * tol:
                _check_singular(where, kin.jacobian(qk), 10 * singular, t, x.p[k])
                raise TaskSpaceError(f"{where} cannot reach the target at t = {t:.3f} s: "
                                     f"{np.linalg.norm(e[:3]):.3g} m away (out of reach), target "
                                     f"{np.round(x.p[k], 4).tolist()} m")
        J = kin.jacobian(qk)
        _check_singular(where, J, singular, t, x.p[k])
        vk = _right_inverse(J, xd[k])
        ak = _right_inverse(J, xdd[k] - kin.drift(qk, vk))
        miss = max(float(np.abs(J @ vk - xd[k]).max()), 0.0)
        if miss > 1e-9 * (1 + float(np.abs(xd[k]).max())):
            raise TaskSpaceError(f"{where} cannot move along the path at t = {t:.3f} s: the "
                                 f"joints miss its velocity by {miss:.3g} (m/s or rad/s); the "
                                 f"path leaves the directions the frame can move in")
        if k:
            coords = coords + pin.difference(model, q_prev, qk)  # continuous through ±π
        q_prev = qk
        Q[k], V[k], A[k] = coords, vk, ak
        for j in np.flatnonzero((coords < lo) | (coords > hi)):
            raise TaskSpaceError(f"{where} needs joint {names[j]!r} at {coords[j]:.4g} rad at "
                                 f"t = {t:.3f} s, beyond its limits [{lo[j]:.4g}, {hi[j]:.4g}]")
        for j in np.flatnonzero(np.abs(vk) > vmax):
            raise TaskSpaceError(f"{where} needs joint {names[j]!r} at {vk[j]:.4g} rad/s at "
                                 f"t = {t:.3f} s, beyond its velocity limit {vmax[j]:.4g} rad/s")
    joint = PiecewiseQuintic(times=times, positions=Q, velocities=V, accelerations=A)
    return TaskReference(kind=kind, frame=frame, target=target, joint=joint,
                         orientation_free=orientation_free)


# --------------------------------------------------------------------------- the four kinds


def _orientation(value: str) -> bool:
    if value not in ("hold", "free"):
        raise ParameterError(f"task orientation must be 'hold' or 'free', got {value!r}")
    return value == "free"


def _path(kind: str, p0: np.ndarray, R0: np.ndarray, free: bool, keys: dict[str, Any]) -> TaskPath:
    """The target path of ``kind`` from the frame's initial pose (p0, R0)."""
    held = None if free else R0
    if kind in ("pose", "line"):
        if kind == "pose":
            goal = _vec3("pose position", keys.pop("position"))
            rpy = keys.pop("rpy", None)
            R1 = held if rpy is None else rpy_matrix("pose rpy", rpy)
            if rpy is not None and free:
                raise ParameterError("pose: rpy given with orientation = 'free'")
        else:
            goal, R1 = _vec3("line end", keys.pop("end")), held
        duration = positive(f"{kind} duration", float(keys.pop("duration", 2.0)))
        rot = None if R1 is None else np.stack([R0, R1])
        return Segments(times=np.array([0.0, duration]), positions=np.stack([p0, goal]),
                        rotations=rot)
    if kind == "poses":
        times = np.asarray(keys.pop("times"), float).ravel()
        pos = np.asarray(keys.pop("positions"), float)
        if pos.ndim != 2 or pos.shape != (times.size, 3):
            raise ParameterError(f"poses positions must be one [x, y, z] per time ({times.size}), "
                                 f"got shape {pos.shape}")
        rpy = keys.pop("rpy", None)
        rots = None if free else np.broadcast_to(R0, (times.size, 3, 3))
        if rpy is not None:
            r = np.asarray(rpy, float)
            if r.shape != (times.size, 3):
                raise ParameterError(f"poses rpy must be one [roll, pitch, yaw] per time "
                                     f"({times.size}), got shape {r.shape}")
            rots = np.stack([rpy_matrix("poses rpy", x) for x in r])
        if times.size and times[0] > 0:  # start where the frame is
            times = np.r_[0.0, times]
            pos = np.vstack([p0, pos])
            rots = None if rots is None else np.vstack([R0[None], rots])
        return Segments(times=times, positions=pos, rotations=rots)
    if kind == "circle":
        radius = positive("circle radius", float(keys.pop("radius", 0.05)))
        period = positive("circle period", float(keys.pop("period", 4.0)))
        ramp = float(keys.pop("ramp", 0.5))
        if not ramp >= 0:
            raise ParameterError(f"circle ramp must be ≥ 0 s, got {ramp}")
        normal = _vec3("circle normal", keys.pop("normal", (0.0, 0.0, 1.0)))
        if np.linalg.norm(normal) == 0:
            raise ParameterError("circle normal must not be zero")
        normal = normal / np.linalg.norm(normal)
        center = keys.pop("center", None)
        if center is None:  # through the initial position, centred along world x in the plane
            axis = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
            if np.linalg.norm(axis) < 1e-6:
                axis = np.array([0.0, 1.0, 0.0]) - normal[1] * normal
            c = p0 + radius * axis / np.linalg.norm(axis)
            start = p0
        else:  # the start: the point of the circle nearest the frame's initial position
            c = _vec3("circle center", center)
            d = (p0 - c) - np.dot(p0 - c, normal) * normal
            if np.linalg.norm(d) < 1e-9:
                d = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
            start = c + radius * d / np.linalg.norm(d)
        return Circle(center=c, normal=normal, start=start, period=period, ramp=ramp, R=held)
    raise ParameterError(f"unknown task reference type {kind!r}")


#: The task-space reference types and the keys each takes beside ``frame``, ``orientation``,
#: ``start`` (joint coordinates [rad] the frame starts from; default the robot's home) and
#: ``step`` (the resolution's sample period [s]).
TASK_KEYS: dict[str, tuple[str, ...]] = {
    "pose": ("position", "rpy", "duration"),
    "line": ("end", "duration"),
    "circle": ("radius", "period", "center", "normal", "ramp"),
    "poses": ("times", "positions", "rpy"),
}
COMMON_KEYS = ("frame", "orientation", "start", "step")


def task_reference(kind: str, model: pin.Model, home: np.ndarray, horizon: float,
                   joint_names: tuple[str, ...] = (), **keys: Any) -> TaskReference:
    """The task reference ``kind`` for ``model`` (keys: :data:`TASK_KEYS`, :data:`COMMON_KEYS`),
    resolved over [0, ``horizon``] s. The frame starts at rest at the joint coordinates
    ``start`` (default ``home`` (nv,) [rad]).
    """
    check_name("task reference type", kind, TASK_KEYS)
    check_keys(f"task reference {kind!r}", keys, (*TASK_KEYS[kind], *COMMON_KEYS))
    keys = dict(keys)
    frame = keys.pop("frame", None) or default_frame(model)
    fid = frame_id(model, frame)
    free = _orientation(keys.pop("orientation", "hold"))
    start = np.asarray(keys.pop("start", home), dtype=float)
    if start.shape != (model.nv,):
        raise ParameterError(f"task start must have one value per joint ({model.nv}), got "
                             f"{start.tolist()}")
    step = float(keys.pop("step", 1e-3))
    q0 = pin.integrate(model, pin.neutral(model), start)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q0)
    p0, R0 = data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()
    try:
        target = _path(kind, p0, R0, free, keys)
    except KeyError as exc:
        raise ParameterError(f"task reference {kind!r} needs {exc.args[0]!r}") from None
    return resolve(model, frame, target, q0, horizon, kind=kind, step=step,
                   joint_names=joint_names, orientation_free=free)


def target_sample(reference: TaskReference, times: ArrayLike) -> TaskSample:
    """The target path of a task reference at ``times`` (T,) [s]."""
    return reference.target.sample(times)
