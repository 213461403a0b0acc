"""Which robot names are controllable arms, and why not when they are not (``ftnn robots``)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from ..errors import FtnnError, UrdfRepairWarning
from .load import load_robot
from .sources import bundled_robots, erd_loaders, resolve

__all__ = ["RobotStatus", "catalogue"]


@dataclass(frozen=True)
class RobotStatus:
    """One loadable name.

    Attributes:
        name: The name ``load_robot`` takes.
        source: ``"bundled"`` or ``"example-robot-data"``.
        joints: Controlled joints after the arm reduction (0 when not controllable).
        controllable: Whether ``load_robot(name)`` gives an arm ftnn can control.
        why: Why not (floating base, or the refused defect); for an arm, its locked joints and
            repairs, or "".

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
    return RobotStatus(name, source, robot.nv, True, ", ".join(notes))


def catalogue() -> list[RobotStatus]:
    """Every bundled and example-robot-data name, loaded to tell whether it is a controllable arm.

    Floating-base robots are reported without loading them. Takes a few seconds (each arm is
    built and its M(q) checked).
    """
    out = [_status(n, "bundled") for n in sorted(bundled_robots())]
    for name, loader in sorted(erd_loaders().items()):
        if loader.free_flyer:
            out.append(RobotStatus(name, "example-robot-data", 0, False, "floating base"))
        else:
            out.append(_status(name, "example-robot-data"))
    return out
