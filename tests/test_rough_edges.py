"""The rough edges a new user met (issue 33), one test each: so100's gripper lock (a kept mimic
gripper: tests/test_robot.py), locked continuous joints as angles, a head that is not a wheel,
spherical joints and NUL bytes refused with what to do, --friction none with --viscous, a
one-joint robot in every viewer path."""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from ftnn import viz
from ftnn.cli import main
from ftnn.cli.main import parser
from ftnn.cli.parsing import scenario as scenario_of
from ftnn.errors import FixedBaseWarning, UrdfError
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, run

FIXTURES = Path(__file__).parent / "fixtures"
PENDULUM = FIXTURES / "one_joint_pendulum.urdf"
HEAD = FIXTURES / "r2d2_head.urdf"

BODY = ('<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" '
        'izz="0.01"/></inertial>')


def test_so100_gripper_joint_and_link_of_one_name_lock():
    with pytest.warns(FixedBaseWarning, match="floating base"):  # example-robot-data's
        robot = load_robot("so100")  # its joint and its link are both called 'gripper'
    assert robot.nv == 5 and [n for n, _ in robot.locked_joints] == ["gripper"]
    kinds = sorted(str(f.type) for f in robot.full_model.frames if f.name == "gripper")
    assert kinds == ["BODY", "JOINT"]  # the file's names are given back
    assert sorted(str(f.type) for f in robot.model.frames if f.name == "gripper") == [
        "BODY", "FIXED_JOINT"]


def test_a_locked_continuous_joint_is_shown_as_its_angle(tmp_path):
    path = tmp_path / "spin.urdf"
    path.write_text(f"""<robot name="spin"><link name="base"/><link name="a">{BODY}</link>
<link name="b">{BODY}</link>
<joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
  <limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
<joint name="spin" type="continuous"><parent link="a"/><child link="b"/><origin xyz="0.3 0 0"/>
  <axis xyz="1 0 0"/></joint></robot>""")
    robot = load_robot(path, lock=["spin"])
    assert robot.locked_joints == (("spin", 0.0),)  # not cos 0 = 1
    assert "locked: spin=0" in robot.summary()
    turned = load_robot(path, lock=["spin"], locked_positions={"spin": 0.7})
    assert turned.locked_joints[0][1] == pytest.approx(0.7)
    jm = turned.full_model.joints[turned.full_model.getJointId("spin")]
    assert turned.q_full_locked[jm.idx_q:jm.idx_q + 2] == pytest.approx([math.cos(0.7),
                                                                          math.sin(0.7)])


def test_a_ball_turned_on_its_axis_is_a_wheel_unless_named_like_a_head():
    with pytest.warns(FixedBaseWarning):
        robot = load_robot(HEAD, lock=["head_swivel"])
    assert robot.report.base.wheels == ("right_front_wheel_joint", "roller")  # name; shape
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_robot(HEAD)
    said = " ".join(str(w.message) for w in caught)
    assert "--lock right_front_wheel_joint --lock roller" in said and "head_swivel" not in said


def test_spherical_joints_are_refused_with_what_to_do(tmp_path):
    path = tmp_path / "ball.urdf"
    path.write_text(f"""<robot name="b"><link name="a"/><link name="c">{BODY}</link>
<joint name="neck" type="spherical"><parent link="a"/><child link="c"/></joint></robot>""")
    with pytest.raises(UrdfError) as caught:
        load_robot(path)
    assert str(caught.value) == (
        f"{path}: joint 'neck' is spherical: a ball joint turns about three axes at once and ftnn "
        "controls one coordinate per joint: replace it by three revolute joints (axes x, y, z) "
        "chained through two massless links at the same origin, the child keeping the inertial "
        "(the same motion, each axis actuated), or make joint 'neck' type='fixed'")


def test_a_nul_byte_is_refused_in_one_line(tmp_path):
    path = tmp_path / "humanoid.urdf"
    path.write_bytes(PENDULUM.read_bytes() + b"\x00")  # as PyBullet's humanoid.urdf ends
    with pytest.raises(UrdfError) as caught:
        load_robot(path)
    lines = PENDULUM.read_bytes().count(b"\n") + 1
    assert str(caught.value) == (
        f"{path}: a NUL byte at line {lines} (byte {len(PENDULUM.read_bytes())}, after the last "
        "element); XML cannot hold one: remove it (e.g. tr -d '\\000' < in.urdf > out.urdf)")


def _parsed(argv):
    return parser().parse_args(["run", *argv])


def test_friction_none_with_viscous_or_coulomb_means_only_what_was_given(tmp_path):
    s = scenario_of(_parsed(["--friction", "none", "--viscous", "0.5"]))
    assert (s.friction, s.viscous, s.coulomb) == ("explicit", 0.5, 0.0)
    s = scenario_of(_parsed(["--friction", "none", "--coulomb", "0.2"]))
    assert (s.friction, s.viscous, s.coulomb) == ("explicit", 0.0, 0.2)
    s = scenario_of(_parsed(["--viscous", "0.5"]))  # documented: Coulomb stays the URDF's
    assert (s.friction, s.viscous, s.coulomb) == ("explicit", 0.5, None)
    toml = tmp_path / "s.toml"
    toml.write_text('friction = "none"\n')
    s = scenario_of(_parsed(["--scenario", str(toml), "--viscous", "0.5"]))
    assert (s.viscous, s.coulomb) == (0.5, 0.0)


@pytest.fixture(scope="module")
def pendulum_run():
    result = run(Scenario(robot=str(PENDULUM), duration=0.2, saturate=True))
    return result, load_robot(PENDULUM)


def test_a_one_joint_robot_is_drawn_framed_and_exported(pendulum_run, tmp_path):
    result, robot = pendulum_run
    assert robot.nv == 1
    from ftnn.viz.camera import frame_view, plane_normal

    assert np.allclose(plane_normal(robot, robot.configuration(np.zeros(1))), [0, 1, 0]) or \
        np.allclose(plane_normal(robot, robot.configuration(np.zeros(1))), [0, -1, 0])
    view = frame_view(robot, np.asarray(result.q)[::50])
    assert view.planar and view.distance > 0
    export = viz.export_html(result, robot, tmp_path / "p.html", show_reference=True)
    assert export.path.stat().st_size > 0
    shown = viz.show(result, robot, fps=10, height=200)
    assert "ftnn-scene" in shown._repr_html_()
    url = viz.replay(result, robot, speed=100.0, hold=0)  # the live viewer
    assert url.startswith("http://127.0.0.1:")


def test_a_one_joint_robot_runs_and_replays_from_the_command_line(tmp_path, capsys):
    html, saved = tmp_path / "p.html", tmp_path / "p.npz"
    assert main(["run", "--robot", str(PENDULUM), "--duration", "0.2", "--saturate",
                 "--html", str(html), "--save", str(saved)]) == 0
    assert html.stat().st_size > 0
    again = tmp_path / "again.html"
    assert main(["replay", str(saved), "--html", str(again)]) == 0
    assert again.stat().st_size > 0


def test_the_inline_viewer_draws_decimated_copies_of_the_meshes(panda):
    result = run(Scenario(robot="panda", duration=0.1, saturate=True))
    small = viz.show(result, panda, fps=10)  # a refused or missing copy would warn: an error here
    full = viz.show(result, panda, fps=10, mesh_faces=None)
    assert small.export.skipped == () and full.export.skipped == ()
    assert len(small.page) < len(full.page) / 5  # the Panda's 18 MB of meshes, cut down
