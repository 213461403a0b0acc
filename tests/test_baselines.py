"""Issue 14: every controller, tuned by the one rule, tracks every serial arm it can be given.

The setting of the issue (pure model error): 25 % perturbed nominal inertias (seed 3), no friction,
no disturbance, the robot's default reference, 4 s at 1 kHz. No controller may diverge, and each
one's RMS error after 1 s must stay below 5e-2 rad on every joint.

The robots are computed, not listed: every example-robot-data name that ``load_robot`` accepts and
whose reduced model is one serial chain (hands, torsos and dual-arm robots are trees), without
repeats of an identical model and reference, plus the chain fixtures of tools/make_chain_urdfs.py
(a light 5-link pendulum with continuous joints, a heavy 3-link arm).
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from ftnn.analysis import metrics
from ftnn.robot import available_robots
from ftnn.robot.catalogue import distinct_arms
from ftnn.scenario import Scenario, build, simulate_setup

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

CONTROLLERS = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")
FIXTURES = Path(__file__).resolve().parent / "fixtures"
CHAINS = ("light_chain5.urdf", "heavy_chain3.urdf")
RMS_LIMIT = 5e-2  # rad, after 1 s, every joint
#: (robot, controller) cases known to fail, with the reason; none today.
KNOWN_FAILURES: dict[tuple[str, str], str] = {}


@functools.lru_cache(maxsize=1)
def serial_arms() -> tuple[str, ...]:
    """The example-robot-data names that load as one serial chain (first of identical models)."""
    return tuple(distinct_arms(serial=True))


def robots() -> list[str]:
    return [*serial_arms(), *(str(FIXTURES / name) for name in CHAINS)]


def test_the_arm_list_is_the_one_we_mean():
    arms = serial_arms()
    # Computed above; these are the arms a user would try first (issue 14), present if installed.
    for name in ("panda", "ur10", "kinova", "talos_arm", "z1", "xarm7", "double_pendulum"):
        assert name in arms or name not in available_robots()["example-robot-data"]
    for name in arms:  # no hands, no dual-arm torsos, no duplicates
        assert "hand" not in name and name not in ("baxter", "tiago_pro")
    assert not ({"panda", "panda_collision"} <= set(arms))
    assert len(arms) >= 8


def _case_id(robot: str) -> str:
    return Path(robot).stem


def _params():
    for robot in robots():
        for controller in CONTROLLERS:
            marks = []
            reason = KNOWN_FAILURES.get((_case_id(robot), controller))
            if reason:
                marks.append(pytest.mark.xfail(reason=reason, strict=False))
            yield pytest.param(robot, controller, id=f"{_case_id(robot)}-{controller}", marks=marks)


@pytest.mark.slow
@pytest.mark.parametrize(("robot", "controller"), list(_params()))
def test_default_gains_track_without_diverging(robot, controller):
    scenario = Scenario(robot=robot, controller=controller, duration=4.0, perturb=0.25, seed=3,
                        friction="none")
    setup = build(scenario)
    result = simulate_setup(setup)  # raises SimulationDiverged (with time and joint) on blow-up
    assert result.status == "ok"
    rms = metrics.summary(result, settle=1.0)["rms_error"]
    assert np.all(np.isfinite(rms))
    assert max(rms) < RMS_LIMIT, f"{controller} on {_case_id(robot)}: RMS after 1 s {rms}"


def test_the_criterion_rejects_what_issue_14_reported():
    """The test above can fail: the old defaults fail it (computed torque at Kp = 100, Kd = 20,
    i.e. ω = 10 rad/s, on the UR10; PD + gravity with ``diag M0``-scaled gains on the chain)."""
    from ftnn.controllers.tuning import nominal_inertia
    from ftnn.errors import SimulationDiverged

    soft = Scenario(robot="ur10", controller="computed-torque", duration=4.0, perturb=0.25,
                    seed=3, friction="none", controller_params={"kp": 100.0, "kd": 20.0})
    rms = metrics.summary(simulate_setup(build(soft)), settle=1.0)["rms_error"]
    assert max(rms) > 4 * RMS_LIMIT
    chain = str(FIXTURES / "light_chain5.urdf")
    probe = build(Scenario(robot=chain, controller="pd-gravity", perturb=0.25, seed=3))
    d = np.diag(nominal_inertia(probe.controller.dynamics))
    diag = Scenario(robot=chain, controller="pd-gravity", duration=0.5, perturb=0.25, seed=3,
                    friction="none", controller_params={"kp": (1e4 * d).tolist(),
                                                        "kd": (200 * d).tolist()})
    with pytest.raises(SimulationDiverged):
        simulate_setup(build(diag))
