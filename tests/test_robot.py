import shutil
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import (
    FixedBaseWarning,
    RobotNotFoundError,
    UnknownRobotError,
    UrdfError,
    UrdfRepairWarning,
)
from ftnn.robot import (
    MimicGroup,
    RobotStatus,
    available_robots,
    bundled_robots,
    bundled_robots_dir,
    inspect_urdf,
    load_robot,
)


def test_bundled_robots_found_from_installed_package():
    d = bundled_robots_dir()
    assert (d / "two_link_planar.urdf").is_file()
    assert {"two_link_planar", "two_link_planar_estimated"} <= set(bundled_robots())
    # Installed as a wheel, the URDFs live inside the package, not in a checkout.
    pkg = Path(ftnn.__file__).resolve().parent
    if "site-packages" in str(pkg):
        assert d == pkg / "robots"


def test_panda_reduced_to_arm(panda):
    assert panda.nq == panda.nv == 7
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    locked = dict(panda.locked_joints)
    assert set(locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert "locked: " in panda.summary() and "panda_finger_joint1" in panda.summary()


def test_ur5_loads_without_lock():
    ur5 = load_robot("ur5")
    assert ur5.nv == 6 and ur5.locked_joints == ()


def test_load_by_path_and_bundled_name_agree(two_link):
    by_path = load_robot(bundled_robots_dir() / "two_link_planar.urdf")
    q = np.array([0.3, -0.7])
    m1 = pin.crba(two_link.model, two_link.model.createData(), q)
    m2 = pin.crba(by_path.model, by_path.model.createData(), q)
    np.testing.assert_array_equal(m1, m2)


def test_unknown_name_lists_valid():
    with pytest.raises(UnknownRobotError, match="unknown robot 'pandaa'.*two_link_planar.*panda"):
        load_robot("pandaa")


def test_missing_path_and_directory(tmp_path):
    with pytest.raises(RobotNotFoundError, match="not found.*nope.urdf"):
        load_robot(tmp_path / "nope.urdf")
    with pytest.raises(RobotNotFoundError, match="is a directory"):
        load_robot(str(tmp_path) + "/")


def test_floating_base_of_example_robot_data_held_fixed_with_a_warning():
    with pytest.warns(FixedBaseWarning, match="example-robot-data gives it a floating base"):
        robot = load_robot("solo12")
    assert robot.nv == 12 and robot.report.base.root_link == "base_link"


def test_continuous_joints_nq_differs_from_nv(pendulum_continuous):
    r = pendulum_continuous
    assert r.nv == 2 and r.nq == 4
    q = r.configuration(np.array([0.5, -2.0]))
    np.testing.assert_allclose(r.coordinates(q), [0.5, -2.0], atol=1e-12)


def test_dynamics_load_when_meshes_are_missing(tmp_path, panda):
    # A copy of the Panda URDF in a folder where none of its package:// meshes can be resolved.
    src = panda.urdf_path
    dst = tmp_path / "panda_copy.urdf"
    shutil.copy(src, dst)
    text = dst.read_text()
    assert "mesh" in text
    dst.write_text(text.replace("package://", "package://does_not_exist/"))
    r = load_robot(dst)
    assert r.nv == 7
    q = r.configuration(r.home())
    np.testing.assert_allclose(
        pin.crba(r.model, r.model.createData(), q), pin.crba(panda.model, panda.model.createData(), q)
    )


def test_available_robots_lists_both_sources():
    names = available_robots()
    assert "two_link_planar" in names["bundled"]
    assert {"panda", "solo12"} <= set(names["example-robot-data"])  # solo12: base held fixed


def test_explicit_lock_and_unknown_lock(panda):
    r = load_robot("panda", lock=["panda_joint7"])
    assert r.nv == 6 and "panda_joint7" in dict(r.locked_joints)
    with pytest.raises(UrdfError, match="cannot lock joint 'nope'"):
        load_robot("panda", lock=["nope"])


def test_mimic_leader_must_be_locked():
    with pytest.raises(UrdfError, match="mimics 'panda_finger_joint1'"):
        load_robot("panda", lock_grippers=False)


def test_home_within_limits(panda):
    home = panda.home()
    assert np.all(home >= panda.model.lowerPositionLimit) and np.all(home <= panda.model.upperPositionLimit)


def test_joint_limits_are_the_urdf_bounds_and_joint_range_their_widths(panda, pendulum_continuous):
    lower, upper = panda.joint_limits()
    np.testing.assert_array_equal(lower, panda.model.lowerPositionLimit)
    np.testing.assert_array_equal(upper, panda.model.upperPositionLimit)
    np.testing.assert_array_equal(panda.joint_range(), upper - lower)
    assert np.all(panda.joint_range() > 0)
    lower, upper = pendulum_continuous.joint_limits()  # continuous joints: unbounded
    assert lower.shape == upper.shape == (2,)
    assert np.all(np.isneginf(lower)) and np.all(np.isposinf(upper))


def test_hand_with_only_finger_joints_says_how_to_keep_them(capsys):
    with pytest.raises(UrdfError, match="no actuated joint left.*lock_grippers=False"):
        load_robot("finger_edu")
    assert load_robot("finger_edu", lock_grippers=False).nv == 3
    from ftnn.cli import main

    assert main(["run", "--robot", "finger_edu", "--keep-grippers", "--duration", "0.01"]) == 0


# ------------------------------------------------------------------ fixtures: repaired, refused

FIXTURES = Path(__file__).parent / "fixtures"
MASSLESS_ROOT = ("link 'base_link': mass 0 with a non-zero rotational inertia; treated as massless, "
                 "inertia dropped: principal moments 0.03, 0.05, 0.06 → 0, 0, 0 kg·m² (fixed to the "
                 "world, no effect on the dynamics)")
FLANGE = ("link 'flange': mass 0 with a non-zero rotational inertia; treated as massless, inertia "
          "dropped: principal moments 0.1, 0.1, 0.1 → 0, 0, 0 kg·m² (it would have been added to "
          "the body moved by joint '{}')")
BREACH = ("link 'link2': rotational inertia violates the triangle inequality by 0.5 % (0.003 + "
          "0.0236 < 0.0267337); replaced by the nearest physical tensor (same principal axes): "
          "principal moments 0.003, 0.0236, 0.0267337 → 0.00304456, 0.0236446, 0.0266891 kg·m²")
ROD = ("link '{}': rotational inertia has a negative principal moment -2e-06 kg·m² (0.05 % of the "
       "largest in size, 0.004 kg·m²); replaced by the nearest physical tensor (same principal "
       "axes): principal moments -2e-06, 0.004, 0.004 → 0, 0.004, 0.004 kg·m²")
#: fixture -> the warnings its load must give, exactly (without the leading "path: ").
WARNINGS = {
    "massless_root": [MASSLESS_ROOT],
    "massless_flange": [FLANGE.format("joint3")],
    "triangle_breach": [BREACH],
    "negative_moment": [ROD.format("link2")],
    "all_repairs": [MASSLESS_ROOT, BREACH, ROD.format("link4"), FLANGE.format("joint4")],
    "mimic_gripper": [],
    "missing_meshes": [],
}
STRICT_MASSLESS = ("link '{}': mass 0 with a non-zero rotational inertia (principal moments {}); "
                   "strict loading refuses it (the default treats the link as massless)")
STRICT_BREACH = ("link 'link2': rotational inertia violates the triangle inequality (principal "
                 "moments 0.003, 0.0236, 0.0267337: 0.003 + 0.0236 < 0.0267337), off by 0.5 % of "
                 "the largest moment; strict loading refuses it (the default takes the nearest "
                 "physical tensor)")
STRICT_ROD = ("link '{}': rotational inertia is not positive definite (principal moments -2e-06, "
              "0.004, 0.004), off by 0.05 % of the largest moment; strict loading refuses it (the "
              "default takes the nearest physical tensor)")
STRICT = {
    "massless_root": [STRICT_MASSLESS.format("base_link", "0.03, 0.05, 0.06")],
    "massless_flange": [STRICT_MASSLESS.format("flange", "0.1, 0.1, 0.1")],
    "triangle_breach": [STRICT_BREACH],
    "negative_moment": [STRICT_ROD.format("link2")],
    "all_repairs": [STRICT_MASSLESS.format("base_link", "0.03, 0.05, 0.06"), STRICT_BREACH,
                    STRICT_ROD.format("link4"), STRICT_MASSLESS.format("flange", "0.1, 0.1, 0.1")],
}
REFUSED_MANY = [
    "link 'link1': mass -3.0 must be > 0 (or 0 for a massless link)",
    "link 'link2': rotational inertia violates the triangle inequality (principal moments 0.01, "
    "0.01, 0.05: 0.01 + 0.01 < 0.05), off by 60 % of the largest moment, beyond the 1 % repaired "
    "at load (pass --repair-inertia, or repair_inertia=True, to use the nearest physical tensor)",
    "link 'link3': <inertia>: izz='nan' must be a finite number",
    "joint 'joint4': zero axis xyz='0 0 0'; a revolute joint needs a direction",
    "joint 'joint4': lower limit 2.5 > upper limit -2.5",
]


def fixture(name: str) -> Path:
    return FIXTURES / f"{name}.urdf"


def load_recording(path: Path, **kw):
    """load_robot(path), returning (robot, messages of the UrdfRepairWarnings it issued)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = load_robot(path, **kw)
    assert all(issubclass(w.category, UrdfRepairWarning) for w in caught), caught
    return robot, [str(w.message) for w in caught]


def test_fixtures_are_generated_by_the_committed_tool(tmp_path):
    import subprocess
    import sys

    subprocess.run([sys.executable, str(Path(__file__).parents[1] / "tools" /
                                        "make_urdf_fixtures.py"), "--out", str(tmp_path)],
                   check=True, capture_output=True)
    made = sorted(p.name for p in tmp_path.glob("*.urdf"))
    assert made == sorted(f"{n}.urdf" for n in [*WARNINGS, "refused_many"])
    for name in made:
        assert (tmp_path / name).read_text() == (FIXTURES / name).read_text(), name


@pytest.mark.parametrize("name", sorted(WARNINGS))
def test_fixture_loads_with_exactly_the_expected_warnings(name):
    path = fixture(name)
    robot, messages = load_recording(path)
    expected = [f"{path}: {w}" for w in WARNINGS[name]]
    assert messages == expected
    assert list(robot.report.warnings) == expected == list(robot.warnings)
    assert robot.report.as_dict()["warnings"] == expected


def _physical(inertia: pin.Inertia) -> bool:
    lam = np.linalg.eigvalsh(inertia.inertia)
    tol = 1e-12 * max(abs(lam).max(), 1e-300)
    return bool(lam[0] >= -tol and lam[0] + lam[1] >= lam[2] - tol)


@pytest.mark.parametrize("name", sorted(WARNINGS))
def test_repaired_dynamics_physical_and_changed_only_where_a_warning_says(name, rng):
    path = fixture(name)
    robot, _ = load_recording(path)
    raw = pin.buildModelFromUrdf(str(path))  # Pinocchio takes the file as it is
    full = robot.full_model
    assert list(full.names) == list(raw.names)
    # Every body is physical, and M(q) is symmetric positive definite.
    assert all(_physical(full.inertias[i]) for i in range(1, full.njoints))
    data = robot.model.createData()
    for _ in range(5):
        q = robot.configuration(rng.uniform(-2.0, 2.0, robot.nv))
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.linalg.eigvalsh(M)[0] > 0
    # The only change: each repaired link's tensor, on the body that carries it (all fixture
    # frames are unrotated, so the change is the tensor difference itself).
    change = {i: np.zeros((6, 6)) for i in range(full.njoints)}
    info = inspect_urdf(path)
    for rep in robot.report.repairs:
        (before,) = [lk for lk in ET.parse(path).getroot().findall("link")
                     if lk.get("name") == rep.link]
        el = before.find("inertial/inertia")
        v = {k: float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                           [v["ixz"], v["iyz"], v["izz"]]])
        body = 0 if rep.carrier is None else full.getJointId(rep.carrier)
        assert rep.carrier == info.carrier(rep.link)
        new = np.array(rep.inertia)
        np.testing.assert_allclose(tensor @ new, new @ tensor, atol=1e-12)  # same principal axes
        change[body][3:, 3:] += tensor - new
    for i in range(full.njoints):
        np.testing.assert_allclose(raw.inertias[i].matrix() - full.inertias[i].matrix(),
                                   change[i], rtol=0, atol=1e-15, err_msg=f"body {full.names[i]}")
    # Masses, centres of mass, kinematics, limits and friction are the file's.
    for attr in ("lowerPositionLimit", "upperPositionLimit", "effortLimit", "velocityLimit",
                 "damping", "friction"):
        np.testing.assert_array_equal(getattr(full, attr), getattr(raw, attr))
    for a, b in zip(full.jointPlacements, raw.jointPlacements):
        np.testing.assert_array_equal(a.homogeneous, b.homogeneous)
    assert [(f.name, f.parentJoint) for f in full.frames] == [(f.name, f.parentJoint)
                                                              for f in raw.frames]
    for a, b in zip(full.frames, raw.frames):
        np.testing.assert_array_equal(a.placement.homogeneous, b.placement.homogeneous)


def test_massless_root_repair_leaves_the_arm_dynamics_unchanged():
    path = fixture("massless_root")
    robot, _ = load_recording(path)
    raw = pin.buildModelFromUrdf(str(path))
    q = robot.configuration(np.array([0.3, -0.4, 0.5]))
    np.testing.assert_array_equal(pin.crba(robot.model, robot.model.createData(), q),
                                  pin.crba(raw, raw.createData(), q))


def test_massless_flange_would_have_made_the_wrist_heavy():
    """The issue's example: 0.1 kg·m² merged into a ~0.01 kg·m² wrist, silently, without repair."""
    path = fixture("massless_flange")
    robot, _ = load_recording(path)
    raw = pin.buildModelFromUrdf(str(path))
    wrist = robot.full_model.getJointId("joint3")
    assert raw.inertias[wrist].inertia[0, 0] > 5 * robot.full_model.inertias[wrist].inertia[0, 0]


@pytest.mark.parametrize("name", sorted(STRICT))
def test_strict_refuses_each_repair_naming_the_link(name):
    path = fixture(name)
    with pytest.raises(UrdfError) as e:
        load_robot(path, strict=True)
    defects = STRICT[name]
    text = defects[0] if len(defects) == 1 else f"{len(defects)} defects: " + "; ".join(defects)
    assert str(e.value) == f"{path}: {text}"
    assert e.value.defects == tuple(f"{path}: {d}" for d in defects)


@pytest.mark.parametrize("name", ["mimic_gripper", "missing_meshes"])
def test_strict_loads_a_file_without_defects(name):
    assert load_recording(fixture(name), strict=True)[1] == []


def test_gross_defects_all_refused_in_one_message():
    path = fixture("refused_many")
    for strict in (False, True):
        with pytest.raises(UrdfError) as e:
            load_robot(path, strict=strict)
        expected = "; ".join(REFUSED_MANY)
        if strict:  # strict refuses every repair: it does not offer --repair-inertia
            expected = expected.replace("(pass --repair-inertia, or repair_inertia=True, to use "
                                        "the nearest physical tensor)", "(strict: fix the file)")
        assert str(e.value) == f"{path}: 5 defects: " + expected
        assert "\n" not in str(e.value)


def test_mimic_gripper_locked_as_a_group():
    robot, _ = load_recording(fixture("mimic_gripper"))
    assert robot.joint_names == ("joint1", "joint2", "joint3")
    rep = robot.report
    assert [(n, why) for n, _, why in rep.locked] == [
        ("drive_joint", "drives a gripper mimic group"),
        ("left_finger_joint", "mimics 'drive_joint'"),
        ("right_outer_knuckle_joint", "mimics 'drive_joint'"),
        ("right_finger_joint", "mimics 'drive_joint'"),
    ]
    (group,) = rep.mimic_groups
    assert group == MimicGroup("drive_joint", ("left_finger_joint", "right_outer_knuckle_joint",
                                               "right_finger_joint"), gripper=True)
    assert ("gripper mimic group: drive_joint drives left_finger_joint, right_outer_knuckle_joint, "
            "right_finger_joint (locked as a group)") in rep.format()


def test_mimic_gripper_kept_needs_its_driver_locked():
    path = fixture("mimic_gripper")
    with pytest.raises(UrdfError) as e:
        load_robot(path, lock_grippers=False)
    assert str(e.value) == (  # --keep-grippers kept the group: the ways out, not the default
        f"{path}: joint 'left_finger_joint' mimics 'drive_joint', which is not locked; a mimic "
        "group cannot be kept free: ftnn does not simulate mimic constraints (the followers "
        "would move on their own, and Pinocchio's forward dynamics has no mimic joints), so "
        "--keep-grippers keeps the other gripper joints and the group must stay locked: add "
        "--lock drive_joint (lock=['drive_joint']); to control the fingers one by one, remove "
        "the <mimic> of 'left_finger_joint', 'right_outer_knuckle_joint', 'right_finger_joint' "
        "from the file"
    )
    robot = load_robot(path, lock_grippers=False, lock=["drive_joint"])
    assert robot.nv == 3 and {n: why for n, _, why in robot.report.locked}["drive_joint"] == "requested"


def test_unknown_locks_all_named():
    with pytest.raises(UrdfError, match=r"cannot lock joint 'nope', 'nada': no such moving joint"):
        load_robot(fixture("massless_root"), lock=["nope", "joint1", "nada"])


def test_missing_meshes_load_and_are_listed():
    robot, messages = load_recording(fixture("missing_meshes"))
    assert messages == [] and robot.nv == 3
    assert robot.report.meshes == tuple(
        (lk, f"package://acme_arm_description/meshes/{lk}.stl")
        for lk in ("base_link", "link1", "link2", "link3")
    )


def test_report_totals_limits_and_friction():
    rep = load_recording(fixture("mimic_gripper"))[0].report
    assert rep.total_mass == pytest.approx(4 + 3 + 2 + 1.5 + 0.4 + 4 * 0.05)
    assert rep.moving_mass == pytest.approx(rep.total_mass - 4)
    j = rep.joints[0]
    assert (j.name, j.type, j.lower, j.upper, j.effort, j.velocity, j.damping, j.friction) == (
        "joint1", "revolute", -2.5, 2.5, 60.0, 2.5, 0.1, 0.05)


def test_catalogue_tells_arms_from_the_rest():
    from ftnn.robot import catalogue

    status = {s.name: s for s in catalogue()}
    assert (status["panda"].joints, status["panda"].controllable) == (7, True)
    assert status["solo12"] == RobotStatus("solo12", "example-robot-data", 12, True,
                                           "base held fixed: legs, floating in example-robot-data")
    assert status["finger_edu"].why.startswith("refused: no actuated joint left after locking")
    assert status["two_link_planar"].source == "bundled"


def test_mimic_group_that_is_not_a_gripper_is_not_locked_silently(tmp_path):
    """A coupled arm joint (no finger/gripper/jaw in any name) is not a gripper: lock it yourself."""
    from test_urdf_check import joint, link, robot

    path = tmp_path / "coupled.urdf"
    path.write_text(robot(link("base"), link("l1"), link("l2"), link("l3"),
                          joint("j1", "base", "l1"), joint("j2", "l1", "l2", axis="0 1 0"),
                          joint("j3", "l2", "l3", axis="0 1 0", extra='<mimic joint="j2"/>')))
    with pytest.raises(UrdfError, match=r"joint 'j3' mimics 'j2', which is not locked.*--lock j2"):
        load_robot(path)
    robot_ = load_robot(path, lock=["j2"])
    assert robot_.joint_names == ("j1",)
    assert robot_.report.mimic_groups == (MimicGroup("j2", ("j3",), gripper=False),)
    assert "mimic group: j2 drives j3 (locked as a group)" in robot_.report.format()


def test_repr_is_short(two_link):
    assert repr(two_link) == ("Robot('two_link_planar', nq=2, nv=2, joints=['joint1', 'joint2'], "
                              "locked=[], repairs=0, urdf='two_link_planar.urdf')")


def test_near_miss_robot_name_suggests_the_closest():
    with pytest.raises(UnknownRobotError, match=r"; did you mean 'panda'\?$"):
        load_robot("pandaa")


def test_distinct_arms_one_name_per_model():
    from ftnn.robot.catalogue import distinct_arms

    arms = distinct_arms()
    assert "panda" in arms and "panda_collision" in arms["panda"]  # same dynamics, one run
    assert "ur5" in arms["ur3"]  # example-robot-data's ur3 loads the UR5 file
    for name in arms:  # every name is a controllable arm
        assert load_robot(name).nv >= 1
    serial = distinct_arms(serial=True)
    assert set(serial) <= set(arms) and "baxter" in arms and "baxter" not in serial


def test_an_example_robot_data_name_without_a_urdf_is_refused_saying_so():
    from example_robot_data.robots_loader import ROBOTS

    from ftnn.errors import RobotNotFoundError
    from ftnn.robot.sources import example_robot_data_urdf

    sdf_only = [n for n, loader in ROBOTS.items() if not getattr(loader, "urdf_filename", "")]
    if not sdf_only:
        pytest.skip("this example-robot-data has a URDF for every robot")
    with pytest.raises(RobotNotFoundError, match="ships .* without a URDF"):
        example_robot_data_urdf(sdf_only[0])
