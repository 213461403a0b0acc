"""Where the viewer's camera looks from: the robot's reach from its kinematic tree, the part of it a
run uses, and the direction (a planar arm is seen along the normal of its plane).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..robot import Robot
from ..validation import strict_keywords
from .configuration import full_configuration

#: meshcat's vertical field of view [deg] (its ``PerspectiveCamera(75, ...)``).
FOV_DEG = 75.0

#: View direction (from the target towards the camera) of a non-planar robot: front, right, above.
OBLIQUE = np.array([1.0, 0.7, 0.45])

#: Tilt of a planar arm's view away from its plane's normal [rad]: meshcat's orbit controls
#: cannot look exactly along their up axis (world z).
TILT = 0.05


@strict_keywords
@dataclass(frozen=True)
class View:
    """A camera placement: ``target`` (3,) [m] looked at from ``target + distance·direction``.

    ``reach`` [m] is the robot's reach (:func:`reach`), ``radius`` [m] the radius framed,
    ``planar`` whether the arm moves in one plane (then ``direction`` ≈ its normal).
    """

    target: np.ndarray
    direction: np.ndarray
    distance: float
    radius: float
    reach: float
    planar: bool

    @property
    def position(self) -> np.ndarray:
        """The camera's position in the world [m]."""
        return self.target + self.distance * self.direction


def reach(robot: Robot) -> float:
    """The robot's reach [m]: the longest chain of link offsets from the root to any frame.

    Sums ‖translation‖ of each joint placement (and of the frame's own placement) along the
    kinematic tree of ``robot.full_model``; no configuration can put a frame farther from the
    root joint's origin.
    """
    model = robot.full_model
    length = np.zeros(model.njoints)
    for j in range(1, model.njoints):
        length[j] = length[model.parents[j]] + np.linalg.norm(model.jointPlacements[j].translation)
    frames = [length[f.parentJoint] + np.linalg.norm(f.placement.translation)
              for f in model.frames]
    return float(max([*frames, *length]))


def plane_normal(robot: Robot, q: np.ndarray) -> np.ndarray | None:
    """The unit normal of the plane a planar arm moves in, or None if it is not planar.

    Planar: every joint is revolute about the same world axis at ``q`` (reduced configuration),
    which is then the normal (world frame; from the joint Jacobians' angular parts).
    """
    model, data = robot.model, robot.model.createData()
    J = pin.computeJointJacobians(model, data, q)
    axes = [J[3:, i] for i in range(model.nv)]
    if not axes or any(np.linalg.norm(J[:3, i]) > 0 and np.linalg.norm(a) < 1e-9
                       for i, a in enumerate(axes)):
        return None  # a prismatic joint: not a purely rotational planar arm
    n = axes[0] / np.linalg.norm(axes[0])
    if all(np.linalg.norm(np.cross(n, a)) < 1e-6 * max(float(np.linalg.norm(a)), 1.0)
           for a in axes):
        return n if n[2] >= 0 else -n  # seen from above the plane when it is horizontal
    return None


def frame_view(robot: Robot, qs: np.ndarray) -> View:
    """The view of a run whose reduced configurations are ``qs`` (F, nq).

    The target is the centre of the box of every frame origin over ``qs``; the radius is half its
    diagonal, kept between 0.3 and 1 times the reach, plus 15 %; the distance fits a sphere of that
    radius in meshcat's field of view. A planar arm is seen along its plane's normal (tilted by
    :data:`TILT`), any other robot from :data:`OBLIQUE`.
    """
    full = robot.full_model
    data = full.createData()
    points: list[np.ndarray] = []
    for q in qs:
        pin.framesForwardKinematics(full, data, full_configuration(robot, q))
        points.extend(f.translation.copy() for f in data.oMf)
    pts = np.asarray(points)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    r_reach = reach(robot)
    radius = 1.15 * float(np.clip(0.5 * np.linalg.norm(hi - lo), 0.3 * r_reach, r_reach))
    normal = plane_normal(robot, qs[0])
    if normal is None:
        direction = OBLIQUE / np.linalg.norm(OBLIQUE)
    else:
        side = np.cross(normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(side) < 1e-6:
            side = np.cross(normal, [0.0, 1.0, 0.0])
        direction = math.cos(TILT) * normal - math.sin(TILT) * side / np.linalg.norm(side)
    distance = radius / math.sin(math.radians(FOV_DEG / 2))
    return View(target=0.5 * (lo + hi), direction=direction, distance=distance, radius=radius,
                reach=r_reach, planar=normal is not None)
