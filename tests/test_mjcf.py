"""MJCF robots (ftnn.robot.mjcf): what MuJoCo compiles (mass, M(q) at random states, limits,
friction, armature, actuator effort) against mujoco.MjModel, the refusals, the viewer's geometry,
and the original file on the MuJoCo plant against ftnn's."""

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ftnn import viz
from ftnn.errors import DescriptionWarning, UrdfError
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, run

mujoco = pytest.importorskip("mujoco")

ARM = Path(__file__).parent / "fixtures" / "mjcf_arm.xml"
pytestmark = pytest.mark.filterwarnings(
    "ignore:.*first tree under <worldbody>:ftnn.errors.DescriptionWarning")


@pytest.fixture(scope="module")
def arm():
    return load_robot(ARM)


def _mujoco_mass_matrix(mj, x, qadr, dofs):
    d = mujoco.MjData(mj)
    d.qpos[:] = mj.qpos0
    d.qpos[qadr] = x
    mujoco.mj_forward(mj, d)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    return full[np.ix_(dofs, dofs)]


def test_mass_and_mass_matrix_are_mujocos_at_random_states(arm, rng):
    mj = mujoco.MjModel.from_xml_path(str(ARM))
    assert arm.report.source_format == "mjcf"
    assert arm.joint_names == ("shoulder_yaw", "shoulder_pitch", "elbow")
    target = mj.body("target").id
    assert arm.report.total_mass == pytest.approx(mj.body_mass.sum() - mj.body_mass[target],
                                                  rel=1e-12)
    ids = [mj.joint(n).id for n in arm.joint_names]
    qadr, dofs = [mj.jnt_qposadr[j] for j in ids], [mj.jnt_dofadr[j] for j in ids]
    data = arm.model.createData()
    for _ in range(10):
        x = rng.uniform(-1.4, 1.4, 3)
        upper = pin.crba(arm.model, data, arm.configuration(x))
        ours = np.triu(upper) + np.triu(upper, 1).T
        theirs = _mujoco_mass_matrix(mj, x, qadr, dofs)
        np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-14 * np.abs(theirs).max())


def test_ranges_friction_armature_and_actuators_mean_what_mujoco_means(arm):
    lo, hi = arm.joint_limits()
    assert np.array_equal(lo, [-np.inf, -1.5, -2.0]) and np.array_equal(hi, [np.inf, 1.5, 2.0])
    assert np.allclose(arm.viscous_friction, [0.3, 0.3, 0.1])  # defaults class, then its own
    assert np.allclose(arm.coulomb_friction, [0.05, 0.05, 0.05])
    assert np.allclose(arm.model.armature, [0.01, 0.01, 0.01])
    # ctrlrange × gear for the motors; forcerange where it is force-limited
    assert np.array_equal(arm.effort_limit, [50.0, 80.0, 15.0])


def test_bodies_the_parser_leaves_out_are_said_once():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_robot(ARM)
    (said,) = [str(w.message) for w in caught if issubclass(w.category, DescriptionWarning)]
    assert said.startswith(f"{ARM}: Pinocchio's MJCF parser reads the first tree under "
                           "<worldbody> only: 1 body left out of the model: target (joints "
                           "target_x)")


@pytest.mark.parametrize("change, refusal", [
    ('<joint name="shoulder_yaw" type="hinge" axis="0 0 1"/>', "joint 'shoulder_yaw' is free"),
    ('<joint name="shoulder_yaw" type="ball"/>', "joint 'shoulder_yaw' is a ball joint"),
    ('<joint name="shoulder_yaw" type="hinge" axis="0 0 1"/><joint name="extra" type="hinge" '
     'axis="1 0 0"/>', "body 'link1' has 2 joints (shoulder_yaw, extra)"),
])
def test_joints_ftnn_cannot_control_are_refused_in_one_line(tmp_path, change, refusal):
    text = ARM.read_text()
    original = '<joint name="shoulder_yaw" type="hinge" axis="0 0 1"/>'
    new = '<freejoint name="shoulder_yaw"/>' if "free" in refusal else change
    path = tmp_path / "arm.xml"
    path.write_text(text.replace(original, new).replace(
        '<motor joint="shoulder_yaw" gear="50" ctrlrange="-1 1" ctrllimited="true"/>', ""))
    with pytest.raises(UrdfError) as caught:
        load_robot(path)
    assert refusal in str(caught.value) and "\n" not in str(caught.value)


def test_a_file_mujoco_cannot_compile_is_one_line(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text('<mujoco><worldbody><body><geom type="nonsense"/></body></worldbody></mujoco>')
    with pytest.raises(UrdfError, match=f"^{path}: MuJoCo could not compile it: ") as caught:
        load_robot(path)
    assert "\n" not in str(caught.value)


def test_the_viewer_draws_the_geoms(arm):
    drawn = viz.scene_geometry(arm)
    kinds = sorted(type(o.geometry).__name__ for o in drawn.model.geometryObjects)
    assert kinds == ["Box", "Capsule", "Cylinder", "Sphere"]
    assert all(np.allclose(o.meshColor, [0.8, 0.5, 0.2, 1.0]) for o in drawn.model.geometryObjects)


def test_the_mujoco_plant_simulates_the_original_file_as_ftnns_plant(tmp_path):
    # the comparison is of the plants: without the friction feed-forward, whose damping term
    # fv K1 Sig(e)^α is steep at e = 0 and turns the plants' 1e-4 rad difference into 1 % of τ
    base = Scenario(robot=str(ARM), duration=1.0, saturate=True,
                    controller_params={"friction_feedforward": False})
    ours = run(base)
    theirs = run(base.replace(plant="mujoco"))
    from ftnn.scenario import build

    plant = build(base.replace(plant="mujoco")).plant
    assert plant.source == str(ARM) and plant.mj_model.nv == 4  # the file's own, target and all
    assert plant.describe().endswith("the original file mjcf_arm.xml)")
    assert np.abs(np.asarray(ours.q) - np.asarray(theirs.q)).max() < 1e-4
    tau = np.asarray(ours.tau)
    assert np.abs(tau - np.asarray(theirs.tau)).max() < 0.01 * np.abs(tau).max()
