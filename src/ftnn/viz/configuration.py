"""Configurations for the viewer: the reduced arm's q mapped onto the full robot, and frames of a run
resampled at a frame rate (interpolated on the configuration space).
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np
import pinocchio as pin

from ..errors import DimensionError, ParameterError
from ..robot import Robot
from ..simulation import SimulationResult
from ..validation import positive


def full_configuration(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Full-model configuration of a reduced-model configuration ``q`` (shape (robot.nq,)).

    Locked joints keep ``robot.q_full_locked``; each reduced joint's q slice is copied by name.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.model.nq,):
        raise DimensionError(f"q must have shape ({robot.model.nq},), got {q.shape}")
    model, full = robot.model, robot.full_model
    q_full = np.array(robot.q_full_locked, dtype=float, copy=True)
    for j in range(1, model.njoints):
        name = model.names[j]
        if not full.existJointName(name):
            raise ParameterError(f"joint {name!r} of the reduced model is not in the full model")
        src, dst = model.joints[j], full.joints[full.getJointId(name)]
        if src.nq != dst.nq:
            raise ParameterError(f"joint {name!r}: nq {src.nq} in the reduced model, {dst.nq} "
                                 "in the full model")
        q_full[dst.idx_q : dst.idx_q + dst.nq] = q[src.idx_q : src.idx_q + src.nq]
    return q_full


#: The result arrays of configurations a viewer can show: the run's, or the reference's.
Shown = Literal["q", "q_ref"]


def frames(result: SimulationResult, robot: Robot, fps: float = 30,
           which: Shown = "q") -> tuple[np.ndarray, np.ndarray]:
    """Frame times (one per 1/fps over the run, from t[0]) and reduced configurations there.

    ``which`` is ``"q"`` or ``"q_ref"``. Configurations between samples are interpolated on the
    configuration space (``pin.interpolate``). Returns ``(times (F,), q (F, nq))``.
    """
    fps = positive("fps", fps)
    if which not in get_args(Shown):
        raise ParameterError(f"which must be 'q' or 'q_ref', got {which!r}")
    t = np.asarray(result.t, dtype=float)
    qs = np.asarray(getattr(result, which), dtype=float)
    if len(t) == 0:
        raise ParameterError("the result has no samples to show")
    if qs.ndim != 2 or qs.shape != (len(t), robot.model.nq):
        raise DimensionError(f"result.{which} must have shape ({len(t)}, {robot.model.nq}) for "
                             f"robot {robot.name!r}, got {qs.shape}")
    if tuple(result.joint_names) and tuple(result.joint_names) != tuple(robot.joint_names):
        raise ParameterError(f"the result's joints {list(result.joint_names)} are not the robot's "
                             f"{list(robot.joint_names)}")
    n = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) / fps
    out = np.empty((n, qs.shape[1]))
    for k, tk in enumerate(times):
        if len(t) == 1:
            out[k] = qs[0]
            continue
        i = int(np.clip(np.searchsorted(t, tk, side="right") - 1, 0, len(t) - 2))
        span = t[i + 1] - t[i]
        alpha = float(np.clip((tk - t[i]) / span, 0.0, 1.0)) if span > 0 else 0.0
        out[k] = pin.interpolate(robot.model, qs[i], qs[i + 1], alpha)
    return times, out
