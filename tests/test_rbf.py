"""Gaussian RBF network (eq. 27) and its centre layouts."""

import math

import numpy as np
import pytest

from ftnn.controllers.rbf import MAX_GRID_NODES, RBFNetwork
from ftnn.errors import DimensionError, ParameterError


def test_features_by_hand():
    net = RBFNetwork([[0.0, 0.0], [1.0, 2.0]], [1.0, 2.0])
    # x = [1, 1]: ‖x − c1‖² = 2 -> exp(−2/2) ; ‖x − c2‖² = 0 + 1 = 1 -> exp(−1/(2·4))
    np.testing.assert_allclose(net.features(np.array([1.0, 1.0])),
                               [math.exp(-1.0), math.exp(-0.125)])
    np.testing.assert_allclose(net(np.array([0.0, 0.0])), [1.0, math.exp(-5.0 / 8.0)])
    assert net.m == 2 and net.dim == 2


def test_scalar_width_and_batch():
    net = RBFNetwork(np.array([[0.0], [1.0], [3.0]]), 0.5)
    np.testing.assert_allclose(net.widths, [0.5, 0.5, 0.5])
    x = np.array([[0.0], [2.0]])
    batch = net.features(x)
    assert batch.shape == (2, 3)
    # x = 2: distances² 4, 1, 1; exponent −d²/(2·0.25) = −2 d²
    np.testing.assert_allclose(batch[1], [math.exp(-8.0), math.exp(-2.0), math.exp(-2.0)])
    np.testing.assert_allclose(batch[0], net.features(x[0]))


def test_features_many_nodes_vectorised():
    rng = np.random.default_rng(0)
    c = rng.normal(size=(500, 14))
    w = rng.uniform(0.5, 2.0, size=500)
    x = rng.normal(size=14)
    net = RBFNetwork(c, w)
    expected = np.array([math.exp(-np.sum((x - c[i]) ** 2) / (2 * w[i] ** 2)) for i in range(500)])
    np.testing.assert_allclose(net.features(x), expected, rtol=1e-12)
    np.testing.assert_allclose(net.features_unchecked(x), expected, rtol=1e-12)


def test_grid_layout():
    net = RBFNetwork.grid([0.0, -1.0], [1.0, 1.0], [2, 3])
    expected = [[0, -1], [0, 0], [0, 1], [1, -1], [1, 0], [1, 1]]
    np.testing.assert_allclose(net.centers, expected)
    # default width: the largest spacing, max(1/1, 2/2) = 1
    np.testing.assert_allclose(net.widths, np.ones(6))
    net3 = RBFNetwork.grid([-1.0] * 3, [1.0] * 3, 3, width=0.3)
    assert net3.m == 27 and net3.dim == 3
    np.testing.assert_allclose(net3.widths, 0.3)


def test_diagonal_layout():
    net = RBFNetwork.diagonal(-1.0, 1.0, 5, dim=3)
    np.testing.assert_allclose(net.centers, np.repeat([[-1.0], [-0.5], [0.0], [0.5], [1.0]], 3, 1))
    # default width = neighbour distance ‖(0.5, 0.5, 0.5)‖ = 0.5·√3
    np.testing.assert_allclose(net.widths, 0.5 * math.sqrt(3.0))
    net2 = RBFNetwork.diagonal([0.0, 10.0], [1.0, 20.0], 3, width=[1.0, 2.0, 3.0])
    np.testing.assert_allclose(net2.centers, [[0.0, 10.0], [0.5, 15.0], [1.0, 20.0]])
    np.testing.assert_allclose(net2.widths, [1.0, 2.0, 3.0])


def test_errors():
    with pytest.raises(DimensionError, match="centers"):
        RBFNetwork([0.0, 1.0], 1.0)
    with pytest.raises(DimensionError, match="widths"):
        RBFNetwork([[0.0], [1.0]], [1.0, 1.0, 1.0])
    with pytest.raises(ParameterError, match="widths"):
        RBFNetwork([[0.0], [1.0]], [1.0, 0.0])
    with pytest.raises(ParameterError, match="widths"):
        RBFNetwork([[0.0], [1.0]], -2.0)
    with pytest.raises(ParameterError, match="finite"):
        RBFNetwork([[np.nan]], 1.0)
    net = RBFNetwork([[0.0, 0.0]], 1.0)
    with pytest.raises(DimensionError, match=r"\(2,\)"):
        net.features(np.zeros(3))
    with pytest.raises(ParameterError, match="diagonal"):
        RBFNetwork.grid(-np.ones(14), np.ones(14), 3)
    assert 3**14 > MAX_GRID_NODES
    with pytest.raises(ParameterError, match="nodes_per_dim"):
        RBFNetwork.grid([0.0], [1.0], 1)
    with pytest.raises(ParameterError, match="m must"):
        RBFNetwork.diagonal(0.0, 1.0, 1, dim=2)
    with pytest.raises(ParameterError, match="high"):
        RBFNetwork.diagonal([0.0, 1.0], [1.0, 1.0], 3)
    with pytest.raises(DimensionError, match="same length"):
        RBFNetwork.diagonal([0.0, 0.0], [1.0, 1.0, 1.0], 3)


def test_jointwise_features_by_hand_and_the_raw_hot_path():
    from ftnn.controllers.rbf import JointwiseRBF

    net = JointwiseRBF(3)  # grid −1, 0, 1 per axis, σ = 1
    phi = net.features(np.array([0.0, 1.0]), np.array([1.0, -1.0]))  # joint 0: (0, 1); 1: (1, −1)
    assert phi.shape == (9, 2)
    # node (a, b) = (g_a, g_b) at row 3a + b: joint 0 sits on node (0, 1) -> row 5
    assert phi[5, 0] == 1.0 and phi[6, 1] == 1.0  # joint 1 on node (1, −1) -> row 6
    assert phi[0, 0] == pytest.approx(math.exp(-(1 + 4) / 2))  # node (−1, −1) from (0, 1)
    rng = np.random.default_rng(0)
    x, o, s = rng.normal(size=6), rng.normal(size=6), rng.uniform(0.5, 2.0, size=6)
    np.testing.assert_allclose(net.raw_features(x, *net.raw_grid(o, s)),
                               net.features_stacked((x - o) * s), rtol=1e-12)
    with pytest.raises(ParameterError, match="integer ≥ 2"):
        JointwiseRBF(1)
