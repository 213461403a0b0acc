"""Mass properties from geometry, on request (``inertia_from_geometry``, ``--inertia-from-geometry``).

A link without ``<inertial>`` is massless to the URDF reader; many descriptions drawn for
kinematics only (Robotics Toolbox's Puma 560, iiwa14, IRB140) have no ``<inertial>`` at all, or
point masses (the AL5D: a mass, an all-zero tensor), so M(q) is singular. On request each link
without ``<inertial>`` is given the mass, centre of mass and rotational inertia of a uniform
solid of its ``<collision>`` geometry (else its ``<visual>``) at a density [kg/m³] (MuJoCo's
default 1000, water); a point mass keeps the file's mass and takes the solid's centre and
inertia scaled to it. Primitives in closed form (box, cylinder
along z, sphere); meshes by trimesh's exact volume integrals (a closed mesh), or those of its
convex hull (an open mesh: MuJoCo's compiler takes the hull too). The shapes of a link are summed
with the parallel-axis theorem in the link frame (``pinocchio.Inertia`` addition).
"""

from __future__ import annotations

import dataclasses
import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import ParameterError, UrdfError
from ..validation import strict_keywords
from .packages import package_roots, resolve_package_file

__all__ = ["DEFAULT_DENSITY", "InferredInertia", "box_inertia", "cylinder_inertia",
           "infer_inertials", "point_mass", "sphere_inertia"]

#: Density of the solids [kg/m³] when none is given: MuJoCo's default (water).
DEFAULT_DENSITY = 1000.0


@strict_keywords
@dataclass(frozen=True)
class InferredInertia:
    """One link given mass properties from its geometry.

    Attributes:
        link: The link.
        mass: Mass [kg] (0 when no shape could be used: then ``note`` says why).
        com: Centre of mass in the link frame [m].
        inertia: Rotational inertia about the centre of mass, link axes [kg·m²], 3×3 rows.
        source: What the solid is: ``collision`` or ``visual`` and the shapes
            (``box, mesh 'a.stl' (convex hull)``).
        note: Why some shape was left out ('' when none was).

    """

    link: str
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]
    source: str
    note: str = ""

    @property
    def line(self) -> str:
        """One line for the load report."""
        return (f"link '{self.link}': {self.mass:.6g} kg from its {self.source}"
                + (f" ({self.note})" if self.note else ""))


def box_inertia(size: tuple[float, float, float], density: float) -> tuple[float, np.ndarray]:
    """Mass [kg] and inertia about the centre [kg·m²] of a uniform box of edges ``size`` [m]."""
    a, b, c = size
    m = density * a * b * c
    return m, m / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def cylinder_inertia(radius: float, length: float, density: float) -> tuple[float, np.ndarray]:
    """Mass [kg] and inertia about the centre [kg·m²] of a uniform cylinder along z [m]."""
    m = density * math.pi * radius**2 * length
    side = m * (3 * radius**2 + length**2) / 12.0
    return m, np.diag([side, side, 0.5 * m * radius**2])


def sphere_inertia(radius: float, density: float) -> tuple[float, np.ndarray]:
    """Mass [kg] and inertia about the centre [kg·m²] of a uniform ball of ``radius`` [m]."""
    m = density * 4.0 / 3.0 * math.pi * radius**3
    return m, np.eye(3) * 0.4 * m * radius**2


def _numbers(text: str | None, n: int, default: str, where: str) -> tuple[float, ...]:
    pieces = (default if text is None else text).split()
    try:
        values = tuple(float(p) for p in pieces)
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{where}: {text!r} must be {n} finite numbers")
    return values


def _placement(origin: ET.Element | None, where: str) -> pin.SE3:
    if origin is None:
        return pin.SE3.Identity()
    xyz = _numbers(origin.get("xyz"), 3, "0 0 0", f"{where}: <origin> xyz")
    rpy = _numbers(origin.get("rpy"), 3, "0 0 0", f"{where}: <origin> rpy")
    return pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(xyz))


def _mesh_solid(file: Path, scale: tuple[float, ...], density: float
                ) -> tuple[float, np.ndarray, np.ndarray, str]:
    """(mass, centre, inertia about the centre, how) of a mesh file as a uniform solid."""
    mesh: Any
    try:
        import trimesh
    except ImportError:
        raise ParameterError("inertia from a mesh needs trimesh: pip install trimesh") from None
    try:
        mesh = trimesh.load(str(file), force="mesh")
    except Exception as exc:  # trimesh raises what its loaders raise
        raise UrdfError(f"{file}: the mesh cannot be read for its inertia: {exc}") from None
    mesh.apply_scale(np.asarray(scale, dtype=float))
    how = "closed"
    if not mesh.is_watertight or mesh.volume <= 0:
        mesh, how = mesh.convex_hull, "convex hull: the mesh is not closed"
    mesh.density = density
    return (float(mesh.mass), np.asarray(mesh.center_mass, float),
            np.asarray(mesh.moment_inertia, float), how)


def _shape(geometry: ET.Element, density: float, where: str, description_dir: Path,
           roots: list[Path]) -> tuple[float, np.ndarray, np.ndarray, str]:
    """(mass, centre in the shape frame, inertia about the centre, name) of one ``<geometry>``."""
    for shape in geometry:
        if shape.tag == "box":
            size = _numbers(shape.get("size"), 3, "", f"{where}: <box> size")
            m, inertia = box_inertia((size[0], size[1], size[2]), density)
            return m, np.zeros(3), inertia, "box"
        if shape.tag == "cylinder":
            r = _numbers(shape.get("radius"), 1, "", f"{where}: <cylinder> radius")[0]
            length = _numbers(shape.get("length"), 1, "", f"{where}: <cylinder> length")[0]
            m, inertia = cylinder_inertia(r, length, density)
            return m, np.zeros(3), inertia, "cylinder"
        if shape.tag == "sphere":
            r = _numbers(shape.get("radius"), 1, "", f"{where}: <sphere> radius")[0]
            m, inertia = sphere_inertia(r, density)
            return m, np.zeros(3), inertia, "sphere"
        if shape.tag == "mesh":
            filename = shape.get("filename", "")
            file = resolve_package_file(filename, description_dir, roots) if filename else None
            if file is None:
                raise LookupError(f"mesh '{filename}' not found")
            scale = _numbers(shape.get("scale"), 3, "1 1 1", f"{where}: <mesh> scale")
            m, com, inertia, how = _mesh_solid(file, scale, density)
            return m, com, inertia, f"mesh '{Path(filename).name}'" + (
                f" ({how})" if how != "closed" else "")
        if shape.tag == "capsule":  # not URDF, but some files carry it
            break
    raise LookupError(f"no box, cylinder, sphere or mesh in {where}")


def _link_solid(link: ET.Element, density: float, description_dir: Path,
                roots: list[Path]) -> InferredInertia | None:
    """The summed solid of ``link``'s collision shapes (else visual), or None if it has none."""
    name = str(link.get("name"))
    for kind in ("collision", "visual"):
        elements = [e for e in link.findall(kind) if e.find("geometry") is not None]
        if not elements:
            continue
        total = pin.Inertia.Zero()
        names: list[str] = []
        left_out: list[str] = []
        for k, element in enumerate(elements):
            where = f"link '{name}': <{kind}> {k + 1}"
            try:
                m, com, inertia, what = _shape(element.find("geometry"),  # type: ignore[arg-type]
                                               density, where, description_dir, roots)
            except LookupError as exc:
                left_out.append(str(exc))
                continue
            frame = _placement(element.find("origin"), where)
            total += frame.act(pin.Inertia(m, com, inertia))
            names.append(what)
        source = f"{kind} " + (", ".join(names) if names else "shapes")
        inertia = np.asarray(total.inertia, float)
        return InferredInertia(
            link=name, mass=float(total.mass), com=_triple(total.lever),
            inertia=tuple(_triple(row) for row in inertia), source=source,
            note="; ".join(f"left out: {why}" for why in left_out))
    return None


def _triple(x: Iterable[float]) -> tuple[float, float, float]:
    a, b, c = (float(v) for v in x)
    return (a, b, c)


def point_mass(inertial: ET.Element | None) -> float | None:
    """The mass [kg] of an ``<inertial>`` that is a point mass (mass > 0, every inertia
    attribute 0: AL5D's links, whose last joint then turns no inertia), else None.
    """
    if inertial is None:
        return None
    mass, tensor = inertial.find("mass"), inertial.find("inertia")
    try:
        m = float(mass.get("value", "0")) if mass is not None else 0.0
        zero = tensor is not None and all(float(tensor.get(k, "0")) == 0.0 for k in
                                          ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    except ValueError:
        return None  # the URDF checks say what is wrong
    return m if m > 0 and math.isfinite(m) and zero else None


def infer_inertials(root: ET.Element, description: str | os.PathLike[str], density: float,
                    package_dirs: Iterable[str | os.PathLike[str]] | None = None
                    ) -> tuple[InferredInertia, ...]:
    """Give each ``<link>`` of ``root`` without ``<inertial>`` one from its geometry, in place.

    Args:
        root: The URDF's ``<robot>`` element (changed: an ``<inertial>`` is added to each link
            given a positive mass).
        description: The description's file (relative mesh paths start from its folder).
        density: Density of the solids [kg/m³], > 0.
        package_dirs: Extra folders of ROS packages (:mod:`ftnn.robot.packages`).

    Returns:
        The links given mass properties, and those left massless for want of a usable shape
        (mass 0, ``note`` saying why), in file order.

    Raises:
        ParameterError: ``density`` is not a positive finite number.

    """
    if not (isinstance(density, int | float) and math.isfinite(density) and density > 0):
        raise ParameterError(f"inertia_from_geometry (--inertia-from-geometry): density "
                             f"{density!r} must be a positive number [kg/m³]")
    path = Path(description)
    roots = package_roots(path, package_dirs)
    out: list[InferredInertia] = []
    for link in root.findall("link"):
        given = link.find("inertial")
        point = point_mass(given)
        if given is not None and point is None:
            continue
        solid = _link_solid(link, float(density), path.resolve().parent, roots)
        if solid is None:
            continue  # no geometry at all: a frame, left massless
        if point is not None and solid.mass > 0:  # the file's mass, the shape's distribution
            scale = point / solid.mass
            solid = dataclasses.replace(
                solid, mass=point, source=f"{solid.source} (the file's mass, a point mass)",
                inertia=tuple(_triple(np.asarray(row) * scale) for row in solid.inertia))
            link.remove(given)  # type: ignore[arg-type]
        elif point is not None:
            continue
        out.append(solid)
        if solid.mass <= 0:
            continue
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(repr(c) for c in solid.com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(solid.mass))
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = solid.inertia
        ET.SubElement(inertial, "inertia", ixx=repr(ixx), ixy=repr(ixy), ixz=repr(ixz),
                      iyy=repr(iyy), iyz=repr(iyz), izz=repr(izz))
    return tuple(out)
