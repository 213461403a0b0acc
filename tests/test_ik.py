"""The differential IK's QP (ftnn.references.ik): its closed form against pink's QP, the limits as
constraints, the refusal and beyond_limits, and the resolved references' identities."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import BeyondLimitsWarning
from ftnn.references.ik import IKSettings, QPVelocity, activity
from ftnn.references.task_space import TaskSpaceError, _Kinematics, frame_id, task_reference
from ftnn.robot.limits import joint_limits


@pytest.fixture(scope="module")
def panda() -> ftnn.Robot:
    return ftnn.load_robot("panda")


def _narrowed(panda: ftnn.Robot, joint: int, width: float) -> pin.Model:
    """A copy of the Panda whose joint ``joint`` may move only ±``width`` rad about home."""
    model = pin.Model(panda.model)
    model.lowerPositionLimit[joint] = panda.home()[joint] - width
    model.upperPositionLimit[joint] = panda.home()[joint] + width
    return model


def test_the_closed_form_is_the_qp_solution_where_no_limit_binds(panda: ftnn.Robot) -> None:
    """v = J⁺ẋ + N k_p (q* − q), by hand, against pink's QP solved by daqp, at a posture away
    from the posture target (so the null-space pull is not zero)."""
    model = panda.model
    fid = frame_id(model, "panda_hand_tcp")
    posture = panda.configuration(panda.home())
    qp = QPVelocity(model, fid, slice(0, 6), posture, 1e-3, IKSettings(posture_gain=2.0))
    q = panda.configuration(panda.home() + np.array([0.1, -0.1, 0.2, 0.1, -0.1, 0.1, 0.3]))
    J = _Kinematics(model, fid, slice(0, 6)).jacobian(q)
    xd = np.array([0.05, -0.02, 0.03, 0.1, 0.0, -0.1])
    N = np.eye(7) - np.linalg.pinv(J) @ J
    rho2 = (0.05**2 + 0.02**2 + 0.03**2) / 0.01**2 + (0.1**2 + 0.1**2) / 0.05**2
    weight = rho2 / (1 + rho2)  # the pull's weight at this frame speed (module doc)
    assert activity(xd) == pytest.approx(weight, rel=1e-15)
    by_hand = np.linalg.pinv(J) @ xd + N @ (weight * 2.0 * (panda.home() - panda.coordinates(q)))
    assert np.abs(N @ (panda.home() - panda.coordinates(q))).max() > 1e-2  # the pull matters
    assert np.allclose(qp(q, J, xd), by_hand, atol=1e-12)
    assert np.allclose(qp.solve(q, xd), by_hand, atol=1e-7)  # pink's QP, the same optimum
    assert np.abs(J @ qp.solve(q, xd) - xd).max() < 1e-12  # the frame task: exact
    assert np.array_equal(qp(q, J, np.zeros(6)), np.zeros(7))  # the frame at rest: joints too


def test_the_velocity_box_is_pinks_inequalities(panda: ftnn.Robot) -> None:
    """The box the closed form is checked against is what pink's limits write, near a limit."""
    model = _narrowed(panda, 2, 0.02)
    qp = QPVelocity(model, frame_id(model, "panda_hand_tcp"), slice(0, 6),
                    panda.configuration(panda.home()), 1e-3, IKSettings())
    for offset in (0.0, 0.015, -0.019):
        q = panda.configuration(panda.home() + np.r_[0.3, -0.2, offset, 0.1, 0.0, 0.2, -0.4])
        fast, slow = qp.bounds(q), qp.pink_bounds(q)
        assert np.allclose(fast[0], slow[0], rtol=1e-15, atol=0)
        assert np.allclose(fast[1], slow[1], rtol=1e-15, atol=0)
        assert fast[1][2] == pytest.approx(20.0 * (0.02 - offset), rel=1e-12)  # r (q_max − q)


def test_a_binding_limit_is_held_by_the_qp_and_the_frame_task_still_met(panda: ftnn.Robot) -> None:
    """Joint 3 may move ±0.02 rad: the minimum-norm resolution leaves that range, the QP moves
    the redundancy elsewhere, and the frame's path is still met to round-off."""
    model = _narrowed(panda, 2, 0.02)
    keys = dict(radius=0.05, period=2.0, frame="panda_hand_tcp")
    with pytest.raises(TaskSpaceError, match="panda_joint3"):  # no limits in the QP: refused
        task_reference("circle", model, panda.home(), 2.5, panda.joint_names,
                       ik=IKSettings(limits=False), **keys)
    ref = task_reference("circle", model, panda.home(), 2.5, panda.joint_names, **keys)
    lo, hi = joint_limits(model)
    q, v, a = ref.sample(np.linspace(0, 2.5, 10001))  # between the samples too
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    assert np.all(np.abs(v) <= model.velocityLimit * (1 + 1e-9))
    assert q[:, 2].max() - q[:, 2].min() > 0.01  # joint 3 did use its range
    kin = _Kinematics(model, frame_id(model, "panda_hand_tcp"), slice(0, 6))
    knots = ref.joint.times[::20]
    qs, vs, as_ = ref.sample(knots)
    x = ref.target.sample(knots)
    for k in range(knots.size):
        qc = panda.configuration(qs[k])
        J = kin.jacobian(qc)
        assert np.abs(kin.pose(qc)[0] - x.p[k]).max() < 1e-10
        assert np.abs(J @ vs[k] - np.r_[x.v[k], x.w[k]]).max() < 1e-10
        assert np.abs(J @ as_[k] + kin.drift(qc, vs[k]) - np.r_[x.a[k], x.dw[k]]).max() < 1e-9


def test_velocities_and_accelerations_are_the_rates_of_the_samples(panda: ftnn.Robot) -> None:
    """q̇ and q̈ at the samples are the time derivatives of q and q̇ (central differences agree
    to O(h²)), also in the null space, where the posture moves the redundant joint."""
    start = panda.home() + np.array([0, 0, 0, 0, 0, 0, 0.4])  # another posture than home
    ref = task_reference("circle", panda.model, start, 1.5, panda.joint_names, radius=0.05,
                         period=2.0, ik=IKSettings(posture_gain=1.0))
    j = ref.joint
    h = float(j.times[1] - j.times[0])
    dq = (j.positions[2:] - j.positions[:-2]) / (2 * h)
    dv = (j.velocities[2:] - j.velocities[:-2]) / (2 * h)
    assert np.abs(dq - j.velocities[1:-1]).max() < 1e-5 * np.abs(j.velocities).max()
    assert np.abs(dv - j.accelerations[1:-1]).max() < 1e-3 * np.abs(j.accelerations).max()


def test_limits_that_leave_no_path_are_refused_or_with_beyond_limits_warned(
        panda: ftnn.Robot) -> None:
    model = _narrowed(panda, 3, 0.005)  # joint 4 (the elbow) nearly locked
    keys = dict(radius=0.05, period=2.0)
    with pytest.raises(TaskSpaceError) as exc:
        task_reference("circle", model, panda.home(), 1.5, panda.joint_names, **keys)
    msg = str(exc.value)
    assert "\n" not in msg
    for words in ("cannot follow the path within the joint limits at t = ", "target [",
                  "joint 'panda_joint4'", "--beyond-limits"):
        assert words in msg, msg
    with pytest.warns(BeyondLimitsWarning, match="run anyway: beyond_limits") as got:
        ref = task_reference("circle", model, panda.home(), 1.5, panda.joint_names,
                             beyond_limits=True, **keys)
    assert len(got) == 1  # said once
    q = ref.sample(ref.joint.times)[0]
    assert np.abs(q[:, 3] - panda.home()[3]).max() > 0.005  # it did leave the range
    x = ref.target.sample(ref.joint.times[-1:])
    data = model.createData()
    pin.framesForwardKinematics(model, data, panda.configuration(q[-1]))
    assert np.abs(data.oMf[frame_id(model, ref.frame)].translation - x.p[0]).max() < 1e-10


def test_beyond_limits_reaches_a_scenarios_task_reference() -> None:
    from ftnn.scenario import Scenario, build

    s = Scenario(robot="panda", controller="computed-torque", duration=0.5, beyond_limits=True,
                 reference={"type": "circle", "radius": 0.1, "period": 1.0})
    with pytest.warns(BeyondLimitsWarning):
        build(s)
