"""User references: waypoints, files, blended starts (joint space)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ftnn.references.blend import Blend
from ftnn.references.from_file import ReferenceFileError, from_file
from ftnn.references.trajectories import Sinusoid
from ftnn.references.waypoints import waypoints

TIMES = [0.0, 0.7, 1.5, 2.0, 3.2]
POS = [[0.0, 1.0], [0.4, 0.2], [-0.3, 0.5], [0.1, 0.1], [0.5, -0.4]]


def _jumps(ref: object, knots: np.ndarray, eps: float = 1e-7) -> tuple[float, float]:
    """Largest change of v and a across each knot over ±eps (0 for a C² path, up to O(eps))."""
    qm, vm, am = ref.sample(knots - eps)  # type: ignore[attr-defined]
    qp, vp, ap = ref.sample(knots + eps)  # type: ignore[attr-defined]
    return float(np.abs(vp - vm).max()), float(np.abs(ap - am).max())


def test_waypoints_pass_through_every_waypoint_with_continuous_v_and_a() -> None:
    ref = waypoints(TIMES, POS)
    q, v, a = ref.sample(TIMES)
    assert np.abs(q - np.array(POS)).max() <= 1e-15  # exact at the knots
    for t, p in zip(TIMES, POS):  # and so is the control loop's one-instant call
        assert np.array_equal(ref.evaluate(t)[0], p)
    t = np.linspace(-0.5, 3.7, 101)  # the one-instant call is the same path (before, after too)
    for mine, each in zip(ref.sample(t), zip(*(ref.evaluate(x) for x in t))):
        assert np.abs(mine - np.array(each)).max() < 1e-12
    assert np.abs(v[[0, -1]]).max() == 0 and np.abs(a[[0, -1]]).max() == 0  # from and to rest
    dv, da = _jumps(ref, np.array(TIMES[1:-1]))
    assert dv < 1e-5 and da < 1e-4
    # the velocity is the derivative of the position, the acceleration that of the velocity
    t = np.linspace(0.01, 3.19, 200)
    h = 1e-6
    qp, vp, _ = ref.sample(t + h)
    qm, vm, _ = ref.sample(t - h)
    _, v, a = ref.sample(t)
    assert np.abs((qp - qm) / (2 * h) - v).max() < 1e-6
    assert np.abs((vp - vm) / (2 * h) - a).max() < 1e-5


def test_waypoint_holds_stop_and_shift_the_later_times() -> None:
    ref = waypoints(TIMES, POS, holds=[0, 0.5, 0, 0, 0])
    q, v, a = ref.sample([0.7, 0.9, 1.2, 2.0])
    assert np.all(q[:3] == np.array(POS[1])) and np.all(v[:3] == 0) and np.all(a[:3] == 0)
    assert np.abs(q[3] - POS[2]).max() <= 1e-15  # 1.5 s + the 0.5 s hold


def test_waypoints_refuse_bad_input_in_one_line() -> None:
    for times, pos, word in (([0, 1, 1], POS[:3], "increase"), (TIMES, POS[:4], "shape"),
                             (TIMES, [*POS[:4], [np.nan, 0]], "finite")):
        with pytest.raises(ValueError, match=word) as exc:
            waypoints(times, pos)
        assert "\n" not in str(exc.value)


JOINTS = ("j1", "j2")


def _csv(path: Path, header: str, rows: np.ndarray) -> Path:
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(x)) for x in r) for r in rows) + "\n")
    return path


def test_file_reference_reproduces_its_samples(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.05, 0.2, 30))
    q = rng.normal(size=(30, 2))
    v = rng.normal(size=(30, 2))
    # columns in another order than the robot's joints
    ref = from_file(_csv(tmp_path / "r.csv", "j2,t,j1", np.c_[q[:, 1], t, q[:, 0]]), JOINTS)
    qs, _, _ = ref.sample(t)
    assert np.array_equal(qs, q)
    ref = from_file(_csv(tmp_path / "rv.csv", "t,j1,j2,v:j2,v:j1", np.c_[t, q, v[:, 1], v[:, 0]]),
                    JOINTS)
    qs, vs, _ = ref.sample(t)
    assert np.array_equal(qs, q) and np.array_equal(vs, v)
    np.savez(tmp_path / "r.npz", t=t, q=q[:, ::-1], joints=np.array(["j2", "j1"]))
    qs, _, _ = from_file(tmp_path / "r.npz", JOINTS).sample(t)
    assert np.array_equal(qs, q)


@pytest.mark.parametrize(("header", "rows", "word"), [
    ("t,j1,j2", [[0, 0, 0], [0.2, 1, 1], [0.1, 0, 0]], "increase strictly"),
    ("t,j1,jx", [[0, 0, 0], [1, 1, 1]], "unknown joint column 'jx'"),
    ("t,j1", [[0, 0], [1, 1]], r"missing joint column\(s\) \['j2'\]"),
    ("t,j1,j2", [[0, 0, 0], [1, float("nan"), 1]], "j1 is nan at t = 1 s"),
    ("t,j1,j2,v:j1", [[0, 0, 0, 0], [1, 1, 1, 1]], "v: columns for some joints only"),
])
def test_bad_reference_files_are_refused_in_one_line(tmp_path: Path, header: str,
                                                     rows: list[list[float]], word: str) -> None:
    with pytest.raises(ReferenceFileError, match=word) as exc:
        from_file(_csv(tmp_path / "bad.csv", header, np.array(rows, float)), JOINTS)
    assert "\n" not in str(exc.value) and "bad.csv" in str(exc.value)


def test_blended_start_has_zero_error_and_rate_at_t0_and_joins_the_path() -> None:
    path = Sinusoid(amplitude=[0.3, 0.2], omega=3.0, offset=[0.1, -0.2])
    q0, v0 = np.array([0.25, 0.05]), np.zeros(2)
    ref = Blend(path=path, q0=q0, v0=v0, duration=0.5)
    q, v, _ = ref.evaluate(0.0)
    assert np.array_equal(q, q0) and np.array_equal(v, v0)
    t = np.linspace(0.5, 2.0, 7)
    for mine, theirs in zip(ref.sample(t), path.sample(t)):
        assert np.abs(mine - theirs).max() < 1e-15
    dv, da = _jumps(ref, np.array([0.5]))
    assert dv < 1e-5 and da < 1e-4


def test_scenario_waypoints_and_file_from_toml_start_on_their_path(tmp_path: Path) -> None:
    from ftnn.scenario import Scenario, build

    robot_nv = 2
    (tmp_path / "ref.csv").write_text("t,joint2,joint1\n0,0,0\n0.5,0.2,0.1\n1.0,0.3,-0.2\n")
    toml = tmp_path / "s.toml"
    cases = (('type = "waypoints"\ntimes = [0, 0.5, 1.0]\npositions = [[0, 0], [0.1, 0.2], '
              '[-0.2, 0.3]]\nholds = [0, 0.2, 0]', [0.0, 0.5, 0.7, 1.2]),
             (f'type = "file"\npath = "{tmp_path / "ref.csv"}"', [0.0, 0.5, 0.5, 1.0]))
    for table, times in cases:
        toml.write_text(f'robot = "{TWO_LINK}"\nduration = 1.5\n[reference]\n{table}\n')
        setup = build(Scenario.from_toml(toml))
        assert setup.reference.nv == robot_nv
        q, v, _ = setup.reference.sample(times)
        assert np.abs(q - [[0, 0], [0.1, 0.2], [0.1, 0.2], [-0.2, 0.3]]).max() < 1e-15
        # the user references start on their path at rest: no offset, no blend
        assert np.array_equal(setup.robot.coordinates(setup.q0), q[0])
        assert np.array_equal(setup.v0, v[0])


def test_demonstration_references_blend_in_from_the_offset_start_and_blend_0_keeps_the_step(
        ) -> None:
    """By default the robot starts 0.1 rad off the demonstration path at rest and the reference
    blends from there into its path (no step: zero error and error rate at t = 0); blend = 0 is
    the step study from that known error."""
    from ftnn.references import Blend
    from ftnn.scenario import Scenario, build, simulate_setup

    s = Scenario(robot=TWO_LINK, controller="pd-gravity", duration=1.0)
    setup = build(s)
    assert isinstance(setup.reference, Blend) and setup.reference.duration == 0.5
    path0 = setup.reference.path.evaluate(0.0)[0]
    assert np.allclose(setup.robot.coordinates(setup.q0) - path0, 0.1)  # the known offset
    q, v, _ = setup.reference.evaluate(0.0)
    assert np.allclose(setup.robot.coordinates(setup.q0), q, atol=1e-15)
    assert np.array_equal(v, setup.v0)
    result = simulate_setup(setup)
    assert np.abs(result.error[0]).max() < 1e-15 and np.abs(result.error_rate[0]).max() == 0
    step = build(s.replace(blend=0.0))  # the same start, met by the path itself
    assert not isinstance(step.reference, Blend)
    assert np.allclose(step.robot.coordinates(step.q0) - step.reference.evaluate(0.0)[0], 0.1)


TWO_LINK = str(Path(__file__).resolve().parents[1] / "robots" / "two_link_planar.urdf")


def test_the_default_reference_is_one_the_actuators_can_carry() -> None:
    """Issue 30: where the default sinusoid's own torque (with the plant's friction) passes 60 %
    of an effort limit, the amplitude shrinks, then the centre moves towards the nearest posture
    where gravity takes at most 40 % of each limit while the inertia stays within 4× of
    mid-range's; the note says so. The TALOS arm, held out at mid-range (0.97× on its second
    joint from gravity alone), fits once lowered (0.99× of a limit before this search)."""
    import re
    import warnings

    from ftnn.errors import FixedBaseWarning
    from ftnn.model.friction import Friction
    from ftnn.references import demonstration as demo
    from ftnn.references.trajectories import default_reference
    from ftnn.robot import load_robot

    panda = load_robot("panda")
    base = default_reference(panda.home(), panda.joint_range(), panda.model.velocityLimit)
    amp, centre, note, weight = demo.performable_sinusoid(panda, base.amplitude, np.pi)
    assert note == weight == "" and np.array_equal(amp, base.amplitude) and np.array_equal(centre,
                                                                                 panda.home())
    assert demo.feedforward_ratio(panda, amp, np.pi, centre).max() <= demo.EFFORT_SHARE
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FixedBaseWarning)  # its wheels
        tiago = load_robot("tiago")
    friction = Friction.from_model(tiago.model)
    base = default_reference(tiago.home(), tiago.joint_range(), tiago.model.velocityLimit)
    assert demo.feedforward_ratio(tiago, base.amplitude, np.pi, tiago.home(),
                                  friction).max() > demo.EFFORT_SHARE  # as the rule gives it
    amp, centre, note, _ = demo.performable_sinusoid(tiago, base.amplitude, np.pi, friction)
    ratio = demo.feedforward_ratio(tiago, amp, np.pi, centre, friction).max()
    assert ratio <= demo.EFFORT_SHARE and f"(its peak: {ratio:.0%}" in note
    assert "amplitude × 0.25" in note  # not × 0.1: its head needs the least-load posture
    assert not np.array_equal(centre, tiago.home()) and demo.inertia_close(tiago, tiago.home(),
                                                                           centre)
    lo, hi = tiago.joint_limits()
    assert np.all(centre - amp >= lo) and np.all(centre + amp <= hi)  # inside every range
    arm = load_robot("talos_arm")  # holds itself out at mid-range
    base = default_reference(arm.home(), arm.joint_range(), arm.model.velocityLimit)
    friction = Friction.from_model(arm.model)
    assert np.abs(demo.gravity_ratio(arm, arm.home())).max() > 0.95
    amp, centre, note, weight = demo.performable_sinusoid(arm, base.amplitude, np.pi, friction)
    said = float(re.search(r"\(its peak: ([0-9]+)%", note).group(1)) / 100
    assert said == pytest.approx(demo.feedforward_ratio(arm, amp, np.pi, centre, friction).max(),
                                 abs=5e-3)
    assert said <= demo.EFFORT_SHARE and weight == "" and "arm_left_2_joint -0.69" in note
    assert np.abs(demo.gravity_ratio(arm, centre)).max() <= demo.GRAVITY_SHARE + 1e-9
    assert np.all(amp >= 0.25 * base.amplitude - 1e-15)  # still a motion of every joint
