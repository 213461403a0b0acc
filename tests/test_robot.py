import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import RobotNotFoundError, UnknownRobotError, UrdfError
from ftnn.robot import available_robots, bundled_robots, bundled_robots_dir, load_robot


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


def test_floating_base_refused():
    with pytest.raises(UrdfError, match="floating base"):
        load_robot("solo12")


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
    assert "panda" in names["example-robot-data"] and "solo12" not in names["example-robot-data"]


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


def test_hand_with_only_finger_joints_says_how_to_keep_them(capsys):
    with pytest.raises(UrdfError, match="no actuated joint left.*lock_grippers=False"):
        load_robot("finger_edu")
    assert load_robot("finger_edu", lock_grippers=False).nv == 3
    from ftnn.cli import main

    assert main(["run", "--robot", "finger_edu", "--keep-grippers", "--duration", "0.01"]) == 0
