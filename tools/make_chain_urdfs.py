#!/usr/bin/env python3
r"""Generate the serial-chain test robots of the tuning rule (``tests/fixtures/*_chain*.urdf``).

Two robots a user might bring from another project, at the two ends of the inertia scale that
:mod:`ftnn.controllers.tuning` must handle::

    python tools/make_chain_urdfs.py            # writes into tests/fixtures/
    python tools/make_chain_urdfs.py --out DIR  # writes into DIR (used by the tests)

- ``light_chain5``: five equal links of 0.1 m and 0.05 kg hanging from a fixed base (``-z``, the
  stable equilibrium at q = 0), every joint ``continuous`` about y (nq = 10, nv = 5). The
  joint-space inertia is tiny (``M55`` ≈ 1.7e-4 kg·m²) and strongly coupled:
  ``λmax(M⁻¹ diag M)`` ≈ 364 at q = 0, the case where gains scaled by ``diag M0`` alone overdrive
  the sampled loop, and where gains in torque units that ignore the inertia are far too stiff.
- ``heavy_chain3``: three links of 0.5 m and 20 kg, revolute about y with limits ±2.5 rad,
  starting horizontal (along +x, gravity loads every joint): ``M11`` = 45 kg·m² at q = 0, where
  fixed gains in torque units are far too soft.

Each link is a uniform slender rod (COM at mid-length, ``Ixx = Iyy = m l²/12``,
``Izz = Iyy/10`` about the COM). No damping or friction. Only the standard library is used, and
the output is deterministic (floats written with ``repr``).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Chain:
    """A planar chain of equal slender links: name, links, length [m], mass [kg], joint kind."""

    name: str
    links: int
    length: float
    mass: float
    continuous: bool
    direction: tuple[float, float, float]  # unit vector of each link in its frame at q = 0


CHAINS = (
    Chain("light_chain5", 5, 0.1, 0.05, True, (0.0, 0.0, -1.0)),
    Chain("heavy_chain3", 3, 0.5, 20.0, False, (1.0, 0.0, 0.0)),
)


def _xyz(direction: tuple[float, float, float], scale: float) -> str:
    return " ".join(repr(scale * c + 0.0) for c in direction)


def urdf(chain: Chain) -> str:
    """The URDF text of ``chain``."""
    inertia_about_axis = chain.mass * chain.length**2 / 12.0
    izz = inertia_about_axis / 10.0
    kind = "continuous" if chain.continuous else "revolute"
    limit = ('    <limit effort="10.0" velocity="20.0"/>' if chain.continuous else
             '    <limit lower="-2.5" upper="2.5" effort="2000.0" velocity="3.0"/>')
    lines = ['<?xml version="1.0"?>', f'<robot name="{chain.name}">', '  <link name="base_link"/>']
    for i in range(1, chain.links + 1):
        parent = "base_link" if i == 1 else f"link{i - 1}"
        offset = 0.0 if i == 1 else chain.length
        # Inertia about the COM in the link frame: the axis along the link gets Izz.
        along = [abs(c) > 0.5 for c in chain.direction]
        diag = [izz if a else inertia_about_axis for a in along]
        lines += [
            f'  <joint name="joint{i}" type="{kind}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{_xyz(chain.direction, offset)}" rpy="0 0 0"/>',
            '    <axis xyz="0 1 0"/>',
            limit,
            '  </joint>',
            f'  <link name="link{i}">',
            '    <inertial>',
            f'      <origin xyz="{_xyz(chain.direction, chain.length / 2)}" rpy="0 0 0"/>',
            f'      <mass value="{chain.mass!r}"/>',
            f'      <inertia ixx="{diag[0]!r}" ixy="0" ixz="0" iyy="{diag[1]!r}" iyz="0" '
            f'izz="{diag[2]!r}"/>',
            '    </inertial>',
            '  </link>',
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the URDFs; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parents[1] / "tests" / "fixtures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for chain in CHAINS:
        path = args.out / f"{chain.name}.urdf"
        path.write_text(urdf(chain))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
