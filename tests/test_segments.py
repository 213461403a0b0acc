"""Task segments (ftnn.references.segments): relative targets in world and frame axes, sequences
from a scenario and from Python, checked against their offsets and radius."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import ParameterError
from ftnn.references.segments import segment_path, sequence_path
from ftnn.references.task_space import _Kinematics, frame_id, task_reference
from ftnn.robot.limits import joint_limits
from ftnn.scenario import Scenario, build

#: The issue's example: a UR arm, a line, a circle, a hold.
UR_START = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]
SEGMENTS = [{"type": "line", "offset": [0.15, 0.0, 0.0], "duration": 2.0},
            {"type": "circle", "radius": 0.05, "period": 4.0},
            {"type": "hold", "duration": 1.0}]
TOML = """
robot = "ur10"
controller = "computed-torque"
duration = 8.0
[reference]
type = "sequence"
frame = "tool0"
start = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]   # optional joint start
[[reference.segments]]
type = "line"
offset = [0.15, 0.0, 0.0]      # relative to where the segment starts, world axes
duration = 2.0
[[reference.segments]]
type = "circle"
radius = 0.05
period = 4.0                   # one turn, starting where the line ended
[[reference.segments]]
type = "hold"
duration = 1.0
"""


@pytest.fixture(scope="module")
def ur10() -> ftnn.Robot:
    return ftnn.load_robot("ur10")


def _start_pose(robot: ftnn.Robot, start: list[float], frame: str) -> tuple[np.ndarray, np.ndarray]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(np.asarray(start)))
    oMf = data.oMf[frame_id(robot.model, frame)]
    return oMf.translation.copy(), oMf.rotation.copy()


def _check_line_circle_hold(ref: object, p0: np.ndarray, R0: np.ndarray) -> None:
    """The target against the segments' offsets and radius, and the joints' identities."""
    target = ref.target  # type: ignore[attr-defined]
    assert np.allclose(target.starts, [0.0, 2.0, 6.5]) and target.duration == 7.5
    t = np.linspace(0.0, 8.0, 1601)
    x = target.sample(t)
    end_line = p0 + [0.15, 0.0, 0.0]
    at = {c: int(np.flatnonzero(np.isclose(t, c))[0]) for c in (2.0, 4.25, 6.5, 7.5)}
    assert np.allclose(x.p[at[2.0]], end_line, atol=1e-15)  # the line's offset
    line = (t >= 0) & (t <= 2.0)  # on the segment from p0 to its end, in order
    s = (x.p[line] - p0) @ np.array([1.0, 0, 0]) / 0.15
    assert np.allclose(x.p[line], p0 + np.outer(s, [0.15, 0, 0]), atol=1e-15)
    assert np.all(np.diff(s) >= 0)
    circle = (t > 2.0) & (t < 6.5)  # the circle: centre 5 cm along x from where the line ended
    centre = end_line + [0.05, 0.0, 0.0]
    assert np.allclose(np.linalg.norm(x.p[circle] - centre, axis=1), 0.05, atol=1e-14)
    assert np.allclose(x.p[circle][:, 2], p0[2], atol=1e-15)  # horizontal
    assert np.allclose(x.p[at[4.25]], centre + [0.05, 0.0, 0.0], atol=1e-14)  # half a turn
    assert np.allclose(x.p[t >= 6.5], end_line, atol=1e-12)  # one turn, back; then held
    for junction in (2.0, 6.5, 7.5):  # the segments join at rest
        k = at[junction]
        assert np.abs(x.v[k]).max() < 1e-12 and np.abs(x.a[k]).max() < 1e-9
    assert np.allclose(x.R, R0, atol=1e-12)  # orientation held throughout


def test_a_line_circle_hold_sequence_from_python(ur10: ftnn.Robot) -> None:
    ref = task_reference("sequence", ur10.model, ur10.home(), 8.0, ur10.joint_names,
                         frame="tool0", start=UR_START, segments=SEGMENTS)
    p0, R0 = _start_pose(ur10, UR_START, "tool0")
    _check_line_circle_hold(ref, p0, R0)
    kin = _Kinematics(ur10.model, frame_id(ur10.model, "tool0"), slice(0, 6))
    knots = ref.joint.times[::40]
    q, v, a = ref.sample(knots)
    x = ref.target.sample(knots)
    for k in range(knots.size):
        qc = ur10.configuration(q[k])
        J = kin.jacobian(qc)
        assert np.abs(kin.pose(qc)[0] - x.p[k]).max() < 1e-10
        assert np.abs(J @ v[k] - np.r_[x.v[k], x.w[k]]).max() < 1e-10
        assert np.abs(J @ a[k] + kin.drift(qc, v[k]) - np.r_[x.a[k], x.dw[k]]).max() < 1e-9
    lo, hi = joint_limits(ur10.model)
    q, v, _ = ref.sample(np.linspace(0, 8.0, 8001))
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.all(np.abs(v) <= ur10.model.velocityLimit)


def test_the_same_sequence_from_a_scenario_file(tmp_path: Path, ur10: ftnn.Robot) -> None:
    path = tmp_path / "sequence.toml"
    path.write_text(TOML)
    setup = build(Scenario.from_toml(path))
    p0, R0 = _start_pose(ur10, UR_START, "tool0")
    _check_line_circle_hold(setup.reference, p0, R0)
    assert np.allclose(setup.robot.coordinates(setup.q0), UR_START)  # the run starts on it


def test_relative_targets_in_the_frames_own_axes() -> None:
    R0 = pin.rpy.rpyToMatrix(0.3, -0.2, 1.1)
    p0 = np.array([0.4, 0.1, 0.5])
    line, _ = segment_path("line", p0, R0, {"offset": [0.0, 0.0, 0.1], "axes": "frame"})
    assert np.allclose(line.sample([2.0]).p[0], p0 + 0.1 * R0[:, 2], atol=1e-15)
    world, _ = segment_path("line", p0, R0, {"offset": [0.0, 0.0, 0.1]})
    assert np.allclose(world.sample([2.0]).p[0], p0 + [0, 0, 0.1], atol=1e-15)
    turn = [0.0, 0.0, 0.5]
    pose, _ = segment_path("pose", p0, R0, {"offset": [0, 0, 0], "rpy_offset": turn,
                                            "axes": "frame"})
    assert np.allclose(pose.sample([2.0]).R[0], R0 @ pin.rpy.rpyToMatrix(*turn), atol=1e-12)
    pose, _ = segment_path("pose", p0, R0, {"offset": [0, 0, 0], "rpy_offset": turn})
    assert np.allclose(pose.sample([2.0]).R[0], pin.rpy.rpyToMatrix(*turn) @ R0, atol=1e-12)
    # a circle about the frame's z, centred 4 cm along the frame's y from its start
    circle, duration = segment_path("circle", p0, R0, {"radius": 0.04, "period": 2.0,
                                                       "center_offset": [0, 0.04, 0],
                                                       "axes": "frame"}, in_sequence=True)
    assert duration == 2.5
    x = circle.sample(np.linspace(0, 2.5, 101))
    centre = p0 + 0.04 * R0[:, 1]
    assert np.allclose(np.linalg.norm(x.p - centre, axis=1), 0.04, atol=1e-14)
    assert np.allclose((x.p - centre) @ R0[:, 2], 0.0, atol=1e-14)  # in the frame's xy plane
    assert np.allclose(x.p[-1], p0, atol=1e-14) and np.abs(x.v[-1]).max() < 1e-14
    poses, _ = segment_path("poses", p0, None, {"times": [1.0, 2.0],
                                                "offsets": [[0.02, 0, 0], [0.02, 0.03, 0]]})
    assert np.allclose(poses.sample([1.0, 2.0]).p, p0 + [[0.02, 0, 0], [0.02, 0.03, 0]])


def test_each_segment_type_accepts_an_offset_alone_in_a_sequence() -> None:
    p0 = np.array([0.5, 0.0, 0.4])
    seq = sequence_path([{"type": "pose", "offset": [0, 0, -0.05], "duration": 1.0},
                         {"type": "poses", "times": [0.5, 1.0],
                          "offsets": [[0.01, 0, 0], [0.02, 0, 0]]},
                         {"type": "circle", "radius": 0.02, "period": 1.0, "ramp": 0.2},
                         {"type": "line", "offset": [0, 0.03, 0], "duration": 1.0},
                         {"type": "hold"}], p0, np.eye(3))
    assert np.allclose(seq.starts, [0.0, 1.0, 2.0, 3.2, 4.2]) and seq.duration == 5.2
    x = seq.sample([1.0, 2.0, 3.2, 4.2, 5.2])
    assert np.allclose(x.p, p0 + [[0, 0, -0.05], [0.02, 0, -0.05], [0.02, 0, -0.05],
                                  [0.02, 0.03, -0.05], [0.02, 0.03, -0.05]], atol=1e-14)


@pytest.mark.parametrize(("segments", "words"), [
    ([{"type": "line", "offset": [0.1, 0, 0], "end": [0.5, 0, 0]}],
     ["segment #1", "'end'", "'offset'", "not both"]),
    ([{"type": "line"}], ["segment #1", "got neither"]),
    ([{"type": "spiral"}], ["spiral", "line"]),
    ([{"offset": [0, 0, 0.1]}], ["segment #1", "'type'"]),
    ([{"type": "hold"}, {"type": "circle", "center": [9.0, 0, 0]}], ["segment #2", "not where"]),
    ([{"type": "circle", "period": 0.2, "ramp": 0.5}], ["shorter than its ramp"]),
    ([], ["non-empty list"]),
])
def test_bad_segments_are_refused_in_one_line(segments: list, words: list[str]) -> None:
    with pytest.raises(ParameterError) as exc:
        sequence_path(segments, np.array([0.5, 0.0, 0.4]), np.eye(3))
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_frame_axes_need_a_held_orientation() -> None:
    with pytest.raises(ParameterError, match="axes = 'frame' needs the frame's orientation held"):
        segment_path("line", np.zeros(3), None, {"offset": [0, 0, 0.1], "axes": "frame"})


def test_without_stops_lines_pass_their_junctions_moving_and_circles_still_rest() -> None:
    p0 = np.array([0.5, 0.0, 0.4])
    segments = [{"type": "line", "offset": [0.1, 0, 0], "duration": 1.0},
                {"type": "line", "offset": [0, 0.1, 0], "duration": 1.0},
                {"type": "pose", "offset": [0, 0, -0.05], "duration": 1.0},
                {"type": "circle", "radius": 0.02, "period": 1.0, "ramp": 0.2},
                {"type": "hold", "duration": 0.5}]
    stopping = sequence_path(segments, p0, np.eye(3))
    moving = sequence_path(segments, p0, np.eye(3), stop=False)
    assert np.allclose(moving.starts, [0.0, 3.0, 4.2]) and moving.duration == stopping.duration
    t = np.array([1.0, 2.0, 3.0, 4.2])
    a, b = stopping.sample(t), moving.sample(t)
    assert np.allclose(a.p, b.p, atol=1e-15)  # the same junction points, at the same times
    assert np.abs(a.v[:2]).max() < 1e-15  # stopping: at rest at the lines' junctions
    assert np.linalg.norm(b.v[0]) > 0.05 and np.linalg.norm(b.v[1]) > 0.05  # passing through
    assert np.abs(b.v[2:]).max() < 1e-15  # into the circle and the hold: at rest
    fine = np.linspace(0.0, moving.duration, 20001)  # continuous velocity and acceleration
    x = moving.sample(fine)
    dt = fine[1] - fine[0]
    assert np.abs(np.diff(x.v, axis=0)).max() < 50 * dt * np.abs(x.a).max()
    with pytest.raises(ParameterError, match="stop must be true or false"):
        sequence_path(segments, p0, np.eye(3), stop="no")  # type: ignore[arg-type]


def test_a_redundant_arms_joints_rest_where_its_frame_rests() -> None:
    """Panda: at the start, at each junction and through a hold the joints are still (the
    posture's pull weighs nothing while the frame's path is at rest), yet the frame's path is
    met, J q̇ = ẋ and J q̈ + J̇ q̇ = ẍ included."""
    panda = ftnn.load_robot("panda")
    segments = [{"type": "line", "offset": [0.0, 0.08, -0.05], "duration": 1.0},
                {"type": "hold", "duration": 0.5},
                {"type": "circle", "radius": 0.03, "period": 1.5, "ramp": 0.3}]
    ref = task_reference("sequence", panda.model, panda.home(), 3.5, panda.joint_names,
                         segments=segments)
    times = ref.joint.times
    for junction in (0.0, 1.0, 1.5, 3.3):
        k = int(np.argmin(np.abs(times - junction)))
        assert np.abs(ref.joint.velocities[k]).max() < 1e-12, junction
    hold = (times > 1.0) & (times < 1.5)
    assert np.abs(ref.joint.velocities[hold]).max() < 1e-12
    assert np.ptp(ref.joint.positions[hold], axis=0).max() < 1e-12
    moving = (times > 1.6) & (times < 3.0)
    assert np.abs(ref.joint.velocities[moving]).max() > 0.05
    kin = _Kinematics(panda.model, frame_id(panda.model, ref.frame), slice(0, 6))
    knots = times[::25]
    q, v, a = ref.sample(knots)
    x = ref.target.sample(knots)
    for k in range(knots.size):
        qc = panda.configuration(q[k])
        J = kin.jacobian(qc)
        assert np.abs(kin.pose(qc)[0] - x.p[k]).max() < 1e-10
        assert np.abs(J @ v[k] - np.r_[x.v[k], x.w[k]]).max() < 1e-10
        assert np.abs(J @ a[k] + kin.drift(qc, v[k]) - np.r_[x.a[k], x.dw[k]]).max() < 1e-9
