#!/usr/bin/env python3
"""Generate ``tests/fixtures/scara_friction.urdf``: a SCARA-like arm with a prismatic joint.

Four joints as a CAD exporter writes them for a pick-and-place SCARA: two revolute arms about the
vertical (no gravity torque on them), a vertical prismatic quill (gravity acts on it as a force
[N]), and a light revolute wrist (about 2e-4 kg·m² about its axis) whose URDF ``<dynamics>``
declares friction larger than its inertia would suggest (1 N·m Coulomb, 0.5 N·m·s/rad viscous),
as gearboxes do. It exercises what the example-robot-data arms do not: a joint in metres, and a
joint whose friction dominates its dynamics.

    python tools/make_scara_urdf.py [--out DIR]

Deterministic: re-running reproduces the committed file byte for byte.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def box_inertia(m: float, x: float, y: float, z: float) -> str:
    """``<inertia>`` of a solid box of mass m [kg] and sides x, y, z [m] about its COM."""
    ixx, iyy, izz = m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12
    return (f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" '
            f'izz="{izz!r}"/>')


def link(name: str, m: float, com: tuple[float, float, float], size: tuple[float, float, float]) -> str:
    """A link with a box's inertial (no visual: the dynamics need none)."""
    x, y, z = com
    return (f'  <link name="{name}">\n    <inertial>\n      <origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/>\n'
            f'      <mass value="{m!r}"/>\n      {box_inertia(m, *size)}\n    </inertial>\n  </link>\n')


def joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str, lower: float,
          upper: float, effort: float, velocity: float, damping: float, friction: float) -> str:
    """A joint with limits and ``<dynamics>``."""
    return (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{xyz}" rpy="0 0 0"/>\n'
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="{lower!r}" upper="{upper!r}" effort="{effort!r}" '
            f'velocity="{velocity!r}"/>\n'
            f'    <dynamics damping="{damping!r}" friction="{friction!r}"/>\n  </joint>\n')


def scara() -> str:
    """The URDF text."""
    parts = ['<?xml version="1.0"?>\n<robot name="scara_friction">\n',
             link("base", 5.0, (0.0, 0.0, 0.1), (0.2, 0.2, 0.2)),
             link("arm1", 2.0, (0.15, 0.0, 0.0), (0.35, 0.08, 0.06)),
             joint("shoulder", "revolute", "base", "arm1", "0 0 0.3", "0 0 1", -2.5, 2.5,
                   40.0, 3.0, 0.2, 0.3),
             link("arm2", 1.2, (0.12, 0.0, 0.0), (0.3, 0.06, 0.05)),
             joint("elbow", "revolute", "arm1", "arm2", "0.3 0 0", "0 0 1", -2.5, 2.5,
                   20.0, 3.0, 0.1, 0.2),
             link("quill", 0.5, (0.0, 0.0, -0.1), (0.03, 0.03, 0.3)),
             joint("quill", "prismatic", "arm2", "quill", "0.25 0 0", "0 0 1", -0.15, 0.0,
                   100.0, 0.5, 5.0, 2.0),
             link("wrist", 0.3, (0.0, 0.0, -0.02), (0.05, 0.05, 0.04)),
             joint("wrist", "revolute", "quill", "wrist", "0 0 -0.25", "0 0 1", -3.0, 3.0,
                   5.0, 6.0, 0.5, 1.0),
             "</robot>\n"]
    return "".join(parts)


def main() -> None:
    """Write the SCARA fixture URDF (default: tests/fixtures)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "tests" / "fixtures"))
    out = Path(ap.parse_args().out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scara_friction.urdf").write_text(scara())


if __name__ == "__main__":
    main()
