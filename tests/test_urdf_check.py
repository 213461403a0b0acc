"""Tests for the URDF checks of ftnn.robot: every rejection path, and real example-robot-data arms passing."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ftnn.errors import RobotNotFoundError, UrdfError
from ftnn.robot import check_mass_matrix, inspect_urdf

pin = pytest.importorskip("pinocchio")

INERTIAL = """<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1.0"/>
  <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"""


def link(name: str, inertial: str | None = INERTIAL) -> str:
    return f'<link name="{name}">{inertial or ""}</link>'


def joint(
    name: str,
    parent: str,
    child: str,
    jtype: str = "revolute",
    axis: str | None = "0 0 1",
    limit: str | None = '<limit lower="-1" upper="1" effort="10" velocity="2"/>',
    extra: str = "",
    xyz: str = "0 0 0.2",
) -> str:
    ax = f'<axis xyz="{axis}"/>' if axis is not None else ""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="0 0 0"/>{ax}{limit or ""}{extra}</joint>'
    )


def robot(*elements: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="test">\n' + "\n".join(elements) + "\n</robot>\n"


def arm(**j2) -> str:
    """base -> j1 -> l1 -> j2 -> l2, with j2 customisable."""
    return robot(
        link("base"),
        link("l1"),
        link("l2"),
        joint("j1", "base", "l1"),
        joint("j2", "l1", "l2", **j2),
    )


@pytest.fixture
def write(tmp_path):
    def _write(text: str, name: str = "r.urdf") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p

    return _write


def raises(path: Path, match: str):
    """pytest.raises(UrdfError) whose message must start with the path and match ``match``."""
    return pytest.raises(UrdfError, match=re.escape(str(path)) + ": .*" + match)


# ----------------------------------------------------------------------------- files / XML


def test_missing_file(tmp_path):
    p = tmp_path / "nope.urdf"
    with pytest.raises(RobotNotFoundError, match=re.escape(str(p))):
        inspect_urdf(p)


def test_directory(tmp_path):
    with pytest.raises(RobotNotFoundError, match=re.escape(str(tmp_path)) + ".*directory"):
        inspect_urdf(tmp_path)


def test_malformed_xml(write):
    p = write('<robot name="x">\n  <link name="a">\n</robot>\n')
    with raises(p, r"malformed XML at line 3, column \d+: mismatched tag"):
        inspect_urdf(p)


def test_not_a_urdf(write):
    p = write("<sdf><model/></sdf>")
    with raises(p, r"not a URDF: root element is <sdf>"):
        inspect_urdf(p)


def test_xacro_file(write):
    p = write(
        '<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">'
        '<xacro:include filename="arm.xacro"/><link name="a"/></robot>'
    )
    with raises(p, "xacro"):
        inspect_urdf(p)


def test_no_links(write):
    p = write(robot())
    with raises(p, "no <link>"):
        inspect_urdf(p)


# ----------------------------------------------------------------------------- tree


def test_missing_parent_link(write):
    p = write(robot(link("base"), link("l1"), joint("j1", "ghost", "l1")))
    with raises(p, "joint 'j1': parent link 'ghost' does not exist"):
        inspect_urdf(p)


def test_missing_child_link(write):
    p = write(robot(link("base"), joint("j1", "base", "ghost")))
    with raises(p, "joint 'j1': child link 'ghost' does not exist"):
        inspect_urdf(p)


def test_two_roots(write):
    p = write(robot(link("base"), link("l1"), link("stray"), joint("j1", "base", "l1")))
    with raises(p, "more than one root link.*base, stray"):
        inspect_urdf(p)


def test_no_root(write):
    p = write(robot(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")))
    with raises(p, "no root link"):
        inspect_urdf(p)


def test_detached_loop(write):
    p = write(
        robot(link("base"), link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a"))
    )
    with raises(p, "not connected to root 'base'.*a, b"):
        inspect_urdf(p)


def test_link_child_of_two_joints(write):
    p = write(
        robot(
            link("base"), link("l1"), link("l2"), joint("j1", "base", "l2"), joint("j2", "l1", "l2")
        )
    )
    with raises(p, "link 'l2' is the child of two joints \\('j1' and 'j2'\\)"):
        inspect_urdf(p)


def test_duplicate_link(write):
    p = write(robot(link("base"), link("base")))
    with raises(p, "duplicate link name 'base'"):
        inspect_urdf(p)


def test_duplicate_joint(write):
    p = write(
        robot(
            link("base"), link("l1"), link("l2"), joint("j1", "base", "l1"), joint("j1", "l1", "l2")
        )
    )
    with raises(p, "duplicate joint name 'j1'"):
        inspect_urdf(p)


# ----------------------------------------------------------------------------- joints


def test_unknown_joint_type(write):
    p = write(arm(jtype="hinge"))
    with raises(
        p,
        "joint 'j2': unknown joint type 'hinge'; ftnn takes revolute, continuous, prismatic, "
        r"fixed \(URDF's floating and planar are refused\)$",
    ):
        inspect_urdf(p)


def test_revolute_without_limit(write):
    p = write(arm(limit=None))
    with raises(p, "joint 'j2': revolute joint without <limit>.*add <limit lower='...' "
                   "upper='...' effort='...' velocity='...'/>.*type='continuous' for an "
                   "unlimited revolute joint, or type='fixed' to hold it still"):
        inspect_urdf(p)


def test_prismatic_without_limit_says_how_to_go_on_and_that_lock_cannot(write):
    p = write(arm(jtype="prismatic", limit=None))
    with raises(p, "joint 'j2': prismatic joint without <limit>.*add <limit .*or "
                   r"type='fixed' to hold it still \(--lock cannot: the file is checked before"):
        inspect_urdf(p)
    with pytest.raises(UrdfError) as e:
        inspect_urdf(p)
    assert "continuous" not in str(e.value)  # the revolute joint's hint only


def test_limit_without_lower_upper_is_no_range(write):
    p = write(arm(limit='<limit effort="1" velocity="1"/>'))
    j2 = inspect_urdf(p).joint("j2")
    assert (j2.lower, j2.upper, j2.effort) == (None, None, 1.0)


@pytest.mark.parametrize("given, missing", [("lower", "upper"), ("upper", "lower")])
def test_limit_with_one_end_only_refused(write, given, missing):
    p = write(arm(limit=f'<limit {given}="0.5" effort="1" velocity="1"/>'))
    with raises(p, f"joint 'j2': <limit> gives {given} but not {missing} .*give both, or "
                   "neither for no range"):
        inspect_urdf(p)


def test_lower_above_upper(write):
    p = write(arm(limit='<limit lower="1.0" upper="-1.0" effort="1" velocity="1"/>'))
    with pytest.raises(UrdfError) as e:
        inspect_urdf(p)
    assert str(e.value) == f"{p}: joint 'j2': lower limit 1.0 > upper limit -1.0"


def test_non_numeric_limit(write):
    p = write(arm(limit='<limit lower="-1" upper="one" effort="1" velocity="1"/>'))
    with raises(p, "joint 'j2'.*upper='one'"):
        inspect_urdf(p)


@pytest.mark.parametrize("axis", ["0 0 0", "nan 0 1", "x y z", "0 1"])
def test_bad_axis(write, axis):
    p = write(arm(axis=axis))
    with raises(p, f"joint 'j2'.*(zero axis|xyz=)'{axis}'"):
        inspect_urdf(p)


def test_zero_axis_ignored_on_fixed_joint(write):
    inspect_urdf(write(arm(jtype="fixed", axis="0 0 0", limit=None)))


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_floating_base_rejected(write, jtype):
    p = write(arm(jtype=jtype, limit=None))
    with raises(
        p,
        f"joint 'j2' is {jtype}: a floating base is not supported .*make joint 'j2' "
        "type='fixed'",
    ):
        inspect_urdf(p)


def test_mimic_missing_joint(write):
    p = write(arm(extra='<mimic joint="j9" multiplier="1" offset="0"/>'))
    with raises(p, "joint 'j2': <mimic joint='j9'> refers to a missing joint"):
        inspect_urdf(p)


def test_bad_joint_origin(write):
    p = write(arm(xyz="0 0 nan"))
    with raises(p, "joint 'j2': <origin>: xyz='0 0 nan'"):
        inspect_urdf(p)


# ----------------------------------------------------------------------------- inertials


def inertial(
    mass="1.0", ixx="0.01", iyy="0.01", izz="0.01", ixy="0", xyz="0 0 0", rpy="0 0 0"
) -> str:
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def one_link(write, **kw) -> Path:
    return write(robot(link("base"), link("l1", inertial(**kw)), joint("j1", "base", "l1")))


@pytest.mark.parametrize(
    "kw, attr",
    [
        ({"mass": "heavy"}, "value='heavy'"),
        ({"mass": "nan"}, "value='nan'"),
        ({"ixx": "NaN"}, "ixx='NaN'"),
        ({"izz": "inf"}, "izz='inf'"),
        ({"xyz": "0 0 inf"}, "xyz='0 0 inf'"),
        ({"rpy": "0 zero 0"}, "rpy='0 zero 0'"),
    ],
)
def test_non_finite_inertial(write, kw, attr):
    p = one_link(write, **kw)
    with raises(p, f"link 'l1'.*{re.escape(attr)}"):
        inspect_urdf(p)


def test_negative_mass(write):
    p = one_link(write, mass="-2.5")
    with raises(p, "link 'l1': mass -2.5 must be > 0"):
        inspect_urdf(p)


def test_zero_mass_with_inertia_repaired_or_refused_under_strict(write):
    p = one_link(write, mass="0")
    (repair,) = inspect_urdf(p).repairs
    assert (repair.link, repair.kind, repair.after) == ("l1", "massless", (0.0, 0.0, 0.0))
    with pytest.raises(UrdfError) as e:
        inspect_urdf(p, strict=True)
    assert str(e.value) == (
        f"{p}: link 'l1': mass 0 with a non-zero rotational inertia (principal moments 0.01, "
        "0.01, 0.01); strict loading refuses it (the default treats the link as massless)"
    )


def test_massless_frame_link_accepted(write):
    """mass 0 with zero inertia is the common 'frame marker' convention (Panda, UR, Kinova)."""
    inspect_urdf(one_link(write, mass="0", ixx="0", iyy="0", izz="0"))


def test_point_mass_accepted(write):
    """Positive mass with zero rotational inertia is a legal point mass (Talos ft links)."""
    inspect_urdf(one_link(write, ixx="0", iyy="0", izz="0"))


def test_inertia_not_positive_definite(write):
    p = one_link(write, ixx="-0.01")
    with raises(p, "link 'l1': rotational inertia is not positive definite.*-0.01"):
        inspect_urdf(p)


def test_inertia_off_diagonal_not_positive_definite(write):
    p = one_link(write, ixy="0.05")
    with raises(p, "link 'l1': rotational inertia is not positive definite"):
        inspect_urdf(p)


def test_inertia_triangle_inequality(write):
    p = one_link(write, ixx="1", iyy="1", izz="3")
    with raises(p, r"link 'l1': rotational inertia violates the triangle inequality.*1 \+ 1 < 3"):
        inspect_urdf(p)


def test_inertia_triangle_tolerance(write):
    """A thin plate rounded to a few digits (1 + 2 = 3.0001) stays within INERTIA_RTOL."""
    inspect_urdf(one_link(write, ixx="1", iyy="2", izz="3.0001"))


def test_inertial_without_mass(write):
    p = write(
        robot(
            link(
                "base",
                "<inertial><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial>",
            )
        )
    )
    with raises(p, "link 'base': <inertial> without <mass"):
        inspect_urdf(p)


# ----------------------------------------------------------------------------- success


def test_info(write):
    p = write(
        robot(
            link("base"),
            link("l1"),
            link("f1"),
            link("f2"),
            link("tool", None),
            joint("j1", "base", "l1", jtype="continuous", limit=None),
            joint(
                "fj1",
                "l1",
                "f1",
                jtype="prismatic",
                axis="0 1 0",
                limit='<limit lower="0" upper="0.04" effort="100" velocity="0.2"/>',
            ),
            joint(
                "fj2",
                "l1",
                "f2",
                jtype="prismatic",
                axis="0 -1 0",
                limit='<limit lower="0" upper="0.04" effort="100" velocity="0.2"/>',
                extra='<mimic joint="fj1"/>',
            ),
            joint("tcp", "l1", "tool", jtype="fixed", axis=None, limit=None),
        )
    )
    info = inspect_urdf(p)
    assert info.path == p and info.robot_name == "test" and info.root_link == "base"
    assert info.links == ("base", "l1", "f1", "f2", "tool")
    assert [j.name for j in info.moving_joints] == ["j1", "fj1"]
    assert [j.name for j in info.mimic_joints] == ["fj2"]
    j1, fj1 = info.joint("j1"), info.joint("fj1")
    assert j1.type == "continuous" and j1.axis == (0.0, 0.0, 1.0) and j1.lower is None
    assert (fj1.lower, fj1.upper, fj1.effort, fj1.velocity) == (0.0, 0.04, 100.0, 0.2)
    assert info.joint("tcp").axis is None and info.joint("fj2").mimic == "fj1"
    with pytest.raises(KeyError):
        info.joint("nope")


def test_urdf_error_is_value_error(write):
    with pytest.raises(ValueError):
        inspect_urdf(write("<sdf/>"))


# ----------------------------------------------------------------------------- mass matrix


def test_mass_matrix_ok(write):
    p = write(arm())
    inspect_urdf(p)
    check_mass_matrix(pin.buildModelFromUrdf(str(p)), p)


def test_mass_matrix_massless_moving_link(write):
    p = write(
        robot(
            link("base"),
            link("l1"),
            link("l2", None),
            joint("j1", "base", "l1"),
            joint("j2", "l1", "l2", axis="1 0 0"),
        )
    )
    inspect_urdf(p)  # statically fine: a link may omit <inertial>
    with raises(
        p,
        "a moving link without mass: joint 'j2' moves only massless links \\(no <inertial>, or "
        "mass 0\\); M\\(q\\) is singular",
    ):
        check_mass_matrix(pin.buildModelFromUrdf(str(p)), p)


def test_mass_matrix_coincident_axes(write):
    """Two coaxial joints separated by a massless link: no zero column, but M is singular."""
    p = write(
        robot(
            link("base"),
            link("l1", None),
            link("l2"),
            joint("j1", "base", "l1"),
            joint("j2", "l1", "l2", xyz="0 0 0"),
        )
    )
    with raises(p, "M\\(q\\) is singular.*'j1', 'j2'"):
        check_mass_matrix(pin.buildModelFromUrdf(str(p)), p)


def test_mass_matrix_custom_names_and_unbounded(write):
    p = write(
        robot(
            link("base"),
            link("l1"),
            link("l2", None),
            joint("j1", "base", "l1", jtype="continuous", limit=None),
            joint("j2", "l1", "l2", jtype="continuous", axis="1 0 0", limit=None),
        )
    )
    model = pin.buildModelFromUrdf(str(p))
    assert model.nq == 4 and model.nv == 2
    with raises(p, "joint 'wrist' moves only massless"):
        check_mass_matrix(model, p, joint_names=["shoulder", "wrist"])


# ----------------------------------------------------------------------------- real robots

REAL_ROBOTS = [
    "panda",
    "ur5",
    "ur3",
    "ur10",
    "kinova",
    "xarm7",
    "z1",
    "so100",
    "double_pendulum",
    "double_pendulum_continuous",
    "talos_arm",
]


def erd_path(name: str) -> Path:
    from example_robot_data import getModelPath
    from example_robot_data.robots_loader import ROBOTS

    L = ROBOTS[name]
    sub = f"{L.path}/{L.urdf_subpath}/{L.urdf_filename}"
    return Path(getModelPath(sub)) / sub


def erd_file(rel: str) -> Path:
    from example_robot_data import getModelPath

    return Path(getModelPath(rel)) / rel


@pytest.mark.parametrize(
    "path",
    [pytest.param(n, id=n) for n in REAL_ROBOTS]
    + [pytest.param("ur_description/urdf/ur3_robot.urdf", id="ur3_robot.urdf")],
)
def test_real_robots_pass(path):
    # ROBOTS["ur3"] maps to UR5Loader in example-robot-data 5.0, hence the explicit ur3 file too.
    p = erd_path(path) if "/" not in path else erd_file(path)
    info = inspect_urdf(p)
    assert not any(j.type in ("floating", "planar") for j in info.joints)
    model = pin.buildModelFromUrdf(str(p))
    assert model.nv == len(info.moving_joints) + len(info.mimic_joints)
    assert np.all(np.isfinite(model.upperPositionLimit))
    check_mass_matrix(model, p)


def test_panda_mimic():
    p = erd_path("panda")
    info = inspect_urdf(p)
    assert [j.name for j in info.mimic_joints] == ["panda_finger_joint2"]
    assert info.joint("panda_finger_joint2").mimic == "panda_finger_joint1"
    assert len(info.moving_joints) == 8
    model = pin.buildModelFromUrdf(str(p), mimic=True)
    assert model.nv == 8
    check_mass_matrix(model, p)
