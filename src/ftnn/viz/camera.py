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
    # (6, nv); Pinocchio hands a one-joint robot's back as a flat (6,) array
    J = np.asarray(pin.computeJointJacobians(model, data, q)).reshape(6, model.nv)
    axes = [J[3:, i] for i in range(model.nv)]
    if not axes or any(np.linalg.norm(J[:3, i]) > 0 and np.linalg.norm(a) < 1e-9
                       for i, a in enumerate(axes)):
        return None  # a prismatic joint: not a purely rotational planar arm
    n = axes[0] / np.linalg.norm(axes[0])
    if all(np.linalg.norm(np.cross(n, a)) < 1e-6 * max(float(np.linalg.norm(a)), 1.0)
           for a in axes):
        return n if n[2] >= 0 else -n  # seen from above the plane when it is horizontal
    return None


#: Most configurations of a run whose drawn geometry is placed to find its extent.
EXTENT_FRAMES = 60

#: Half the share of the picture's half-height kept free at its top for the caption (the robot is
#: framed below it, by looking at a point above the drawn box's centre).
CAPTION_CLEARANCE = 0.16

#: Share of the field of view left as a margin around the drawn robot.
MARGIN = 0.08


def _local_boxes(geom: pin.GeometryModel) -> list[tuple[int, np.ndarray]]:
    """(object index, corners (8, 3) [m] of its own bounding box) of each drawn object (meshes as
    loaded, i.e. scaled); computed once per run, as a mesh's box costs a pass over its vertices.
    """
    boxes = []
    for gid, obj in enumerate(geom.geometryObjects):
        shape = obj.geometry
        shape.computeLocalAABB()
        lo, hi = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
        if np.isfinite(lo).all() and np.isfinite(hi).all():
            boxes.append((gid, np.array([[(lo, hi)[i >> k & 1][k] for k in range(3)]
                                         for i in range(8)])))
    return boxes


def _geometry_corners(model: pin.Model, data: pin.Data, geom: pin.GeometryModel,
                      gdata: pin.GeometryData,
                      boxes: list[tuple[int, np.ndarray]]) -> list[np.ndarray]:
    """The world corners (8, 3) of each box of :func:`_local_boxes`, at the configuration
    ``data`` holds (after forward kinematics) [m].
    """
    pin.updateGeometryPlacements(model, data, geom, gdata)
    return [box @ gdata.oMg[gid].rotation.T + gdata.oMg[gid].translation for gid, box in boxes]


def _screen_axes(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """The camera's right and up axes (world, unit) for a view ``direction``: up is world z
    projected across the view, as meshcat's camera keeps it; whether that up is well defined
    (False for a view along z, then any pair across the view).
    """
    up = np.array([0.0, 0.0, 1.0]) - direction[2] * direction
    upright = bool(np.linalg.norm(up) > 0.3)
    if not upright:
        up = np.cross(direction, [1.0, 0.0, 0.0])
    up = up / np.linalg.norm(up)
    return np.cross(up, direction), up, upright


def frame_view(robot: Robot, qs: np.ndarray, geom: pin.GeometryModel | None = None) -> View:
    """The view of a run whose reduced configurations are ``qs`` (F, nq), drawn as ``geom``.

    The points framed are every frame origin and, given ``geom``, every corner of each drawn
    object's bounding box, over ``qs`` (at most :data:`EXTENT_FRAMES` of them, evenly spread).
    The camera looks from ``direction`` (a planar arm along its plane's normal, tilted by
    :data:`TILT`; any other robot from :data:`OBLIQUE`) at the centre of their box, raised so
    that the top :data:`CAPTION_CLEARANCE` of the picture stays free, from the least distance
    at which every point is inside meshcat's field of view less :data:`MARGIN` (a square
    field: the window is assumed no taller than wide). ``radius`` is the sphere that distance
    fits, at least 0.35 times the robot's size (its reach, or half the drawn box's diagonal).
    """
    full = robot.full_model
    data = full.createData()
    gdata = geom.createData() if geom is not None else None
    boxes = _local_boxes(geom) if geom is not None else []
    points: list[np.ndarray] = []
    picked = qs[np.unique(np.linspace(0, len(qs) - 1, min(len(qs), EXTENT_FRAMES)).astype(int))]
    for q in picked:
        pin.framesForwardKinematics(full, data, full_configuration(robot, q))
        points.extend(f.translation.copy() for f in data.oMf)
        if geom is not None and gdata is not None:
            points.extend(_geometry_corners(full, data, geom, gdata, boxes))
    pts = np.vstack([np.atleast_2d(p) for p in points])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    r_reach = reach(robot)
    size = max(r_reach, 0.5 * float(np.linalg.norm(hi - lo)) if geom is not None else 0.0)
    normal = plane_normal(robot, qs[0])
    if normal is None:
        direction = OBLIQUE / np.linalg.norm(OBLIQUE)
    else:
        side = np.cross(normal, [1.0, 0.0, 0.0])
        if np.linalg.norm(side) < 1e-6:
            side = np.cross(normal, [0.0, 1.0, 0.0])
        direction = math.cos(TILT) * normal - math.sin(TILT) * side / np.linalg.norm(side)
    right, up, upright = _screen_axes(direction)
    rel = pts - centre
    s, x, y = rel @ direction, np.abs(rel @ right), rel @ up  # towards the camera, across
    tan = math.tan(math.radians(FOV_DEG / 2)) * (1 - MARGIN)
    # Screen heights y'/z allowed: [-tan, tan (1 - 2c)], by looking at centre + k·d·up with
    # k = c·tan (z = d - s the depth, y' = y - k d); solved for the distance d, per point.
    k = CAPTION_CLEARANCE * tan if upright else 0.0
    top = tan * (1 - 2 * CAPTION_CLEARANCE)
    needed = [s + x / tan, (y + top * s) / (top + k), (tan * s - y) / (tan - k)]
    if not upright:  # no screen up to rely on: the caption's share off every side
        needed.append(s + np.abs(y) / top)
    fit = float(np.max(needed))
    radius = max(fit * math.sin(math.radians(FOV_DEG / 2)), 0.35 * size, 1e-3)
    distance = radius / math.sin(math.radians(FOV_DEG / 2))
    return View(target=centre + k * distance * up, direction=direction, distance=distance,
                radius=radius, reach=r_reach, planar=normal is not None)
