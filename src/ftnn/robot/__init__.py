"""The robot stage: a description (bundled, example-robot-data or a path) to a checked, reduced arm.

One job per module: :mod:`.sources` (where a name's URDF is), :mod:`.description` (a file to the
text the model is built from: URDF, xacro rendered by :mod:`.xacro_render`, inertials added by
:mod:`.geometry_inertia`, SDF refused), :mod:`.mjcf` (an MJCF file to a model with what MuJoCo
compiles), :mod:`.packages` (the ROS package search path of ``$(find pkg)`` and
``package://``), :mod:`.checks` (the XML checks,
every refused item at once), :mod:`.repair` (inertial defects: nearest physical tensor),
:mod:`.base` (the root link fixed to the world; wheels and legs named),
:mod:`.lock` (the arm reduction: grippers, mimic groups, user locks), :mod:`.mass_matrix` (M(q)
of the built model), :mod:`.limits` (joint limits in joint coordinates), :mod:`.report` (what
loading did), :mod:`.load` (the pipeline and :class:`Robot`), :mod:`.catalogue` (which names are
controllable arms). docs/urdf.md has the loading policy.

May import: errors, validation, io and kernels only: the robot stage is the bottom of the
data flow that knows about robots.
"""

from .base import BaseReport, base_report
from .catalogue import RobotStatus, catalogue
from .checks import (
    INERTIA_REPAIR_RTOL,
    INERTIA_RTOL,
    REFUSED_JOINT_TYPES,
    VALID_JOINT_TYPES,
    JointInfo,
    UrdfInfo,
    inspect_urdf,
)
from .limits import joint_limits
from .load import Robot, build_model, load_nominal_urdf, load_robot
from .lock import GRIPPER_PATTERN, LockPlan, MimicGroup, plan_locks
from .mass_matrix import check_mass_matrix
from .repair import Repair, inertia_violation, nearest_physical_inertia, project_moments
from .report import JointReport, LoadReport
from .sources import (
    available_robots,
    bundled_robots,
    bundled_robots_dir,
    example_robot_data_urdf,
)

__all__ = [
    "GRIPPER_PATTERN",
    "INERTIA_REPAIR_RTOL",
    "INERTIA_RTOL",
    "REFUSED_JOINT_TYPES",
    "VALID_JOINT_TYPES",
    "BaseReport",
    "JointInfo",
    "JointReport",
    "LoadReport",
    "LockPlan",
    "MimicGroup",
    "Repair",
    "Robot",
    "RobotStatus",
    "UrdfInfo",
    "available_robots",
    "base_report",
    "build_model",
    "bundled_robots",
    "bundled_robots_dir",
    "catalogue",
    "check_mass_matrix",
    "example_robot_data_urdf",
    "inertia_violation",
    "inspect_urdf",
    "joint_limits",
    "load_nominal_urdf",
    "load_robot",
    "nearest_physical_inertia",
    "plan_locks",
    "project_moments",
]
