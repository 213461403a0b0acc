"""Task-space references: a path of one frame, resolved before the run into joint space.

The resolution samples the target path every ``step`` seconds and, at each sample t_k:

1. solves the closed-loop inverse kinematics x(q_k) = x_d(t_k) by damped least squares
   (``dq = Jᵀ (J Jᵀ + λ² I)⁻¹ e``, Newton steps from the previous solution advanced by its own
   velocity and acceleration, until ‖e‖ < ``tol``: to round-off), with ``e`` the position error
   and, unless the orientation is free, the rotation error log(R_d Rᵀ), both in the world frame;
2. takes q̇_k from the differential IK of :mod:`.ik` where the arm is redundant for the task
   (J v = ẋ_d exactly, the joint limits as constraints, a low-weight posture task for the
   redundant joints), else q̇_k = J⁺ ẋ_d (J⁺ the minimum-norm right inverse, the one solution);
3. takes q̈_k as the rate of change of q̇ between samples corrected in the row space of J, so
   that J q̈ + J̇ q̇ = ẍ_d (J̇ q̇ from Pinocchio's classical frame acceleration at zero joint
   acceleration): without redundancy q̈_k = J⁺ (ẍ_d − J̇ q̇_k). J q̇ = ẋ and J q̈ + J̇ q̇ = ẍ
   hold to round-off at every sample;
4. refuses, naming the frame and the time, a target the IK cannot reach (with the distance
   left), a Jacobian whose smallest singular value is below ``singular`` (a singularity on the
   path), a path the joint limits leave no velocity for (naming the joint and the bounds), or a
   joint beyond its position or velocity limit (naming the joint); with ``beyond_limits`` the
   limits' refusals are one warning instead.

The joint-space reference is the C² quintic spline of :mod:`.spline` through the (q_k, q̇_k, q̈_k),
exact at the samples (the control instants when ``step`` is the control period). It uses the
robot's (true) model: the kinematics are the robot's; a perturbed nominal model differs only in
its inertial parameters, so the path would be the same.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..errors import BeyondLimitsWarning, ParameterError, TaskStartWarning, UnknownNameError, user_stacklevel
from ..robot.limits import joint_limits
from ..validation import check_keys, check_name, did_you_mean, positive, strict_keywords
from .ik import IKSettings, LimitsInfeasible, QPVelocity
from .segments import SEGMENT_KEYS, segment_path, sequence_path
from .spline import PiecewiseQuintic
from .start import FEASIBLE_ROUNDS, SINGULAR_START, feasible_start, nearby_start, smallest_singular
from .task_paths import TaskPath, TaskSample
from .trajectories import Trajectory

__all__ = ["TaskReference", "TaskSpaceError", "default_frame", "frame_id", "frame_pose", "resolve",
           "task_reference"]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class TaskSpaceError(ParameterError):
    """A task-space target the robot cannot follow (names the frame, the time and why).

    ``at``: the time on the path [s] the resolution was refused at (None: not a point of the
    path, as an arm with too few joints).
    """

    def __init__(self, message: str, at: float | None = None) -> None:
        super().__init__(message)
        self.at = at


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


def frame_pose(model: pin.Model, name: str, coords: np.ndarray) -> dict[str, Any]:
    """Where frame ``name`` is at the joint coordinates ``coords`` (nv,) [rad or m], as JSON
    values: ``frame``, ``start`` (coords), ``position`` [m] and ``rotation`` (3 × 3) in the world,
    ``rpy`` [rad] (Pinocchio's convention, R = Rz(y) Ry(p) Rx(r)), ``smallest_singular_value``
    of its Jacobian (6 rows, world-aligned), and where that is below
    :data:`ftnn.references.start.SINGULAR_START`, ``suggested_start``: a nearby well-conditioned
    posture (:func:`ftnn.references.start.nearby_start`), else None.
    """
    fid = frame_id(model, name)
    coords = np.asarray(coords, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.integrate(model, pin.neutral(model), coords))
    oMf = data.oMf[fid]
    sigma = smallest_singular(model, fid, 6, coords)
    suggested = nearby_start(model, fid, 6, coords)[0] if sigma < SINGULAR_START else None
    return {"frame": name, "start": coords.tolist(), "position": oMf.translation.tolist(),
            "rotation": oMf.rotation.tolist(),
            "rpy": np.asarray(pin.rpy.matrixToRpy(oMf.rotation)).tolist(),
            "smallest_singular_value": sigma,
            "suggested_start": None if suggested is None else suggested.tolist()}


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
                             f"{np.round(p, 4).tolist()} m", at=t)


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
            orientation_free: bool = False, ik: IKSettings | None = None,
            beyond_limits: bool = False) -> TaskReference:
    """Resolve ``target`` for ``frame`` over [0, ``horizon``] s from ``q_start`` (nq,) (module doc).

    ``damping`` λ of the least squares; ``tol`` the IK residual [m, rad]; ``singular`` the
    smallest singular value of J allowed [m or rad per rad]; ``ik`` the differential IK's
    posture and limits (:class:`ftnn.references.ik.IKSettings`; the posture is ``q_start``);
    ``beyond_limits``: a path only the limits refuse is resolved without them, with a
    :class:`ftnn.errors.BeyondLimitsWarning` saying what the refusal would have been.
    """
    positive("task step", step)
    positive("task horizon", horizon)
    fid = frame_id(model, frame)
    _check_orientation(model, orientation_free, kind, frame)
    kin = _Kinematics(model, fid, slice(0, 3) if orientation_free else slice(0, 6))
    names = joint_names or tuple(model.names[1:])
    n = int(np.ceil(horizon / step - 1e-9))
    times = np.minimum(np.arange(n + 1) * step, horizon)
    x = target.sample(times)
    xd = np.concatenate([x.v, x.w], axis=1)[:, kin.rows]
    xdd = np.concatenate([x.a, x.dw], axis=1)[:, kin.rows]
    where = f"task reference {kind!r}: frame {frame!r}"
    _check_reach(model, fid, np.asarray(q_start, float), times, x.p, where)
    ik = ik or IKSettings()
    redundant = kin.rows.stop < model.nv
    limited = _Limited(where, names, beyond_limits, model)
    solvers = [QPVelocity(model, fid, kin.rows, q_start, step, replace(ik, limits=lim))
               for lim in ((ik.limits, False) if ik.limits else (False,))] if redundant else []
    q = np.array(q_start, dtype=float)
    coords = pin.difference(model, pin.neutral(model), q)
    Q = np.empty((n + 1, model.nv))
    V, A = np.empty_like(Q), np.empty_like(Q)
    drift = np.empty((n + 1, kin.rows.stop))
    jacobians = np.empty((n + 1, kin.rows.stop, model.nv))
    q_prev = q
    for k, t in enumerate(times):
        guess = q if not k else pin.integrate(model, q_prev, V[k - 1] * (t - times[k - 1])
                                              + 0.5 * A[k - 1] * (t - times[k - 1]) ** 2)
        qk = _project(kin, guess, x.p[k], None if x.R is None else x.R[k], damping, tol,
                      max_iterations, where, t, singular)
        J = kin.jacobian(qk)
        _check_singular(where, J, singular, t, x.p[k])
        if redundant:
            vk = _qp_velocity(solvers, qk, J, xd[k], limited, t, x.p[k])
        else:
            vk = _right_inverse(J, xd[k])
        miss = float(np.abs(J @ vk - xd[k]).max())
        if miss > 1e-9 * (1 + float(np.abs(xd[k]).max())):
            raise TaskSpaceError(f"{where} cannot move along the path at t = {t:.3f} s: the "
                                 f"joints miss its velocity by {miss:.3g} (m/s or rad/s); the "
                                 f"path leaves the directions the frame can move in", at=float(t))
        drift[k], jacobians[k] = xdd[k] - kin.drift(qk, vk), J
        rate = (vk - V[k - 1]) / (t - times[k - 1]) if k else np.zeros(model.nv)
        A[k] = rate + _right_inverse(J, drift[k] - J @ rate)  # predictor: J a + J̇ v = ẍ
        if k:
            coords = coords + pin.difference(model, q_prev, qk)  # continuous through ±π
        q_prev = qk
        Q[k], V[k] = coords, vk
        limited.check(t, coords, vk)
    A = _accelerations(times, V, jacobians, drift)
    joint = PiecewiseQuintic(times=times, positions=Q, velocities=V, accelerations=A)
    return TaskReference(kind=kind, frame=frame, target=target, joint=joint,
                         orientation_free=orientation_free)


def _check_orientation(model: pin.Model, free: bool, kind: str, frame: str) -> None:
    """Refuse holding an orientation with fewer than 6 joints (it takes 6)."""
    if not free and model.nv < 6:
        raise TaskSpaceError(f"task reference {kind!r}: frame {frame!r}: holding a position and "
                             f"an orientation takes 6 joints, this arm has {model.nv}; use "
                             f"orientation = 'free' (position only)")


def _check_reach(model: pin.Model, fid: int, q_start: np.ndarray, times: np.ndarray,
                 p: np.ndarray, where: str) -> None:
    """Refuse a target beyond the chain's reach (a bound from its link lengths), before solving."""
    origin, reach = _reach(model, fid, q_start)
    beyond = np.linalg.norm(p - origin, axis=1) - reach
    if beyond.max() > 0:
        k, w = int(np.argmax(beyond > 0)), int(np.argmax(beyond))
        raise TaskSpaceError(f"{where} cannot reach the target from t = {times[k]:.3f} s on (out "
                             f"of reach): up to {beyond[w]:.3g} m beyond its reach of "
                             f"{reach:.3g} m from the first joint, at t = {times[w]:.3f} s, "
                             f"target {np.round(p[w], 4).tolist()} m", at=float(times[k]))


def _project(kin: _Kinematics, guess: np.ndarray, pd: np.ndarray, Rd: np.ndarray | None,
             damping: float, tol: float, max_iterations: int, where: str, t: float,
             singular: float) -> np.ndarray:
    """The configuration nearest ``guess`` on the target pose: damped least-squares Newton steps
    (each in the row space of J, so the redundant joints keep the guess's) until ‖e‖ < ``tol``.
    """
    eye = damping**2 * np.eye(kin.rows.stop)
    qk = guess
    for _ in range(max_iterations):
        p, R = kin.pose(qk)
        e = _error(p, R, pd, Rd)
        if np.linalg.norm(e) < tol:
            return qk
        J = kin.jacobian(qk)
        qk = pin.integrate(kin.model, qk, J.T @ np.linalg.solve(J @ J.T + eye, e))
    p, R = kin.pose(qk)
    e = _error(p, R, pd, Rd)
    if np.linalg.norm(e) > 1e3 * tol:
        _check_singular(where, kin.jacobian(qk), 10 * singular, t, pd)
        raise TaskSpaceError(f"{where} cannot reach the target at t = {t:.3f} s: "
                             f"{np.linalg.norm(e[:3]):.3g} m away (out of reach), target "
                             f"{np.round(pd, 4).tolist()} m", at=t)
    return qk


def _qp_velocity(solvers: list[QPVelocity], q: np.ndarray, J: np.ndarray, xd: np.ndarray,
                 limited: _Limited, t: float, p: np.ndarray) -> np.ndarray:
    """The QP's joint velocity (:mod:`.ik`); where the limits leave none, the refusal (or, with
    ``beyond_limits``, its warning and the limit-free QP's velocity).
    """
    try:
        return solvers[0](q, J, xd)
    except LimitsInfeasible as exc:
        j = exc.joint
        model = solvers[0].model
        at = pin.difference(model, pin.neutral(model), q)[j]
        lo, hi = joint_limits(model)
        digits = _digits(exc.value, *exc.bound)
        sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
        limited.refuse(f"cannot follow the path within the joint limits at t = {t:.3f} s, "
                       f"target {np.round(p, 4).tolist()} m: it needs joint "
                       f"{limited.names[j]!r} at {exc.value:.{digits}g} rad/s, outside the "
                       f"[{exc.bound[0]:.{digits}g}, {exc.bound[1]:.{digits}g}] rad/s its "
                       f"velocity limit {model.velocityLimit[j]:.4g} rad/s and its position "
                       f"limits [{lo[j]:.4g}, {hi[j]:.4g}] allow at {at:.4g} rad (smallest "
                       f"singular value of the frame's Jacobian there {sigma:.2g})", t)
        return solvers[-1](q, J, xd)


def _digits(value: float, *bounds: float) -> int:
    """Significant digits (4 to 8) that print ``value`` unlike each of ``bounds`` (in absolute
    value), so a velocity just past its limit does not read as equal to it.
    """
    digits = 4
    while digits < 8 and f"{abs(value):.{digits}g}" in [f"{abs(b):.{digits}g}" for b in bounds]:
        digits += 1
    return digits


def _accelerations(times: np.ndarray, V: np.ndarray, jacobians: np.ndarray,
                   drift: np.ndarray) -> np.ndarray:
    """q̈ at each sample: the rate of change of q̇ (central differences, one-sided at the ends),
    corrected in the row space of J so that J q̈ + J̇ q̇ = ẍ holds exactly. Where J has no null
    space this is J⁺ (ẍ − J̇ q̇), the only solution; where it has one, the null-space part of q̈
    is the derivative of the null-space part of q̇ (the posture's and the limits' motion).
    """
    rate = np.gradient(V, times, axis=0) if times.size > 2 else np.zeros_like(V)
    residual = drift - np.einsum("kij,kj->ki", jacobians, rate)
    if jacobians.shape[1] <= jacobians.shape[2]:  # full row rank (checked): all samples at once
        JJt = np.einsum("kij,klj->kil", jacobians, jacobians)
        y = np.linalg.solve(JJt, residual[..., None])[..., 0]
        return rate + np.einsum("kij,ki->kj", jacobians, y)
    return rate + np.stack([_right_inverse(J, r) for J, r in zip(jacobians, residual)])


class _Limited:
    """The joint-limit checks of one resolution: refuse, or with ``beyond_limits`` warn once."""

    def __init__(self, where: str, names: tuple[str, ...], beyond_limits: bool,
                 model: pin.Model) -> None:
        self.where, self.names, self.beyond, self.warned = where, names, beyond_limits, False
        self.lo, self.hi = joint_limits(model)
        limit = np.asarray(model.velocityLimit)
        self.vmax = np.where(limit > 0, limit, np.inf)

    def refuse(self, why: str, t: float) -> None:
        """Raise :class:`TaskSpaceError` "``where`` ``why``" (refused at ``t`` [s]), or warn it
        (once) with beyond_limits.
        """
        line = f"{self.where} {why}"
        if not self.beyond:
            raise TaskSpaceError(f"{line} (pass --beyond-limits / beyond_limits=True to run it "
                                 f"anyway)", at=t)
        if not self.warned:
            self.warned = True
            warnings.warn(f"{line} (run anyway: beyond_limits)", BeyondLimitsWarning,
                          stacklevel=user_stacklevel())

    def check(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        """One sample's coordinates ``q`` and velocity ``v`` (nv,) within the position and the
        velocity limits (to 1e-9), checked as the resolution goes: the first breach is said.
        """
        tol = 1e-9
        lo, hi, vmax = self.lo, self.hi, self.vmax
        for j in np.flatnonzero((q < lo - tol) | (q > hi + tol)):
            d = _digits(q[j], lo[j], hi[j])
            self.refuse(f"needs joint {self.names[j]!r} at {q[j]:.{d}g} rad at t = {t:.3f} s, "
                        f"beyond its limits [{lo[j]:.{d}g}, {hi[j]:.{d}g}]", t)
            return
        for j in np.flatnonzero(np.abs(v) > vmax * (1 + tol)):
            d = _digits(v[j], vmax[j])
            self.refuse(f"needs joint {self.names[j]!r} at {v[j]:.{d}g} rad/s at t = {t:.3f} s, "
                        f"beyond its velocity limit {vmax[j]:.{d}g} rad/s", t)
            return


# --------------------------------------------------------------------------- the task types


def _orientation(value: str) -> bool:
    if value not in ("hold", "free"):
        raise ParameterError(f"task orientation must be 'hold' or 'free', got {value!r}")
    return value == "free"


#: The task-space reference types and the keys each takes beside :data:`COMMON_KEYS`: the segment
#: types of :mod:`.segments` on their own, and ``sequence`` (a list of ``segments``).
TASK_KEYS: dict[str, tuple[str, ...]] = {
    **{kind: keys for kind, keys in SEGMENT_KEYS.items() if kind != "hold"},
    "sequence": ("segments", "stop"),
}
#: Keys of every task type: ``frame``, ``orientation``, ``start`` (joint coordinates [rad] the
#: frame starts from; default the robot's home), ``step`` (the resolution's sample period [s]).
COMMON_KEYS = ("frame", "orientation", "start", "step")


def task_reference(kind: str, model: pin.Model, home: np.ndarray, horizon: float,
                   joint_names: tuple[str, ...] = (), *, beyond_limits: bool = False,
                   ik: IKSettings | None = None, **keys: Any) -> TaskReference:
    """The task reference ``kind`` for ``model`` (keys: :data:`TASK_KEYS`, :data:`COMMON_KEYS`),
    resolved over [0, ``horizon``] s. The frame starts at rest at the joint coordinates
    ``start`` (default ``home`` (nv,) [rad]); where that posture is singular for the frame
    (:mod:`.start`), a default start is replaced by a nearby well-conditioned one, with a
    :class:`ftnn.errors.TaskStartWarning` giving it, and a given ``start`` is refused with it.
    ``beyond_limits`` and ``ik``: as :func:`resolve` takes them.
    """
    check_name("task reference type", kind, TASK_KEYS)
    check_keys(f"task reference {kind!r}", keys, (*TASK_KEYS[kind], *COMMON_KEYS))
    keys = dict(keys)
    frame = keys.pop("frame", None) or default_frame(model)
    fid = frame_id(model, frame)
    free = _orientation(keys.pop("orientation", "hold"))
    given = keys.get("start") is not None
    start = np.asarray(keys.pop("start", None) if given else home, dtype=float)
    keys.pop("start", None)
    if start.shape != (model.nv,):
        raise ParameterError(f"task start must have one value per joint ({model.nv}), got "
                             f"{start.tolist()}")
    _check_orientation(model, free, kind, frame)
    start = _conditioned_start(model, fid, frame, kind, 3 if free else 6, start, given)
    step = float(keys.pop("step", 1e-3))
    if kind == "sequence" and "segments" not in keys:
        raise ParameterError("task reference 'sequence' needs 'segments'")

    def from_start(coords: np.ndarray, at_step: float, beyond: bool) -> TaskReference:
        """The task from the joint coordinates ``coords`` (its relative targets from there)."""
        q0 = pin.integrate(model, pin.neutral(model), coords)
        data = model.createData()
        pin.framesForwardKinematics(model, data, q0)
        p0, R0 = data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy()
        held = None if free else R0
        if kind == "sequence":
            target: TaskPath = sequence_path(keys["segments"], p0, held,
                                             stop=keys.get("stop", True))
        else:
            target = segment_path(kind, p0, held, keys)[0]
        return resolve(model, frame, target, q0, horizon, kind=kind, step=at_step,
                       joint_names=joint_names, orientation_free=free, ik=ik,
                       beyond_limits=beyond)

    try:
        return from_start(start, step, beyond_limits)
    except TaskSpaceError as exc:
        if exc.at is None:
            raise
        raise TaskSpaceError(f"{exc}{_feasible_hint(model, fid, start, exc.at, step, from_start)}",
                             at=exc.at) from None


#: The sample period [s] at which :func:`_feasible_hint` screens a start (the start it names
#: is then checked at the task's own step).
SCREEN_STEP = 1e-2


def _feasible_hint(model: pin.Model, fid: int, start: np.ndarray, at: float, step: float,
                   from_start: Any) -> str:
    """The end of a refusal at ``at`` [s] from ``start``: a nearby start from which the task is
    solved (:func:`ftnn.references.start.feasible_start`; each start screened at
    :data:`SCREEN_STEP`, the one named resolved at ``step``), with where the frame starts there
    and the peak joint velocity over its limit; else that none was found.
    """
    coarse = max(step, SCREEN_STEP)
    vmax = np.asarray(model.velocityLimit, dtype=float)
    vmax = np.where(vmax > 0, vmax, np.inf)
    peak: dict[bytes, float] = {}

    def attempt(coords: np.ndarray) -> float:
        try:
            ref = from_start(coords, coarse, False)
            if coarse != step:
                ref = from_start(coords, step, False)
        except TaskSpaceError as exc:
            return -np.inf if exc.at is None else float(exc.at)
        except ParameterError:  # e.g. a sequence's absolute circle no longer on the path
            return -np.inf
        peak[coords.tobytes()] = float(np.max(np.abs(ref.joint.velocities) / vmax))
        return np.inf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BeyondLimitsWarning)
        found = feasible_start(model, start, attempt, reached=at)
    if found is None:
        return (f"; no start up to {FEASIBLE_ROUNDS} joint moves of 0.2 or 0.4 rad from this one "
                f"solves it")
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.integrate(model, pin.neutral(model), found))
    where = (np.round(data.oMf[fid].translation, 4) + 0.0).tolist()  # no -0.0
    text = "start=[" + ", ".join(f"{x:g}" for x in found) + "]"
    rate = peak.get(found.tobytes())
    speed = "" if rate is None else f", its joints at most {rate:.2f} of their velocity limits"
    return (f"; it is solved from the nearby {text} (the frame starting at {where} m{speed}): "
            f"pass that start")


def _conditioned_start(model: pin.Model, fid: int, frame: str, kind: str, rows: int,
                       start: np.ndarray, given: bool) -> np.ndarray:
    """``start``, or where the frame's Jacobian is singular there, a nearby posture (module doc
    of :mod:`.start`): used with a warning for the default start, suggested in the refusal of a
    given one.
    """
    sigma = smallest_singular(model, fid, rows, start)
    if sigma >= SINGULAR_START:
        return start
    better, s_new = nearby_start(model, fid, rows, start)
    text = "start=[" + ", ".join(f"{x:g}" for x in better) + "]"
    where = f"task reference {kind!r}: frame {frame!r}"
    now = np.round(start, 4).tolist()
    if given:
        raise TaskSpaceError(f"{where} starts at a singularity at start = {now} (smallest "
                             f"singular value of its Jacobian {sigma:.2g} < {SINGULAR_START:g}); "
                             f"a nearby well-conditioned posture: {text} (smallest singular "
                             f"value {s_new:.2g})")
    warnings.warn(f"{where}: the robot's home {now} is singular for the frame (smallest singular "
                  f"value of its Jacobian {sigma:.2g}); starting from the nearby posture {text} "
                  f"instead (smallest singular value {s_new:.2g}); pass {text} or another start "
                  f"to choose it", TaskStartWarning, stacklevel=user_stacklevel())
    return better


def target_sample(reference: TaskReference, times: ArrayLike) -> TaskSample:
    """The target path of a task reference at ``times`` (T,) [s]."""
    return reference.target.sample(times)
