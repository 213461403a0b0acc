"""The load report of a robot: what was kept, locked and repaired, and what the file says.

Built by :func:`ftnn.robot.load_robot` (``Robot.report``); printed by ``ftnn inspect`` and carried
in the JSON output of the commands. Mesh *lookup* belongs to the viewer (``ftnn.viz``); the report
lists the mesh filenames as written and formats the locations it is given.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..validation import strict_keywords
from .base import BaseReport
from .geometry_inertia import InferredInertia
from .lock import MimicGroup
from .repair import Repair

__all__ = ["JointReport", "LoadReport"]


@strict_keywords
@dataclass(frozen=True)
class JointReport:
    """One kept (controlled) joint, with the values the file gives it.

    Attributes:
        name: Joint name.
        type: ``revolute``, ``continuous`` or ``prismatic``.
        lower, upper: Position limits [rad or m] (±inf when unbounded).
        effort: ``<limit effort>`` [N·m or N] (inf when the joint has no ``<limit>``).
        velocity: ``<limit velocity>`` [rad/s or m/s] (inf when the joint has no ``<limit>``).
        damping: ``<dynamics damping>``, viscous friction [N·m·s/rad or N·s/m].
        friction: ``<dynamics friction>``, Coulomb friction [N·m or N].

    """

    name: str
    type: str
    lower: float
    upper: float
    effort: float
    velocity: float
    damping: float
    friction: float


@strict_keywords
@dataclass(frozen=True)
class LoadReport:
    """What :func:`ftnn.robot.load_robot` did with a URDF.

    Attributes:
        path: The URDF file.
        strict: Whether repairs were refused (``strict=True``).
        joints: The kept (controlled) joints, in model order.
        locked: ``(joint, position [rad or m], reason)`` for each locked joint.
        mimic_groups: Drivers and their mimic followers (locked as a group for a gripper).
        repairs: The inertial repairs (empty when none were needed).
        total_mass: Sum of all link masses in the file [kg] (repairs never change a mass).
        moving_mass: Mass carried by the kept joints [kg] (links fixed to the world excluded).
        meshes: ``(link, filename)`` of each ``<visual>`` mesh, as written in the file.
        base: The root link fixed to the world, and the wheels/legs that make the robot look
            mobile (:class:`~ftnn.robot.base.BaseReport`); None only for reports built by hand.
        repair_inertia: Whether any non-physical inertia was to be repaired (``repair_inertia``,
            ``--repair-inertia``), not only those within the 1 % tolerance.
        unchecked: ``(link, what is wrong)`` for each link fixed to the world whose non-physical
            rotational inertia was not refused: it never enters the dynamics (left as in the file).
        zero_effort: Controlled joints whose URDF writes ``effort="0"`` (perhaps unactuated, as a
            cart-pole's pole; driven as any joint, not clipped under ``--saturate``).
        no_range: Controlled revolute/prismatic joints whose URDF range has zero width (no
            ``lower``/``upper``, or equal ones): read as no range.
        source_format: What the file is: ``urdf``, ``xacro`` (rendered) or ``mjcf``.
        inferred: The links given mass properties from their geometry (``inertia_from_geometry``).
        inertia_from_geometry: The density asked for [kg/m³], None when not asked.

    """

    path: Path
    strict: bool
    joints: tuple[JointReport, ...]
    locked: tuple[tuple[str, float, str], ...]
    mimic_groups: tuple[MimicGroup, ...]
    repairs: tuple[Repair, ...]
    total_mass: float
    moving_mass: float
    meshes: tuple[tuple[str, str], ...]
    base: BaseReport | None = None
    repair_inertia: bool = False
    unchecked: tuple[tuple[str, str], ...] = ()
    zero_effort: tuple[str, ...] = ()
    no_range: tuple[str, ...] = ()
    source_format: str = "urdf"
    inferred: tuple[InferredInertia, ...] = ()
    inertia_from_geometry: float | None = None

    def describe_base(self) -> str:
        """One sentence for a report or run header: the root link fixed to the world (named),
        and the wheels or legs of a robot that looks mobile but is held fixed.
        """
        if self.base is None:
            return "root link fixed to the world"
        return self.base.describe()

    @property
    def no_effort_limit(self) -> tuple[str, ...]:
        """The controlled joints whose URDF gives no effort limit (no ``<limit>``, or effort 0)."""
        return tuple(j.name for j in self.joints if not 0 < j.effort < math.inf)  # absent: inf

    def describe_effort(self) -> str:
        """One clause naming the joints without a URDF effort limit ("" when every joint has one):
        those with ``effort="0"`` are said to be perhaps unactuated when another joint has a
        limit (a file that gives no joint one says nothing about actuation).
        """
        if not self.no_effort_limit:
            return ""
        guess = len(self.no_effort_limit) < len(self.joints)
        names = [f"{n} (effort 0: maybe unactuated)" if guess and n in self.zero_effort else n
                 for n in self.no_effort_limit]
        return f"no effort limit in the URDF: {', '.join(names)}"

    @property
    def warnings(self) -> tuple[str, ...]:
        """One line per repair (file, link, what was wrong, what was changed)."""
        return tuple(r.message for r in self.repairs)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready record of the report (non-finite limits stay floats: clean them for JSON)."""
        return {
            "urdf": str(self.path),
            "strict": self.strict,
            "joints": [vars(j).copy() for j in self.joints],
            "locked": [{"joint": n, "position": v, "reason": why} for n, v, why in self.locked],
            "mimic_groups": [
                {"driver": g.driver, "followers": list(g.followers), "gripper": g.gripper}
                for g in self.mimic_groups
            ],
            "repairs": [r.as_dict() for r in self.repairs],
            "warnings": list(self.warnings),
            "total_mass": self.total_mass,
            "moving_mass": self.moving_mass,
            "meshes": [{"link": lk, "filename": f} for lk, f in self.meshes],
            "base": None if self.base is None else self.base.as_dict(),
            "no_effort_limit": list(self.no_effort_limit),
            "zero_effort": list(self.zero_effort),
            "no_range": list(self.no_range),
            "repair_inertia": self.repair_inertia,
            "unchecked": [{"link": lk, "problem": why, "fixed_to_world": True}
                          for lk, why in self.unchecked],
            "format": self.source_format,
            "inertia_from_geometry": self.inertia_from_geometry,
            "inferred": [{"link": i.link, "mass": i.mass, "com": list(i.com),
                          "source": i.source, "note": i.note} for i in self.inferred],
        }

    def format(self, mesh_paths: Mapping[str, Path | None] | None = None,
               units: Sequence[Mapping[str, str]] | None = None) -> str:
        """Multi-line text for ``ftnn inspect``; ``mesh_paths`` maps a mesh filename to its file;
        ``units``, one per joint, the unit of each column (``lower``, ``effort``, ``velocity``,
        ``damping``, ...), printed as a last column.
        """
        lines = [f"{'urdf' if self.source_format == 'urdf' else self.source_format}: {self.path}"
                 + (" (rendered by xacro)" if self.source_format == "xacro" else "")
                 + (" (strict)" if self.strict else "")
                 + (" (--repair-inertia)" if self.repair_inertia else "")]
        lines.append(f"base: {self.describe_base()}")
        lines.append(f"controlled joints: {len(self.joints)}")
        width = max((len(j.name) for j in self.joints), default=5)
        lines.append(f"  {'joint':<{width}}  {'type':<10} {'lower':>9} {'upper':>9} "
                     f"{'effort':>9} {'velocity':>9} {'damping':>9} {'friction':>9}"
                     + ("  units (lower/upper, effort/friction, velocity, damping)" if units
                        else ""))
        for k, j in enumerate(self.joints):
            u = (", ".join(units[k][c] for c in ("lower", "effort", "velocity", "damping"))
                 if units else "")
            lines.append(f"  {j.name:<{width}}  {j.type:<10} {j.lower:9.4g} {j.upper:9.4g} "
                         f"{j.effort:9.4g} {j.velocity:9.4g} {j.damping:9.4g} {j.friction:9.4g}"
                         + (f"  {u}" if u else ""))
        if self.no_effort_limit:
            lines.append(f"{self.describe_effort()}; driven without bound, not clipped under "
                         "--saturate")
        if self.no_range:
            lines.append(f"no position range in the URDF (no lower/upper, or equal ones: read as "
                         f"unbounded): {', '.join(self.no_range)}")
        lines.append(f"locked joints: {len(self.locked)}")
        for n, v, why in self.locked:
            lines.append(f"  {n} = {v:g} ({why})")
        for g in self.mimic_groups:
            state = "locked as a group" if all(
                name in {n for n, _, _ in self.locked} for name in (g.driver, *g.followers)
            ) else "followers locked"
            kind = "gripper " if g.gripper else ""
            lines.append(f"{kind}mimic group: {g.driver} drives {', '.join(g.followers)} ({state})")
        lines.append(f"repairs: {len(self.repairs)}" + ("" if self.repairs else " (none needed)"))
        lines += [f"  {r.message}" for r in self.repairs]
        lines += [f"not checked: link '{lk}' is fixed to the world, so its tensor never enters the "
                  f"dynamics ({why}; left as in the file)" for lk, why in self.unchecked]
        if self.inertia_from_geometry is not None:
            given = [i for i in self.inferred if i.mass > 0]
            lines.append(f"inertia from geometry ({self.inertia_from_geometry:g} kg/m³): "
                         f"{len(given)} link{'s' * (len(given) != 1)}")
            lines += [f"  {i.line}" for i in self.inferred]
        lines.append(f"total mass: {self.total_mass:.6g} kg ({self.moving_mass:.6g} kg moved by "
                     "the controlled and locked joints)")
        found = sum(1 for _, f in self.meshes if mesh_paths and mesh_paths.get(f) is not None)
        lines.append(f"meshes: {len(self.meshes)}" + (
            f" ({found} found, {len(self.meshes) - found} not found)" if mesh_paths is not None
            else ""))
        for link, f in self.meshes:
            where = "" if mesh_paths is None else (
                f" -> {mesh_paths[f]}" if mesh_paths.get(f) is not None else " -> not found")
            lines.append(f"  link '{link}': {f}{where}")
        return "\n".join(lines)
