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

__all__ = ["task_of", "task_summary", "with_task_trace"]


def task_of(reference: Trajectory) -> TaskReference | None:
    """The task reference behind ``reference`` (itself, or the path of a blend), else None."""
    if isinstance(reference, TaskReference):
        return reference
    if isinstance(reference, Blend):
        return task_of(reference.path)
    return None


def with_task_trace(result: SimulationResult, reference: Trajectory,
                    model: pin.Model) -> SimulationResult:
    """``result`` with the task diagnostics (module docstring) when ``reference`` is a task path,
    and ``provenance["task_frame"]``; otherwise ``result`` itself.
    """
    task = task_of(reference)
    if task is None or result.q.shape[0] == 0:
        return result
    data = model.createData()
    fid = frame_id(model, task.frame)
    target = task.target.sample(result.t)
    p = np.empty((result.t.size, 3))
    angle = np.empty(result.t.size)
    for k, q in enumerate(result.q):
        pin.framesForwardKinematics(model, data, q)
        oMf = data.oMf[fid]
        p[k] = oMf.translation
        if target.R is not None:
            angle[k] = np.linalg.norm(pin.log3(target.R[k].T @ oMf.rotation))
    extra = {"task_position": p, "task_target": target.p,
             "task_position_error": np.linalg.norm(p - target.p, axis=1)}
    if target.R is not None:
        extra["task_orientation_error"] = angle
    return replace(result, diagnostics=MappingProxyType({**result.diagnostics, **extra}),
                   provenance={**result.provenance, "task_frame": task.frame,
                               "task_type": task.kind})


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
    after = result.t >= result.t[0] + settle - 1e-12
    if not after.any():
        raise ParameterError(f"settle window {settle} s is longer than the run ({result.duration} s)")
    e = d["task_position_error"][after]
    rot = d.get("task_orientation_error")
    return {"frame": result.provenance.get("task_frame", ""),
            "position_error_rms": float(np.sqrt(np.mean(e**2))),
            "position_error_max": float(e.max()),
            "orientation_error_max": None if rot is None else float(rot[after].max()),
            "settle_s": settle}
