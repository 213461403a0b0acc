"""Loading, second round of issue 20: tensors fixed to the world, the inertia message's figures,
ranges and efforts a URDF leaves out, units in ``ftnn inspect``, resolved paths."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.errors import FixedBaseWarning, UrdfError, UrdfRepairWarning
from ftnn.robot import load_robot
from ftnn.robot.repair import inertia_violation, percent
from ftnn.robot.sources import example_robot_data_urdf, resolve

pin = pytest.importorskip("pinocchio")

FIXTURES = Path(__file__).parent / "fixtures"
WORLD = FIXTURES / "loading2_world_tensor.urdf"  # base and mount carry the bad tensor
MOVING = FIXTURES / "loading2_moving_tensor.urdf"  # link1 (moved by j1) carries it
RANGES = FIXTURES / "loading2_ranges.urdf"
BAD = (-0.002, 0.008, 0.01)  # the fixtures' non-physical principal moments [kg·m²]


# ------------------------------------------------------------- item 3: tensors fixed to the world

def test_a_bad_tensor_fixed_to_the_world_loads_and_is_said():
    robot = load_robot(WORLD)
    assert robot.joint_names == ("j1", "j2")
    assert [link for link, _ in robot.report.unchecked] == ["base", "mount"]
    assert robot.report.repairs == ()
    text = robot.report.format()
    for link in ("base", "mount"):
        assert (f"not checked: link '{link}' is fixed to the world, so its tensor never enters "
                "the dynamics (rotational inertia is not positive definite") in text
    record = robot.report.as_dict()["unchecked"]
    assert [u["link"] for u in record] == ["base", "mount"]  # type: ignore[index]


def test_the_tensor_fixed_to_the_world_never_enters_the_dynamics(tmp_path):
    """The same robot with a physical base tensor has the same M(q) and gravity torques."""
    text = WORLD.read_text().replace('ixx="-0.002" iyy="0.008"', 'ixx="0.009" iyy="0.008"')
    fixed = tmp_path / "good_base.urdf"
    fixed.write_text(text)
    a, b = load_robot(WORLD), load_robot(fixed)
    assert b.report.unchecked == ()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-2, 2, a.nv)
        v = rng.normal(size=a.nv)
        da, db = a.model.createData(), b.model.createData()
        np.testing.assert_allclose(pin.crba(a.model, da, q), pin.crba(b.model, db, q), atol=1e-12)
        np.testing.assert_allclose(pin.rnea(a.model, da, q, v, 0 * v),
                                   pin.rnea(b.model, db, q, v, 0 * v), atol=1e-12)


def test_the_same_tensor_on_a_moving_link_is_still_refused():
    with pytest.raises(UrdfError, match=r"link 'link1': rotational inertia is not positive "
                                        r"definite .*--repair-inertia") as e:
        load_robot(MOVING)
    assert "base" not in str(e.value) and "not checked" not in str(e.value)


def test_strict_refuses_the_tensor_fixed_to_the_world():
    with pytest.raises(UrdfError, match=r"link 'base': rotational inertia") as e:
        load_robot(WORLD, strict=True)
    assert "link 'mount'" in str(e.value)


def test_repair_inertia_repairs_it_instead_of_leaving_it():
    with pytest.warns(UrdfRepairWarning):
        robot = load_robot(WORLD, repair_inertia=True)
    assert [r.link for r in robot.report.repairs] == ["base", "mount"]
    assert robot.report.unchecked == ()


@pytest.mark.parametrize("name, link", [("go1", "base"), ("tiago", "base_antenna_left_link")])
def test_example_robot_data_robots_refused_for_a_fixed_tensor_now_load(name, link):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FixedBaseWarning)
        robot = load_robot(name)
    assert link in [lk for lk, _ in robot.report.unchecked]
    with pytest.raises(UrdfError, match=f"link '{link}'"):
        load_robot(name, strict=True)


# ------------------------------------------------------- item 15: the negative moment's figures

def test_negative_moment_message_gives_its_share_of_the_largest_and_the_violation():
    with pytest.warns(UrdfRepairWarning):
        robot = load_robot(MOVING, repair_inertia=True)
    (repair,) = robot.report.repairs
    share = percent(-BAD[0] / BAD[2])  # 20 %: the moment against the largest one
    breach = percent(inertia_violation(BAD))  # 40 %: 0.01 - 0.008 + 0.002 over 0.01
    assert share != breach
    assert (f"has a negative principal moment {BAD[0]:g} kg·m² ({share} of the largest in size, "
            f"{BAD[2]:g} kg·m²), breaking the triangle inequality by {breach} of it") in repair.message


# ------------------------------------------ item 19 and 16: ranges and efforts a URDF leaves out

def test_zero_width_and_missing_ranges_are_no_range_and_said():
    robot = load_robot(RANGES)
    lower, upper = robot.joint_limits()
    k = [robot.joint_names.index(n) for n in ("slide", "swing")]
    assert np.all(np.isneginf(lower[k])) and np.all(np.isposinf(upper[k]))
    assert robot.report.no_range == ("slide", "swing")
    assert ("no position range in the URDF (no lower/upper, or equal ones: read as unbounded): "
            "slide, swing") in robot.report.format()


def test_zero_effort_joint_said_in_the_summary_once():
    robot = load_robot(RANGES)
    assert robot.report.zero_effort == ("pole_joint",)
    summary = robot.summary()
    assert ("4 actuated joints (slide, swing, spin, pole_joint; no effort limit in the URDF: "
            "spin, pole_joint (effort 0: maybe unactuated)); locked: none") in summary
    assert summary.count("effort") == 2  # spin has no <limit>: no effort limit, no guess
    plain = load_robot(WORLD).summary()
    assert "effort" not in plain and plain.startswith("loading2_world_tensor: 2 actuated joints "
                                                      "(j1, j2); locked: none")


def test_effort_zero_everywhere_is_no_guess_of_actuation():
    robot = load_robot("double_pendulum")
    assert robot.report.zero_effort == robot.joint_names
    effort = robot.report.describe_effort()
    assert effort == f"no effort limit in the URDF: {', '.join(robot.joint_names)}"
    assert effort in robot.summary()


def test_lock_does_not_pass_a_joint_without_limit_and_the_message_says_so(tmp_path):
    text = RANGES.read_text().replace('<limit effort="40" velocity="2"/>', "")
    path = tmp_path / "nolimit.urdf"
    path.write_text(text)
    with pytest.raises(UrdfError, match=r"joint 'swing': revolute joint without <limit> .*add "
                                        r"<limit .*--lock cannot"):
        load_robot(path, lock=["swing"])


# --------------------------------------------------------------------- item 11: inspect units

def test_inspect_gives_each_row_its_units(capsys):
    assert main(["inspect", str(RANGES)]) == 0
    out = capsys.readouterr().out
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith("  ")}
    assert "units (lower/upper, effort/friction, velocity, damping)" in rows["joint"]
    assert rows["slide"].endswith("  m, N, m/s, N·s/m")
    assert rows["swing"].endswith("  rad, N·m, rad/s, N·m·s/rad")


def test_inspect_json_has_units_per_joint(capsys):
    assert main(["inspect", str(RANGES), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    units = out["units"]
    assert units["lower"] == units["upper"] == ["m", "rad", "rad", "rad"]
    assert units["effort"] == units["friction"] == ["N", "N·m", "N·m", "N·m"]
    assert units["velocity"] == ["m/s", "rad/s", "rad/s", "rad/s"]
    assert units["damping"] == ["N·s/m", "N·m·s/rad", "N·m·s/rad", "N·m·s/rad"]
    assert out["zero_effort"] == ["pole_joint"] and out["no_range"] == ["slide", "swing"]
    assert out["no_effort_limit"] == ["spin", "pole_joint"]


# ------------------------------------------------------------ item 18: resolved robot paths

def test_example_robot_data_paths_are_resolved():
    path = example_robot_data_urdf("panda")
    assert ".." not in path.parts and path == path.resolve() and path.is_file()
    assert resolve("panda")[1] == path
    with pytest.raises(UrdfError) as e:
        load_robot("panda", lock=["panda_joint9"])
    assert not re.search(r"[/\\]\.\.[/\\]", str(e.value))
