"""Mass properties from geometry on request (ftnn.robot.geometry_inertia): primitives against their
closed forms, meshes against the primitive they triangulate, shapes summed with the parallel-axis
theorem, collision before visual, the load report and the refusal that names the option."""

import math

import numpy as np
import pinocchio as pin
import pytest

from ftnn.cli import main
from ftnn.errors import ParameterError, UrdfError
from ftnn.robot import load_robot
from ftnn.robot.geometry_inertia import box_inertia, cylinder_inertia, sphere_inertia

trimesh = pytest.importorskip("trimesh")

INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
            'izz="0.01"/></inertial>')


def _arm(tmp_path, link1: str, link2: str = "", name: str = "geo.urdf"):
    """A two-joint arm whose links carry the given children (geometry, or an inertial)."""
    text = f"""<?xml version="1.0"?>
<robot name="geo">
  <link name="base"/>
  <link name="link1">{link1}</link>
  <link name="link2">{link2 or INERTIAL}</link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
</robot>
"""
    path = tmp_path / name
    path.write_text(text)
    return path


def _body(robot, joint="j1"):
    """The Pinocchio inertia of ``joint``'s body (its links' sum) in the joint frame."""
    return robot.full_model.inertias[robot.full_model.getJointId(joint)]


def test_closed_forms_agree_with_trimesh_integrals_of_the_same_solids():
    rho = 2700.0
    for (m, inertia), mesh in (
        (box_inertia((0.1, 0.2, 0.3), rho), trimesh.creation.box((0.1, 0.2, 0.3))),
        (cylinder_inertia(0.05, 0.4, rho), trimesh.creation.cylinder(0.05, 0.4, sections=512)),
        (sphere_inertia(0.07, rho), trimesh.creation.icosphere(6, 0.07)),
    ):
        mesh.density = rho
        assert m == pytest.approx(mesh.mass, rel=1e-3)
        np.testing.assert_allclose(inertia, mesh.moment_inertia, rtol=2e-3, atol=1e-12)
    m, inertia = box_inertia((1.0, 2.0, 3.0), 1.0)  # by hand: m/12 (b²+c², a²+c², a²+b²)
    assert m == 6.0 and np.allclose(np.diag(inertia), [6.5, 5.0, 2.5])
    m, inertia = cylinder_inertia(1.0, 2.0, 1.0)
    assert m == pytest.approx(2 * math.pi)
    assert np.allclose(np.diag(inertia), [2 * math.pi * 7 / 12, 2 * math.pi * 7 / 12, math.pi])
    m, inertia = sphere_inertia(1.0, 3.0)
    assert m == pytest.approx(4 * math.pi) and np.allclose(inertia, np.eye(3) * 1.6 * math.pi)


def test_shapes_are_placed_and_summed_by_the_parallel_axis_theorem(tmp_path):
    shapes = ('<collision><origin xyz="0 0 0.25" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.5"/>'
              '</geometry></collision>'
              '<collision><origin xyz="0.2 0 0.5" rpy="0 1.5707963267948966 0"/><geometry>'
              '<cylinder radius="0.05" length="0.4"/></geometry></collision>')
    robot = load_robot(_arm(tmp_path, shapes), inertia_from_geometry=1000.0)
    mb, ib = box_inertia((0.1, 0.1, 0.5), 1000.0)
    mc, ic = cylinder_inertia(0.05, 0.4, 1000.0)
    ry = pin.rpy.rpyToMatrix(0, math.pi / 2, 0)
    cb, cc = np.array([0, 0, 0.25]), np.array([0.2, 0, 0.5])
    com = (mb * cb + mc * cc) / (mb + mc)
    by_hand = sum(m * (np.dot(c - com, c - com) * np.eye(3) - np.outer(c - com, c - com)) + i
                  for m, c, i in ((mb, cb, ib), (mc, cc, ry @ ic @ ry.T)))
    body = _body(robot)
    assert body.mass == pytest.approx(mb + mc, rel=1e-12)
    np.testing.assert_allclose(body.lever, com, atol=1e-12)
    np.testing.assert_allclose(body.inertia, by_hand, atol=1e-12)
    (line,) = [i for i in robot.report.inferred if i.link == "link1"]
    assert line.source == "collision box, cylinder" and line.mass == pytest.approx(mb + mc)


def test_a_mesh_link_gets_the_solid_it_encloses_and_an_open_mesh_its_hull(tmp_path):
    box = trimesh.creation.box((0.2, 0.1, 0.4))
    box.apply_translation((0.05, 0, 0.2))
    box.export(tmp_path / "box.stl")
    open_box = trimesh.creation.box((0.2, 0.1, 0.4))
    open_box.update_faces(np.arange(len(open_box.faces)) != 0)  # one triangle gone: not closed
    open_box.export(tmp_path / "open.stl")
    mesh = ('<collision><geometry><mesh filename="box.stl" scale="1 1 1"/></geometry></collision>'
            '<visual><geometry><sphere radius="1"/></geometry></visual>')  # collision wins
    hull = '<visual><geometry><mesh filename="open.stl"/></geometry></visual>'
    robot = load_robot(_arm(tmp_path, mesh, hull), inertia_from_geometry=500.0)
    m, inertia = box_inertia((0.2, 0.1, 0.4), 500.0)
    body = _body(robot)  # STL stores float32 vertices: agreement to their precision
    assert body.mass == pytest.approx(m, rel=1e-6)
    np.testing.assert_allclose(body.lever, [0.05, 0, 0.2], atol=1e-7)
    np.testing.assert_allclose(body.inertia, inertia, rtol=1e-6, atol=1e-9)
    link2 = robot.report.inferred[1]
    assert link2.source == "visual mesh 'open.stl' (convex hull: the mesh is not closed)"
    assert link2.mass == pytest.approx(m, rel=1e-6)  # the hull of the open box is the box


def test_a_massless_robot_names_the_option_and_the_report_lists_what_it_inferred(tmp_path, capsys):
    shape = '<visual><geometry><cylinder radius="0.04" length="0.5"/></geometry></visual>'
    path = _arm(tmp_path, shape, shape)
    with pytest.raises(UrdfError) as caught:
        load_robot(path)
    assert str(caught.value).endswith(
        "(3 links without <inertial>: base, link1, link2; --inertia-from-geometry [DENSITY], or "
        "inertia_from_geometry=1000.0, gives each the mass of its collision or visual geometry)")
    robot = load_robot(path, inertia_from_geometry=1000.0)
    m = cylinder_inertia(0.04, 0.5, 1000.0)[0]
    assert robot.report.total_mass == pytest.approx(2 * m)
    assert [(i.link, round(i.mass, 9)) for i in robot.report.inferred] == [
        ("link1", round(m, 9)), ("link2", round(m, 9))]  # base has no geometry: left alone
    assert main(["inspect", str(path), "--inertia-from-geometry"]) == 0
    out = capsys.readouterr().out
    assert "inertia from geometry (1000 kg/m³): 2 links" in out
    assert f"  link 'link1': {m:.6g} kg from its visual cylinder" in out
    assert main(["inspect", str(path), "--inertia-from-geometry", "2000"]) == 0
    assert f"link 'link2': {2 * m:.6g} kg from its visual cylinder" in capsys.readouterr().out
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ParameterError, match="density .* must be a positive number"):
            load_robot(path, inertia_from_geometry=bad)


def test_links_with_an_inertial_keep_it_and_a_missing_mesh_is_said(tmp_path):
    missing = '<collision><geometry><mesh filename="nowhere.stl"/></geometry></collision>'
    path = _arm(tmp_path, INERTIAL, missing)
    with pytest.raises(UrdfError, match="joint 'j2' moves only massless links") as caught:
        load_robot(path, inertia_from_geometry=1000.0)
    assert str(caught.value).endswith(
        "(--inertia-from-geometry left 1 link massless: link 'link2': mesh 'nowhere.stl' not "
        "found; meshes are looked up as the viewer's: add the folder of their package with "
        "--package-dir DIR or ROS_PACKAGE_PATH)")
    robot = load_robot(_arm(tmp_path, INERTIAL, INERTIAL, "full.urdf"), inertia_from_geometry=1.0)
    assert robot.report.inferred == () and _body(robot).mass == 1.0
    from ftnn.robot.description import read_description

    said = read_description(path, inertia_from_geometry=1000.0).inferred
    assert [(i.link, i.mass, i.note) for i in said] == [
        ("link2", 0.0, "left out: mesh 'nowhere.stl' not found")]


def test_a_point_mass_keeps_its_mass_and_takes_the_shape_of_its_geometry(tmp_path):
    point = ('<inertial><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" '
             'izz="0"/></inertial>')  # as the AL5D's links: its last joint turns no inertia
    shape = '<visual><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.2 0.2"/></geometry></visual>'
    path = _arm(tmp_path, INERTIAL, point + shape)
    with pytest.raises(UrdfError, match="singular") as caught:
        load_robot(path)
    assert str(caught.value).endswith(
        "(1 link without <inertial>: base; 1 link with a mass but no rotational inertia: link2; "
        "--inertia-from-geometry [DENSITY] gives each the mass or inertia of its collision or "
        "visual geometry (a point mass keeps its mass))")
    robot = load_robot(path, inertia_from_geometry=1000.0)
    body = _body(robot, "j2")
    assert body.mass == 0.5  # the file's
    np.testing.assert_allclose(body.lever, [0, 0, 0.1], atol=1e-15)
    np.testing.assert_allclose(body.inertia, box_inertia((0.1, 0.2, 0.2), 1.0)[1] * 0.5 / 0.004,
                               rtol=1e-12)
    (line,) = robot.report.inferred
    assert line.line == "link 'link2': 0.5 kg from its visual box (the file's mass, a point mass)"
