"""The base of a loaded robot, said out loud: which link is fixed to the world, and whether the
robot looks mobile (wheels), legged or free-flying, in which case ftnn holds it fixed anyway.

Pinocchio builds a URDF without a root joint: the root link (the one no joint has as child) is
the world's body, fixed. A URDF cannot say that its root floats (a ``floating`` or ``planar``
*joint* is refused by :mod:`.checks`); simulators decide that themselves (example-robot-data
adds a free-flyer joint to the robots it marks ``free_flyer``; Gazebo and PyBullet let a root
without a ``world`` link fall). So ftnn says, for every robot, which root link it fixes, and
warns once (:class:`~ftnn.errors.FixedBaseWarning`) when the robot looks made to move:

* example-robot-data loads the file with a free-flyer base (by name or by path);
* *wheels*: continuous joints named like ``wheel``/``caster`` (joint or child link), or whose
  child link carries a disc-shaped cylinder (length at most its diameter) coaxial with the
  joint, or a sphere centred on the joint axis, and moves nothing further, unless the joint
  or its child is named like another part (:data:`NOT_WHEEL_PATTERN`: R2D2's ``head_swivel``
  turns a ball on its axis, and is a head);
* *legs*: two or more moving joints named like leg joints (:data:`LEG_PATTERN`).

The rules are heuristics on names and shapes; docs/urdf.md lists them.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..validation import strict_keywords
from .checks import UrdfInfo

__all__ = ["LEG_PATTERN", "NOT_WHEEL_PATTERN", "WHEEL_PATTERN", "BaseReport", "base_report"]

#: A continuous joint (or its child link) named like this is a wheel.
WHEEL_PATTERN = re.compile(r"wheel|caster", re.IGNORECASE)
#: A continuous joint (or its child link) named like this is not a wheel, whatever its shape.
NOT_WHEEL_PATTERN = re.compile(r"head|neck|swivel|pan|tilt|turret|waist|torso|shoulder|elbow|"
                               r"wrist|arm|finger|gripper|eye|camera|sensor|lidar|laser",
                               re.IGNORECASE)
#: Moving joints named like this are leg joints (ANYmal/Solo ``HAA``/``HFE``/``KFE``, Unitree
#: ``hip``/``thigh``/``calf``, humanoid ``leg``/``knee``/``ankle``).
LEG_PATTERN = re.compile(r"leg|knee|hip|thigh|calf|shin|shank|ankle|foot|haa|hfe|kfe",
                         re.IGNORECASE)


@strict_keywords
@dataclass(frozen=True)
class BaseReport:
    """The root of a loaded robot and what makes it look mobile.

    Attributes:
        root_link: The link fixed to the world (no joint has it as child).
        root_mass: Mass fixed to the world with it (links reached through fixed joints) [kg].
        wheels: Continuous joints that look like wheels (see the module docstring).
        legs: Moving joints named like leg joints (empty unless there are two or more).
        free_flyer: example-robot-data loads this URDF with a free-flyer base.

    """

    root_link: str
    root_mass: float
    wheels: tuple[str, ...] = ()
    legs: tuple[str, ...] = ()
    free_flyer: bool = False

    @property
    def looks_mobile(self) -> bool:
        """True when the robot looks made to move (free-flyer, wheels or legs)."""
        return bool(self.free_flyer or self.wheels or self.legs)

    def _why(self) -> str:
        """Why the robot looks made to move, in words (empty when it does not)."""
        parts = []
        if self.wheels:
            n = len(self.wheels)
            parts.append(f"it has {n} wheel{'s' if n > 1 else ''} ({', '.join(self.wheels)})")
        if self.legs:
            parts.append(f"it has legs ({len(self.legs)} leg joints)")
        if self.free_flyer:
            parts.append("example-robot-data gives it a floating base")
        return " and ".join(parts)

    def describe(self) -> str:
        """One sentence: the root link fixed to the world, its mass, and why it looks mobile."""
        text = f"root link '{self.root_link}' fixed to the world"
        if self.root_link == "world":
            text = "root link 'world': the robot is fixed to the world"
        if self.root_mass > 0:
            text += f" (with {self.root_mass:.4g} kg that never moves)"
        if self.looks_mobile:
            text += f", although {self._why()}"
        return text

    def warning(self, path: Path, locked: Iterable[str] = ()) -> str | None:
        """The one-line :class:`~ftnn.errors.FixedBaseWarning` for a robot that looks mobile, or
        None for one that does not; ``locked``: the locked joints (wheels not to offer to lock).
        """
        if not self.looks_mobile:
            return None
        text = (f"{path}: {self._why()}, but ftnn controls fixed-base robots: root link "
                f"'{self.root_link}' is held fixed to the world (no floating base, no ground "
                "contact) and the joints are controlled as those of an arm")
        free = [w for w in self.wheels if w not in set(locked)]
        if free:
            flags = " ".join(f"--lock {w}" for w in free)
            text += (f"; the wheels spin in the air (to hold them still: {flags}; in Python "
                     f"load_robot(..., lock={list(free)!r}))")
        elif self.wheels:
            text += "; the wheels are locked"
        return text

    def as_dict(self) -> dict[str, object]:
        """JSON-ready record, with the sentence of :meth:`describe`."""
        return {"root_link": self.root_link, "fixed_to_world": True,
                "root_mass": self.root_mass, "wheels": list(self.wheels),
                "legs": list(self.legs), "free_flyer": self.free_flyer,
                "description": self.describe()}


def _rotation(rpy: tuple[float, ...]) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw to a rotation matrix (R = Rz(y) Ry(p) Rx(r))."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), \
        math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _vector(text: str | None, default: str) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or default).split())


def _spins_on_axis(link: ET.Element, axis: np.ndarray) -> bool:
    """True if ``link`` has a cylinder (length <= diameter) coaxial with ``axis`` or a sphere
    centred on it, in a ``<collision>`` or ``<visual>`` (all in the link's frame).
    """
    for tag in ("collision", "visual"):
        for el in link.findall(tag):
            geometry = el.find("geometry")
            if geometry is None:
                continue
            origin = el.find("origin")
            cylinder, sphere = geometry.find("cylinder"), geometry.find("sphere")
            try:
                xyz = np.array(_vector(None if origin is None else origin.get("xyz"), "0 0 0"))
                off_axis = float(np.linalg.norm(xyz - (xyz @ axis) * axis))
                if cylinder is not None:
                    radius = float(cylinder.get("radius", "0"))
                    length = float(cylinder.get("length", "0"))
                    rpy = _vector(None if origin is None else origin.get("rpy"), "0 0 0")
                    along = _rotation(rpy)[:, 2]
                    if (radius > 0 and length <= 2 * radius and abs(float(along @ axis)) > 0.99
                            and off_axis <= 0.1 * radius):
                        return True
                if sphere is not None:
                    radius = float(sphere.get("radius", "0"))
                    if radius > 0 and off_axis <= 0.1 * radius:
                        return True
            except ValueError:  # a shape the URDF parser refuses is reported by the build
                continue
    return False


def _wheels(info: UrdfInfo, root: ET.Element) -> tuple[str, ...]:
    links = {lk.get("name"): lk for lk in root.findall("link")}
    movers: dict[str, list[str]] = {}  # link -> links below it through any joint
    for j in info.joints:
        movers.setdefault(j.parent, []).append(j.child)
    moving_below = {j.parent for j in info.joints if j.is_moving}

    def leaf(link: str) -> bool:  # nothing moves further down
        stack = [link]
        while stack:
            here = stack.pop()
            if here in moving_below:
                return False
            stack.extend(movers.get(here, ()))
        return True

    out = []
    for j in info.joints:
        if j.type != "continuous" or j.axis is None:
            continue
        if WHEEL_PATTERN.search(j.name) or WHEEL_PATTERN.search(j.child):
            out.append(j.name)
            continue
        if NOT_WHEEL_PATTERN.search(j.name) or NOT_WHEEL_PATTERN.search(j.child):
            continue
        axis = np.asarray(j.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        link = links.get(j.child)
        if link is not None and leaf(j.child) and _spins_on_axis(link, axis):
            out.append(j.name)
    return tuple(out)


def base_report(info: UrdfInfo, root: ET.Element, free_flyer: bool = False) -> BaseReport:
    """The :class:`BaseReport` of a checked URDF (``info``, its XML ``root``).

    ``free_flyer``: example-robot-data loads this file with a free-flyer base.
    """
    legs = tuple(j.name for j in info.joints if j.is_moving and LEG_PATTERN.search(j.name))
    root_mass = float(sum(m for link, m in info.masses if info.carrier(link) is None))
    return BaseReport(root_link=info.root_link, root_mass=root_mass, wheels=_wheels(info, root),
                      legs=legs if len(legs) >= 2 else (), free_flyer=free_flyer)
