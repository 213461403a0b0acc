"""What the viewer draws of a robot loaded from MJCF: its geoms, read by Pinocchio's MJCF geometry
parser (``pin.buildGeomFromMJCF``) against the full model the same parser built (primitives with
their ``rgba``; meshes from the file's ``meshdir``).
"""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin

from ..errors import UrdfError
from ..robot import Robot

__all__ = ["mjcf_geometry"]


def mjcf_geometry(robot: Robot) -> tuple[pin.GeometryModel, int]:
    """The visual geometry of an MJCF robot, and its number of bodies.

    Raises:
        UrdfError: Pinocchio cannot build the geometry (the message names the file).

    """
    path = Path(robot.urdf_path)
    try:
        geom = pin.buildGeomFromMJCF(robot.full_model, str(path), pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"{path}: Pinocchio could not build the visual geometry: "
                        f"{' '.join(str(exc).split())}") from None
    bodies = sum(1 for f in robot.full_model.frames if f.type == pin.FrameType.BODY)
    return geom, bodies
