"""MuJoCo as the true plant (ftnn.plants.mujoco) against ftnn's own plant: the same arm, the
same trajectories to round-off without friction, the same tracking with friction."""

import sys

import numpy as np
import pytest

from ftnn import scenario
from ftnn.errors import PlantUnavailableError
from ftnn.model.dynamics import Dynamics
from ftnn.model.friction import Friction
from ftnn.plants import PinocchioPlant
from ftnn.scenario import Scenario

mujoco = pytest.importorskip("mujoco", reason="the optional extra ftnn[mujoco] is not installed")

# The Panda's closed loops run default gains from an offset start, which pass its URDF effort
# limits in the first milliseconds on both plants alike; the report itself is tested in
# tests/test_sensors.py. Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings(
    "ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

from ftnn.plants.mujoco import MujocoPlant  # noqa: E402


def _open_loop(plant, robot, taus, q0):
    """q (N + 1, nq) under the torque sequence ``taus`` (N, nv), 1 ms steps, from q0 at rest."""
    q, v, out = q0, np.zeros(robot.nv), [q0]
    for k, tau in enumerate(taus):
        q, v = plant.step(k * 1e-3, q, v, tau, 1e-3)
        out.append(q)
    return np.array(out)


@pytest.mark.parametrize("name", ["two_link", "panda", "pendulum_continuous"])
def test_frictionless_open_loop_matches_ftnns_plant(name, two_link, panda, pendulum_continuous):
    """2 s of a torque sequence (gravity compensation along ftnn's run plus a sine, replayed
    unchanged on MuJoCo): every sample within 1e-8 rad; the continuous pendulum's (cos, sin)
    coordinates too, so the angle mapping is right."""
    robot = {"two_link": two_link, "panda": panda, "pendulum_continuous": pendulum_continuous}[name]
    native, dyn = PinocchioPlant(robot.model), Dynamics(robot.model)
    q0 = robot.configuration(robot.home() + 0.3)
    q, v, taus = q0, np.zeros(robot.nv), []
    for k in range(2000):
        taus.append(dyn.gravity(q) + np.sin(3e-3 * k + np.arange(robot.nv)))
        q, v = native.step(k * 1e-3, q, v, taus[-1], 1e-3)
    expected = _open_loop(native, robot, taus, q0)
    got = _open_loop(MujocoPlant(robot.model), robot, taus, q0)
    assert np.abs(expected - expected[0]).max() > 0.3  # it moved
    assert np.abs(got - expected).max() < 1e-8


def _closed_loop(robot, plant, **kw):
    s = Scenario(robot=robot, controller="nnftc", duration=2.0, perturb=0.1, seed=0, plant=plant,
                 **kw)
    return scenario.simulate_setup(scenario.build(s))


@pytest.mark.parametrize("robot", ["two_link_planar", "panda"])
def test_frictionless_closed_loop_matches_ftnns_plant(robot):
    """NNFTC on a perturbed nominal model, 2 s, no friction: the trajectories agree within
    1e-8 rad, and the result says which plant ran."""
    native = _closed_loop(robot, "pinocchio", friction="none")
    mj = _closed_loop(robot, "mujoco", friction="none")
    assert mj.provenance["plant"] == "mujoco" and native.provenance["plant"] == "pinocchio"
    assert np.abs(mj.q - native.q).max() < 1e-8


@pytest.mark.parametrize("robot", ["two_link_planar", "panda"])
def test_tracking_with_friction_matches_within_two_percent(robot):
    """Viscous 0.5 and Coulomb 1 N·m (frictionloss in the stiff setting) with a sine
    disturbance, physics step 0.25 ms: the closed-loop NNFTC RMS error agrees with ftnn's
    plant within 2 %. (At 1 ms the two-link arm's differ by 2.3 %: ftnn's Coulomb step is
    first order, and its RMS moves towards MuJoCo's as h shrinks, while MuJoCo's barely moves.)"""
    kw = {"friction": "explicit", "viscous": 0.5, "coulomb": 1.0, "physics_dt": 2.5e-4,
          "disturbance": {"type": "sine", "amplitude": 1.0}}
    native, mj = _closed_loop(robot, "pinocchio", **kw), _closed_loop(robot, "mujoco", **kw)

    def rms(r):
        return float(np.sqrt(np.mean(r.error ** 2)))

    assert (mj.tau_friction != 0).any()
    assert abs(rms(mj) / rms(native) - 1.0) < 0.02


def test_a_joint_driven_into_its_limit_stops_there(panda):
    """Limits on: joint 4 pushed by 20 N·m towards its upper limit (-0.0698 rad) stops within
    a few mrad of it and stays; without limits it goes through."""
    lower, upper = panda.model.lowerPositionLimit, panda.model.upperPositionLimit
    dyn = Dynamics(panda.model)
    push = np.zeros(7)
    push[3] = 20.0
    for limits in (True, False):
        plant = MujocoPlant(panda.model, limits=limits)
        q, v = panda.configuration(panda.home()), np.zeros(7)
        for k in range(1500):
            q, v = plant.step(k * 1e-3, q, v, dyn.gravity(q) + push, 1e-3)
        if limits:
            assert abs(q[3] - upper[3]) < 5e-3 and abs(v[3]) < 1e-3
            assert np.all(q >= lower - 5e-3) and np.all(q <= upper + 5e-3)
        else:
            assert q[3] > upper[3] + 0.1


def test_stiff_coulomb_setting_holds_a_joint_almost_still():
    """A vertical joint under 1.5 N·m against 2 N·m of Coulomb friction: ftnn's plant holds it
    at exactly 0; MuJoCo's stiff frictionloss creeps far less than its default setting."""
    from ftnn.robot import load_robot

    r = load_robot("panda", lock=[f"panda_joint{i}" for i in range(2, 8)])
    creep = {}
    for setting in ("stiff", "default"):
        plant = MujocoPlant(r.model, friction=Friction.create(1, coulomb=2.0), coulomb=setting)
        q, v = r.configuration(np.array([0.1])), np.zeros(1)
        for k in range(1000):
            q, v = plant.step(k * 1e-3, q, v, np.array([1.5]), 1e-3)
        creep[setting] = abs(v[0])
    assert creep["stiff"] < 0.1 * creep["default"]


def test_accelerations_satisfy_the_equation_of_motion(panda, rng):
    """M a + C v + G + f + τd = τ at random states (f: everything MuJoCo adds), and the same
    q̈ as ftnn's plant without friction."""
    from ftnn.plants.disturbances import SinusoidalDisturbance

    d = SinusoidalDisturbance(np.full(7, 0.5), 10.0)
    plant = MujocoPlant(panda.model, friction=Friction.create(7, viscous=0.3), disturbance=d)
    dyn = Dynamics(panda.model)
    n = 5
    t, v = rng.random(n), rng.standard_normal((n, 7))
    q = np.array([panda.configuration(panda.home() + 0.3 * rng.standard_normal(7)) for _ in t])
    tau = rng.standard_normal((n, 7))
    a, f, dist = plant.accelerations(t, q, v, tau)
    for i in range(n):
        lhs = dyn.inverse_dynamics(q[i], v[i], a[i]) + f[i] + dist[i]
        np.testing.assert_allclose(lhs, tau[i], atol=1e-8)
        np.testing.assert_allclose(f[i], 0.3 * v[i], atol=1e-10)
    free = MujocoPlant(panda.model).accelerations(t, q, v, tau).a
    np.testing.assert_allclose(free, PinocchioPlant(panda.model).accelerations(t, q, v, tau).a, atol=1e-8)


def test_saturation_clips_as_ftnns_plant(panda):
    limit = panda.effort_limit
    tau = np.array([100.0, -100, 10, 10, 20, -20, 5])
    np.testing.assert_array_equal(MujocoPlant(panda.model, effort_limit=limit).saturate(tau),
                                  PinocchioPlant(panda.model, effort_limit=limit).saturate(tau))


def test_missing_mujoco_names_the_extra(panda, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(PlantUnavailableError, match=r"ftnn\[mujoco\]"):
        MujocoPlant(panda.model)


def test_a_body_without_rotational_inertia_is_refused_in_one_line():
    """A repaired URDF may leave a link with mass and zero rotational inertia (iCub's hip,
    loaded with repair_inertia): Pinocchio takes it, MuJoCo raised a ValueError traceback from its
    XML compiler. The MJCF writer now refuses it naming the joint and the moments."""
    import pinocchio as pin

    from ftnn.errors import UrdfError
    from ftnn.plants.mujoco import mjcf

    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "hip")
    model.appendBodyToJoint(j, pin.Inertia(1.0, np.array([0.0, 0.0, -0.1]), np.zeros((3, 3))),
                            pin.SE3.Identity())
    model.lowerPositionLimit[:], model.upperPositionLimit[:] = -1.0, 1.0
    with pytest.raises(UrdfError, match=r"joint 'hip'.*0, 0, 0 kg·m²"):
        mjcf(model)
    model.inertias[1] = pin.Inertia(1.0, np.array([0.0, 0.0, -0.1]), np.eye(3) * 1e-3)
    mujoco.MjModel.from_xml_string(mjcf(model))  # the same body with an inertia builds
