"""Loading said out loud: the root link fixed to the world, wheels and legs named (one
FixedBaseWarning), ``repair_inertia`` past the 1 % tolerance, and the hints of refused files.

Fixtures of this part: tests/fixtures/loading_*.urdf (a wheeled base with an arm, a small
quadruped, an arm whose root has no world link, a tensor 14 % off the triangle inequality).
"""

from __future__ import annotations

import json
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from test_urdf_check import arm, joint, link, robot

from ftnn.cli import main
from ftnn.errors import FixedBaseWarning, ParameterError, UrdfError, UrdfRepairWarning
from ftnn.robot import load_nominal_urdf, load_robot, nearest_physical_inertia, project_moments
from ftnn.robot.base import BaseReport
from ftnn.robot.sources import erd_loaders, example_robot_data_urdf
from ftnn.scenario import Scenario

FIXTURES = Path(__file__).parent / "fixtures"
WHEELED = FIXTURES / "loading_wheeled_arm.urdf"
QUADRUPED = FIXTURES / "loading_quadruped.urdf"
ARM = FIXTURES / "loading_arm.urdf"
BREACH = FIXTURES / "loading_breach15.urdf"


def load_warned(spec, category=FixedBaseWarning, **kw):
    """The robot and the one warning of ``category`` its load issued (exactly one)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(spec, **kw)
    said = [str(w.message) for w in caught if issubclass(w.category, category)]
    assert len(said) == 1, said
    return robot, said[0]


def triangle_ok(moments, rtol=1e-12) -> bool:
    lam = np.sort(np.asarray(moments, float))
    return bool(lam[0] + lam[1] >= lam[2] * (1 - rtol) and lam[0] >= -rtol * lam[2])


# ----------------------------------------------------------------------------- the base, said


def test_every_report_names_the_root_link_fixed_to_the_world():
    robot = load_robot(ARM)  # no warning: pytest turns an FtnnWarning into an error
    base = robot.report.base
    assert base == BaseReport(root_link="link_0", root_mass=4.0)
    # the root's mass is the mass the model does not move (file's total minus the bodies')
    assert base.root_mass == pytest.approx(robot.report.total_mass - robot.report.moving_mass)
    sentence = robot.report.describe_base()
    assert sentence == "root link 'link_0' fixed to the world (with 4 kg that never moves)"
    assert f"base: {sentence}" in robot.report.format().splitlines()
    assert robot.summary().endswith(f"; {sentence}")  # the run header's line
    record = robot.report.as_dict()["base"]
    assert (record["root_link"], record["fixed_to_world"], record["wheels"]) == ("link_0", True, [])


def test_wheels_named_by_name_and_by_shape_with_one_warning():
    robot, said = load_warned(WHEELED)
    base = robot.report.base
    # wheel_left_joint by its name, drive_r by its coaxial disc, front_roller_joint by its ball;
    # arm_joint1 is continuous with a coaxial cylinder too, but long and carrying arm_joint2
    assert base.wheels == ("wheel_left_joint", "drive_r", "front_roller_joint")
    assert "arm_joint1" in robot.joint_names and base.legs == ()
    assert said.startswith(f"{WHEELED}: it has 3 wheels (wheel_left_joint, drive_r, "
                           "front_roller_joint), but ftnn controls fixed-base robots: root link "
                           "'base_link' is held fixed to the world")
    assert said.endswith("(to hold them still: --lock wheel_left_joint --lock drive_r "
                         "--lock front_roller_joint; in Python load_robot(..., lock=["
                         "'wheel_left_joint', 'drive_r', 'front_roller_joint']))")
    assert robot.report.describe_base().endswith(
        "although it has 3 wheels (wheel_left_joint, drive_r, front_roller_joint)")


def test_locked_wheels_are_no_longer_offered_to_lock():
    robot, said = load_warned(WHEELED, lock=["wheel_left_joint", "drive_r", "front_roller_joint"])
    assert robot.joint_names == ("arm_joint1", "arm_joint2")
    assert "--lock" not in said and "the wheels are locked" in said


def test_a_disc_across_its_joint_axis_is_not_a_wheel(tmp_path):
    text = WHEELED.read_text().replace('<visual><origin xyz="0 0 0" rpy="-1.5707963 0 0"/>',
                                       '<visual><origin xyz="0 0 0" rpy="0 0 0"/>')
    path = tmp_path / "turned.urdf"
    path.write_text(text)
    robot, _ = load_warned(path)
    assert robot.report.base.wheels == ("wheel_left_joint", "front_roller_joint")


def test_legs_said_and_root_held_fixed():
    robot, said = load_warned(QUADRUPED)
    base = robot.report.base
    assert len(base.legs) == 8 and set(base.legs) == set(robot.joint_names)
    assert base.root_link == "trunk" and base.wheels == () and not base.free_flyer
    assert "it has legs (8 leg joints), but ftnn controls fixed-base robots: root link 'trunk'" \
        in said


def test_example_robot_data_floating_base_said_the_same_by_name_and_by_path():
    by_name, said_name = load_warned("solo12")
    by_path, said_path = load_warned(example_robot_data_urdf("solo12"))
    assert said_name.split(": ", 1)[1] == said_path.split(": ", 1)[1]  # after the file's path
    assert by_name.report.base == by_path.report.base
    assert by_name.report.base.free_flyer and len(by_name.report.base.legs) == 12
    assert "example-robot-data gives it a floating base" in said_name


def test_example_robot_data_mobile_robots_named_and_arms_not():
    """Every example-robot-data robot that is not a free-flyer and loads: only the Tiago
    family looks mobile (its wheels and casters, by name); no arm is taken for one."""
    mobile = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UrdfRepairWarning)
        warnings.simplefilter("ignore", FixedBaseWarning)
        for name, loader in sorted(erd_loaders().items()):
            if loader.free_flyer:
                continue
            try:
                robot = load_robot(name, repair_inertia=True)
            except (UrdfError, OSError):
                continue
            if robot.report.base.looks_mobile:
                mobile[name] = robot.report.base
    assert set(mobile) == {"tiago", "tiago_dual", "tiago_no_hand", "tiago_pro"}
    assert mobile["tiago"].wheels == ("wheel_right_joint", "wheel_left_joint")
    assert all(not b.legs for b in mobile.values())


def test_nominal_model_does_not_repeat_the_base_warning():
    robot, _ = load_warned(QUADRUPED)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_nominal_urdf(robot, QUADRUPED)
    assert not [w for w in caught if issubclass(w.category, FixedBaseWarning)]


def test_inspect_prints_and_stores_the_base_and_unlimited_joints(capsys):
    assert main(["inspect", str(WHEELED)]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("ftnn: warning:") == 1 and "it has 3 wheels" in captured.err
    lines = captured.out.splitlines()
    assert lines[2].startswith("base: root link 'base_link' fixed to the world (with 20 kg")
    assert ("no effort limit in the URDF: arm_joint2 (effort 0: maybe unactuated); driven "
            "without bound, not clipped under --saturate") in lines
    assert main(["inspect", str(WHEELED), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["base"]["wheels"] == ["wheel_left_joint", "drive_r", "front_roller_joint"]
    assert out["base"]["root_link"] == "base_link" and out["base"]["fixed_to_world"] is True
    assert out["no_effort_limit"] == ["arm_joint2"]
    assert [w for w in out["warnings"] if "it has 3 wheels" in w] == [
        captured.err.strip().removeprefix("ftnn: warning: ")]


# ----------------------------------------------------------------------------- repair_inertia


def file_tensor(path: Path, name: str) -> np.ndarray:
    el = ET.parse(path).getroot().find(f"link[@name='{name}']/inertial/inertia")
    v = {k: float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    return np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                     [v["ixz"], v["iyz"], v["izz"]]])


def test_breach_beyond_tolerance_refused_naming_the_option():
    with pytest.raises(UrdfError) as e:
        load_robot(BREACH)
    assert str(e.value) == (
        f"{BREACH}: link 'link2': rotational inertia violates the triangle inequality (principal "
        "moments 0.003, 0.012, 0.0175: 0.003 + 0.012 < 0.0175), off by 14 % of the largest "
        "moment, beyond the 1 % repaired at load (pass --repair-inertia, or repair_inertia=True, "
        "to use the nearest physical tensor)")


def test_repair_inertia_loads_the_nearest_physical_tensor():
    robot, said = load_warned(BREACH, UrdfRepairWarning, repair_inertia=True)
    original = file_tensor(BREACH, "link2")
    used = robot.model.inertias[robot.model.getJointId("joint2")].inertia
    assert triangle_ok(np.linalg.eigvalsh(used))
    np.testing.assert_allclose(used, nearest_physical_inertia(original), atol=1e-15)
    # each moment moves by the deficit / 3 (0.0175 - 0.015 = 0.0025), the axes stay
    np.testing.assert_allclose(np.linalg.eigvalsh(used) - np.linalg.eigvalsh(original),
                               [0.0025 / 3, 0.0025 / 3, -0.0025 / 3], atol=1e-12)
    change = np.linalg.norm(used - original) / np.linalg.norm(original)
    (repair,) = robot.report.repairs
    assert repair.change == pytest.approx(change, rel=1e-9)
    assert f"a change of {100 * change:.2g} % of the tensor (Frobenius norm)" in said
    assert said.startswith(f"{BREACH}: link 'link2': rotational inertia violates the triangle "
                           "inequality by 14 %") and "--repair-inertia" in said
    assert robot.model.inertias[robot.model.getJointId("joint2")].mass == 2.0
    assert robot.report.repair_inertia and robot.report.as_dict()["repair_inertia"] is True


def test_repair_inertia_leaves_physical_files_alone():
    plain = load_robot(ARM)
    opted = load_robot(ARM, repair_inertia=True)
    assert opted.report.repairs == ()
    for a, b in zip(plain.model.inertias, opted.model.inertias, strict=True):
        np.testing.assert_array_equal(a.inertia, b.inertia)


def test_strict_and_repair_inertia_contradict():
    with pytest.raises(ParameterError, match=r"strict \(--strict-urdf\) refuses every repair and "
                                             r"repair_inertia \(--repair-inertia\)"):
        load_robot(BREACH, strict=True, repair_inertia=True)
    with pytest.raises(ParameterError, match="strict_urdf .* repair_inertia"):
        Scenario(strict_urdf=True, repair_inertia=True)


def test_nominal_model_takes_the_robots_repair_inertia():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UrdfRepairWarning)
        robot = load_robot(BREACH, repair_inertia=True)
        assert load_nominal_urdf(robot, BREACH).nv == 2
    with pytest.raises(UrdfError, match="--repair-inertia"):
        load_nominal_urdf(robot, BREACH, repair_inertia=False)


def test_repair_inertia_on_the_command_line_and_in_a_scenario(tmp_path, capsys):
    assert main(["inspect", str(BREACH)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pass --repair-inertia" in err
    assert main(["inspect", str(BREACH), "--repair-inertia", "--json"]) == 0
    captured = capsys.readouterr()
    assert "a change of 6.7 % of the tensor" in captured.err
    out = json.loads(captured.out)
    assert out["repair_inertia"] is True and out["repairs"][0]["kind"] == "inertia-beyond"
    assert triangle_ok(out["repairs"][0]["moments_after"])
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'robot = "{BREACH}"\nrepair_inertia = true\nduration = 0.01\n')
    assert main(["run", "--scenario", str(scenario), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and out["load_report"]["repair_inertia"] is True
    assert main(["run", "--robot", str(BREACH), "--repair-inertia", "--duration", "0.01"]) == 0
    assert main(["run", "--robot", str(BREACH), "--repair-inertia", "--strict-urdf",
                 "--duration", "0.01"]) == 2
    err = capsys.readouterr().err.splitlines()[-1]
    assert "--strict-urdf" in err and "--repair-inertia" in err


def test_projection_is_the_nearest_physical_point():
    # hand case: (1, 1, 3) breaks 1 + 1 >= 3 by 1; the nearest point on the face
    # λ3 = λ1 + λ2 moves each moment by 1/3: (4/3, 4/3, 8/3), at distance 1/sqrt(3)
    lam = np.array([1.0, 1.0, 3.0])
    best = project_moments(lam)
    np.testing.assert_allclose(best, [4 / 3, 4 / 3, 8 / 3], rtol=1e-12)
    rng = np.random.default_rng(7)
    for candidate in rng.uniform(0, 4, size=(20000, 3)):  # no physical point is closer
        if triangle_ok(candidate, rtol=0):
            assert np.linalg.norm(candidate - lam) >= np.linalg.norm(best - lam) - 1e-12
    # any tensor comes out physical; a physical one comes out unchanged
    for _ in range(200):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        moments = rng.normal(size=3)
        tensor = q @ np.diag(moments) @ q.T
        fixed = nearest_physical_inertia(tensor)
        assert triangle_ok(np.linalg.eigvalsh(fixed), rtol=1e-9)
        again = nearest_physical_inertia(fixed)
        np.testing.assert_allclose(again, fixed, atol=1e-12 * np.abs(moments).max())


# ----------------------------------------------------------------------------- hints


def refusal(tmp_path, text: str, **kw) -> str:
    path = tmp_path / "r.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError) as e:
        load_robot(path, **kw)
    return str(e.value).removeprefix(f"{path}: ")


def test_all_fixed_robot_told_there_is_nothing_to_control(tmp_path, capsys):
    text = robot(link("base"), link("l1"), joint("j1", "base", "l1", jtype="fixed"))
    said = refusal(tmp_path, text)
    assert said == ("no movable joint: the file's 1 joint is fixed, so there is nothing to "
                    "control (a controlled joint is revolute, continuous or prismatic)")
    assert main(["inspect", str(tmp_path / "r.urdf")]) == 2
    assert "keep-grippers" not in capsys.readouterr().err


def test_a_robot_without_any_joint_is_told_so(tmp_path):
    assert refusal(tmp_path, robot(link("base"))).startswith(
        "no movable joint: the file has no joint, so there is nothing to control")


def test_keep_grippers_offered_only_when_gripper_locking_took_every_joint(tmp_path):
    fingers = robot(link("base"), link("l1"), joint("finger_joint", "base", "l1"))
    assert "--keep-grippers, to keep finger_joint" in refusal(tmp_path, fingers)
    said = refusal(tmp_path, ARM.read_text(), lock=["joint_1", "joint_2"])
    assert "keep-grippers" not in said and "locked on request: joint_1, joint_2" in said


def test_joint_types_listed_are_those_taken(tmp_path):
    said = refusal(tmp_path, arm(jtype="hinge"))
    assert said == ("joint 'j2': unknown joint type 'hinge'; ftnn takes revolute, continuous, "
                    "prismatic, fixed (URDF's floating and planar are refused)")
    assert refusal(tmp_path, arm(jtype="revolut")).endswith("; did you mean 'revolute'?")
    said = refusal(tmp_path, arm(jtype="floating", axis=None, limit=None))
    assert said.startswith("joint 'j2' is floating: a floating base is not supported")
    assert said.endswith("make joint 'j2' type='fixed'")


@pytest.mark.parametrize("where, bad, good", [
    ("limit", '<limit lower="-1" uper="1" effort="1" velocity="1"/>', "upper"),
    ("limit", '<limit lowr="-1" upper="1" effort="1" velocity="1"/>', "lower"),
    ("limit", '<limit lower="-1" upper="1" efort="1" velocity="1"/>', "effort"),
    ("dynamics", '<limit lower="-1" upper="1" effort="1" velocity="1"/><dynamics dampin="1"/>',
     "damping"),
    ("axis", '<limit lower="-1" upper="1" effort="1" velocity="1"/><axis xzy="0 1 0"/>', "xyz"),
])
def test_misspelt_joint_attribute_named_with_the_right_one(tmp_path, where, bad, good):
    said = refusal(tmp_path, arm(limit=bad, axis=None if where == "axis" else "0 0 1"))
    wrong = ET.fromstring(bad if where == "limit" else bad.split("/>", 1)[1]).attrib
    typo = next(a for a in wrong if a != good and a not in ("lower", "upper", "effort",
                                                             "velocity"))
    assert said == f"unknown attribute {typo!r} of <{where}> of joint 'j2'; did you mean {good!r}?"


def test_misspelt_elements_and_inertia_attributes(tmp_path):
    said = refusal(tmp_path, arm(limit='<limits lower="-1" upper="1" effort="1" velocity="1"/>'))
    assert said == "unknown element <limits> of joint 'j2'; did you mean 'limit'?"
    text = arm().replace('ixy="0"', 'iyx="0"', 1)
    assert refusal(tmp_path, text) == ("unknown attribute 'iyx' of <inertia> of link 'base'; "
                                       "did you mean 'ixy'?")
    text = arm().replace('<mass value="1.0"/>', '<mass valeu="1.0"/>', 1)
    assert refusal(tmp_path, text) == ("unknown attribute 'valeu' of <mass> of link 'base'; "
                                       "did you mean 'value'?")


def test_misspelt_names_said_once_without_the_default_they_lead_to(tmp_path):
    text = arm().replace('<joint name="j2" type="revolute"', '<joint name="j2" tpye="revolute"')
    assert refusal(tmp_path, text) == ("unknown attribute 'tpye' of <joint> of joint 'j2'; did "
                                       "you mean 'type'?")
    text = arm().replace('<parent link="l1"/>', '<parent lnk="l1"/>')
    assert refusal(tmp_path, text) == ("unknown attribute 'lnk' of <parent> of joint 'j2'; did "
                                       "you mean 'link'?")
    text = arm().replace('<mass value="1.0"/>', '<mas value="1.0"/>', 1)
    assert refusal(tmp_path, text) == ("unknown element <mas> of link 'base'; did you mean "
                                       "'mass'?")
    text = arm().replace('<inertial>', '<intertial>', 1).replace('</inertial>', '</intertial>', 1)
    assert refusal(tmp_path, text).startswith("unknown element <intertial> of link 'base'; did "
                                              "you mean 'inertial'?")
    text = arm().replace('<origin xyz="0 0 0.1" rpy="0 0 0"/><mass', '<origin xzy="0 0 0.1" '
                         'rpy="0 0 0"/><mass', 1)
    assert refusal(tmp_path, text) == ("unknown attribute 'xzy' of <origin> of link 'base'; did "
                                       "you mean 'xyz'?")


def test_unknown_attributes_that_are_no_typo_are_ignored(tmp_path):
    # Panda's <dynamics D= K= mu_coulomb=>, ANYmal's <limit current= command_effort=>
    path = tmp_path / "r.urdf"
    path.write_text(arm(limit='<limit lower="-1" upper="1" effort="1" velocity="1" current="3" '
                               'command_effort="2"/><dynamics damping="0.1" friction="0" D="1" '
                               'K="2" mu_coulomb="0"/>'))
    assert load_robot(path).nv == 2


def test_every_typo_of_one_file_in_one_message(tmp_path):
    text = arm(limit='<limit lower="-1" uper="1" effort="1" velocity="1"/>')
    text = text.replace('ixy="0"', 'iyx="0"', 1)
    said = refusal(tmp_path, text)
    assert said.startswith("2 defects:")
    assert all(part in said for part in ("'uper'", "'iyx'"))
    assert "continuous" not in said


def test_saved_run_reloads_with_its_repair_inertia(tmp_path):
    from ftnn.viz.playback import load_run

    saved = tmp_path / "run.npz"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UrdfRepairWarning)
        assert main(["run", "--robot", str(BREACH), "--repair-inertia", "--duration", "0.01",
                     "--save", str(saved)]) == 0
        result, robot = load_run(saved)
    assert result.provenance["repair_inertia"] is True
    assert robot.report.repair_inertia and len(robot.report.repairs) == 1


def test_strict_refusal_of_a_breach_does_not_offer_the_repair_it_refuses():
    with pytest.raises(UrdfError) as err:
        load_robot(BREACH, strict=True)
    assert "strict: fix the file" in str(err.value) and "--repair-inertia" not in str(err.value)
    with pytest.raises(UrdfError, match="pass --repair-inertia"):
        load_robot(BREACH)
