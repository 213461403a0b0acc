"""Joint limits respected (ftnn.plants.limits_check, the plants' position_limits): a reference beyond a
position or velocity limit refused before the run and run with the opt-out; a joint driven into
its limit under each plant setting, on ftnn's plant (single and batch) and on MuJoCo.

Fixture: tests/fixtures/limits_arm.urdf, a swing (revolute, ±1 rad, 2 rad/s), a slide
(prismatic, 0 to 0.2 m, 0.5 m/s) and a tilt (revolute, ±0.5 rad, 3 rad/s), axes vertical.
"""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from ftnn.cli import main
from ftnn.controllers import make_controller
from ftnn.controllers.base import StackedControllers
from ftnn.errors import (
    BeyondLimitsWarning,
    EffortLimitWarning,
    ParameterError,
    PositionLimitWarning,
    ReferenceLimitError,
    ScenarioError,
)
from ftnn.plants import PinocchioPlant
from ftnn.plants.limits_check import Bounds
from ftnn.references.trajectories import Quintic, Sinusoid
from ftnn.robot import load_robot
from ftnn.scenario import Scenario, build, run, simulate_setup
from ftnn.simulation import simulate, simulate_batch
from ftnn.simulation.external import ExternalLoop

# the arm's small effort limits are passed in the first milliseconds of most runs here: the effort
# warning has its own tests (tests/test_effort.py)
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

ARM = Path(__file__).parent / "fixtures" / "limits_arm.urdf"
DT = 1e-3
SWING, SLIDE, TILT = 0, 1, 2
UPPER = (1.0, 0.2, 0.5)


@pytest.fixture(scope="module")
def arm():
    return load_robot(str(ARM))


class Push:
    """A duck-typed controller: a constant torque (nv,), whatever the state."""

    name = "push"

    def __init__(self, tau):
        self.tau = np.asarray(tau, dtype=float)

    def reset(self):
        pass

    def plan(self, reference, duration):
        pass

    @classmethod
    def batch(cls, controllers):
        return StackedControllers(controllers)

    def compute(self, t, q, v, ref):
        return self.tau.copy()

    def diagnostics(self):
        return {}


def _first_beyond(reference, duration, test):
    """The first control instant [s] at which ``test(q, v)`` holds, by evaluate() one at a time."""
    for k in range(int(round(duration / DT)) + 1):
        q, v, _ = reference.evaluate(k * DT)
        if test(q, v):
            return k * DT
    raise AssertionError("never beyond")


def _controller(arm):
    return make_controller("computed-torque", arm.model)


# ------------------------------------------------------------------- the reference, before the run


def test_bounds_of_the_fixture_in_their_units(arm):
    b = Bounds.of_model(arm.model, arm.joint_names)
    np.testing.assert_array_equal(b.upper, UPPER)
    np.testing.assert_array_equal(b.velocity, (2.0, 0.5, 3.0))
    assert b.units == ("rad", "m", "rad") and b.names == ("swing", "slide", "tilt")


def test_a_reference_beyond_a_position_limit_is_refused_in_one_line(arm):
    goal = np.array([0.0, 0.35, 0.0])  # the slide's upper limit is 0.2 m
    ref = Quintic(start=np.array([0.0, 0.1, 0.0]), goal=goal, duration=0.6)
    plant = PinocchioPlant(arm.model)
    with pytest.raises(ReferenceLimitError) as info:
        simulate(plant, _controller(arm), ref, 1.0)
    msg = str(info.value)
    first = _first_beyond(ref, 1.0, lambda q, v: q[SLIDE] > 0.2)
    assert "\n" not in msg
    assert msg.startswith("reference leaves joint 'slide' range: 0.35 m > upper limit 0.2 m ")
    assert f"first at t = {first:.4g} s" in msg and "--beyond-limits" in msg
    assert "beyond_limits=True" in msg and "swing" not in msg and "rad" not in msg


def test_the_opt_out_runs_it_with_a_warning_and_the_plant_warns_of_the_pass(arm):
    ref = Quintic(start=np.array([0.0, 0.1, 0.0]), goal=np.array([0.0, 0.35, 0.0]), duration=0.6)
    plant = PinocchioPlant(arm.model)  # position_limits "warn": nothing stops the slide
    with pytest.warns(BeyondLimitsWarning, match=r"^reference leaves joint 'slide' range: 0\.35 m "
                      r"> upper limit 0\.2 m first at t = [0-9.]+ s \(run anyway: beyond_limits\)$"):
        with pytest.warns(PositionLimitWarning, match="'slide'"):
            result = simulate(plant, _controller(arm), ref, 1.0, beyond_limits=True)
    assert result.status == "ok" and result.q[:, SLIDE].max() > 0.3  # it did follow it


def test_a_reference_beyond_a_velocity_limit_is_refused(arm):
    # the swing at 0.3 rad · 8 rad/s = 2.4 rad/s peak, its limit 2 rad/s; within its range
    ref = Sinusoid(amplitude=np.array([0.3, 0.0, 0.0]), omega=8.0, offset=np.array([0, 0.1, 0]))
    with pytest.raises(ReferenceLimitError) as info:
        simulate(PinocchioPlant(arm.model), _controller(arm), ref, 0.5)
    first = _first_beyond(ref, 0.5, lambda q, v: abs(v[SWING]) > 2.0)
    assert str(info.value).startswith(
        f"reference exceeds joint 'swing' velocity limit: 2.4 rad/s > 2 rad/s first at "
        f"t = {first:.4g} s ")
    # the slide's in m/s, found after the swing's slower one would be (0.05 m · 20 rad/s = 1 m/s)
    ref = Sinusoid(amplitude=np.array([0.0, 0.05, 0.0]), omega=20.0, offset=np.array([0, 0.1, 0]))
    with pytest.raises(ReferenceLimitError, match=r"joint 'slide' velocity limit: 1 m/s > 0\.5 m/s"):
        simulate(PinocchioPlant(arm.model), _controller(arm), ref, 0.5)


def test_a_reference_within_the_limits_runs_without_a_word(arm):
    ref = Sinusoid(amplitude=np.array([0.5, 0.05, 0.2]), omega=3.0, offset=np.array([0, 0.1, 0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", EffortLimitWarning)  # not a limit's word: tests/test_effort.py
        assert simulate(PinocchioPlant(arm.model), _controller(arm), ref, 1.0).status == "ok"


def test_the_default_run_starts_and_stays_within_the_limits(arm):
    """The default reference and initial offset (0.1, at most a quarter of a range, and at most
    what the 0.5 s blend covers at 20 % of the velocity limit: 0.2 · 0.5 m/s · 0.5 s / 1.875 on
    the slide) on the fixture: q(0) within every range, and no limit passed, so not a word."""
    setup = build(Scenario(robot=str(ARM), duration=1.0))
    b = Bounds.of_model(arm.model)
    start = setup.plant.joint_space.coordinates(setup.q0)
    path0 = setup.reference.path.evaluate(0.0)[0]  # the default start blends into the path
    vmax = np.array(arm.model.velocityLimit)
    np.testing.assert_allclose(start - path0,
                               np.minimum([0.1, 0.05, 0.1], 0.2 * vmax * 0.5 / 1.875))
    assert start[1] - path0[1] < 0.05  # the slide's 0.5 m/s is what holds it
    assert np.all(start > b.lower) and np.all(start < b.upper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", EffortLimitWarning)  # not a limit's word: test_effort
        assert simulate_setup(setup).status == "ok"


def test_the_scenario_key_and_the_cli_flag(arm, tmp_path, capsys):
    beyond = {"type": "quintic", "goal": [0.0, 0.1, 0.8], "duration": 0.5}  # tilt ≤ 0.5 rad
    s = Scenario(robot=str(ARM), duration=1.0, reference=beyond, initial_offset=0.0)
    with pytest.raises(ReferenceLimitError, match="joint 'tilt' range: 0.8 rad > upper limit 0.5 rad"):
        run(s)
    with pytest.warns(BeyondLimitsWarning), pytest.warns(PositionLimitWarning, match="'tilt'"):
        assert run(s.replace(beyond_limits=True)).status == "ok"
    with pytest.raises(ScenarioError, match="beyond_limits must be true or false"):
        Scenario.from_dict({"beyond_limits": "yes"})
    args = ["run", "--robot", str(ARM), "--duration", "1", "--reference", "quintic",
            "--reference-param", "goal=[0.0, 0.1, 0.8]", "--reference-param", "duration=0.5",
            "--initial-offset", "0"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("ftnn: error: reference leaves joint 'tilt'")
    assert main([*args, "--beyond-limits", "--position-limits", "stop"]) == 0
    err = capsys.readouterr().err
    assert "ftnn: warning: reference leaves joint 'tilt'" in err
    assert "passed their position limits" not in err  # the stop held it: nothing passed


def test_simulate_batch_checks_the_reference_once(arm):
    ref = Quintic(start=np.array([0.0, 0.1, 0.0]), goal=np.array([0.0, -0.1, 0.0]), duration=0.3)
    plants = [PinocchioPlant(arm.model, position_limits="stop") for _ in range(2)]
    controllers = [_controller(arm) for _ in range(2)]
    with pytest.raises(ReferenceLimitError, match="joint 'slide' range: -0.1 m < lower limit 0 m"):
        simulate_batch(plants, controllers, ref, 0.5)
    with pytest.warns(BeyondLimitsWarning) as record:
        traces = simulate_batch(plants, controllers, ref, 0.5, beyond_limits=True)
    assert sum(issubclass(w.category, BeyondLimitsWarning) for w in record) == 1
    assert all(t.status == "ok" for t in traces)
    # the stop held both runs at 0 m while the reference went on to -0.1 m
    assert all(np.isclose(t.error[-1, SLIDE], 0.1, atol=1e-9) for t in traces)


def test_lockstep_runs_that_pass_a_limit_are_listed_in_one_line(arm):
    """simulate_batch logs no positions: the warning reads them as reference + error."""
    ref = Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.15, 0.0]))
    plants = [PinocchioPlant(arm.model) for _ in range(3)]
    pushes = [Push([0.0, f, 0.0]) for f in (20.0, 0.0, 10.0)]  # the middle run stays put
    with pytest.warns(PositionLimitWarning) as record:
        traces = simulate_batch(plants, pushes, ref, 0.5)
    assert len(record) == 1
    singles = []
    for p, c in zip(plants, pushes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PositionLimitWarning)
            singles.append(simulate(p, c, ref, 0.5))
    over = [r.q[:, SLIDE] - 0.2 for r in singles]
    first = min(r.t[np.flatnonzero(o > 0)[0]] for r, o in zip(singles, over) if (o > 0).any())
    np.testing.assert_allclose(traces[0].error[:, SLIDE], singles[0].error[:, SLIDE], atol=1e-12)
    assert str(record[0].message).startswith(
        f"under push, 2 of 3 lockstep runs passed joint position limits (the plant does not stop "
        f"them): 'slide' up to {max(o.max() for o in over):.3g} m beyond its upper limit 0.2 m "
        f"(first at t = {first:.4g} s, in 2 runs);")


def test_external_loop_checks_the_reference_too(arm):
    ref = Quintic(start=np.zeros(3), goal=np.array([1.5, 0.1, 0.0]), duration=1.0)
    controller = make_controller("pd-gravity", arm.model)
    with pytest.raises(ReferenceLimitError, match="joint 'swing' range: 1.5 rad > upper limit 1 rad"):
        ExternalLoop(controller, ref, 2.0)
    with pytest.warns(BeyondLimitsWarning):
        ExternalLoop(controller, ref, 2.0, beyond_limits=True)


# ------------------------------------------------------------------- the start, before the run


def _within():
    return Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.1, 0.0]))


def test_a_start_beyond_a_position_limit_is_refused_like_a_reference(arm):
    plant = PinocchioPlant(arm.model)
    with pytest.raises(ReferenceLimitError) as info:
        simulate(plant, _controller(arm), _within(), 0.2, q0=np.array([0.0, 0.25, 0.0]))
    assert str(info.value) == (
        "the start leaves joint 'slide' range: 0.25 m > upper limit 0.2 m at t = 0 (the initial "
        "state) (pass --beyond-limits / beyond_limits=True to run it anyway)")
    with pytest.raises(ReferenceLimitError, match=r"^the start leaves joint 'swing' range: 1\.2 "
                       r"rad > upper limit 1 rad at t = 0 \(the initial state\); also joint "
                       r"'tilt' \("):  # the first joint named, the others listed
        simulate(plant, _controller(arm), _within(), 0.2, q0=np.array([1.2, 0.1, -0.7]))
    with pytest.warns(BeyondLimitsWarning, match=r"^the start leaves joint 'slide' range: 0\.25 m "
                      r"> upper limit 0\.2 m at t = 0 \(the initial state\) \(run anyway: "
                      r"beyond_limits\)$"), pytest.warns(PositionLimitWarning, match="'slide'"):
        result = simulate(plant, _controller(arm), _within(), 0.2, q0=np.array([0.0, 0.25, 0.0]),
                          beyond_limits=True)
    assert result.q[0, SLIDE] == 0.25  # it did start there


def test_a_start_beyond_a_velocity_limit_is_refused(arm):
    with pytest.raises(ReferenceLimitError, match=r"^the start exceeds joint 'slide' velocity "
                       r"limit: 0\.8 m/s > 0\.5 m/s at t = 0 \(the initial state\) \(pass"):
        simulate(PinocchioPlant(arm.model), _controller(arm), _within(), 0.2,
                 v0=np.array([0.0, -0.8, 0.0]))


def test_simulate_batch_names_the_run_that_starts_beyond(arm):
    plants = [PinocchioPlant(arm.model) for _ in range(3)]
    controllers = [_controller(arm) for _ in range(3)]
    q0 = np.array([[0.0, 0.1, 0.0], [0.0, 0.1, 0.0], [0.0, 0.1, 0.6]])
    with pytest.raises(ReferenceLimitError, match=r"^the start leaves joint 'tilt' range: 0\.6 rad "
                       r"> upper limit 0\.5 rad at t = 0 \(the initial state of run 2\) \("):
        simulate_batch(plants, controllers, _within(), 0.2, q0=q0)
    with pytest.warns(BeyondLimitsWarning, match="of run 2"), pytest.warns(PositionLimitWarning):
        traces = simulate_batch(plants, controllers, _within(), 0.2, q0=q0, beyond_limits=True)
    assert len(traces) == 3


def test_external_loop_checks_its_first_measured_state(arm):
    controller = make_controller("pd-gravity", arm.model)
    loop = ExternalLoop(controller, _within(), 1.0)
    with pytest.raises(ReferenceLimitError, match=r"^the start leaves joint 'swing' range: 1\.3 rad "
                       r"> upper limit 1 rad at t = 0 \(the initial state\)"):
        loop.torque(0.0, np.array([1.3, 0.1, 0.0]), np.zeros(3))
    loop.reset()
    loop.torque(0.0, np.array([0.0, 0.1, 0.0]), np.zeros(3))  # within: no word
    loop.torque(DT, np.array([1.3, 0.1, 0.0]), np.zeros(3))  # mid-run: the plant's to report
    loop = ExternalLoop(controller, _within(), 1.0, beyond_limits=True)
    with pytest.warns(BeyondLimitsWarning, match="'swing' range: 1.3 rad"):
        loop.torque(0.0, np.array([1.3, 0.1, 0.0]), np.zeros(3))


def test_a_blend_from_a_start_beyond_names_the_start_not_the_reference():
    """A user reference is blended in from the start (0.5 s): the start is named, not the
    blend that begins there."""
    wp = {"type": "waypoints", "times": [0.0, 1.0], "positions": [[0.0, 0.1, 0.0], [0.2, 0.1, 0.0]]}
    s = Scenario(robot=str(ARM), duration=0.1, reference=wp, initial_offset=0.5)
    assert s.blend_time() > 0
    with pytest.raises(ReferenceLimitError, match=r"^the start leaves joint 'slide' range: 0\.6 m"):
        run(s)


def test_the_cli_refuses_an_initial_offset_beyond_a_range(capsys):
    args = ["run", "--robot", str(ARM), "--duration", "0.1", "--controller", "pd-gravity",
            "--initial-offset", "0.5"]  # the slide (0..0.2 m) from its default 0.1 m to 0.6 m
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("ftnn: error: the start leaves joint 'slide' range: 0.6 m > upper "
                          "limit 0.2 m at t = 0 (the initial state)")
    assert main([*args, "--beyond-limits"]) == 0
    err = capsys.readouterr().err
    assert "ftnn: warning: the start leaves joint 'slide' range: 0.6 m" in err
    assert "(run anyway: beyond_limits)" in err


# ------------------------------------------------------------------- the plant at a limit


def _push_slide(plant, steps=600, force=20.0):
    """Step the plant from the slide at 0.15 m with ``force`` [N] outwards: (q, v) per step."""
    q, v = np.array([0.0, 0.15, 0.0]), np.zeros(3)
    qs, vs = [], []
    for k in range(steps):
        q, v = plant.step(k * DT, q, v, np.array([0.0, force, 0.0]), DT)
        qs.append(q.copy())
        vs.append(v.copy())
    return np.array(qs), np.array(vs)


def test_warn_lets_the_joint_through_and_names_joint_amount_and_time(arm):
    plant = PinocchioPlant(arm.model)
    assert plant.position_limits == "warn"
    ref = Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.15, 0.0]))
    with pytest.warns(PositionLimitWarning) as record:
        result = simulate(plant, Push([0.0, 20.0, 0.0]), ref, 0.5)
    assert len(record) == 1
    msg = str(record[0].message)
    over = result.q[:, SLIDE] - 0.2
    first = result.t[np.flatnonzero(over > 0)[0]]
    assert over.max() > 0.5  # it went through: 20 N on ~2.2 kg for 0.5 s
    assert (f"'slide' {over.max():.3g} m beyond its upper limit 0.2 m (first at t = {first:.4g} s)"
            in msg), msg
    assert msg.startswith("under push, joints passed their position limits")
    assert "swing" not in msg and "tilt" not in msg and "\n" not in msg


def test_stop_holds_the_joint_on_its_limit_with_no_velocity_into_it(arm):
    plant = PinocchioPlant(arm.model, position_limits="stop")
    q, v = _push_slide(plant)
    assert q[:, SLIDE].max() <= 0.2 + 1e-15
    held = q[:, SLIDE] == 0.2
    assert held.sum() > 400  # it reached the stop early and stays on it
    assert np.all(v[held, SLIDE] <= 0.0) and np.all(v[held, SLIDE] == 0.0)
    # the other joints move on (the slide's reaction is not theirs to stop)
    assert np.all(np.isfinite(q)) and np.abs(q[-1, [SWING, TILT]]).max() < 1.0
    # released: pulled back inwards, it leaves the limit at once
    qb, vb = plant.step(0.0, q[-1], v[-1], np.array([0.0, -20.0, 0.0]), DT)
    assert qb[SLIDE] < 0.2 and vb[SLIDE] < 0.0


def test_stop_on_a_model_with_a_continuous_joint():
    """The manifold step (nq ≠ nv): the slide is q[2] and v[1]; the continuous swing is free."""
    spin = load_robot(str(ARM.with_name("limits_spin.urdf")))
    assert (spin.nq, spin.nv) == (4, 3)
    plant = PinocchioPlant(spin.model, position_limits="stop")
    q, v = spin.configuration(np.array([0.0, 0.15, 0.0])), np.zeros(3)
    tau = np.array([2.0, 20.0, 0.0])  # the swing turns on past ±1 rad: it has no range
    on = 0
    for k in range(800):
        q, v = plant.step(k * DT, q, v, tau, DT)
        assert q[2] <= 0.2 and (q[2] < 0.2 or v[1] == 0.0)
        on += q[2] == 0.2
    assert on > 500 and abs(np.arctan2(q[1], q[0])) > 0.0 and np.abs(v[0]) > 1.0


def test_stop_from_a_scenario_and_the_simulated_run(arm):
    s = Scenario(robot=str(ARM), duration=0.5, position_limits="stop", initial_offset=0.0,
                 reference={"type": "quintic", "goal": [0.0, 0.1, 0.8], "duration": 0.3},
                 beyond_limits=True)
    with pytest.warns(BeyondLimitsWarning):
        result = run(s)  # no PositionLimitWarning: pytest would raise it
    assert result.q[:, TILT].max() <= 0.5 + 1e-15 and (result.q[:, TILT] == 0.5).sum() > 100
    with pytest.raises(ScenarioError, match="position_limits must be one of"):
        Scenario.from_dict({"position_limits": "clamp"})


def test_off_neither_stops_nor_warns(arm):
    plant = PinocchioPlant(arm.model, position_limits="off")
    ref = Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.15, 0.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = simulate(plant, Push([0.0, 20.0, 0.0]), ref, 0.5)
    assert result.q[:, SLIDE].max() > 0.5
    with pytest.raises(ParameterError, match="position_limits must be one of"):
        PinocchioPlant(arm.model, position_limits="hard")


def test_the_batch_agrees_with_single_runs_under_stop(arm):
    forces = (20.0, -15.0, 5.0)  # into the upper limit, into the lower one, slowly
    plants = [PinocchioPlant(arm.model, position_limits="stop") for _ in forces]
    batch = PinocchioPlant.batch(plants)
    assert type(batch).__name__ == "PinocchioBatch"
    q = np.tile([0.0, 0.15, 0.0], (3, 1))
    v = np.zeros((3, 3))
    tau = np.array([[0.3, f, -0.2] for f in forces])
    singles = [(q[i].copy(), v[i].copy()) for i in range(3)]
    hit = np.zeros(3, dtype=bool)
    for k in range(800):
        q, v = batch.step(k * DT, q, v, tau, DT)
        for i, p in enumerate(plants):
            singles[i] = p.step(k * DT, *singles[i], tau[i], DT)
            np.testing.assert_allclose(singles[i][0], q[i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(singles[i][1], v[i], rtol=0, atol=1e-10)
        hit |= (q[:, SLIDE] == 0.2) | (q[:, SLIDE] == 0.0)
    assert hit.all()  # every run met a stop
    assert np.all(q[:, SLIDE] >= 0.0) and np.all(q[:, SLIDE] <= 0.2)
    mixed = [PinocchioPlant(arm.model, position_limits="stop"), PinocchioPlant(arm.model)]
    assert type(PinocchioPlant.batch(mixed)).__name__ != "PinocchioBatch"


# ------------------------------------------------------------------- MuJoCo: the same option


def test_mujoco_takes_the_same_option(arm):
    mujoco_plant = pytest.importorskip("ftnn.plants.mujoco")
    pytest.importorskip("mujoco")
    stop = mujoco_plant.MujocoPlant(arm.model, position_limits="stop")
    assert stop.limits and "position limits stop" in stop.describe()
    q, _ = _push_slide(stop)
    # a soft stop: past the limit by ~1 cm on the way in, then held within 1 mm of it
    assert q[:, SLIDE].max() < 0.2 + 0.015 and abs(q[-1, SLIDE] - 0.2) < 1e-3
    plant = mujoco_plant.MujocoPlant(arm.model)
    assert plant.position_limits == "warn" and not plant.limits
    ref = Sinusoid(amplitude=np.zeros(3), omega=1.0, offset=np.array([0.0, 0.15, 0.0]))
    with pytest.warns(PositionLimitWarning, match=r"'slide' [0-9.]+ m beyond its upper limit"):
        result = simulate(plant, Push([0.0, 20.0, 0.0]), ref, 0.5)
    assert result.q[:, SLIDE].max() > 0.5
    assert mujoco_plant.MujocoPlant(arm.model, limits=True).position_limits == "stop"
    with pytest.raises(ParameterError, match=re.escape("limits=True means position_limits='stop'")):
        mujoco_plant.MujocoPlant(arm.model, limits=True, position_limits="off")
