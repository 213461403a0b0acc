"""The user reference types, registered in :data:`ftnn.references.trajectories.REFERENCES` beside the
demonstration ones: ``waypoints``, ``file`` and the task-space ``pose``, ``line``, ``circle``,
``poses`` and ``sequence``. Each factory takes the run's :class:`ftnn.registry.BuildContext`: the robot (joint
names, model), the duration (a task path is resolved over it) and the control period (the IK's
sample period).

These references describe a task the robot executes, so by default a run starts on them at rest
(no initial offset) and, if the initial state is not the path's, the reference blends into its
path from the initial state (:mod:`.blend`); the demonstration references keep the 0.1 rad
offset of a convergence study (:meth:`ftnn.scenario.Scenario.start_offset`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..registry import BuildContext
from .from_file import from_file
from .task_space import COMMON_KEYS, TASK_KEYS, task_reference
from .trajectories import REFERENCES, Trajectory
from .waypoints import waypoints

__all__ = ["TASK_TYPES", "USER_TYPES", "is_task_type"]

#: The task-space reference types.
TASK_TYPES: tuple[str, ...] = tuple(TASK_KEYS)
#: Every user reference type (the run starts on them by default).
USER_TYPES: tuple[str, ...] = ("waypoints", "file", *TASK_TYPES)


def is_task_type(kind: str) -> bool:
    """Whether ``kind`` is a task-space reference type."""
    return kind in TASK_TYPES


def _plain(value: Any) -> Any:
    """A frozen scenario value (tuples) as an array where numeric, a table (a sequence's
    segment) as a dict of plain values, else as it is.
    """
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        if value and all(isinstance(v, Mapping) for v in value):
            return [_plain(v) for v in value]
        try:
            return np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            return list(value)
    return value


@REFERENCES.register("waypoints")
def _waypoints(ctx: BuildContext, *, times: Any, positions: Any, holds: Any = 0.0) -> Trajectory:
    """Timed joint positions joined by a C² spline, exactly through each (docs/tasks.md)."""
    return waypoints(_plain(times), _plain(positions), holds=_plain(holds), nv=ctx.nv)


@REFERENCES.register("file")
def _file(ctx: BuildContext, *, path: str) -> Trajectory:
    """A CSV or NPZ trajectory, reproduced at its samples (docs/tasks.md)."""
    return from_file(path, ctx.require_robot("a file reference").joint_names)


def _task(kind: str) -> Callable[..., Trajectory]:
    """The factory of task-space type ``kind`` (keys: ``TASK_KEYS[kind]`` and ``COMMON_KEYS``)."""
    def make(ctx: BuildContext, **keys: Any) -> Trajectory:
        robot = ctx.require_robot(f"a task-space {kind!r} reference")
        if ctx.duration is None:
            raise ParameterError(f"a task-space {kind!r} reference needs the run's duration")
        given = {k: _plain(v) for k, v in keys.items() if v is not None}
        given.setdefault("step", ctx.control_dt)
        return task_reference(kind, robot.model, robot.home(), ctx.duration, robot.joint_names,
                              beyond_limits=ctx.beyond_limits, **given)
    make.__doc__ = f"The frame's {kind} in the world, resolved by inverse kinematics (docs/tasks.md)."
    return make


for _kind in TASK_TYPES:
    REFERENCES.register(_kind, _task(_kind), keys=(*TASK_KEYS[_kind], *COMMON_KEYS))
