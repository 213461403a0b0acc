"""References a user writes down: joint-space waypoints and files, blended starts, and task-space
paths of any frame (absolute or relative targets, sequences of segments) resolved into joint
space by a differential IK with the joint limits as constraints (docs/tasks.md).

Owns: what the robot should do, as a joint-space reference (:mod:`.trajectories`: the
``REFERENCES`` registry). May import: model, robot, registry and below.
"""

from .blend import Blend
from .from_file import ReferenceFileError, from_file
from .spline import PiecewiseQuintic, knot_derivatives
from .waypoints import waypoints

__all__ = ["Blend", "PiecewiseQuintic", "ReferenceFileError", "from_file", "knot_derivatives",
           "waypoints"]
