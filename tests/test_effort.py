"""Effort limits told the same way whoever runs the loop: Python (`simulate`, `simulate_batch`,
a plant made by hand or by a scenario, ftnn's plant or MuJoCo) and the command line; one line
per run listing the joints, each in its unit (N on a prismatic joint); `--saturate` naming the
joints it cannot clip.
"""

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import ftnn
from ftnn.cli.main import main
from ftnn.errors import EffortLimitWarning
from ftnn.plants.effort import effort_units, excess, model_limits, unclipped
from ftnn.scenario import Scenario, build, simulate_setup
from ftnn.simulation import simulate_batch

FIXTURES = Path(__file__).parent / "fixtures"
SCARA = str(FIXTURES / "scara_friction.urdf")  # shoulder, elbow revolute; quill prismatic; wrist
CARTPOLE = str(FIXTURES / "effort_cartpole.urdf")  # cart prismatic (30 N), pole effort 0
#: The step study at the rule's bandwidth (the default run blends in and lowers the bandwidth
#: to what the actuators deliver: docs/tuning.md), whose 0.1 rad step passes the effort limits.
STEP = {"blend": 0.0, "bandwidth": 100.0}
STEP_FLAGS = ("--blend", "0", "--bandwidth", "100")


def _scara_run(plant_of, **kw):
    """A computed-torque run on the SCARA from 0.1 off its reference (0.02 m on the quill, whose
    range is 0.15 m), far beyond its effort limits, within its position limits."""
    robot = ftnn.load_robot(SCARA)
    plant = plant_of(robot)
    controller = ftnn.make_controller("computed-torque", robot.model)
    reference = ftnn.Sinusoid(amplitude=[0.3, 0.3, 0.05, 0.3], omega=3.0, offset=robot.home())
    q0 = robot.configuration(robot.home() + np.array([0.1, 0.1, 0.02, 0.1]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = ftnn.simulate(plant, controller, reference, 0.2, q0=q0, **kw)
    return robot, result, [w for w in caught if issubclass(w.category, EffortLimitWarning)]


def _parts(line):
    """{joint: (peak, unit, limit, seconds)} of an effort warning's line; the limit is said
    in the peak's unit."""
    found = re.findall(r"(\w+) ([\d.e+]+) (N·m|N) \(limit ([\d.e+]+) (N·m|N), beyond it for "
                       r"([\d.e+]+) s\)", line)
    assert all(m[2] == m[4] for m in found), line
    return {m[0]: (float(m[1]), m[2], float(m[3]), float(m[5])) for m in found}


@pytest.mark.parametrize("plant_of", [
    lambda r: ftnn.PinocchioPlant(r.model),
    lambda r: ftnn.plants.MujocoPlant(r.model) if _has_mujoco() else pytest.skip("no mujoco"),
], ids=["pinocchio", "mujoco"])
def test_a_plant_made_by_hand_is_checked_against_its_models_urdf_limits(plant_of):
    robot, result, caught = _scara_run(plant_of)
    np.testing.assert_array_equal(result.effort_limit, robot.model.effortLimit)
    report = result.effort_excess
    assert report, "the run must pass the limits for this test to mean anything"
    assert len(caught) == 1  # one warning for the run, however many joints
    line = str(caught[0].message)
    assert line.startswith(f"computed-torque commanded beyond the URDF effort limit at "
                           f"{len(report)} joint")
    parts = _parts(line)
    assert set(parts) == {r["joint"] for r in report}
    units = dict(zip(robot.joint_names, effort_units(robot.model, robot.nv)))
    assert units["quill"] == "N" and units["shoulder"] == "N·m"
    for r in report:
        peak, unit, limit, seconds = parts[r["joint"]]
        assert unit == units[r["joint"]]
        assert peak == pytest.approx(r["peak"], rel=1e-3) and peak > limit == r["limit"]
        assert seconds == pytest.approx(r["time_beyond_s"], rel=1e-3)
    assert "--saturate" in line


def _has_mujoco():
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def test_a_clipping_plant_does_not_warn_and_the_limits_are_still_the_urdfs():
    robot, result, caught = _scara_run(
        lambda r: ftnn.PinocchioPlant(r.model, effort_limit=r.effort_limit))
    assert not caught
    np.testing.assert_array_equal(result.effort_limit, robot.model.effortLimit)
    assert result.effort_excess  # commanded beyond, applied within
    assert np.all(np.abs(result.tau_applied) <= robot.effort_limit + 1e-12)


class _NoModel(ftnn.plants.Plant):
    """A user's plant with no Pinocchio model (e.g. a wrapper around another simulator)."""

    name = "no-model"

    def __init__(self, model, effort_limit=None):
        inner = self._inner = ftnn.PinocchioPlant(model)
        self.joint_space, self.joint_names = inner.joint_space, inner.joint_names
        self.friction, self.disturbance = inner.friction, inner.disturbance
        self.effort_limit = effort_limit

    def step(self, t, q, v, tau, h):
        return self._inner.step(t, q, v, tau, h)

    def accelerations(self, t, q, v, tau):
        return self._inner.accelerations(t, q, v, tau)


def test_a_plant_without_a_model_is_checked_only_against_limits_given():
    robot, result, caught = _scara_run(lambda r: _NoModel(r.model))
    assert result.effort_limit is None and not caught and result.effort_excess == []
    assert model_limits(_NoModel(robot.model)) is None
    _, result, caught = _scara_run(lambda r: _NoModel(r.model), effort_limit=robot.effort_limit)
    assert len(caught) == 1 and result.effort_excess
    assert "N·m" in str(caught[0].message)  # without a model: every joint in N·m


def test_the_python_path_warns_the_line_the_command_line_prints(capsys):
    args = ["run", "--robot", SCARA, "--controller", "computed-torque", "--perturb", "0",
            "--duration", "0.2", *STEP_FLAGS, "--json"]
    assert main(args) == 0
    cli = [x.removeprefix("ftnn: warning: ") for x in capsys.readouterr().err.splitlines()
           if "URDF effort limit" in x]
    setup = build(Scenario(robot=SCARA, controller="computed-torque", perturb=0.0, duration=0.2,
                           **STEP))
    with pytest.warns(EffortLimitWarning) as caught:
        result = simulate_setup(setup)
    assert [str(w.message) for w in caught] == cli and len(cli) == 1
    np.testing.assert_array_equal(result.effort_limit, setup.robot.effort_limit)


def test_compare_prints_one_effort_line_per_controller_listing_its_joints(capsys):
    assert main(["compare", "--robot", SCARA, "--duration", "0.3", *STEP_FLAGS, "--controllers",
                 "nnftc,computed-torque", "--json"]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    lines = [x for x in cap.err.splitlines() if "URDF effort limit" in x]
    assert len(lines) == 2
    for line, run in zip(lines, out["controllers"]):
        assert line.startswith(f"ftnn: warning: {run['controller']} commanded beyond")
        assert set(_parts(line)) == {r["joint"] for r in run["metrics"]["effort_excess"]}


def test_simulate_batch_checks_each_run_and_says_so_in_one_line_for_the_batch():
    setups = [build(Scenario(robot=SCARA, controller="computed-torque", perturb=p, seed=1,
                             duration=0.2, **STEP)) for p in (0.0, 0.1, 0.2)]
    with pytest.warns(EffortLimitWarning) as caught:
        traces = simulate_batch([s.plant for s in setups], [s.controller for s in setups],
                                setups[0].reference, 0.2, q0=np.stack([s.q0 for s in setups]),
                                v0=np.stack([s.v0 for s in setups]))
    assert len(caught) == 1 and len(traces) == 3
    line = str(caught[0].message)
    assert line.startswith("computed-torque (in 3 of 3 lockstep runs; the worst of them per joint)")
    for trace, setup in zip(traces, setups):
        np.testing.assert_array_equal(trace.effort_limit, setup.robot.effort_limit)
        assert trace.effort_excess == excess(trace.tau, setup.robot.effort_limit, 1e-3,
                                             setup.robot.joint_names)
    parts = _parts(line)
    assert set(parts) == {r["joint"] for t in traces for r in t.effort_excess}
    for joint, (peak, unit, _, seconds) in parts.items():  # each joint's worst run
        assert peak == pytest.approx(max(r["peak"] for t in traces for r in t.effort_excess
                                         if r["joint"] == joint), rel=1e-3)
        assert seconds == pytest.approx(max(r["time_beyond_s"] for t in traces
                                            for r in t.effort_excess if r["joint"] == joint),
                                        rel=1e-3)
        assert unit == ("N" if joint == "quill" else "N·m")


def test_saturate_names_a_joint_without_an_effort_limit_once(capsys):
    assert unclipped(np.array([30.0, 0.0, np.inf]), ["cart", "pole", "x"]) == ["pole", "x"]
    args = ["compare", "--robot", CARTPOLE, "--duration", "0.2", *STEP_FLAGS, "--controllers",
            "computed-torque,pd-gravity", "--saturate", "--json"]
    assert main(args) == 0
    cap = capsys.readouterr()
    lines = [x for x in cap.err.splitlines() if "not clipped" in x]
    assert lines == ["ftnn: warning: not clipped: joint 'pole' has no effort limit in the URDF "
                     "(effort 0 or absent); saturation leaves its effort unbounded"]
    assert lines[0].removeprefix("ftnn: warning: ") in json.loads(cap.out)["warnings"]
    # what the line says is what the plant does: the cart clipped at 30 N, the pole not
    with pytest.warns(EffortLimitWarning, match="not clipped: joint 'pole' has") as caught:
        setup = build(Scenario(robot=CARTPOLE, controller="computed-torque", duration=0.2, **STEP,
                               saturate=True))  # the same line from Python
    assert len(caught) == 1
    result = simulate_setup(setup)
    applied = np.abs(result.tau_applied).max(axis=0)
    assert applied[0] == pytest.approx(30.0) and applied[1] > 0
    assert np.abs(result.tau[:, 0]).max() > 30.0  # the command did ask for more
    # without --saturate nothing is clipped, so nothing is said about clipping
    assert main(args[:-2] + ["--json"]) == 0
    assert "not clipped" not in capsys.readouterr().err


def test_saturate_on_a_robot_limited_everywhere_says_nothing_about_clipping():
    with warnings.catch_warnings():
        warnings.simplefilter("error", EffortLimitWarning)
        build(Scenario(robot=SCARA, duration=0.1, saturate=True))
