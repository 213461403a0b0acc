"""``ftnn inspect ROBOT``: the load report of one robot (joints kept and locked, repairs,
masses, limits, friction, meshes), as text or one JSON object; with ``--frame NAME``, also where
that frame is at the robot's home (the default start of a task).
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
    p.add_argument("--frame", metavar="NAME",
                   help="also print this frame's pose at the home posture (the default start "
                        "of a task): position [m], rotation matrix, rpy [rad]")
    json_flag(p)


def _vector(values: list[float], digits: int = 4) -> str:
    return "[" + ", ".join(f"{round(x, digits) + 0.0:.{digits}f}" for x in values) + "]"


def frame_lines(pose: dict[str, Any]) -> list[str]:
    """The text of :func:`ftnn.references.task_space.frame_pose`."""
    lines = [f"frame {pose['frame']} at the home posture start={_vector(pose['start'], 3)} rad:",
             f"  position [m]: {_vector(pose['position'])}",
             "  rotation:     " + "\n                ".join(_vector(r) for r in pose["rotation"]),
             f"  rpy [rad]:    {_vector(pose['rpy'])}"]
    sigma = pose["smallest_singular_value"]
    if pose["suggested_start"] is None:
        lines.append(f"  smallest singular value of its Jacobian: {sigma:.3g}")
    else:
        start = "[" + ", ".join(f"{x:g}" for x in pose["suggested_start"]) + "]"
        lines.append(f"  singular here (smallest singular value of its Jacobian {sigma:.2g}): a "
                     f"task from home starts instead at the nearby start={start}")
    return lines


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
    from ..references.task_space import frame_pose
    from ..robot import load_robot
    from ..viz.meshes import find_mesh, mesh_places, search_hint

    robot = load_robot(args.robot, **load_options(args), package_dirs=args.package_dir)
    report = robot.report
    places = mesh_places(robot, args.package_dir)  # the viewer's policy (docs/viewer.md)
    urdf_dir = Path(robot.urdf_path).resolve().parent
    looked = {f: find_mesh(f, places) if f else (None, "not found") for _, f in report.meshes}
    found = {f: path for f, (path, _) in looked.items()}
    units = [_units(u) for u in coordinate_units(robot.model)]  # one per joint: all 1-dof
    pose = None if args.frame is None else frame_pose(robot.model, args.frame, robot.home())
    if args.json:
        out = {"status": "ok", "robot": robot.name, **report.as_dict()}
        out["warnings"] = list(getattr(args, "urdf_warnings", report.warnings))  # with the base's
        out["units"] = {column: [u[column] for u in units] for column in units[0]}
        out["meshes"] = [{"link": link, "filename": f,
                          "found": None if found[f] is None else str(found[f])}
                         for link, f in report.meshes]
        if pose is not None:
            out["frame"] = pose
        print(json_text(out))
    else:
        print(f"robot: {robot.name}")
        print(report.format(found, units))
        for hint in dict.fromkeys(search_hint(f, urdf_dir) for f, (path, why) in looked.items()
                                  if f and why == "not found"):  # how the missing ones were looked up
            print(f"  not found: {hint}")
        for f, (_, why) in looked.items():  # the ones the viewer will not read, and why
            if why.startswith("refused"):
                print(f"  mesh '{f}' {why}")
        if pose is not None:
            print("\n".join(frame_lines(pose)))
    return 0
