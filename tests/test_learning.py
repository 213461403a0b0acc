"""NNFTC with its defaults on every arm: it tracks, it beats its ablation, and the network learns w.

The scenario of issue "NNFTC whose network really learns": the nominal model perturbed by 25 %
(seed 3), the URDF's own ``<dynamics>`` friction in the plant, the default sinusoidal disturbance
(0.1 N·m at 10 rad/s), the default reference, 4 s, every controller with its defaults.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftnn.analysis import metrics
from ftnn.robot.catalogue import distinct_arms
from ftnn.scenario import Scenario, run

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

FIXTURES = Path(__file__).parent / "fixtures"
SCENARIO = dict(perturb=0.25, seed=3, friction="urdf", disturbance={"type": "sine"})


#: Every controllable example-robot-data arm (one name per distinct model), and a fixture of ours.
ROBOTS = [*distinct_arms(), str(FIXTURES / "scara_friction.urdf")]


def worst_rms(robot: str, controller: str) -> tuple[np.ndarray, object]:
    res = run(Scenario(robot=robot, controller=controller, duration=4.0, **SCENARIO))
    assert res.status == "ok"
    return metrics.rms_error(res, 1.0), res


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS, ids=lambda r: Path(r).stem)
def test_defaults_track_on_every_arm_and_beat_the_ablation(robot):
    rms_nn, res = worst_rms(robot, "nnftc")
    assert np.all(rms_nn < 1e-2), dict(zip(res.joint_names, rms_nn))
    rms_ftc, _ = worst_rms(robot, "ftc")
    rms_ct, _ = worst_rms(robot, "computed-torque")
    assert rms_nn.max() <= rms_ftc.max(), (rms_nn.max(), rms_ftc.max())
    assert rms_nn.max() <= rms_ct.max(), (rms_nn.max(), rms_ct.max())


def test_the_arms_include_the_ones_users_meet_first():
    for name in ("panda", "ur10", "kinova", "talos_arm", "z1", "xarm7", "double_pendulum"):
        assert name in ROBOTS


@pytest.mark.slow
def test_panda_network_estimates_the_lumped_uncertainty():
    """Over the last 2 s of 6 s on the Panda, the network leaves at most 40 % of w."""
    res = run(Scenario(robot="panda", controller="nnftc", duration=6.0, **SCENARIO))
    per_joint, total = metrics.network_residual(res, last=2.0)
    assert total <= 0.4, per_joint  # measured 0.26
    assert np.all(per_joint < 0.6), per_joint
    # ... and it is the network: with Γ → 0 (no learning) the same residual is w itself
    frozen = run(Scenario(robot="panda", controller="nnftc", duration=6.0,
                          controller_params={"gamma": 1e-9}, **SCENARIO))
    assert metrics.network_residual(frozen)[1] == pytest.approx(1.0, abs=1e-3)


def test_network_residual_by_hand():
    """RMS(w − ŵ)/RMS(w) over the last window, per joint and over all joints."""

    class Result:
        steps = 4
        duration = 4.0
        t = np.arange(5.0)
        diagnostics = {"w": np.array([[1.0, 2.0]] * 5), "w_hat": np.array([[0.5, 2.0]] * 5)}

    per_joint, total = metrics.network_residual(Result(), last=2.0)  # samples t = 2, 3, 4
    np.testing.assert_allclose(per_joint, [0.5, 0.0])
    assert total == pytest.approx(np.sqrt(0.125 / 2.5))  # mean r² = 0.125, mean w² = 2.5
    assert metrics.network_residual(type("R", (), {"diagnostics": {}, "steps": 4})()) is None
    # joint 1's w is round-off next to the commanded acceleration: nothing to learn, NaN
    Result.diagnostics = {"w": np.array([[1e-13, 2.0]] * 5), "w_hat": np.array([[0.1, 2.0]] * 5),
                          "a_cmd": np.array([[1.0, 1.0]] * 5)}
    per_joint, total = metrics.network_residual(Result(), last=2.0)
    assert np.isnan(per_joint[0]) and per_joint[1] == 0.0 and total == pytest.approx(0.05)


def test_exact_model_reports_nothing_to_learn(capsys):
    """ur5 at perturb 0 without friction or disturbance: w is round-off; the line says so."""
    from ftnn.cli import main

    assert main(["run", "--robot", "ur5", "--controller", "nnftc", "--duration", "0.4",
                 "--friction", "none", "--perturb", "0"]) == 0
    assert "network: no uncertainty to learn" in capsys.readouterr().out


def test_scara_fixture_is_generated_by_the_committed_tool(tmp_path):
    import subprocess
    import sys

    tool = Path(__file__).parents[1] / "tools" / "make_scara_urdf.py"
    subprocess.run([sys.executable, str(tool), "--out", str(tmp_path)], check=True)
    assert (tmp_path / "scara_friction.urdf").read_text() == (
        FIXTURES / "scara_friction.urdf").read_text()


def frozen_residual(params, learn):
    """RMS(w − ŵ)/RMS(w) on the Panda over the 2 s after adaptation stops at ``learn`` s."""
    res = run(Scenario(robot="panda", controller="nnftc", duration=learn + 2.0, perturb=0.25,
                       seed=3, friction="urdf", controller_params={**params, "freeze_after": learn}))
    k = res.t > learn
    w, w_hat = res.diagnostics["w"][k], res.diagnostics["w_hat"][k]
    return float(np.sqrt(np.mean((w - w_hat) ** 2) / np.mean(w**2)))


@pytest.mark.slow
def test_the_default_network_learns_w_as_a_function_the_papers_only_integrates():
    """Held after 16 s (8 periods of the reference), the default network still estimates w over
    the next period; the paper's wide Gaussians (≈ 1 everywhere) keep only a constant."""
    assert frozen_residual({}, 16.0) < 0.3  # measured 0.19
    assert frozen_residual({"network": "paper"}, 16.0) > 0.7  # measured 0.85 (frozen at 6 s)


def test_residual_window_is_at_most_half_the_run():
    res = run(Scenario(robot="two_link_planar", controller="nnftc", duration=1.0))
    m = metrics.summary(res)
    assert m["residual_window_s"] == 0.5 == metrics.residual_window(res)
    assert metrics.residual_window(res, last=0.2) == 0.2
