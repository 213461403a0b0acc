"""Property-based tests (hypothesis) of the building blocks: Sig, sat, RBF features, perturbation."""

import numpy as np
import pinocchio as pin
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ftnn.controllers.finite_time import sat, sig, unit_vector_term
from ftnn.controllers.rbf import RBFNetwork
from ftnn.model.uncertainty import is_physical, perturb
from ftnn.robot import load_robot

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_subnormal=False)
vectors = arrays(np.float64, st.integers(1, 8), elements=finite)
alphas = st.floats(0.01, 0.99)
PANDA = load_robot("panda")


@given(vectors, alphas)
def test_sig_odd_monotone_and_magnitude(x, alpha):
    y = sig(x, alpha)
    np.testing.assert_array_equal(np.sign(y), np.sign(x))  # sgn(0) = 0, eq. (8)
    np.testing.assert_allclose(np.abs(y), np.abs(x) ** alpha, rtol=1e-12)
    np.testing.assert_array_equal(sig(-x, alpha), -y)
    order = np.argsort(x, kind="stable")
    assert np.all(np.diff(y[order]) >= 0)


@given(vectors, st.floats(1e-6, 1e3))
def test_sat_bounded_and_linear_inside(z, delta):
    s = sat(z, delta)
    assert np.all(np.abs(s) <= 1.0)
    inside = np.abs(z) < delta
    np.testing.assert_allclose(s[inside], z[inside] / delta, rtol=1e-12)
    np.testing.assert_array_equal(s[~inside], np.sign(z[~inside]))


@example(np.array([5.06633968e-158]), 1.0, "none")  # z·z subnormal: found by hypothesis in CI
@given(vectors, st.floats(1e-6, 10.0), st.sampled_from(["paper", "linear", "none"]))
def test_unit_vector_term_norm_at_most_one(z, delta, boundary):
    u = unit_vector_term(z, delta, boundary)
    assert np.linalg.norm(u) <= 1.0 + 1e-12
    nonzero = u != 0  # a tiny entry next to large ones can underflow to 0 after division
    assert np.all(np.sign(u[nonzero]) == np.sign(z[nonzero]))


@settings(max_examples=50, deadline=None)
@given(
    centers=arrays(np.float64, st.tuples(st.integers(1, 12), st.integers(1, 4)),
                   elements=st.floats(-10, 10)),
    width=st.floats(0.05, 20.0),
    data=st.data(),
)
def test_rbf_features_in_unit_interval_and_peak_at_centre(centers, width, data):
    net = RBFNetwork(centers, width)
    x = data.draw(arrays(np.float64, centers.shape[1], elements=st.floats(-50, 50)))
    phi = net.features(x)
    assert phi.shape == (centers.shape[0],)
    assert np.all((phi >= 0) & (phi <= 1))
    expected = np.exp(-np.sum((x - centers) ** 2, axis=1) / (2 * width**2))
    np.testing.assert_allclose(phi, expected, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(net.features(centers[0])[0], 1.0)


@settings(max_examples=40, deadline=None)
@given(level=st.floats(0.0, 0.99), seed=st.integers(0, 2**32 - 1))
def test_perturbation_always_physical(level, seed):
    nominal = perturb(PANDA.model, level, seed)
    for i in range(1, nominal.njoints):
        inertia = nominal.inertias[i]
        assert is_physical(inertia, tol=1e-9), (i, inertia)
        ratio = inertia.mass / PANDA.model.inertias[i].mass
        assert 1 - level - 1e-12 <= ratio <= 1 + level + 1e-12
    q = PANDA.configuration(PANDA.home())
    M = pin.crba(nominal, nominal.createData(), q)
    M = np.triu(M) + np.triu(M, 1).T
    assert np.linalg.eigvalsh(M).min() > 0
