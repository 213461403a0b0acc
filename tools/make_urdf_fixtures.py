#!/usr/bin/env python3
"""Generate the URDF fixtures of tests/fixtures/: small arms with the defects real exports have.

    python tools/make_urdf_fixtures.py            # writes into <repo>/tests/fixtures/
    python tools/make_urdf_fixtures.py --out DIR  # writes into DIR

Each fixture is a small serial arm (2–4 revolute joints, 1–3 kg links, 0.2–0.3 m long, effort and
velocity limits, ``<dynamics>`` friction) so that a controller has something to do, with one class
of defect as seen in URDFs from CAD exporters and other simulators' data packages:

=========================  ==================================================================
``massless_root``          root link with mass 0 and a non-zero inertia (as ``lbr_iiwa_link_0``)
``massless_flange``        fixed flange child with mass 0 and 0.1 kg·m² per axis (``panda_link8``)
``triangle_breach``        a link whose principal moments break the triangle inequality by 0.5 %,
                           written in a frame rotated from its principal axes (off-diagonal terms)
``negative_moment``        a thin rod whose near-zero moment is printed as -2e-06 kg·m²
``mimic_gripper``          an arm with a gripper driven through mimic joints (xArm-like names)
``missing_meshes``         ``package://`` meshes of a package that is not installed
``all_repairs``            the three repairable defects in one file (warnings all in one go)
``refused_many``           five gross defects in one file (the error lists them all)
=========================  ==================================================================

Only the standard library is used; the output is deterministic.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def inertia(ixx: float, iyy: float, izz: float, ixy: float = 0.0, ixz: float = 0.0,
            iyz: float = 0.0) -> str:
    """An ``<inertia>`` element [kg·m²], values with 8 significant digits."""
    return (f'<inertia ixx="{ixx:.8g}" ixy="{ixy:.8g}" ixz="{ixz:.8g}" iyy="{iyy:.8g}" '
            f'iyz="{iyz:.8g}" izz="{izz:.8g}"/>')


def box_inertia(mass: float, x: float, y: float, z: float) -> str:
    """Solid box of size x × y × z [m]: a physical tensor."""
    k = mass / 12.0
    return inertia(k * (y * y + z * z), k * (x * x + z * z), k * (x * x + y * y))


def link(name: str, mass: float | None, tensor: str = "", com: str = "0 0 0.1",
         visual: str = "") -> str:
    """A ``<link>``; ``mass=None`` gives a link without ``<inertial>``; default tensor: a box."""
    if mass is None:
        return f'  <link name="{name}">{visual}</link>'
    if not tensor:
        tensor = box_inertia(mass, 0.06, 0.06, 0.25)
    return (f'  <link name="{name}">\n    <inertial><origin xyz="{com}" rpy="0 0 0"/>'
            f'<mass value="{mass:g}"/>\n      {tensor}</inertial>{visual}\n  </link>')


def revolute(name: str, parent: str, child: str, axis: str, xyz: str = "0 0 0.25",
             limit: str = '<limit lower="-2.5" upper="2.5" effort="60" velocity="2.5"/>',
             extra: str = "") -> str:
    """A revolute ``<joint>`` with limits and ``<dynamics damping friction>``."""
    return (f'  <joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/>\n    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
            f'{limit}<dynamics damping="0.1" friction="0.05"/>{extra}</joint>')


def fixed(name: str, parent: str, child: str, xyz: str = "0 0 0.25") -> str:
    """A fixed ``<joint>``."""
    return (f'  <joint name="{name}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/></joint>')


def robot(name: str, *parts: str) -> str:
    """The URDF text of a ``<robot>`` made of ``parts``."""
    header = f"<!-- ftnn test fixture (tools/make_urdf_fixtures.py): {name} -->"
    body = "\n".join(parts)
    return f'<?xml version="1.0"?>\n{header}\n<robot name="{name}">\n{body}\n</robot>\n'


AXES = ("0 0 1", "0 1 0", "0 1 0", "1 0 0")
MASSES = (3.0, 2.0, 1.5, 1.0)


def arm(n: int, links: dict[str, str] | None = None, root: str | None = None) -> list[str]:
    """base_link -> joint1 -> link1 -> ... -> link{n}; ``links`` overrides a link's XML."""
    links = links or {}
    parts = [root or link("base_link", 4.0, box_inertia(4.0, 0.2, 0.2, 0.1), com="0 0 0.05")]
    for i in range(1, n + 1):
        name = f"link{i}"
        parts.append(links.get(name, link(name, MASSES[i - 1])))
        parts.append(revolute(f"joint{i}", "base_link" if i == 1 else f"link{i - 1}", name,
                              AXES[i - 1], xyz="0 0 0.1" if i == 1 else "0 0 0.25"))
    return parts


def rotated_tensor(moments: tuple[float, float, float], angle: float) -> str:
    """The diagonal tensor ``moments`` seen from a frame rotated by ``angle`` about z."""
    a, b, c = moments
    co, si = math.cos(angle), math.sin(angle)
    ixx = co * co * a + si * si * b
    iyy = si * si * a + co * co * b
    ixy = co * si * (a - b)
    return inertia(ixx, iyy, c, ixy=ixy)


def breach_tensor() -> str:
    """Principal moments 0.003, 0.0236, c with (c - 0.003 - 0.0236) / c = 0.005."""
    a, b = 0.003, 0.0236
    return rotated_tensor((a, b, (a + b) / 0.995), math.radians(30))


ROD = inertia(0.004, 0.004, -2e-06)  # a 0.22 m, 1 kg thin rod along z: izz ≈ 0 printed as -2e-06
FLANGE = inertia(0.1, 0.1, 0.1)  # panda_link8 in the issue: mass 0, 0.1 kg·m² per axis


def fixtures() -> dict[str, str]:
    """Fixture name -> URDF text."""
    mesh = ('\n    <visual><geometry><mesh filename="package://acme_arm_description/meshes/'
            '{0}.stl"/></geometry></visual>')
    out = {
        "massless_root": robot("massless_root", *arm(3, root=link(
            "base_link", 0.0, inertia(0.05, 0.06, 0.03), com="0 0 0.05"))),
        "massless_flange": robot("massless_flange", *arm(3), link("flange", 0.0, FLANGE),
                                 fixed("flange_joint", "link3", "flange")),
        "triangle_breach": robot("triangle_breach", *arm(3, {"link2": link(
            "link2", 2.0, breach_tensor())})),
        "negative_moment": robot("negative_moment", *arm(2, {"link2": link("link2", 1.0, ROD)})),
        "missing_meshes": robot("missing_meshes", *[
            p.replace("</link>", mesh.format(p.split('"')[1]) + "\n  </link>", 1)
            if p.lstrip().startswith("<link") else p for p in arm(3)
        ]),
        "all_repairs": robot("all_repairs", *arm(4, {"link2": link("link2", 2.0, breach_tensor()),
                                                     "link4": link("link4", 1.0, ROD)},
                                                 root=link("base_link", 0.0, inertia(0.05, 0.06,
                                                                                     0.03))),
                             link("flange", 0.0, FLANGE), fixed("flange_joint", "link4", "flange")),
    }
    gripper = [
        *arm(3),
        link("gripper_base_link", 0.4, box_inertia(0.4, 0.08, 0.08, 0.05), com="0 0 0.02"),
        fixed("gripper_fix", "link3", "gripper_base_link"),
    ]
    lim = '<limit lower="0" upper="0.85" effort="10" velocity="2"/>'
    for side, y in (("left", 0.03), ("right", -0.03)):
        for part, parent, xyz in (("outer_knuckle", "gripper_base_link", f"0 {y} 0.05"),
                                  ("finger", f"{side}_outer_knuckle", "0 0 0.03")):
            child = f"{side}_{part}"
            gripper.append(link(child, 0.05, box_inertia(0.05, 0.01, 0.01, 0.04), com="0 0 0.02"))
            jname = "drive_joint" if child == "left_outer_knuckle" else f"{child}_joint"
            mimic = "" if jname == "drive_joint" else '<mimic joint="drive_joint" multiplier="1"/>'
            gripper.append(revolute(jname, parent, child, "1 0 0", xyz=xyz, limit=lim,
                                    extra=mimic))
    out["mimic_gripper"] = robot("mimic_gripper", *gripper)
    out["refused_many"] = robot("refused_many", *arm(4, {
        "link1": link("link1", -3.0),
        "link2": link("link2", 2.0, inertia(0.01, 0.01, 0.05)),
        "link3": link("link3", 1.5, inertia(0.01, 0.01, float("nan"))),
    })).replace('<axis xyz="1 0 0"/><limit lower="-2.5" upper="2.5"',
                '<axis xyz="0 0 0"/><limit lower="2.5" upper="-2.5"')
    return out


def main() -> None:
    """Write every fixture into ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "tests" / "fixtures")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, text in fixtures().items():
        (args.out / f"{name}.urdf").write_text(text)
        print(args.out / f"{name}.urdf")


if __name__ == "__main__":
    main()
