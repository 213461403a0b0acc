"""What ftnn says, said one way: warnings from Python point at the caller's line, every file
written is named as ``ftnn: wrote PATH`` on stderr.

Fixture: tests/fixtures/limits_arm.urdf (a swing ±1 rad, a slide 0–0.2 m with effort 80 N, a
tilt ±0.5 rad), pushed by a constant torque past the slide's effort and position limits.
"""

import inspect
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_limits import Push  # the constant-torque controller of the limit tests

from ftnn.cli import main
from ftnn.errors import EffortLimitWarning, PositionLimitWarning
from ftnn.plants import PinocchioPlant
from ftnn.references.trajectories import Sinusoid
from ftnn.robot import load_robot
from ftnn.simulation import simulate, simulate_batch

ARM = str(Path(__file__).parent / "fixtures" / "limits_arm.urdf")


def _ours(caught):
    return [w for w in caught if issubclass(w.category, (EffortLimitWarning, PositionLimitWarning))]


@pytest.mark.parametrize("batch", [False, True], ids=["simulate", "simulate_batch"])
def test_limit_warnings_point_at_the_line_that_called_simulate(batch):
    robot = load_robot(ARM)
    ref = Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.1, 0.0]))
    push = [0.0, 100.0, 0.0]  # 100 N on the slide: beyond its 80 N, and past its 0.2 m
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if batch:
            line = inspect.currentframe().f_lineno + 1
            simulate_batch([PinocchioPlant(robot.model)] * 2, [Push(push), Push(push)], ref, 0.3)
        else:
            line = inspect.currentframe().f_lineno + 1
            simulate(PinocchioPlant(robot.model), Push(push), ref, 0.3)
    ours = _ours(caught)
    assert {w.category for w in ours} == {EffortLimitWarning, PositionLimitWarning}
    assert [(w.filename, w.lineno) for w in ours] == [(__file__, line)] * len(ours)


def test_compare_names_what_it_wrote_on_stderr_as_every_command_does(tmp_path, capsys):
    md = tmp_path / "cmp.md"
    argv = ["compare", "--robot", "two_link_planar", "--duration", "0.05", "--controllers",
            "pd-gravity"]
    assert main([*argv, "--out", str(md)]) == 0
    cap = capsys.readouterr()
    assert "wrote" not in cap.out and f"ftnn: wrote {md}" in cap.err.splitlines()
    assert md.read_text() == cap.out
    assert main([*argv, "--out", str(tmp_path / "dir")]) == 0
    cap = capsys.readouterr()
    assert "wrote" not in cap.out
    assert f"ftnn: wrote {tmp_path / 'dir' / 'summary.md'}" in cap.err.splitlines()
    assert all(line.startswith("ftnn: ") for line in cap.err.splitlines() if "wrote" in line)
