import numpy as np
import pytest

from ftnn.errors import ParameterError
from ftnn.model.dynamics import Dynamics
from ftnn.model.uncertainty import is_physical, perturb


def test_level_zero_reproduces_dynamics(panda, rng):
    nominal = perturb(panda.model, 0.0, seed=3)
    true, nom = Dynamics(panda.model), Dynamics(nominal)
    for _ in range(5):
        q = panda.configuration(panda.home() + rng.uniform(-0.5, 0.5, 7))
        v = rng.normal(size=7)
        np.testing.assert_array_equal(nom.mass_matrix(q), true.mass_matrix(q))
        np.testing.assert_array_equal(nom.coriolis_matrix(q, v) @ v, true.coriolis_matrix(q, v) @ v)
        np.testing.assert_array_equal(nom.gravity(q), true.gravity(q))


def test_perturbed_differs_and_stays_physical(panda):
    nominal = perturb(panda.model, 0.3, seed=1)
    q = panda.configuration(panda.home())
    M, M0 = Dynamics(panda.model).mass_matrix(q), Dynamics(nominal).mass_matrix(q)
    rel = np.linalg.norm(M0 - M) / np.linalg.norm(M)
    assert 0.01 < rel < 0.6
    for i in range(1, nominal.njoints):
        assert is_physical(nominal.inertias[i])
        assert nominal.inertias[i].mass != panda.model.inertias[i].mass
    assert np.linalg.eigvalsh(M0).min() > 0
    # The true model is untouched and kinematics are shared.
    assert panda.model.inertias[1].mass != nominal.inertias[1].mass
    for i in range(1, nominal.njoints):
        np.testing.assert_array_equal(nominal.jointPlacements[i].homogeneous,
                                      panda.model.jointPlacements[i].homogeneous)


def test_same_seed_same_model_bit_for_bit(panda):
    a, b, c = (perturb(panda.model, 0.2, seed=s) for s in (7, 7, 8))
    for i in range(1, a.njoints):
        np.testing.assert_array_equal(a.inertias[i].toDynamicParameters(),
                                      b.inertias[i].toDynamicParameters())
    assert not np.array_equal(a.inertias[2].toDynamicParameters(), c.inertias[2].toDynamicParameters())


@pytest.mark.parametrize("level", [-0.1, 1.0, float("nan")])
def test_level_out_of_range(panda, level):
    with pytest.raises(ParameterError, match="perturbation level must lie in"):
        perturb(panda.model, level)
