#!/usr/bin/env python3
r"""Generate the URDFs of the paper's two-link planar arm (Liu & Zhang 2013, Section 5.1).

Writes ``robots/two_link_planar.urdf`` (the "actual" arm) and
``robots/two_link_planar_estimated.urdf`` (the controller's nominal model) so that Pinocchio's
``M(q)`` and ``C(q, q̇) q̇`` equal eq. (51) of the paper exactly (up to float rounding)::

    python tools/make_two_link_urdf.py            # writes into <repo>/robots/
    python tools/make_two_link_urdf.py --out DIR  # writes into DIR (used by the tests)

Only the standard library is used; the output is deterministic (floats are written with
``repr``, which round-trips exactly), so re-running reproduces the committed files byte for byte.

Derivation
----------
Kinematics. ``base_link`` is fixed; ``joint1`` (revolute about z) sits at its origin; ``joint2``
(revolute about z) sits at ``x = l1`` in the ``link1`` frame; a fixed joint places the massless
``tool`` link at ``x = l2`` in the ``link2`` frame. l1 = 0.185 m, l2 = 0.170 m (Fig. 2). Both
axes are parallel to gravity (-z), so the arm moves in a horizontal plane and ``G(q) = 0``.

Inertial parameters. Let link i have mass m_i, COM ``c_i = (c_ix, c_iy, 0)`` in its own frame and
rotational inertia about its COM with zz-component ``Izz_i``. Because every angular velocity is
along z and every velocity lies in the xy-plane, only m_i, c_ix, c_iy and Izz_i enter the joint
torques (Ixx, Iyy and the products of inertia only load the bearings). With
``I1 = Izz_1 + m1 |c_1|²`` (link 1 about joint 1) and ``I2 = Izz_2 + m2 |c_2|²`` (link 2 about
joint 2), the COM of link 2 is at ``l1 (cos q1, sin q1) + R(q1 + q2) c_2`` and the kinetic
energy gives::

    m11 = I1 + m2 l1² + I2 + 2 m2 l1 (c_2x cos q2 − c_2y sin q2)
    m12 = I2 + m2 l1 (c_2x cos q2 − c_2y sin q2)
    m22 = I2

Matching eq. (51) term by term::

    p1 = I1 + m2 l1²      p2 = I2      p3 = m2 l1 c_2x      p4 = m2 l1 c_2y

so a positive p4 needs the COM of link 2 on the +y side of the link (``c_2y > 0``): that is what
produces ``− 2 p4 sin q2``. Coriolis/centrifugal terms follow from the Christoffel symbols of M,
whose only non-zero derivatives are ``∂m11/∂q2 = −2b`` and ``∂m12/∂q2 = −b`` with
``b = p3 sin q2 + p4 cos q2``::

    (C q̇)_1 = ∂m11/∂q2 q̇1 q̇2 + ∂m12/∂q2 q̇2² = −2b q̇1 q̇2 − b q̇2²
    (C q̇)_2 = −½ ∂m11/∂q2 q̇1²                 =  b q̇1²

which is eq. (51)'s ``[−2b q̇2, −b q̇2; b q̇1, 0] q̇``. Pinocchio's RNEA (rigid-body dynamics)
reproduces this vector for any model whose M is the one above.

Free parameters (only p1..p4 are identifiable). Given p1..p4 the inverse map is
``c_2 = (p3, p4) / (m2 l1)``, ``Izz_2 = p2 − (p3² + p4²) / (m2 l1²)``, ``I1 = p1 − m2 l1²``.
Physical consistency (``Izz_2 > 0`` and ``I1 > 0``) confines the mass of link 2 to the open
interval ``((p3² + p4²) / (p2 l1²), p1 / l1²)``, which is non-empty for both parameter sets.
The rules used here:

1. ``m2`` is the midpoint of that interval (the choice farthest from both consistency limits).
2. Link 1 is modelled as a uniform slender rod along its x-axis: COM at mid-length
   ``c_1 = (l1/2, 0, 0)`` and ``Izz_1 = m1 l1² / 12``, hence ``I1 = m1 l1² / 3`` and
   ``m1 = 3 I1 / l1²``. (``Izz_1`` is written as ``I1 − m1 (l1/2)²`` so p1 holds to rounding.)
3. The inertias about the COM are diagonal, with ``Iyy = Izz`` and ``Ixx = Izz / 10`` (a rod-like
   link along x). Then all eigenvalues are positive and every triangle inequality is strict:
   ``Ixx + Iyy = 1.1 Izz > Izz``, ``Iyy + Izz > Ixx``, ``Ixx + Izz > Iyy``.

The fixed ``base_link`` gets the inertia of a solid cylinder (1 kg, r = 0.03 m, h = 0.02 m) so
that every non-fixed-child link has a valid ``<inertial>``; being welded to the world it does not
enter the dynamics. The ``tool`` link has no ``<inertial>`` (massless child of a fixed joint).

Friction. Eq. (51)'s ``f_i = fv_i q̇_i + fc_i sgn(q̇_i)`` goes into each joint's
``<dynamics damping="fv_i" friction="fc_i"/>`` (Pinocchio's ``model.damping``/``model.friction``).
Limits: ``effort = 20 N·m`` (generous; the paper gives no actuator limits), ``velocity = 20 rad/s``,
position ``[-3.14159, 3.14159]`` rad.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

L1 = 0.185  # m, link 1 length (joint 1 -> joint 2)
L2 = 0.170  # m, link 2 length (joint 2 -> tool)
EFFORT = 20.0  # N·m, generous documented effort limit (not given in the paper)
VELOCITY = 20.0  # rad/s
LOWER, UPPER = -3.14159, 3.14159  # rad
LINK_RADIUS = 0.01  # m, visual cylinder radius of the links
BASE_MASS, BASE_RADIUS, BASE_HEIGHT = 1.0, 0.03, 0.02  # base cylinder (welded to the world)

#: Paper values (Section 5.1): robot name -> (p1..p4 in kg·m², fv1, fv2, fc1, fc2).
PAPER = {
    "two_link_planar": {
        "label": "actual arm",
        "p": (0.0398, 0.0026, -0.0015, 0.0081),
        "fv": (0.534684, 0.001),
        "fc": (0.81958, 0.002),
    },
    "two_link_planar_estimated": {
        "label": "estimated (nominal) arm",
        "p": (0.0286, 0.01624, -0.00045, 0.004923),
        "fv": (0.634384, 0.01196),
        "fc": (0.91748, 0.044647),
    },
}


def inertial_parameters(p, l1=L1):
    """Map (p1, p2, p3, p4) to link masses, COMs and COM inertias with the documented rules.

    Returns a dict with, per link ``"link1"``/``"link2"``, ``mass``, ``com`` (x, y, z) and
    ``inertia`` (ixx, iyy, izz) about the COM (products of inertia are zero).
    """
    p1, p2, p3, p4 = p
    m2_min = (p3**2 + p4**2) / (p2 * l1**2)
    m2_max = p1 / l1**2
    if not 0.0 < m2_min < m2_max:
        raise ValueError(f"no physically consistent m2 for p={p}: ({m2_min}, {m2_max})")
    m2 = 0.5 * (m2_min + m2_max)  # rule 1
    c2x = p3 / (m2 * l1)
    c2y = p4 / (m2 * l1)
    izz2 = p2 - m2 * (c2x**2 + c2y**2)
    i1 = p1 - m2 * l1**2  # link 1 about joint 1
    m1 = 3.0 * i1 / l1**2  # rule 2: uniform slender rod
    c1x = 0.5 * l1
    izz1 = i1 - m1 * c1x**2  # = m1 l1² / 12 up to rounding
    links = {}
    for name, m, com, izz in (
        ("link1", m1, (c1x, 0.0, 0.0), izz1),
        ("link2", m2, (c2x, c2y, 0.0), izz2),
    ):
        if not (m > 0.0 and izz > 0.0):
            raise ValueError(f"{name}: inconsistent mass {m} or izz {izz}")
        links[name] = {"mass": m, "com": com, "inertia": (0.1 * izz, izz, izz)}  # rule 3
    links["m2_interval"] = (m2_min, m2_max)
    return links


def _f(x):
    """Format a float with repr (round-trips exactly); normalise -0.0 to 0.0."""
    x = float(x)
    return repr(x + 0.0) if x != 0.0 else "0.0"


def _xyz(v):
    return " ".join(_f(c) for c in v)


def _inertial(mass, com, inertia, indent="    "):
    ixx, iyy, izz = inertia
    return (
        f"{indent}<inertial>\n"
        f'{indent}  <origin xyz="{_xyz(com)}" rpy="0.0 0.0 0.0"/>\n'
        f'{indent}  <mass value="{_f(mass)}"/>\n'
        f'{indent}  <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0"'
        f' izz="{_f(izz)}"/>\n'
        f"{indent}</inertial>\n"
    )


def _link_visual(length, rgba, indent="    "):
    """Cylinder along the link's x-axis from 0 to ``length``."""
    return (
        f"{indent}<visual>\n"
        f'{indent}  <origin xyz="{_f(0.5 * length)} 0.0 0.0" rpy="0.0 {_f(math.pi / 2)} 0.0"/>\n'
        f"{indent}  <geometry>\n"
        f'{indent}    <cylinder radius="{_f(LINK_RADIUS)}" length="{_f(length)}"/>\n'
        f"{indent}  </geometry>\n"
        f'{indent}  <material name="{rgba[0]}"><color rgba="{rgba[1]}"/></material>\n'
        f"{indent}</visual>\n"
    )


def _revolute(name, parent, child, xyz, fv, fc):
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="{_xyz(xyz)}" rpy="0.0 0.0 0.0"/>\n'
        f'    <axis xyz="0.0 0.0 1.0"/>\n'
        f'    <limit effort="{_f(EFFORT)}" velocity="{_f(VELOCITY)}" lower="{_f(LOWER)}"'
        f' upper="{_f(UPPER)}"/>\n'
        f'    <dynamics damping="{_f(fv)}" friction="{_f(fc)}"/>\n'
        f"  </joint>\n"
    )


def urdf_text(name):
    """Return the URDF document for robot ``name`` (a key of :data:`PAPER`)."""
    spec = PAPER[name]
    p, fv, fc = spec["p"], spec["fv"], spec["fc"]
    links = inertial_parameters(p)
    r, h = BASE_RADIUS, BASE_HEIGHT
    base_inertia = (
        BASE_MASS * (3 * r**2 + h**2) / 12,
        BASE_MASS * (3 * r**2 + h**2) / 12,
        BASE_MASS * r**2 / 2,
    )
    out = [
        '<?xml version="1.0"?>\n',
        "<!-- GENERATED by tools/make_two_link_urdf.py; do not edit by hand. -->\n",
        f"<!-- Liu & Zhang (2013) two-link planar arm, Section 5.1, {spec['label']}: -->\n",
        f"<!--   p1..p4 = {', '.join(_f(x) for x in p)} kg m^2 (eq. 51), -->\n",
        f"<!--   fv = {_f(fv[0])}, {_f(fv[1])}; fc = {_f(fc[0])}, {_f(fc[1])}. -->\n",
        "<!-- Joint axes are vertical (gravity along -z), so G(q) = 0. -->\n",
        f'<robot name="{name}">\n',
        '  <link name="base_link">\n',
        _inertial(BASE_MASS, (0.0, 0.0, 0.0), base_inertia),
        "    <visual>\n",
        '      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>\n',
        "      <geometry>\n",
        f'        <cylinder radius="{_f(r)}" length="{_f(h)}"/>\n',
        "      </geometry>\n",
        '      <material name="grey"><color rgba="0.5 0.5 0.5 1.0"/></material>\n',
        "    </visual>\n",
        "  </link>\n",
        _revolute("joint1", "base_link", "link1", (0.0, 0.0, 0.0), fv[0], fc[0]),
    ]
    for lname, length, rgba in (
        ("link1", L1, ("blue", "0.2 0.3 0.8 1.0")),
        ("link2", L2, ("orange", "0.9 0.5 0.1 1.0")),
    ):
        lk = links[lname]
        out += [
            f'  <link name="{lname}">\n',
            _inertial(lk["mass"], lk["com"], lk["inertia"]),
            _link_visual(length, rgba),
            "  </link>\n",
        ]
        if lname == "link1":
            out.append(_revolute("joint2", "link1", "link2", (L1, 0.0, 0.0), fv[1], fc[1]))
    out += [
        '  <joint name="tool_joint" type="fixed">\n',
        '    <parent link="link2"/>\n',
        '    <child link="tool"/>\n',
        f'    <origin xyz="{_f(L2)} 0.0 0.0" rpy="0.0 0.0 0.0"/>\n',
        "  </joint>\n",
        '  <link name="tool">\n',
        "    <visual>\n",
        '      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>\n',
        "      <geometry>\n",
        '        <box size="0.01 0.01 0.01"/>\n',
        "      </geometry>\n",
        '      <material name="red"><color rgba="0.8 0.1 0.1 1.0"/></material>\n',
        "    </visual>\n",
        "  </link>\n",
        "</robot>\n",
    ]
    return "".join(out)


def main(argv=None):
    """Write both URDFs into ``--out`` (default: the repository's ``robots/``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parents[1] / "robots",
        help="output directory (default: <repo>/robots)",
    )
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in PAPER:
        path = args.out / f"{name}.urdf"
        path.write_text(urdf_text(name), encoding="utf-8", newline="\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
