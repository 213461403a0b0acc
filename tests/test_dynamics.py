import numpy as np
import pinocchio as pin
import pytest

from ftnn.model.dynamics import Dynamics


@pytest.fixture(params=["panda", "ur5", "two_link_planar", "double_pendulum_continuous"])
def robot(request):
    from ftnn.robot import load_robot

    return load_robot(request.param)


def random_state(robot, rng):
    q = robot.configuration(robot.home() + rng.uniform(-0.5, 0.5, robot.nv))
    return q, rng.normal(size=robot.nv), rng.normal(size=robot.nv)


def test_mass_matrix_symmetric_positive_definite(robot, rng):
    dyn = Dynamics(robot.model)
    for _ in range(10):
        q, _, _ = random_state(robot, rng)
        M = dyn.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0
        np.testing.assert_allclose(dyn.mass_matrix_inverse(q) @ M, np.eye(robot.nv), atol=1e-9)


def test_aba_inverts_rnea(robot, rng):
    dyn = Dynamics(robot.model)
    for _ in range(10):
        q, v, a = random_state(robot, rng)
        tau = dyn.inverse_dynamics(q, v, a)
        np.testing.assert_allclose(dyn.forward_dynamics(q, v, tau), a, atol=1e-9)


def test_coriolis_gravity_match_rnea(robot, rng):
    dyn = Dynamics(robot.model)
    q, v, a = random_state(robot, rng)
    np.testing.assert_allclose(
        dyn.coriolis_matrix(q, v) @ v + dyn.gravity(q), dyn.nonlinear_effects(q, v), atol=1e-10
    )
    np.testing.assert_allclose(
        dyn.mass_matrix(q) @ a + dyn.nonlinear_effects(q, v), dyn.inverse_dynamics(q, v, a),
        atol=1e-10,
    )
    np.testing.assert_allclose(dyn.regressor(q, v, a) @ dyn.parameters(),
                               dyn.inverse_dynamics(q, v, a), atol=1e-9)


def test_mdot_minus_2c_skew_symmetric(robot, rng):
    dyn = Dynamics(robot.model)
    q, v, _ = random_state(robot, rng)
    h = 1e-6
    mdot = (dyn.mass_matrix(pin.integrate(robot.model, q, h * v))
            - dyn.mass_matrix(pin.integrate(robot.model, q, -h * v))) / (2 * h)
    n = mdot - 2 * dyn.coriolis_matrix(q, v)
    np.testing.assert_allclose(n, -n.T, atol=1e-6)


def test_returned_arrays_are_fresh_not_views_of_data(panda):
    """mass_matrix and nonlinear_effects return Pinocchio's result without copying it again:
    safe only because Pinocchio returns a fresh array; pinned here."""
    from ftnn.model.dynamics import Dynamics

    dyn = Dynamics(panda.model)
    q, v = panda.configuration(panda.home() + 0.1), np.full(panda.nv, 0.2)
    m1, h1 = dyn.mass_matrix(q), dyn.nonlinear_effects(q, v)
    m_ref, h_ref = m1.copy(), h1.copy()
    m1[:] = 0.0
    h1[:] = 0.0
    np.testing.assert_array_equal(dyn.mass_matrix(q), m_ref)
    np.testing.assert_array_equal(dyn.nonlinear_effects(q, v), h_ref)
    assert not np.shares_memory(dyn.mass_matrix(q), dyn.data.M)
    np.testing.assert_array_equal(dyn.mass_matrix(q), dyn.mass_matrix(q).T)  # symmetric
    minv = dyn.mass_matrix_inverse(q)
    np.testing.assert_array_equal(minv, minv.T)
    np.testing.assert_allclose(minv @ dyn.mass_matrix(q), np.eye(panda.nv), atol=1e-9)
    # ABA's result, which Plant.step keeps across its four stages without copying
    a1 = pin.aba(panda.model, dyn.data, q, v, np.ones(panda.nv))
    kept = a1.copy()
    pin.aba(panda.model, dyn.data, q, -v, -np.ones(panda.nv))
    np.testing.assert_array_equal(a1, kept)
