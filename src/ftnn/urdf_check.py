"""Compatibility module: the URDF checks now live in :mod:`ftnn.robot`.

:func:`inspect_urdf` (XML checks) is :mod:`ftnn.robot.checks`; :func:`check_mass_matrix` (M(q) of
the built model) is :mod:`ftnn.robot.mass_matrix`. These names stay importable from here.
"""

from .robot.checks import (
    INERTIA_REPAIR_RTOL,
    INERTIA_RTOL,
    VALID_JOINT_TYPES,
    JointInfo,
    UrdfInfo,
    inspect_urdf,
)
from .robot.mass_matrix import check_mass_matrix

__all__ = [
    "INERTIA_REPAIR_RTOL",
    "INERTIA_RTOL",
    "VALID_JOINT_TYPES",
    "JointInfo",
    "UrdfInfo",
    "check_mass_matrix",
    "inspect_urdf",
]
