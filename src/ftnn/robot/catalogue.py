"""Which robot names are controllable arms, and why not when they are not (``ftnn robots``)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import FixedBaseWarning, FtnnError, UrdfRepairWarning
from ..validation import strict_keywords
from .load import Robot, load_robot
from .sources import bundled_robots, erd_loaders, resolve

__all__ = ["RobotStatus", "catalogue", "distinct_arms"]


@strict_keywords
@dataclass(frozen=True)
class RobotStatus:
    """One loadable name.

    Attributes:
        name: The name ``load_robot`` takes.
        source: ``"bundled"`` or ``"example-robot-data"``.
        joints: Controlled joints after the arm reduction (0 when not controllable).
        controllable: Whether ``load_robot(name)`` gives an arm ftnn can control.
        why: Why not (the refused defect); for a robot it can control, its locked joints and
            repairs, and "base held fixed" when the robot looks mobile (wheels, legs, or a
            floating base in example-robot-data), or "".

    """

    name: str
    source: str
    joints: int
    controllable: bool
    why: str


def _status(name: str, source: str) -> RobotStatus:
    path = ""
    try:
        path = str(resolve(name)[1])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UrdfRepairWarning)
            warnings.simplefilter("ignore", FixedBaseWarning)
            robot = load_robot(name)
    except FtnnError as exc:
        defects = getattr(exc, "defects", (str(exc),))
        why = defects[0].removeprefix(f"{path}: ")
        if len(defects) > 1:
            more = len(defects) - 1
            why += f" (and {more} more defect{'s' if more > 1 else ''})"
        return RobotStatus(name, source, 0, False, f"refused: {why}")
    notes = []
    if robot.locked_joints:
        notes.append(f"{len(robot.locked_joints)} locked")
    if robot.report.repairs:
        notes.append(f"{len(robot.report.repairs)} repaired")
    base = robot.report.base
    if base is not None and base.looks_mobile:
        kinds = [k for k, on in (("wheels", base.wheels), ("legs", base.legs),
                                 ("floating in example-robot-data", base.free_flyer)) if on]
        notes.append(f"base held fixed: {', '.join(kinds)}")
    return RobotStatus(name, source, robot.nv, True, ", ".join(notes))


def catalogue() -> list[RobotStatus]:
    """Every bundled and example-robot-data name, loaded to tell whether it is a controllable arm.

    Robots that example-robot-data gives a floating base are loaded as ftnn loads them, with
    the base fixed (and say so). Takes a few seconds (each robot is built and its M(q) checked).
    """
    out = [_status(n, "bundled") for n in sorted(bundled_robots())]
    out += [_status(name, "example-robot-data") for name in sorted(erd_loaders())]
    return out


def _fingerprint(robot: Robot) -> bytes:
    """Equal for robots with the same reduced dynamics, joint types, friction and home."""
    model = robot.model
    parts = [" ".join(j.shortname() for j in model.joints).encode(),
             *(np.asarray(x, float).round(9).tobytes()
               for x in (robot.home(), model.damping, model.friction))]
    for j in range(1, model.njoints):
        parts.append(np.asarray(model.inertias[j].toDynamicParameters()).round(9).tobytes())
        parts.append(np.asarray(model.jointPlacements[j].homogeneous).round(9).tobytes())
    return b"".join(parts)


def distinct_arms(serial: bool = False) -> dict[str, list[str]]:
    """The controllable example-robot-data arms, one name per distinct model.

    Maps the first name (alphabetically) of each distinct robot to the other names that load the
    same dynamics (example-robot-data ships variants: ``_limited`` with other joint limits,
    ``_collision``, ...). With
    ``serial=True`` only robots whose reduced model is one serial chain (not hands, torsos or
    dual arms). Robots that look mobile (wheels, legs: :mod:`ftnn.robot.base`) or that
    example-robot-data gives a floating base are left out. Loads every name: a few seconds.
    """
    first: dict[bytes, str] = {}
    names: dict[str, list[str]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UrdfRepairWarning)
        warnings.simplefilter("ignore", FixedBaseWarning)
        for name, loader in sorted(erd_loaders().items()):
            if loader.free_flyer:
                continue
            try:
                robot = load_robot(name)
            except FtnnError:
                continue
            if robot.report.base is not None and robot.report.base.looks_mobile:
                continue  # wheels or legs held fixed: not an arm
            model = robot.model
            if serial and any(model.parents[j] != j - 1 for j in range(1, model.njoints)):
                continue
            key = _fingerprint(robot)
            if key in first:
                names[first[key]].append(name)
            else:
                first[key] = name
                names[name] = []
    return names
