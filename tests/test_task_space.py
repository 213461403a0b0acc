"""Task-space references: IK resolution (velocity and acceleration identities), refusals, metrics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import UnknownNameError
from ftnn.references.task_metrics import task_summary
from ftnn.references.task_space import (
    TaskSpaceError,
    _Kinematics,
    default_frame,
    frame_id,
    task_reference,
)
from ftnn.robot.limits import joint_limits
from ftnn.scenario import Scenario, build, run

#: A UR5 posture away from its singularities (home, all zeros, is the stretched-out arm).
UR5_START = [0.0, -1.3, 1.6, -1.87, -1.57, 0.0]


@pytest.fixture(scope="module")
def panda() -> ftnn.Robot:
    return ftnn.load_robot("panda")


@pytest.fixture(scope="module")
def ur5() -> ftnn.Robot:
    return ftnn.load_robot("ur5")


def _identities(robot: ftnn.Robot, ref: object) -> tuple[float, float, float]:
    """Largest |x(q) − x_d|, |J q̇ − ẋ|, |J q̈ + J̇ q̇ − ẍ| over the reference's samples."""
    kin = _Kinematics(robot.model, frame_id(robot.model, ref.frame), slice(0, 6))  # type: ignore[attr-defined]
    knots = ref.joint.times[::25]  # type: ignore[attr-defined]
    q, v, a = ref.sample(knots)  # type: ignore[attr-defined]
    x = ref.target.sample(knots)  # type: ignore[attr-defined]
    ep = ev = ea = 0.0
    for k in range(knots.size):
        qc = robot.configuration(q[k])
        p, R = kin.pose(qc)
        J = kin.jacobian(qc)
        ep = max(ep, float(np.abs(p - x.p[k]).max()), float(np.linalg.norm(pin.log3(x.R[k].T @ R))))
        ev = max(ev, float(np.abs(J @ v[k] - np.r_[x.v[k], x.w[k]]).max()))
        ea = max(ea, float(np.abs(J @ a[k] + kin.drift(qc, v[k]) - np.r_[x.a[k], x.dw[k]]).max()))
    return ep, ev, ea


@pytest.mark.parametrize(("kind", "keys"), [
    ("circle", {"radius": 0.05, "period": 2.0}),
    ("pose", {"duration": 1.5}),
    ("poses", {"times": [0.8, 1.5]}),
])
@pytest.mark.parametrize("arm", ["panda", "ur5"])
def test_ik_references_satisfy_the_velocity_and_acceleration_identities(
        arm: str, kind: str, keys: dict, request: pytest.FixtureRequest) -> None:
    robot = request.getfixturevalue(arm)
    start = np.asarray(UR5_START if arm == "ur5" else robot.home())
    keys = dict(keys)
    data = robot.model.createData()
    fid = frame_id(robot.model, default_frame(robot.model))
    pin.framesForwardKinematics(robot.model, data, robot.configuration(start))
    p0, R0 = data.oMf[fid].translation, data.oMf[fid].rotation
    if kind == "pose":  # 7 cm away from where the frame starts, turned
        keys["position"] = p0 + [0.04, -0.03, 0.05]
        keys["rpy"] = pin.rpy.matrixToRpy(R0 @ pin.rpy.rpyToMatrix(0.1, -0.05, 0.15))
    if kind == "poses":  # two timed poses, the second turned
        keys["positions"] = [p0 + [0.03, 0.0, 0.03], p0 + [0.0, 0.04, 0.0]]
        keys["rpy"] = [pin.rpy.matrixToRpy(R0), pin.rpy.matrixToRpy(R0 @ pin.rpy.rpyToMatrix(0, 0, 0.2))]
    ref = task_reference(kind, robot.model, start, 1.6, robot.joint_names, **keys)
    ep, ev, ea = _identities(robot, ref)
    assert ep < 1e-10 and ev < 1e-10 and ea < 1e-9, (ep, ev, ea)
    lo, hi = joint_limits(robot.model)  # no reference leaves a joint limit, between samples too
    q, v, _ = ref.sample(np.linspace(0.0, 1.6, 6401))
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.all(np.abs(v) <= robot.model.velocityLimit)


def _one_line(exc: pytest.ExceptionInfo, *words: str) -> None:
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_refusals_each_give_one_line(panda: ftnn.Robot, ur5: ftnn.Robot) -> None:
    with pytest.raises(UnknownNameError) as exc:
        task_reference("circle", panda.model, panda.home(), 1.0, frame="panda_hnd")
    _one_line(exc, "did you mean 'panda_hand'", "panda_hand_tcp", "valid")
    with pytest.raises(TaskSpaceError) as exc:  # 3 m away: out of reach
        task_reference("pose", panda.model, panda.home(), 1.0, position=[3.0, 0.0, 0.5])
    _one_line(exc, "out of reach", "panda_hand_tcp", "t = ", " m beyond its reach")
    with pytest.raises(TaskSpaceError) as exc:  # the stretched-out UR5, as a given start
        task_reference("circle", ur5.model, ur5.home(), 1.0, radius=0.05, start=ur5.home())
    _one_line(exc, "singularity", "tool0", "start=[")
    with pytest.raises(TaskSpaceError) as exc:  # a fast circle: beyond a velocity limit
        task_reference("circle", panda.model, panda.home(), 0.5, radius=0.1, period=0.3,
                       ramp=0.0, step=1e-2)
    _one_line(exc, "within the joint limits", "its velocity limit 2.",
              "joint 'panda_joint", "t = ", "--beyond-limits")


def test_a_path_beyond_a_joint_limit_is_refused_naming_the_joint(panda: ftnn.Robot) -> None:
    model = pin.Model(panda.model)  # a copy whose limits leave each joint ±0.01 rad from home
    model.lowerPositionLimit[:] = panda.home() - 0.01
    model.upperPositionLimit[:] = panda.home() + 0.01
    with pytest.raises(TaskSpaceError) as exc:
        task_reference("circle", model, panda.home(), 1.0, panda.joint_names, radius=0.05)
    _one_line(exc, "within the joint limits", "position limits [", "joint 'panda_joint", "t = ")


def test_task_run_starts_on_its_path_and_reports_task_errors() -> None:
    s = Scenario(robot="panda", controller="computed-torque", duration=1.2,
                 reference={"type": "line", "end": [0.55, 0.05, 0.5], "duration": 1.0})
    setup = build(s)
    assert np.array_equal(setup.robot.coordinates(setup.q0), setup.reference.evaluate(0.0)[0])
    result = run(s)
    assert result.error[0].max() == 0 and result.error_rate[0].max() == 0
    task = task_summary(result, settle=0.5)
    assert task is not None and task["frame"] == "panda_hand_tcp"
    # the logged error is the distance between the frame and the target
    d = result.diagnostics
    assert np.allclose(np.linalg.norm(d["task_position"] - d["task_target"], axis=1),
                       d["task_position_error"])
    assert np.allclose(d["task_target"][-1], [0.55, 0.05, 0.5])
    assert 0 <= task["position_error_rms"] <= task["position_error_max"] < 1e-2
    assert task["orientation_error_max"] is not None


def test_panda_nnftc_draws_the_10_cm_circle_within_a_millimetre() -> None:
    """The acceptance scenario, 2 s of it (examples/task_circle.py runs 5 s on two arms)."""
    s = Scenario(robot="panda", controller="nnftc", perturb=0.25, friction="urdf",
                 disturbance={"type": "sine"}, duration=2.0,
                 reference={"type": "circle", "radius": 0.05, "period": 4.0})
    result = run(s)
    task = task_summary(result, settle=1.0)
    assert task is not None and task["position_error_rms"] < 1e-3
    # the frame really went round: the target moved a quarter circle and more
    d = result.diagnostics
    assert np.linalg.norm(d["task_target"][-1] - d["task_target"][0]) > 0.05


def test_the_report_and_the_viewer_draw_the_task(tmp_path: object) -> None:
    from pathlib import Path

    from ftnn.analysis.report import write_report
    from ftnn.viz.task_path import draw_task_paths, even_dots

    s = Scenario(robot="ur5", controller="computed-torque", duration=0.4,
                 reference={"type": "circle", "radius": 0.05, "period": 2.0, "start": UR5_START})
    result = run(s)
    files = write_report(Path(str(tmp_path)), {"ct": result}, np.full(6, 100.0), settle=0.2)
    assert {"task.md", "task.csv", "task.png"} <= set(files)
    md = files["task.md"].read_text()
    assert "tool0" in md and "[mm]" in md
    row = files["task.csv"].read_text().splitlines()[1].split(",")
    d = result.diagnostics
    rms = np.sqrt(np.mean(d["task_position_error"][result.t >= 0.2 - 1e-12] ** 2)) * 1e3
    assert float(row[3]) == pytest.approx(rms)

    drawn: dict[str, object] = {}

    class Node:  # records what meshcat would be sent
        def __init__(self, path: str) -> None:
            self.path = path

        def __getitem__(self, name: str) -> Node:
            return Node(f"{self.path}/{name}")

        def set_object(self, obj: object) -> None:
            drawn[self.path] = obj

    assert draw_task_paths(Node(""), result)
    assert set(drawn) == {"/task/target", "/task/trace"}
    target = drawn["/task/target"].geometry.position  # type: ignore[attr-defined]
    assert np.allclose(target.T, d["task_target"][even_dots(d["task_target"])], atol=1e-6)


def test_the_viewer_spaces_a_sequences_dots_evenly_along_its_whole_path() -> None:
    from ftnn.references.segments import sequence_path
    from ftnn.viz.task_path import TARGET_DOTS, even_dots

    seq = sequence_path([{"type": "line", "offset": [0.2, 0, 0], "duration": 0.5},
                         {"type": "hold", "duration": 3.0},
                         {"type": "circle", "radius": 0.05, "period": 1.0, "ramp": 0.2}],
                        np.array([0.5, 0.0, 0.4]), np.eye(3))
    t = np.linspace(0, seq.duration, 4701)
    p = seq.sample(t).p
    idx = even_dots(p)
    assert idx[0] == 0 and idx[-1] == len(p) - 1 and len(idx) <= TARGET_DOTS + 1
    gaps = np.linalg.norm(np.diff(p[idx], axis=0), axis=1)
    length = 0.2 + 2 * np.pi * 0.05
    step = np.linalg.norm(np.diff(p, axis=0), axis=1).max()  # the samples' own spacing
    assert gaps.max() <= length / (TARGET_DOTS - 1) + step + 1e-12
    hold = (t[idx] > 0.5 + 1e-9) & (t[idx] < 3.5)
    assert hold.sum() <= 1  # 3 s at rest: no pile of dots
    assert ((t[idx] >= 3.5) & (t[idx] <= 4.7)).sum() > 0.5 * TARGET_DOTS  # the circle: most


def test_a_planar_arm_draws_in_its_plane_and_is_refused_out_of_it() -> None:
    from pathlib import Path

    arm = ftnn.load_robot(str(Path(__file__).resolve().parents[1] / "robots" / "two_link_planar.urdf"))
    start = np.array([0.3, 1.2])  # the elbow bent (home is the stretched-out arm)
    with pytest.raises(TaskSpaceError) as exc:
        task_reference("circle", arm.model, start, 1.0, radius=0.03)
    _one_line(exc, "takes 6 joints", "orientation = 'free'")
    with pytest.raises(TaskSpaceError) as exc:  # a vertical circle: out of the arm's plane
        task_reference("circle", arm.model, start, 1.0, radius=0.03, orientation="free",
                       normal=[1, 0, 0])
    _one_line(exc, "leaves the directions the frame can move in", "t = ")
    ref = task_reference("circle", arm.model, start, 1.0, radius=0.03, orientation="free")
    kin = _Kinematics(arm.model, frame_id(arm.model, ref.frame), slice(0, 3))
    q, v, a = ref.sample(ref.joint.times[::50])
    x = ref.target.sample(ref.joint.times[::50])
    for k in range(len(q)):
        qc = arm.configuration(q[k])
        J = kin.jacobian(qc)
        assert np.abs(kin.pose(qc)[0] - x.p[k]).max() < 1e-10
        assert np.abs(J @ v[k] - x.v[k]).max() < 1e-10
        assert np.abs(J @ a[k] + kin.drift(qc, v[k]) - x.a[k]).max() < 1e-9
