"""Descriptions as users have them (ftnn.robot.description, .xacro_render, .packages): xacro
rendered with its arguments and $(find pkg), every namespace spelling, xacro's errors in one line,
SDF refused with the way out, a saved run keeping the rendered text."""

import shutil
import warnings
from pathlib import Path

import pytest

from ftnn.cli import main
from ftnn.errors import ParameterError, SavedUrdfWarning, UrdfError
from ftnn.robot import inspect_urdf, load_robot
from ftnn.robot.description import read_description, root_tag
from ftnn.robot.packages import find_package, package_roots
from ftnn.robot.xacro_render import is_xacro, parse_xacro_arg
from ftnn.scenario import Scenario, run
from ftnn.simulation import SimulationResult
from ftnn.viz.playback import load_run

pytest.importorskip("xacro")

PKG = Path(__file__).parent / "fixtures" / "acme_xacro"
ARM = PKG / "urdf" / "arm.urdf.xacro"
BROKEN = PKG / "urdf" / "broken.urdf.xacro"
SPELLINGS = ("http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro", "http://wiki.ros.org/xacro")


def _mass(robot, link):
    """The mass [kg] the file gives ``link`` (the load report's masses come from the checked XML)."""
    return dict(inspect_urdf(robot.urdf_path, data=robot.description.data).masses)[link]


def test_a_xacro_file_renders_with_its_arguments_and_find():
    robot = load_robot(ARM)
    assert robot.name == "arm" and robot.report.source_format == "xacro"
    assert robot.joint_names == ("joint1", "joint2")
    assert _mass(robot, "link1") == 2.0 and _mass(robot, "link2") == 1.0  # the arg's default
    heavier = load_robot(ARM, xacro_args={"upper_mass": 3.5})
    assert _mass(heavier, "link1") == 3.5
    assert heavier.report.total_mass == pytest.approx(robot.report.total_mass + 1.5)
    # the macro's inertia formula m l²/12 went through xacro's arithmetic
    assert heavier.model.inertias[1].inertia[0, 0] == pytest.approx(3.5 * 0.4**2 / 12, rel=1e-12)
    assert "xacro:" not in heavier.saved_text and "<robot" in heavier.saved_text


def test_find_goes_through_the_package_search_path_and_package_xml_names(tmp_path, monkeypatch):
    roots = package_roots(ARM)
    assert find_package("acme_description", roots) == PKG  # folder acme_xacro, package.xml name
    assert find_package("no_such_package", roots) is None
    moved = tmp_path / "elsewhere" / "arm.urdf.xacro"  # the package is no longer an ancestor
    moved.parent.mkdir()
    shutil.copy(ARM, moved)
    with pytest.raises(UrdfError) as caught:
        load_robot(moved)
    text = str(caught.value)
    assert text.startswith(f"{moved}, line 8: xacro could not render it")  # the include
    assert "$(find acme_description): no package 'acme_description'" in text
    assert "--package-dir DIR" in text and "\n" not in text
    assert load_robot(moved, package_dirs=[PKG.parent]).joint_names == ("joint1", "joint2")
    assert main(["run", "--robot", str(moved), "--package-dir", str(PKG.parent), "--duration",
                 "0.02", "--controller", "pd-gravity", "--saturate"]) == 0  # the viewer's flag
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(PKG.parent))  # the mesh path's variable too
    assert load_robot(moved).joint_names == ("joint1", "joint2")


@pytest.mark.parametrize("uri", SPELLINGS)
def test_every_xacro_namespace_spelling_is_rendered_never_dropped(tmp_path, uri):
    text = ARM.read_text().replace('xmlns:xacro="http://ros.org/wiki/xacro"', f'xmlns:xacro="{uri}"')
    urdf = tmp_path / "acme_description" / "arm.urdf"  # a .urdf that needs xacro
    urdf.parent.mkdir()
    urdf.write_text(text)
    shutil.copytree(PKG / "urdf", tmp_path / "acme_description" / "urdf")
    assert is_xacro(urdf, text.encode())
    with pytest.raises(UrdfError, match="an unprocessed xacro file .* in the xacro namespace"):
        inspect_urdf(urdf)  # read as a URDF, the macros are refused, not silently dropped
    robot = load_robot(urdf)
    assert robot.report.source_format == "xacro" and robot.joint_names == ("joint1", "joint2")
    assert robot.report.total_mass == 3.0


def test_a_xacro_error_is_one_line_with_the_file_and_line():
    with pytest.raises(UrdfError) as caught:
        load_robot(BROKEN)
    assert str(caught.value) == (
        f"{BROKEN}, line 6: xacro could not render it: XacroException: name 'no_such_mass' is "
        "not defined when evaluating expression 'no_such_mass'")


def test_arguments_the_file_does_not_declare_or_a_file_without_xacro_are_refused():
    with pytest.raises(ParameterError, match="xacro argument uppermass not declared by the file "
                                             r"\(<xacro:arg>\); it declares upper_mass"):
        load_robot(ARM, xacro_args={"uppermass": "3"})
    plain = Path(__file__).parent / "fixtures" / "loading_arm.urdf"
    with pytest.raises(ParameterError, match=r"xacro_args \(--xacro-arg\) \['a'\] given, but the "
                                             "file is not xacro"):
        load_robot(plain, xacro_args={"a": "1"})
    assert parse_xacro_arg("use_gripper:=false") == ("use_gripper", "false")
    assert parse_xacro_arg("prefix:=") == ("prefix", "")
    for bad in ("use_gripper=false", ":=1", "a b:=1"):
        with pytest.raises(ParameterError, match="give NAME:=VALUE"):
            parse_xacro_arg(bad)


def test_the_command_line_takes_xacro_arguments(capsys):
    assert main(["inspect", str(ARM), "--xacro-arg", "upper_mass:=3.5"]) == 0
    out = capsys.readouterr().out
    assert f"xacro: {ARM} (rendered by xacro)" in out and "total mass: 4.5 kg" in out
    assert main(["inspect", str(ARM), "--xacro-arg", "upper_mass=3.5"]) == 2
    assert "--xacro-arg 'upper_mass=3.5': give NAME:=VALUE" in capsys.readouterr().err


def test_a_saved_run_keeps_the_rendered_text_and_replays_from_it(tmp_path):
    scenario = Scenario(robot=str(ARM), xacro_args={"upper_mass": 3.5}, duration=0.05,
                        controller="pd-gravity", saturate=True)
    result = run(scenario)
    saved = result.provenance["urdf_text"]
    assert saved == read_description(ARM, xacro_args={"upper_mass": "3.5"}).rendered
    assert "xacro:" not in saved and 'value="3.5"' in saved
    assert result.provenance["xacro_args"] == {"upper_mass": "3.5"}
    path = tmp_path / "run.npz"
    result.save(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SavedUrdfWarning)  # the source renders to the saved text
        _, robot = load_run(path)
    assert robot.report.total_mass == 4.5
    shutil.copytree(PKG, tmp_path / "copy")  # the source gone: the saved text is used
    moved = run(scenario.replace(robot=str(tmp_path / "copy" / "urdf" / "arm.urdf.xacro")))
    moved.save(tmp_path / "moved.npz")
    shutil.rmtree(tmp_path / "copy")
    with pytest.warns(SavedUrdfWarning):
        _, again = load_run(tmp_path / "moved.npz")
    assert again.report.total_mass == 4.5 and again.report.source_format == "urdf"
    assert SimulationResult.load(path).provenance["urdf_text"] == saved


def test_sdf_is_refused_in_one_line_saying_why_and_how_to_convert(tmp_path):
    sdf = tmp_path / "arm.sdf"
    sdf.write_text('<?xml version="1.0"?>\n<sdf version="1.7"><model name="a"/></sdf>\n')
    with pytest.raises(UrdfError) as caught:
        load_robot(sdf)
    text = str(caught.value)
    assert text.startswith(f"{sdf}: an SDF file (<sdf>): not read, because this Pinocchio is "
                           "built without sdformat")
    assert "convert it to URDF" in text and "\n" not in text
    assert root_tag(b'<?xml version="1.0"?>\n<!-- c --><mujoco model="x"/>') == "mujoco"
