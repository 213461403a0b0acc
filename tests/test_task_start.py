"""A singular home for a task (ftnn.references.start): the nearby start chosen, said, and usable."""

from __future__ import annotations

import ast
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

import ftnn
from ftnn.errors import TaskStartWarning
from ftnn.references.start import (
    FEASIBLE_ROUNDS,
    SINGULAR_START,
    WELL_CONDITIONED,
    feasible_start,
    nearby_start,
    smallest_singular,
    start_moves,
)
from ftnn.references.task_space import TaskSpaceError, frame_id, task_reference


@pytest.mark.parametrize("arm", ["ur5", "ur10"])
def test_a_ur_arms_home_is_replaced_by_the_start_it_prints(arm: str) -> None:
    robot = ftnn.load_robot(arm)  # home: all zeros, stretched out, the wrist axes aligned
    fid = frame_id(robot.model, "tool0")
    assert smallest_singular(robot.model, fid, 6, robot.home()) < 1e-12
    with pytest.warns(TaskStartWarning) as got:
        ref = task_reference("circle", robot.model, robot.home(), 1.0, robot.joint_names,
                             radius=0.05, period=2.0)
    msg = str(got[0].message)
    assert "\n" not in msg and "tool0" in msg and "home [0.0, 0.0, 0.0" in msg
    start = ast.literal_eval(re.search(r"start=(\[[^\]]*\])", msg).group(1))
    assert np.allclose(ref.evaluate(0.0)[0], start)  # the printed start is the one used
    assert smallest_singular(robot.model, fid, 6, np.asarray(start)) >= 0.9 * WELL_CONDITIONED
    assert np.abs(np.asarray(start) - robot.home()).max() <= 2.0  # nearby: a few 0.2-0.4 rad moves
    with warnings.catch_warnings():  # passing it: no warning, the same reference
        warnings.simplefilter("error")
        again = task_reference("circle", robot.model, robot.home(), 1.0, robot.joint_names,
                               radius=0.05, period=2.0, start=start)
    assert np.array_equal(again.joint.positions, ref.joint.positions)


def test_a_given_singular_start_is_refused_with_the_suggestion() -> None:
    robot = ftnn.load_robot("ur5")
    with pytest.raises(TaskSpaceError) as exc:
        task_reference("line", robot.model, robot.home(), 1.0, offset=[0, 0, -0.05],
                       start=[0.0] * 6)
    msg = str(exc.value)
    better, sigma = nearby_start(robot.model, frame_id(robot.model, "tool0"), 6, np.zeros(6))
    assert "starts at a singularity" in msg and f"{SINGULAR_START:g}" in msg
    assert "start=[" + ", ".join(f"{x:g}" for x in better) + "]" in msg
    assert sigma >= 0.9 * WELL_CONDITIONED


def test_a_well_conditioned_home_is_kept() -> None:
    panda = ftnn.load_robot("panda")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = task_reference("line", panda.model, panda.home(), 1.0, offset=[0, 0, -0.02],
                             duration=0.5)
    assert np.array_equal(ref.evaluate(0.0)[0], panda.home())


def test_a_planar_arms_stretched_home_is_answered_in_its_plane() -> None:
    from pathlib import Path

    arm = ftnn.load_robot(str(Path(__file__).resolve().parents[1] / "robots" / "two_link_planar.urdf"))
    with pytest.warns(TaskStartWarning, match=r"start=\[") as got:
        ref = task_reference("circle", arm.model, arm.home(), 0.5, radius=0.03,
                             orientation="free")
    assert "\n" not in str(got[0].message)
    fid = frame_id(arm.model, ref.frame)
    start = ref.evaluate(0.0)[0]
    assert smallest_singular(arm.model, fid, 3, arm.home()) < SINGULAR_START
    assert smallest_singular(arm.model, fid, 3, start) > SINGULAR_START  # the elbow bent


def test_feasible_start_keeps_the_move_that_gets_furthest_until_one_solves() -> None:
    model = ftnn.load_robot("panda").model
    home = ftnn.load_robot("panda").home()
    calls: list[np.ndarray] = []

    def attempt(c: np.ndarray) -> float:  # "solved" once joint 1 has moved by 0.8 rad
        calls.append(c)
        return np.inf if c[0] >= 0.8 - 1e-12 else float(c[0])

    found = feasible_start(model, home, attempt, reached=0.0)
    assert found is not None
    assert found[0] == pytest.approx(0.8) and np.array_equal(found[1:], home[1:])  # +0.4 twice
    assert len(calls) == len(start_moves(model, home)) + 3  # round 2 stops at its first solve
    calls.clear()
    assert feasible_start(model, home, attempt, reached=1.0) is None  # no move gets further
    assert len(calls) == len(start_moves(model, home))


def test_an_infeasible_circle_names_a_start_that_solves_it() -> None:
    robot = ftnn.load_robot("panda")  # the case: 20 cm circle in 4 s, hand held down
    model, vmax = robot.model, robot.model.velocityLimit
    keys = dict(radius=0.1, period=4.0, frame="panda_hand_tcp")
    with pytest.raises(TaskSpaceError) as exc:
        task_reference("circle", model, robot.home(), 5.0, robot.joint_names, **keys)
    msg = str(exc.value)
    assert "\n" not in msg and "panda_joint4" in msg and exc.value.at == pytest.approx(1.34)
    found = re.search(r"solved from the nearby start=(\[[^\]]*\]) \(the frame starting at "
                      r"(\[[^\]]*\]) m, its joints at most ([0-9.]+) of their velocity", msg)
    assert found, msg
    start = np.asarray(ast.literal_eval(found.group(1)))
    ref = task_reference("circle", model, robot.home(), 5.0, robot.joint_names, start=start,
                         **keys)
    t = ref.joint.times
    q, v, _ = ref.sample(t)
    target = ref.target.sample(t)
    data = model.createData()
    fid = frame_id(model, "panda_hand_tcp")
    err = []
    for k in range(0, t.size, 10):
        pin.framesForwardKinematics(model, data, robot.configuration(q[k]))
        err.append(np.abs(data.oMf[fid].translation - target.p[k]).max())
    assert max(err) < 1e-10  # the whole circle, met to round-off
    assert np.allclose(target.p[0], ast.literal_eval(found.group(2)), atol=1e-4)
    assert np.max(np.abs(v) / vmax) == pytest.approx(float(found.group(3)), abs=0.006)
    assert np.max(np.abs(v) / vmax) < 1.0


def test_a_refusal_no_nearby_start_solves_says_so() -> None:
    robot = ftnn.load_robot("panda")
    with pytest.raises(TaskSpaceError) as exc:  # 3 m away: out of reach from anywhere
        task_reference("pose", robot.model, robot.home(), 1.0, position=[3.0, 0.0, 0.5])
    assert str(exc.value).endswith(f"; no start up to {FEASIBLE_ROUNDS} joint moves of 0.2 or "
                                   f"0.4 rad from this one solves it")
