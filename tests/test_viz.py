import base64
import os
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftnn import viz
from ftnn.errors import DimensionError, FixedBaseWarning, MissingMeshWarning, ParameterError
from ftnn.robot import bundled_robots, load_robot
from ftnn.scenario import Scenario, run

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

umsgpack = pytest.importorskip("umsgpack")  # shipped with meshcat

COMMAND = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)")


def _meshcat_servers():
    """PIDs of live meshcat server subprocesses of this process (Linux /proc; empty elsewhere)."""
    pids = set()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ")
        except (OSError, ValueError, IndexError):
            continue
        if ppid == os.getpid() and b"meshcat.servers.zmqserver" in cmdline:
            pids.add(int(proc.name))
    return pids


@pytest.fixture
def no_leftover_server():
    before = _meshcat_servers()
    yield
    assert _meshcat_servers() - before == set()


@pytest.fixture(scope="module")
def short_run():
    return run(Scenario(robot="two_link_planar", duration=0.3))


def _commands(html):
    return [umsgpack.unpackb(base64.b64decode(m)) for m in COMMAND.findall(html)]


def _animation(cmds):
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


# --------------------------------------------------------------------------- visual model


def test_panda_visual_model_complete(panda):
    geom, skipped = viz.visual_model(panda)
    assert skipped == []
    names = [o.name for o in geom.geometryObjects]
    assert geom.ngeoms == 11 and "panda_link0_0" in names and "panda_leftfinger_0" in names
    assert all(o.meshPath.endswith(".dae") for o in geom.geometryObjects)


def _panda_copy(tmp_path, panda, broken):
    tree = ET.parse(panda.urdf_path)
    for link in tree.getroot().iter("link"):
        if link.get("name") in broken:
            mesh = link.find("visual/geometry/mesh")
            mesh.set("filename", broken[link.get("name")])
    path = tmp_path / "panda_broken.urdf"
    tree.write(path)
    return path


def test_missing_meshes_are_skipped_and_reported(tmp_path, panda):
    broken = {
        "panda_link3": "package://example-robot-data/robots/panda_description/meshes/nope3.dae",
        "panda_leftfinger": "meshes/missing_finger.stl",
        "panda_hand": (tmp_path / "nonexistent" / "hand.dae").as_uri(),  # in the robot's folder
    }
    robot = load_robot(_panda_copy(tmp_path, panda, broken))  # dynamics never need meshes
    assert robot.joint_names == panda.joint_names
    with pytest.warns(MissingMeshWarning) as caught:
        drawn = viz.scene_geometry(robot)
    lines = [f"link '{link}': mesh '{name}' not found" for link, name in broken.items()]
    assert sorted(drawn.skipped) == sorted(lines)
    # one warning for the robot: every missing mesh, then each kind of path's lookup once
    (said,) = [str(w.message) for w in caught]
    listed, _, hints = said.partition(" (")
    in_file = [lk.get("name") for lk in ET.parse(robot.urdf_path).getroot().iter("link")
               if lk.get("name") in broken]
    assert listed == ("panda_broken.urdf: 3 meshes not found, drawn otherwise: " + "; ".join(
        f"link '{link}': '{broken[link]}'" for link in in_file))
    assert hints.count("--package-dir DIR or ROS_PACKAGE_PATH") == 1  # the search path, once
    assert hints.count(f"a relative path is taken from the URDF's folder {tmp_path}") == 1
    assert hints.count("no such file") == 1 and hints.endswith(")")
    geom = drawn.model
    names = {o.name for o in geom.geometryObjects}
    meshes = [o for o in geom.geometryObjects if o.meshPath.endswith(".dae")]
    assert len(meshes) == 11 - 3
    assert "panda_link3_0" not in names and "panda_link4_0" in names  # found via ERD package root
    assert "panda_rightfinger_0" in names
    # The links that lost their mesh, and only they, are drawn otherwise: the finger by its four
    # collision boxes, the others (mesh collisions) from the kinematic tree.
    assert drawn.from_collision == ("panda_leftfinger",)
    assert sorted(drawn.from_tree) == ["panda_hand", "panda_link3"]
    boxes = [o for o in geom.geometryObjects if o.name.startswith("panda_leftfinger_")]
    assert len(boxes) == 4 and all(type(o.geometry).__name__ == "Box" for o in boxes)
    tree = {o.name.split("_tree_")[0] for o in geom.geometryObjects if "_tree_" in o.name}
    assert tree == {"panda_hand", "panda_link3"}
    assert drawn.note() == (f"drawn from the kinematic tree: 3 of {drawn.links} links had no "
                            "mesh (1 of them by its collision shapes)")


def _ascii_stl(path):
    path.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\n"
        "vertex 0 0.1 0\nendloop\nendfacet\nendsolid t\n"
    )


def test_relative_and_file_uri_meshes_resolve(tmp_path):
    (tmp_path / "meshes").mkdir()
    _ascii_stl(tmp_path / "meshes" / "tri.stl")
    tree = ET.parse(bundled_robots()["two_link_planar"])
    links = {link.get("name"): link for link in tree.getroot().iter("link")}
    for name, filename in (("link1", "meshes/tri.stl"),
                           ("link2", (tmp_path / "meshes" / "tri.stl").as_uri()),
                           ("base_link", "package://no_such_pkg/meshes/base.stl")):
        visual = ET.SubElement(links[name], "visual")
        ET.SubElement(ET.SubElement(visual, "geometry"), "mesh", filename=filename)
    path = tmp_path / "arm.urdf"
    tree.write(path)
    with pytest.warns(MissingMeshWarning, match="no_such_pkg") as caught:
        geom, skipped = viz.visual_model(load_robot(path))
    assert len(caught) == 1
    assert skipped == ["link 'base_link': mesh 'package://no_such_pkg/meshes/base.stl' not found"]
    meshes = [o for o in geom.geometryObjects if o.meshPath.endswith(".stl")]
    # the primitives are kept; base_link keeps its cylinder, so nothing is drawn in its place
    assert len(meshes) == 2 and geom.ngeoms == 4 + 2


BARE = Path(__file__).parent / "fixtures" / "saved_bare_arm.urdf"


def _capsule_ends(geom, gdata):
    """World end points of each capsule, and centres of each sphere, of a placed geometry."""
    ends, centres = [], []
    for gid, obj in enumerate(geom.geometryObjects):
        pose, kind = gdata.oMg[gid], type(obj.geometry).__name__
        if kind == "Capsule":
            half = np.array([0.0, 0.0, obj.geometry.halfLength])
            ends.append({tuple(np.round(pose.act(s * half), 9)) for s in (1, -1)})
        elif kind == "Sphere":
            centres.append(tuple(np.round(pose.translation, 9)))
    return ends, centres


def test_a_robot_without_meshes_is_drawn_from_its_kinematic_tree(rng):
    robot = load_robot(BARE)
    drawn = viz.scene_geometry(robot)  # no mesh is missing: no warning
    assert drawn.skipped == () and drawn.links == 4
    assert drawn.from_collision == ("base_link",)  # its <collision> box, in its place
    assert drawn.from_tree == ("link1", "link2", "link3")
    assert drawn.note() == ("drawn from the kinematic tree: 4 of 4 links had no mesh (1 of them "
                            "by its collision shapes)")
    (box,) = [o for o in drawn.model.geometryObjects if not o.name.count("_tree_")]
    assert box.geometry.halfSide == pytest.approx([0.08, 0.08, 0.05])
    # At any configuration each link is a capsule from its origin to its child's (the last one to
    # its centre of mass, 0.12 m along its x) and a sphere at its origin: checked against the
    # frames' forward kinematics, not the code that placed them.
    model, data = robot.full_model, robot.full_model.createData()
    geom = drawn.model
    gdata = geom.createData()
    q = pin.randomConfiguration(model)
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    at = {n: data.oMf[model.getBodyId(n)] for n in ("link1", "link2", "link3")}
    com = at["link3"].act(np.array([0.12, 0.0, 0.0]))
    expected = [{tuple(np.round(a, 9)), tuple(np.round(b, 9))} for a, b in (
        (at["link1"].translation, at["link2"].translation),
        (at["link2"].translation, at["link3"].translation), (at["link3"].translation, com))]
    ends, centres = _capsule_ends(geom, gdata)
    assert sorted(map(sorted, ends)) == sorted(map(sorted, expected))
    assert sorted(centres) == sorted(tuple(np.round(f.translation, 9)) for f in at.values())
    radii = {round(o.geometry.radius, 9) for o in geom.geometryObjects
             if type(o.geometry).__name__ == "Capsule"}
    assert len(radii) == 1 and 0.004 <= radii.pop() <= 0.04  # one size, scaled to the links


FIXTURES = Path(__file__).parent / "fixtures"


def test_inertia_box_is_the_uniform_box_of_that_inertia(rng):
    # A box of sides (a, b, c) and mass m, turned by a random rotation: its tensor
    # R diag(m(b²+c²)/12, ...) Rᵀ gives back the sides, along R's columns.
    sides, mass = np.array([0.3, 0.12, 0.05]), 2.5
    a2 = sides ** 2
    moments = mass / 12 * (a2.sum() - a2)
    rot = pin.Quaternion(*rng.normal(size=4)).normalized().matrix()
    got = viz.meshes.inertia_box(mass, rot @ np.diag(moments) @ rot.T)
    assert got is not None
    found, axes = got
    assert sorted(found) == pytest.approx(sorted(sides))
    assert np.linalg.det(axes) == pytest.approx(1.0)
    for side, axis in zip(found, axes.T, strict=True):  # each side along its own axis of the box
        k = int(np.argmin(np.abs(sides - side)))
        assert abs(axis @ rot[:, k]) == pytest.approx(1.0)
    assert viz.meshes.inertia_box(0.0, np.eye(3)) is None  # no mass: no box


def _placed(robot, geom, q):
    """(model data, geometry data) of ``geom`` at the full configuration ``q``."""
    data, gdata = robot.full_model.createData(), geom.createData()
    pin.framesForwardKinematics(robot.full_model, data, q)
    pin.updateGeometryPlacements(robot.full_model, data, geom, gdata)
    return data, gdata


@pytest.mark.parametrize("name", ["viewer_cartpole", "viewer_gantry"])
def test_links_whose_joint_frames_coincide_are_drawn_by_their_inertia(name, rng):
    # Every joint origin of these robots is at the root: no capsule has a length. Each link with
    # mass is drawn anyway, as the uniform box of its inertia at its centre of mass.
    urdf = FIXTURES / f"{name}.urdf"
    robot = load_robot(urdf)
    drawn = viz.scene_geometry(robot)
    links = ET.parse(urdf).getroot().findall("link")
    assert drawn.from_tree == tuple(link.get("name") for link in links)
    assert drawn.note() == f"drawn from the kinematic tree: {len(links)} of {len(links)} links had no mesh"
    q = pin.randomConfiguration(robot.full_model)
    data, gdata = _placed(robot, drawn.model, q)
    model = robot.full_model
    for link in links:
        mass = float(link.find("inertial/mass").get("value")) if link.find("inertial") else 0.0
        objects = [(gid, o) for gid, o in enumerate(drawn.model.geometryObjects)
                   if o.name.startswith(f"{link.get('name')}_")]
        capsules = [o for _, o in objects if type(o.geometry).__name__ == "Capsule"]
        if mass == 0 or capsules:
            continue
        (gid, box), = [(g, o) for g, o in objects if type(o.geometry).__name__ == "Box"]
        # closed form: a cube-like tensor diag(I, I, I) of mass m is a cube of side √(6 I/m)
        inertia = link.find("inertial/inertia")
        moments = np.array([float(inertia.get(k)) for k in ("ixx", "iyy", "izz")])
        expected = np.sqrt(6 / mass * (moments.sum() - 2 * moments))
        assert sorted(2 * np.asarray(box.geometry.halfSide)) == pytest.approx(sorted(expected))
        com = link.find("inertial/origin")
        offset = np.array([float(x) for x in com.get("xyz").split()]) if com is not None else 0.0
        at = data.oMf[model.getBodyId(link.get("name"))].act(np.zeros(3) + offset)
        assert gdata.oMg[gid].translation == pytest.approx(at)  # at the centre of mass
    # every link, the massless base too, has something of at least 2 cm to see
    assert {o.name.split("_tree_")[0].removesuffix("_body") for o in drawn.model.geometryObjects
            if float(np.max(_extent(o))) >= 0.02} == {link.get("name") for link in links}


def _extent(obj):
    """Size (3,) [m] of a geometry object's own bounding box."""
    obj.geometry.computeLocalAABB()
    return np.asarray(obj.geometry.aabb_local.max_) - np.asarray(obj.geometry.aabb_local.min_)


def test_a_partly_meshed_robot_draws_its_massive_links_without_a_visual_and_says_so():
    # The wheel has a cylinder; the chassis and both arm links have mass and no visual.
    with pytest.warns(FixedBaseWarning):  # a wheel: said at load, not here
        robot = load_robot(FIXTURES / "viewer_rover.urdf")
    drawn = viz.scene_geometry(robot)
    assert drawn.from_tree == ("chassis", "arm_link", "arm_link2")
    assert drawn.note() == "drawn from the kinematic tree: 3 of 4 links had no mesh"
    names = {o.name for o in drawn.model.geometryObjects}
    assert "left_wheel_0" in names
    assert {n.split("_tree_")[0] for n in names if "_tree_" in n} == set(drawn.from_tree)


def test_missing_meshes_count_like_no_mesh(tmp_path):
    # viewer_meshy's two links name meshes that do not exist; the same tree without any visual
    # must be counted and drawn the same way.
    meshy = FIXTURES / "viewer_meshy.urdf"
    tree = ET.parse(meshy)
    for link in tree.getroot().iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    bare = tmp_path / "viewer_meshy.urdf"
    tree.write(bare)
    with pytest.warns(MissingMeshWarning):
        missing = viz.scene_geometry(load_robot(meshy))
    plain = viz.scene_geometry(load_robot(bare))
    assert missing.note() == plain.note() == "drawn from the kinematic tree: 3 of 3 links had no mesh"
    assert missing.from_tree == plain.from_tree
    assert sorted(o.name for o in missing.model.geometryObjects) == sorted(
        o.name for o in plain.model.geometryObjects)


@pytest.mark.parametrize("name", ["viewer_meshy", "viewer_cartpole", "viewer_gantry"])
def test_the_camera_frames_the_drawn_geometry(name):
    # Invariant: at every configuration of a run, every corner of every drawn object is in front
    # of the camera and inside meshcat's field of view, below the caption's band at the top
    # (meshy's last link reaches 0.2 m above its last joint frame, which frame origins miss).
    import warnings

    robot = load_robot(FIXTURES / f"{name}.urdf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MissingMeshWarning)
        geom = viz.scene_geometry(robot).model
    qs = np.array([pin.randomConfiguration(robot.model) for _ in range(12)])
    view = viz.camera.frame_view(robot, qs, geom)
    d = view.direction
    up = np.array([0.0, 0.0, 1.0]) - d[2] * d
    up /= np.linalg.norm(up)
    right = np.cross(up, d)
    tan = np.tan(np.radians(viz.camera.FOV_DEG / 2))
    seen = 0
    for q in qs:
        data, gdata = _placed(robot, geom, viz.full_configuration(robot, q))
        for gid, obj in enumerate(geom.geometryObjects):
            obj.geometry.computeLocalAABB()
            box = obj.geometry.aabb_local
            corners = np.array(np.meshgrid(*zip(box.min_, box.max_, strict=True))).reshape(3, -1).T
            for corner in corners:
                rel = gdata.oMg[gid].act(corner) - view.position
                depth = -rel @ d
                assert depth > 0, obj.name
                assert abs(rel @ right) / depth <= tan, obj.name
                assert -tan <= rel @ up / depth <= tan * (1 - viz.camera.CAPTION_CLEARANCE), obj.name
                seen += 1
    assert seen >= 8 * len(qs) * 3


def test_a_mesh_less_robot_is_exported_with_its_tree_and_said(tmp_path, two_link, short_run,
                                                              no_leftover_server):
    result = run(Scenario(robot=str(BARE), duration=0.1, controller="pd-gravity"))
    robot = load_robot(BARE)
    out = viz.export_html(result, robot, tmp_path / "bare.html", show_reference=True)
    assert out.note.startswith("drawn from the kinematic tree: 4 of 4 links had no mesh")
    html = out.path.read_text()
    assert f'<span id="ftnn-note" style="color:#555">{out.note}</span>' in html
    objects = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    for layer in ("robot", "reference"):
        drawn = {p.rsplit("/", 1)[-1] for p in objects if p.startswith(f"/meshcat/{layer}/")}
        assert {"base_link_0", "link1_tree_0", "link3_tree_4"} <= drawn, drawn
        assert len(drawn) == 1 + 3 + 3  # the box, three capsules, three spheres
    # a robot drawn by its own visuals has no such line
    plain = viz.export_html(short_run, two_link, tmp_path / "two.html")
    assert plain.note == "" and "ftnn-note" not in plain.path.read_text()


# --------------------------------------------------------------------------- configurations


def test_full_configuration_round_trip(panda, rng):
    coords = panda.home() + 0.3 * rng.uniform(-1, 1, panda.nv)
    q = panda.configuration(coords)
    q_full = viz.full_configuration(panda, q)
    full = panda.full_model
    assert q_full.shape == (full.nq,)
    for name, value in panda.locked_joints:  # fingers at their locked values
        assert q_full[full.joints[full.getJointId(name)].idx_q] == value
    back = np.concatenate([q_full[full.joints[full.getJointId(n)].idx_q:][:1]
                           for n in panda.joint_names])
    np.testing.assert_array_equal(back, q)
    # Same kinematics: the flange is where the reduced model puts it.
    d, dfull = panda.model.createData(), full.createData()
    pin.framesForwardKinematics(panda.model, d, q)
    pin.framesForwardKinematics(full, dfull, q_full)
    fid = panda.model.getFrameId("panda_link8")
    assert np.allclose(d.oMf[fid].homogeneous,
                       dfull.oMf[full.getFrameId("panda_link8")].homogeneous)


def test_full_configuration_continuous_joints(pendulum_continuous):
    robot = pendulum_continuous
    assert robot.model.nq != robot.model.nv
    q = robot.configuration(np.full(robot.nv, 0.4))
    q_full = viz.full_configuration(robot, q)
    assert robot.coordinates(q) == pytest.approx(np.full(robot.nv, 0.4))
    assert q_full.shape == (robot.full_model.nq,)


def test_full_configuration_checks_shape(panda):
    with pytest.raises(DimensionError, match=r"\(7,\)"):
        viz.full_configuration(panda, np.zeros(9))


# --------------------------------------------------------------------------- export


def test_export_html_animation(tmp_path, two_link, short_run, no_leftover_server):
    out = viz.export_html(short_run, two_link, tmp_path / "sub" / "run.html", fps=30)
    assert out.path == tmp_path / "sub" / "run.html" and out.skipped == ()
    html = out.path.read_text()
    assert '<div id="meshcat-pane">' in html and "new MeshCat.Viewer(" in html
    cmds = _commands(html)
    objects = {c["path"] for c in cmds if c["type"] == "set_object"}
    nodes = {f"/meshcat/robot/visuals/{n}" for n in ("base_link_0", "link1_0", "link2_0", "tool_0")}
    assert nodes <= objects
    clips = _animation(cmds)
    assert set(clips) == nodes
    expected = int(np.floor(short_run.duration * 30 + 1e-9)) + 1  # one frame per 1/30 s
    assert out.frames == expected == 10
    for clip in clips.values():
        assert clip["fps"] == 30
        for track in clip["tracks"]:
            assert [k["time"] for k in track["keys"]] == list(range(expected))
    # Last keyframe of link2 = forward kinematics of the last sample (t = duration = 9/30 s).
    geom, _ = viz.visual_model(two_link)
    gdata, data = geom.createData(), two_link.full_model.createData()
    pin.forwardKinematics(two_link.full_model, data,
                          viz.full_configuration(two_link, short_run.q[-1]))
    pin.updateGeometryPlacements(two_link.full_model, data, geom, gdata)
    pos = {t["name"]: t["keys"] for t in clips["/meshcat/robot/visuals/link2_0"]["tracks"]}
    gid = geom.getGeometryId("link2_0")
    assert pos[".position"][-1]["value"] == pytest.approx(gdata.oMg[gid].translation, abs=1e-9)
    assert pos[".position"][0]["value"] != pytest.approx(pos[".position"][-1]["value"])


def test_export_html_with_reference_and_fps(tmp_path, two_link, short_run, no_leftover_server):
    out = viz.export_html(short_run, two_link, tmp_path / "ref.html", fps=10, show_reference=True)
    assert out.frames == 4  # t = 0, 0.1, 0.2, 0.3
    clips = _animation(_commands(out.path.read_text()))
    assert "/meshcat/reference/visuals/link1_0" in clips
    assert all(len(c["tracks"][0]["keys"]) == 4 for c in clips.values())


def test_show_embeds_the_export_page_inline(tmp_path, two_link, short_run, no_leftover_server):
    import html

    view = viz.show(short_run, two_link, fps=10, height=300)
    exported = viz.export_html(short_run, two_link, tmp_path / "run.html", fps=10,
                               show_reference=True)
    assert view.export.frames == exported.frames == 4
    inline = view._repr_html_()
    assert inline.startswith('<iframe class="ftnn-scene" srcdoc="') and "height: 300px" in inline
    page = html.unescape(inline.split('srcdoc="', 1)[1].split('" style=', 1)[0])
    assert page == view.page  # the attribute round-trips to the page itself
    assert _animation(_commands(page)) == _animation(_commands(exported.path.read_text()))
    assert view.save(tmp_path / "again.html").read_text() == view.page
    assert "4 frames at 10 fps" in repr(view)
    with pytest.raises(ParameterError, match="height"):
        viz.show(short_run, two_link, height=0)


def test_export_rejects_mismatched_robot(tmp_path, panda, short_run, no_leftover_server):
    with pytest.raises(DimensionError):
        viz.export_html(short_run, panda, tmp_path / "x.html")
    with pytest.raises(ParameterError, match="fps"):
        viz.export_html(short_run, panda, tmp_path / "x.html", fps=0)
    assert not list(tmp_path.iterdir())


def test_missing_meshcat_gives_install_hint(tmp_path, two_link, short_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(viz.ViewerUnavailableError, match="pip install"):
        viz.export_html(short_run, two_link, tmp_path / "x.html")
    assert not (tmp_path / "x.html").exists()


def test_replay_smoke_headless(two_link, short_run, capsys, no_leftover_server):
    url = viz.replay(short_run, two_link, speed=50.0, open_browser=False, hold=0)
    assert url.startswith("http://127.0.0.1:")
    assert url in capsys.readouterr().out
