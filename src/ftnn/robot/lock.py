"""Which joints of a URDF are locked to reduce it to the actuated arm, and why.

Locked, at the reference position (neutral, clipped to limits, or the user's):

* every joint that follows another through ``<mimic>`` (ftnn does not simulate mimic constraints,
  and a mimic joint simulated as an independent one would be wrong);
* with ``lock_grippers``: joints whose names match :data:`GRIPPER_PATTERN`, and the driver of a
  *gripper mimic group* (a driver and its followers where a joint's name, or the name of a link the
  group moves or the driver hangs from, matches the pattern: xArm's ``drive_joint`` on
  ``xarm_gripper_base_link`` driving ``left_finger_joint``, ...);
* the joints the user names (``lock=[...]``, ``--lock JOINT``, scenario key ``lock``).

A driver left free while its followers are locked is refused, naming the joint to lock.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import UrdfError
from ..validation import strict_keywords
from .checks import UrdfInfo

__all__ = ["GRIPPER_PATTERN", "LockPlan", "MimicGroup", "plan_locks"]

#: Joint names matching this pattern are locked by default (end-effector fingers, not arm joints).
GRIPPER_PATTERN = re.compile(r"finger|gripper|jaw", re.IGNORECASE)


@strict_keywords
@dataclass(frozen=True)
class MimicGroup:
    """A joint driving others through ``<mimic>``.

    Attributes:
        driver: The driving joint.
        followers: The joints that mimic it (directly or through another follower).
        gripper: True when the group is a gripper (see the module docstring).

    """

    driver: str
    followers: tuple[str, ...]
    gripper: bool


@strict_keywords
@dataclass(frozen=True)
class LockPlan:
    """The joints to lock, in model order, each with the reason (one short phrase)."""

    joints: tuple[str, ...]
    reasons: tuple[str, ...]
    groups: tuple[MimicGroup, ...]


def mimic_groups(info: UrdfInfo) -> tuple[MimicGroup, ...]:
    """The mimic groups of a URDF, by driver in file order."""
    by_name = {j.name: j for j in info.joints}
    followers: dict[str, list[str]] = {}
    for j in info.mimic_joints:
        driver, seen = j.mimic, {j.name}
        while driver is not None and by_name[driver].mimic is not None and driver not in seen:
            seen.add(driver)
            driver = by_name[driver].mimic
        assert driver is not None
        followers.setdefault(driver, []).append(j.name)
    groups = []
    for driver, names in followers.items():
        d = by_name[driver]
        words = [driver, d.parent, d.child, *names, *(by_name[n].child for n in names)]
        groups.append(MimicGroup(driver, tuple(names),
                                 any(GRIPPER_PATTERN.search(w) for w in words)))
    return tuple(groups)


def plan_locks(
    info: UrdfInfo,
    moving: Sequence[str],
    lock: Iterable[str] = (),
    lock_grippers: bool = True,
) -> LockPlan:
    """Decide the locked joints of a URDF whose model has the moving joints ``moving``.

    Raises:
        UrdfError: a name in ``lock`` is not a moving joint (all such names at once), or a mimic
            joint's driver stays free.

    """
    path: Path = info.path
    requested = list(dict.fromkeys(lock))
    unknown = [n for n in requested if n not in moving]
    if unknown:
        which = "joint " + ", ".join(repr(n) for n in unknown)
        raise UrdfError(f"{path}: cannot lock {which}: no such moving joint in {list(moving)}")
    groups = mimic_groups(info)
    reasons: dict[str, str] = {}
    for g in groups:
        for f in g.followers:
            reasons[f] = f"mimics '{g.driver}'"
        if lock_grippers and g.gripper and g.driver in moving:
            reasons[g.driver] = "drives a gripper mimic group"
    if lock_grippers:
        for n in moving:
            if n not in reasons and GRIPPER_PATTERN.search(n):
                reasons[n] = "gripper/finger name"
    for n in requested:
        reasons.setdefault(n, "requested")
    free = [g for g in groups if g.driver in moving and g.driver not in reasons]
    if free:
        what = "; ".join(
            f"joint {g.followers[0]!r} mimics {g.driver!r}, which is not locked" for g in free
        )
        drivers = [g.driver for g in free]
        flags = " ".join(f"--lock {d}" for d in drivers)
        if not lock_grippers and any(g.gripper for g in free):
            raise UrdfError(
                f"{path}: {what}; a mimic group cannot be kept free: ftnn does not simulate "
                "mimic constraints (the followers would move on their own, and Pinocchio's "
                "forward dynamics has no mimic joints), so --keep-grippers keeps the other "
                f"gripper joints and the group must stay locked: add {flags} "
                f"(lock={drivers!r}); to control the fingers one by one, remove the <mimic> "
                f"of {', '.join(repr(f) for g in free for f in g.followers)} from the file")
        raise UrdfError(
            f"{path}: {what}; ftnn does not simulate mimic constraints: lock "
            f"{', '.join(repr(d) for d in drivers)} too (lock={drivers!r}, or {flags})"
        )
    order = [n for n in moving if n in reasons]
    return LockPlan(tuple(order), tuple(reasons[n] for n in order), groups)
