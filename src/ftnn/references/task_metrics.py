"""Task-space results of a run whose reference is a task path: where the frame went and where it
should have gone, logged as diagnostics (so a saved run keeps them), and the task indices.

Diagnostics (first axis = sample, as every array of a result): ``task_position`` (N+1, 3) and
``task_target`` (N+1, 3) [m, world frame], ``task_position_error`` (N+1,) [m] (the distance
between them), ``task_orientation_error`` (N+1,) [rad] (the angle of R_dᵀ R; absent when the
orientation is free).
"""

from __future__ import annotations

from dataclasses import replace
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from .blend import Blend
from .task_space import TaskReference, frame_id

if TYPE_CHECKING:
    from ..simulation import SimulationResult
    from .trajectories import Trajectory

__all__ = ["frame_errors", "task_indices", "task_of", "task_summary", "with_task_trace"]


def task_of(reference: Trajectory) -> TaskReference | None:
    """The task reference behind ``reference`` (itself, or the path of a blend), else None."""
    if isinstance(reference, TaskReference):
        return reference
    if isinstance(reference, Blend):
        return task_of(reference.path)
    return None


def frame_errors(task: TaskReference, model: pin.Model, t: np.ndarray, q: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Where ``task``'s frame is at the configurations ``q`` (T, nq) at ``t`` (T,) [s], its
    target there, the distance between them [m] and the angle of R_dᵀ R [rad] (None when the
    orientation is free): (p (T, 3), p_d (T, 3), (T,), (T,) or None).
    """
    data = model.createData()
    fid = frame_id(model, task.frame)
    target = task.target.sample(t)
    p = np.empty((t.size, 3))
    angle = np.empty(t.size)
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        oMf = data.oMf[fid]
        p[k] = oMf.translation
        if target.R is not None:
            angle[k] = np.linalg.norm(pin.log3(target.R[k].T @ oMf.rotation))
    return p, target.p, np.linalg.norm(p - target.p, axis=1), None if target.R is None else angle


def with_task_trace(result: SimulationResult, reference: Trajectory,
                    model: pin.Model) -> SimulationResult:
    """``result`` with the task diagnostics (module docstring) when ``reference`` is a task path,
    and ``provenance["task_frame"]``; otherwise ``result`` itself.
    """
    task = task_of(reference)
    if task is None or result.q.shape[0] == 0:
        return result
    p, target, distance, angle = frame_errors(task, model, result.t, result.q)
    extra = {"task_position": p, "task_target": target, "task_position_error": distance}
    if angle is not None:
        extra["task_orientation_error"] = angle
    return replace(result, diagnostics=MappingProxyType({**result.diagnostics, **extra}),
                   provenance={**result.provenance, "task_frame": task.frame,
                               "task_type": task.kind})


def task_indices(t: np.ndarray, position_error: np.ndarray, orientation_error: np.ndarray | None,
                 settle: float) -> dict[str, float | None]:
    """``position_error_rms``, ``position_error_max`` [m] and ``orientation_error_max`` [rad]
    (None without an orientation error) of the samples at ``t`` (T,) [s] from ``settle`` s on.
    """
    if settle < 0:
        raise ParameterError(f"settle window must be ≥ 0 s, got {settle}")
    after = t >= t[0] + settle - 1e-12
    if not after.any():
        raise ParameterError(f"settle window {settle} s is longer than the run "
                             f"({t[-1] - t[0]} s)")
    e = position_error[after]
    return {"position_error_rms": float(np.sqrt(np.mean(e**2))),
            "position_error_max": float(e.max()),
            "orientation_error_max": (None if orientation_error is None
                                      else float(orientation_error[after].max()))}


def task_summary(result: SimulationResult, settle: float = 1.0) -> dict[str, Any] | None:
    """The task indices of a run with task diagnostics, else None: ``position_error_rms`` and
    ``position_error_max`` [m] and ``orientation_error_max`` [rad] (None when the orientation is
    free), all after ``settle`` s; ``frame`` and ``settle_s``.
    """
    d = result.diagnostics
    if "task_position_error" not in d:
        return None
    if settle < 0:
        raise ParameterError(f"settle window must be ≥ 0 s, got {settle}")
    if not (result.t >= result.t[0] + settle - 1e-12).any():
        raise ParameterError(f"settle window {settle} s is longer than the run ({result.duration} s)")
    return {"frame": result.provenance.get("task_frame", ""),
            **task_indices(result.t, d["task_position_error"], d.get("task_orientation_error"),
                           settle),
            "settle_s": settle}
