"""``ftnn inspect ROBOT``: the load report of one robot (joints kept and locked, repairs,
masses, limits, friction, meshes), as text or one JSON object.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .parsing import json_flag, json_text, load_options, lock_flags


def add_parser(sub: Any, common: argparse.ArgumentParser) -> None:
    """Register ``inspect`` on the subcommands ``sub``."""
    p = sub.add_parser("inspect", help="print the load report of one robot: joints kept "
                       "and locked, repairs, masses, limits, friction, meshes",
                       parents=[common])
    p.add_argument("robot", help="bundled or example-robot-data name, or URDF")
    lock_flags(p)
    p.add_argument("--package-dir", action="append", default=[], metavar="DIR",
                   help="a directory holding ROS packages, for package:// meshes "
                        "(repeatable)")
    json_flag(p)


def _units(position: str) -> dict[str, str]:
    """The unit of each column of a joint whose coordinate is in ``position`` (rad or m)."""
    from ..model.units import METRIC_UNITS

    unit = METRIC_UNITS[position]
    return {"lower": position, "upper": position, "effort": unit["effort"],
            "velocity": unit["velocity"], "damping": f"{unit['effort']}·s/{position}",
            "friction": unit["effort"]}


def command(args: argparse.Namespace) -> int:
    """Load the robot and print its report."""
    from ..model.units import coordinate_units
    from ..robot import load_robot
    from ..viz.meshes import package_roots, resolve_mesh, search_hint

    robot = load_robot(args.robot, **load_options(args), package_dirs=args.package_dir)
    report = robot.report
    roots = package_roots(robot, args.package_dir)
    urdf_dir = Path(robot.urdf_path).resolve().parent
    found = {f: resolve_mesh(f, urdf_dir, roots) if f else None for _, f in report.meshes}
    units = [_units(u) for u in coordinate_units(robot.model)]  # one per joint: all 1-dof
    if args.json:
        out = {"status": "ok", "robot": robot.name, **report.as_dict()}
        out["warnings"] = list(getattr(args, "urdf_warnings", report.warnings))  # with the base's
        out["units"] = {column: [u[column] for u in units] for column in units[0]}
        out["meshes"] = [{"link": link, "filename": f,
                          "found": None if found[f] is None else str(found[f])}
                         for link, f in report.meshes]
        print(json_text(out))
    else:
        print(f"robot: {robot.name}")
        print(report.format(found, units))
        for hint in dict.fromkeys(search_hint(f, urdf_dir) for f, path in found.items()
                                  if f and path is None):  # how the missing ones were looked up
            print(f"  not found: {hint}")
    return 0
