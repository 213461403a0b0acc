"""A controller in a user's own loop (ftnn.simulation.external.ExternalLoop) against ftnn.simulate."""

import numpy as np
import pinocchio as pin
import pytest

from ftnn.controllers import make_controller
from ftnn.errors import ParameterError
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant as Plant
from ftnn.references.trajectories import Sinusoid
from ftnn.simulation import simulate
from ftnn.simulation.external import ExternalLoop

# closed loops from an offset start command beyond the fixtures' URDF effort limits (tested
# in test_effort.py); the warning is not what these tests are about
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")


def _hand_loop(robot, controller, reference, steps, h=1e-3):
    """The loop a user writes: angles and rates in, torque out, one plant step per period."""
    plant = Plant(robot.model)
    loop = ExternalLoop(controller, reference, duration=steps * h)
    q, v = robot.configuration(reference.evaluate(0.0)[0]), np.zeros(robot.nv)
    angles = [robot.coordinates(q)]
    for k in range(steps):
        tau = loop.torque(k * h, robot.coordinates(q), v)
        q, v = plant.step(k * h, q, v, tau, h)
        angles.append(robot.coordinates(q))
    return np.array(angles)


@pytest.mark.parametrize("name", ["panda", "pendulum_continuous"])
def test_the_hand_written_loop_is_simulate(name, panda, pendulum_continuous):
    """NNFTC on a perturbed model, 0.5 s: the hand loop (joint angles, the plan made by
    ExternalLoop) gives simulate()'s trajectory to round-off, also with continuous joints
    ((cos, sin) configurations hidden from the user)."""
    robot = {"panda": panda, "pendulum_continuous": pendulum_continuous}[name]
    reference = Sinusoid(amplitude=np.full(robot.nv, 0.3), omega=2.0, offset=robot.home())

    def controller():
        return make_controller("nnftc", perturb(robot.model, 0.2, 0), control_dt=1e-3)

    result = simulate(Plant(robot.model), controller(), reference, 0.5)
    expected = np.array([robot.coordinates(q) for q in result.q])
    got = _hand_loop(robot, controller(), reference, 500)
    assert np.abs(expected - expected[0]).max() > 0.05  # it moved
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_the_plan_is_made_from_the_reference(two_link):
    """The network box is the reference's range (as simulate plans it), not the joint limits."""
    reference = Sinusoid(amplitude=np.array([0.2, 0.4]), omega=3.0)
    planned = make_controller("nnftc", two_link.model)
    planned.plan(reference, 1.0)
    c = make_controller("nnftc", two_link.model)
    ExternalLoop(c, reference, 1.0)
    np.testing.assert_array_equal(c.input_span, planned.input_span)
    assert c.input_span[0] < 0.5  # limits would give ±π


def test_calls_off_the_tuned_period_are_refused(two_link):
    c = make_controller("nnftc", two_link.model, control_dt=1e-3)
    loop = ExternalLoop(c, Sinusoid(amplitude=np.full(2, 0.1)), 1.0)
    x = np.zeros(2)
    loop.torque(0.0, x, x)
    loop.torque(1e-3 * (1 + 1e-4), x, x)  # jitter within the tolerance
    with pytest.raises(ParameterError, match=r"tuned for a period of 0.001 s.*came 0.0019999 s"):
        loop.torque(3e-3, x, x)
    loop.reset()
    loop.torque(5.0, x, x)  # a new run may start anywhere


def test_torque_is_clipped_at_the_limits_given_once(two_link):
    c = make_controller("computed-torque", two_link.model, effort_limit=[1.0, 2.0])
    loop = ExternalLoop(c, Sinusoid(amplitude=np.full(2, 1.0)), 1.0)
    tau = loop.torque(0.0, np.array([1.0, -1.0]), np.zeros(2))  # a large error
    np.testing.assert_array_equal(np.abs(tau), [1.0, 2.0])
    assert c.unsaturated(tau) is not None  # the controller itself knows the limits


def test_a_wrong_length_is_named(two_link):
    loop = ExternalLoop(make_controller("pd-gravity", two_link.model),
                        Sinusoid(amplitude=np.full(2, 0.1)), 1.0)
    with pytest.raises(ParameterError, match="angles"):
        loop.torque(0.0, np.zeros(3), np.zeros(2))
    assert pin.neutral(two_link.model).shape == (2,)
