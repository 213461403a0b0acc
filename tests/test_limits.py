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
import pinocchio as pin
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
from ftnn.kernels import plant as kernels
from ftnn.model.dynamics import Dynamics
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
    """The default reference and initial offset (0.1, at most a quarter of a range) on the
    fixture: q(0) within every range, and no limit passed, so not a word."""
    setup = build(Scenario(robot=str(ARM), duration=1.0))
    b = Bounds.of_model(arm.model)
    start = setup.plant.joint_space.coordinates(setup.q0)
    np.testing.assert_allclose(start - setup.reference.evaluate(0.0)[0], [0.1, 0.05, 0.1])
    assert np.all(start > b.lower) and np.all(start < b.upper)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", EffortLimitWarning)  # the 0.1 rad step asks for more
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
        assert q[2] <= 0.2 and (q[2] < 0.2 or v[1] <= 0.0)  # on the limit: not into it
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


# ------------------------------------------------------------------- the stop's impulse (energy)


def _on_limits(plant, q):
    """Velocity indices of the joints on a limit at q and their sides s (+1 upper, −1 lower)."""
    iq, iv, lower, upper = plant._stop[0].astype(int), plant._stop[1].astype(int), *plant._stop[2:]
    side = np.where(q[iq] >= upper, 1.0, np.where(q[iq] <= lower, -1.0, 0.0))
    return iv[side != 0], side[side != 0]


@pytest.mark.parametrize("name", [str(ARM), "panda", "ur5"])
def test_the_stop_never_adds_energy_over_random_coupled_states(name):
    """An impact with several joints at their limits at once: kinetic energy ½ vᵀMv does not
    grow, no joint on a limit moves into it, and the velocity change is an impulse of the
    limits' constraints, ``M Δv = −Jᵀλ``: the other joints' momenta are kept, λ ≥ 0, and λ > 0
    only where the joint ends at rest. Zeroing the joints' velocities instead gains energy in
    some of these states (the mass matrix couples the joints)."""
    robot = load_robot(name)
    plant, dynamics = PinocchioPlant(robot.model, position_limits="stop"), Dynamics(robot.model)
    iq, lower, upper = plant._stop[0].astype(int), plant._stop[2], plant._stop[3]
    rng = np.random.default_rng(30)
    impacts = gains_if_zeroed = others_moved = 0
    for _ in range(400):
        q = pin.neutral(robot.model)
        q[iq] = rng.uniform(lower, upper)
        hit = rng.random(iq.size) < 2.0 / iq.size
        beyond = 1e-3 * rng.random(iq.size)
        q[iq] = np.where(hit, np.where(rng.random(iq.size) < 0.5, upper + beyond, lower - beyond), q[iq])
        v = 2.0 * rng.standard_normal(robot.nv)
        q_after, v_after = q.copy(), v.copy()
        plant._hard_stop(q_after, v_after, plant._stop)
        index, side = _on_limits(plant, q_after)
        mass = dynamics.mass_matrix(q_after)
        energy, energy_after = 0.5 * v @ mass @ v, 0.5 * v_after @ mass @ v_after
        assert energy_after <= energy * (1 + 1e-12)
        assert np.all(side * v_after[index] <= 0.0)
        impulse = mass @ (v_after - v)  # −Jᵀλ
        free = np.setdiff1d(np.arange(robot.nv), index)
        scale = np.abs(mass @ v).max()
        np.testing.assert_allclose(impulse[free], 0.0, atol=1e-10 * scale)
        lam = -side * impulse[index]
        assert np.all(lam >= -1e-10 * scale)
        assert np.all(v_after[index][lam > 1e-10 * scale] == 0.0)
        if np.any(side * v[index] > 0):
            impacts += 1
            zeroed = v.copy()
            zeroed[index] = np.where(side * v[index] > 0, 0.0, v[index])
            gains_if_zeroed += 0.5 * zeroed @ mass @ zeroed > energy
            others_moved += np.abs(v_after - v)[free].max(initial=0.0) > 1e-3
    assert impacts > 200 and gains_if_zeroed > 5 and others_moved > 100


def test_the_stop_reduces_to_zeroing_the_joint_where_the_mass_matrix_is_diagonal(rng):
    for n in (1, 3, 6):
        lower, upper = -rng.random(n), rng.random(n)
        index = np.arange(n, dtype=float)
        stop = np.stack([index, index, lower, upper])
        for _ in range(50):
            q = rng.uniform(lower - 0.3, upper + 0.3)
            v = rng.standard_normal(n)
            minv = np.diag(rng.uniform(0.1, 10.0, n))
            qs, vs = q.copy(), v.copy()
            if kernels.hard_stop(qs, vs, stop):
                kernels.stop_impulse(minv, qs, vs, stop)
            into = ((q >= upper) & (v > 0)) | ((q <= lower) & (v < 0))
            np.testing.assert_array_equal(qs, np.clip(q, lower, upper))
            np.testing.assert_array_equal(vs, np.where(into, 0.0, v))


def test_the_stop_of_a_two_link_arm_against_a_hand_computation(two_link):
    """Joint 1 hits its upper limit: its impulse keeps joint 2's momentum ``M21 v1 + M22 v2``,
    so ``v2⁺ = v2 + (M21 / M22) v1`` and the energy falls by ``½ v1² (M11 − M12² / M22)``.
    With joint 2 on the limit that kick pushes it into, both stop: v⁺ = 0."""
    plant = PinocchioPlant(two_link.model, position_limits="stop")
    bounds = Bounds.of_model(two_link.model)
    v = np.array([1.5, -0.4])
    q, vs = np.array([bounds.upper[0] + 1e-4, 0.7]), v.copy()
    plant._hard_stop(q, vs, plant._stop)
    (m11, m12), (_, m22) = Dynamics(two_link.model).mass_matrix(q)
    assert q[0] == bounds.upper[0] and q[1] == 0.7 and abs(m12) > 1e-4
    assert vs[0] == 0.0 and vs[1] == pytest.approx(v[1] + m12 / m22 * v[0], rel=1e-12)
    energy = 0.5 * vs @ Dynamics(two_link.model).mass_matrix(q) @ vs
    energy0 = 0.5 * v @ Dynamics(two_link.model).mass_matrix(q) @ v
    assert energy - energy0 == pytest.approx(-0.5 * v[0] ** 2 * (m11 - m12 ** 2 / m22), rel=1e-9)
    for into in (True, False):  # joint 2 at rest on a limit: the kick pushes it in, or out
        q = np.array([bounds.upper[0] + 1e-4, bounds.upper[1]])
        m12 = Dynamics(two_link.model).mass_matrix(np.array([bounds.upper[0], q[1]]))[0, 1]
        if (m12 * v[0] > 0) != into:
            q[1] = bounds.lower[1]
        m = Dynamics(two_link.model).mass_matrix(np.array([bounds.upper[0], q[1]]))
        vs = np.array([v[0], 0.0])
        plant._hard_stop(q, vs, plant._stop)
        expected = [0.0, 0.0] if into else [0.0, m[0, 1] / m[1, 1] * v[0]]
        np.testing.assert_allclose(vs, expected, rtol=1e-12, atol=0)


def test_a_coasting_arm_loses_energy_at_each_impact_and_never_gains(arm):
    """No torque, no friction, vertical axes (gravity does no work): between impacts RK4 keeps
    the energy to ~1e-10 J; the stops only take it away."""
    plant, bounds = PinocchioPlant(arm.model, position_limits="stop"), Bounds.of_model(arm.model)
    dynamics = Dynamics(arm.model)
    q, v = np.array([0.0, 0.1, 0.45]), np.array([-2.0, 0.3, 3.0])
    energy = [0.5 * v @ dynamics.mass_matrix(q) @ v]
    on = 0
    for k in range(1500):
        q, v = plant.step(k * DT, q, v, np.zeros(3), DT)
        energy.append(0.5 * v @ dynamics.mass_matrix(q) @ v)
        on += bool(np.any((q == bounds.upper) | (q == bounds.lower)))
    steps = np.diff(energy)
    assert steps.max() < 1e-9 and steps.min() < -1e-3 and on > 10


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
