"""A singular home for a task (ftnn.references.start): the nearby start chosen, said, and usable."""

from __future__ import annotations

import ast
import re
import warnings

import numpy as np
import pytest

import ftnn
from ftnn.errors import TaskStartWarning
from ftnn.references.start import SINGULAR_START, WELL_CONDITIONED, nearby_start, smallest_singular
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
