"""The default run on a robot whose weight is near its effort limits (issue 30, item 2).

Two URDFs written here:

- ``held_out_arm``: a shoulder and an elbow pitching about y, the arm level at mid-range (both
  ranges symmetric about 0), 2 kg upper arm (0.5 m) and 1 kg forearm. Held level, gravity asks the
  shoulder for ``9.81 (2·0.25 + 1·0.7) = 11.8 N·m`` against its 8 N·m limit (1.47×); lowered
  towards hanging it needs a third of that. Mid-range is also the *top* of the shoulder's
  ``cos q`` load, where ``∂G/∂q = 0``, so a gradient search started there does not move at all.
- ``weak_lift``: a vertical prismatic lift carrying 11 kg (108 N) on a 50 N limit, and a wrist
  about z: no posture changes what the lift carries.

The arm, lift and waist tests fail before this change: the arm's default run commanded 1.64× the
shoulder's limit with every controller (no centre was found: "no default sinusoid keeps its own
torque within 60 %"), the lift's header did not say that the robot cannot hold its own weight,
and the simple humanoid's bare run commanded 1.5× its waist's limit.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ftnn.errors import EffortLimitWarning, FixedBaseWarning
from ftnn.scenario import Scenario, build, simulate_setup

CONTROLLERS = ("nnftc", "ftc", "fidc", "computed-torque", "pd-gravity", "slotine-li")
G = 9.81


def _link(name: str, mass: float, com: str, moment: float) -> str:
    return (f'  <link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
            f'<inertia ixx="{moment}" iyy="{moment}" izz="{moment}" ixy="0" ixz="0" iyz="0"/>'
            "</inertial></link>\n")


def _joint(name: str, kind: str, parent: str, child: str, xyz: str, axis: str, lo: float,
           hi: float, effort: float, velocity: float = 2.0) -> str:
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="{velocity}"/>'
            "</joint>\n")


def _urdf(path: Path, name: str, body: str) -> Path:
    path.write_text(f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base"/>\n'
                    f"{body}</robot>\n")
    return path


@pytest.fixture
def held_out_arm(tmp_path: Path) -> Path:
    return _urdf(tmp_path / "held_out_arm.urdf", "held_out_arm",
                 _link("upper", 2.0, "0.25 0 0", 0.05) + _link("fore", 1.0, "0.2 0 0", 0.02)
                 + _joint("shoulder", "revolute", "base", "upper", "0 0 0.1", "0 1 0", -1.7, 1.7,
                          8.0)
                 + _joint("elbow", "revolute", "upper", "fore", "0.5 0 0", "0 1 0", -1.5, 1.5,
                          10.0))


@pytest.fixture
def weak_lift(tmp_path: Path) -> Path:
    return _urdf(tmp_path / "weak_lift.urdf", "weak_lift",
                 _link("carriage", 10.0, "0 0 0", 0.05) + _link("arm", 1.0, "0.2 0 0", 0.02)
                 + _joint("lift", "prismatic", "base", "carriage", "0 0 0", "0 0 1", -0.2, 0.2,
                          50.0, 0.5)
                 + _joint("wrist", "revolute", "carriage", "arm", "0 0 0", "0 0 1", -1.5, 1.5,
                          10.0))


def test_an_arm_held_out_at_mid_range_is_lowered_and_its_default_run_stays_within_limits(
        held_out_arm: Path) -> None:
    """The default demonstration is centred where gravity takes at most 40 % of each limit, the
    header says so, and every controller's command stays within the URDF limits (default
    scenario: 20 % model error, URDF friction), the run still a motion of the shoulder.
    """
    from ftnn.references import demonstration as demo

    for controller in CONTROLLERS:
        setup = build(Scenario(robot=str(held_out_arm), controller=controller, duration=2.0))
        robot = setup.robot
        if controller == CONTROLLERS[0]:
            home = robot.home()
            assert np.abs(demo.gravity_ratio(robot, home)).max() > 1.4  # as the URDF gives it
            centre = setup.reference.path.offset  # type: ignore[attr-defined]
            assert np.abs(demo.gravity_ratio(robot, centre)).max() <= demo.GRAVITY_SHARE + 1e-9
            note = setup.notes[0]
            assert "centre 100% of the way from mid-range to the nearest posture where gravity" \
                   in note and "shoulder +1.3" in note
            amplitude = setup.reference.path.amplitude  # type: ignore[attr-defined]
            assert amplitude[0] >= 0.1  # rad: a real motion of the shoulder
        result = simulate_setup(setup)
        assert result.status == "ok"
        ratio = np.abs(result.tau) / np.array(robot.effort_limit)
        assert ratio.max() <= 1.0, (controller, ratio.max(axis=0))


def test_a_robot_that_cannot_hold_its_own_weight_says_so_in_the_header(weak_lift: Path) -> None:
    """One line before the others names the joint, the gravity load and its limit; the run is
    not hidden as within the limits (its command does pass the lift's limit).
    """
    with pytest.warns(EffortLimitWarning, match="cannot hold its own weight"):  # before the run
        setup = build(Scenario(robot=str(weak_lift), duration=0.5))
    line = setup.notes[0]
    found = re.search(r"cannot hold its own weight .* asks lift for ([0-9.]+) N \(limit 50 N\)", line)
    assert found and float(found.group(1)) == pytest.approx(11.0 * G, rel=1e-3)
    with pytest.warns(EffortLimitWarning, match="lift"):  # said after the run too
        result = simulate_setup(setup)
    assert np.abs(result.tau[:, 0]).max() > 50.0


def test_a_robot_that_holds_itself_gets_no_weight_line(held_out_arm: Path) -> None:
    """The weight line is only for a joint no posture found relieves."""
    setup = build(Scenario(robot=str(held_out_arm), duration=0.2))
    assert not any("cannot hold its own weight" in n for n in setup.notes)


def test_a_waist_carrying_the_upper_body_is_spared_its_own_acceleration() -> None:
    """The simple humanoid (fixed at the pelvis): its WAIST_R carries 22.8 kg·m², so even a
    tenth of the default amplitude at 0.5 Hz, and the blend from a 0.1 rad start, ask it for more
    than 60 % / 80 % of its 30 N·m. The overloaded joints' amplitude is halved further and the
    start offset halved; the bare default run then stays within the limits (1.5× before).
    """
    with pytest.warns(FixedBaseWarning):  # its legs, held at the pelvis
        setup = build(Scenario(robot="simple_humanoid", controller="computed-torque",
                               duration=2.0))
    note, *rest = setup.notes
    assert "amplitude halved further (WAIST_R × 1/8" in note and "(its peak: 58%" in note
    assert any(n.startswith("start offset × 1/2 (the largest 0.05)") for n in rest)
    path = setup.reference.path  # type: ignore[attr-defined]
    assert np.max(np.abs(setup.reference.q0 - path.evaluate(0.0)[0])) == pytest.approx(0.05)  # type: ignore[attr-defined]
    result = simulate_setup(setup)
    assert (np.abs(result.tau) / np.array(setup.robot.effort_limit)).max() <= 1.0
