"""Finite-time primitives (eqs. 7, 8, 10, 23, 24, 25, 39) against hand computations."""

import math

import numpy as np
import pytest

from ftnn.controllers.finite_time import (
    check_alpha,
    sat,
    settling_time_bound,
    sig,
    unit_vector_term,
    virtual_control,
    virtual_control_rate,
)
from ftnn.errors import DimensionError, ParameterError


def test_sig_by_hand():
    # |4|^0.5 = 2, −|−9|^0.5 = −3, sgn(0) = 0 (eq. 8), −|−0.25|^0.5 = −0.5
    np.testing.assert_allclose(sig(np.array([4.0, -9.0, 0.0, -0.25]), 0.5), [2.0, -3.0, 0.0, -0.5])
    # 0.5^0.8 = 0.574349177...
    assert sig(np.array([0.5]), 0.8)[0] == pytest.approx(0.5743491774985175)
    assert sig(np.array([-0.0]), 0.8)[0] == 0.0


def test_virtual_control_by_hand():
    # φ = −K1 Sig(x1)^α: −[2, 4] * [0.2, −0.3] for x1 = [0.04, −0.09], α = 0.5
    np.testing.assert_allclose(virtual_control(np.array([0.04, -0.09]), np.array([2.0, 4.0]), 0.5),
                               [-0.4, 1.2])


def test_sat_both_branches():
    # δ = 0.1: z/δ = [0.5, −2, 1, 0, −0.3] -> [0.5, −1, 1, 0, −0.3]
    np.testing.assert_allclose(sat(np.array([0.05, -0.2, 0.1, 0.0, -0.03]), 0.1),
                               [0.5, -1.0, 1.0, 0.0, -0.3])


def test_phi_dot_all_branches_of_eq24():
    k1 = np.array([2.0, 2.0, 2.0, 2.0, 2.0])
    x1 = np.array([0.25, 0.001, 0.25, 0.0, -0.25])
    dx1 = np.array([3.0, 2.0, 0.0, 5.0, 1.0])
    out = virtual_control_rate(x1, dx1, k1, 0.5, lam=0.01, Delta=0.04)
    expected = [
        -2 * 0.5 * 0.25**-0.5 * 3.0,  # |x1| ≥ λ: −k1 α |x1|^(α−1) ẋ1 = −1·2·3 = −6
        -2 * 0.5 * 0.04**-0.5 * 2.0,  # |x1| < λ: −k1 α |Δ|^(α−1) ẋ1 = −1·5·2 = −10
        0.0,  # ẋ1 = 0
        -2 * 0.5 * 0.04**-0.5 * 5.0,  # x1 = 0 exactly: guarded, −25 (finite)
        -2 * 0.5 * 0.25**-0.5 * 1.0,  # negative x1 uses |x1|: −2
    ]
    np.testing.assert_allclose(out, [-6.0, -10.0, 0.0, -25.0, -2.0])
    np.testing.assert_allclose(out, expected)


def test_phi_dot_per_joint_delta_and_zero_rate_at_zero_error():
    out = virtual_control_rate(np.array([0.0, 0.0]), np.array([0.0, 1.0]), np.array([1.0, 1.0]),
                               0.5, lam=0.1, Delta=np.array([0.25, 0.01]))
    # joint 1: ẋ1 = 0 -> 0; joint 2: −1·0.5·0.01^(−0.5)·1 = −5
    np.testing.assert_allclose(out, [0.0, -5.0])
    assert np.all(np.isfinite(out))


def test_boundary_layer_eq39_outside_and_inside():
    delta = 0.01
    # ‖z‖ = 0.5 ≥ δ: z/‖z‖ = [0.6, 0.8] for every reading
    for b in ("paper", "linear", "none"):
        np.testing.assert_allclose(unit_vector_term(np.array([0.3, 0.4]), delta, b), [0.6, 0.8])
    z = np.array([0.003, 0.004])  # ‖z‖ = 0.005 < δ
    np.testing.assert_allclose(unit_vector_term(z, delta, "paper"),
                               [0.003 / 0.015, 0.004 / 0.015])  # z / (‖z‖ + δ)
    np.testing.assert_allclose(unit_vector_term(z, delta, "linear"), [0.3, 0.4])  # z / δ
    np.testing.assert_allclose(unit_vector_term(z, delta, "none"), [0.6, 0.8])  # z / ‖z‖
    for b in ("paper", "linear", "none"):
        np.testing.assert_array_equal(unit_vector_term(np.zeros(2), delta, b), [0.0, 0.0])
    with pytest.raises(ParameterError, match="boundary"):
        unit_vector_term(z, delta, "smooth")


def test_boundary_layer_per_unit_group_by_hand():
    """Groups (units) each get their own norm and δ: [0.3, ·, 0.4, ·] in m/s and
    [·, 0.006, ·, 0.008] in rad/s (‖z_rad‖ = 0.01 < δ_rad = 0.02: z/δ there)."""
    z, groups = np.array([0.3, 0.006, 0.4, 0.008]), np.array([0, 1, 0, 1])
    delta = np.array([0.01, 0.02, 0.01, 0.02])
    np.testing.assert_allclose(unit_vector_term(z, delta, "linear", groups),
                               [0.6, 0.3, 0.8, 0.4], rtol=1e-15)
    np.testing.assert_allclose(unit_vector_term(z, delta, "paper", groups),
                               [0.6, 0.006 / 0.03, 0.8, 0.008 / 0.03], rtol=1e-15)
    np.testing.assert_allclose(unit_vector_term(z, delta, "none", groups), [0.6, 0.6, 0.8, 0.8])
    # a batch of two such vectors; one group (None, or every joint in group 0): the paper's ‖z‖
    batch = unit_vector_term(np.stack([z, 2 * z]), 0.01, "linear", groups)
    np.testing.assert_allclose(batch, [[0.6, 0.6, 0.8, 0.8]] * 2)
    for one in (None, np.zeros(4, dtype=int)):
        np.testing.assert_array_equal(unit_vector_term(z, 0.01, "linear", one),
                                      unit_vector_term(z, 0.01, "linear"))


def test_boundary_layer_paper_reading_jumps_by_half_at_delta():
    delta = 0.01
    just_in = unit_vector_term(np.array([0.00999999, 0.0]), delta, "paper")
    just_out = unit_vector_term(np.array([0.01, 0.0]), delta, "paper")
    assert just_in[0] == pytest.approx(0.5, rel=1e-5)
    assert just_out[0] == 1.0


def test_settling_time_bound_by_hand():
    # x1 = [0.6, 0.8], z = [1, 1] -> V2 = ½·1 + ½·2 = 1.5; α = 0.6 -> μ = 0.8;
    # k = min(2^0.8·2, 2^0.8·4) = 2^0.8·2 = 3.4822022531844965; T = 1.5^0.2 / (3.482… · 0.2)
    t = settling_time_bound([0.6, 0.8], [1.0, 1.0], [3.0, 2.0], 4.0, 0.6)
    assert t == pytest.approx(1.5**0.2 / (3.4822022531844965 * 0.2))
    assert t == pytest.approx(1.084472 / 0.696440, rel=1e-6)  # 1.5^0.2 = 1.084472…


def test_settling_time_bound_paper_initial_state():
    # e(0) = 0.2, ė(0) = −2π (q̇(0) = 0, q̇d(0) = 2π), K1 = K2 = 50, α = 0.8
    z0 = -2 * math.pi + 50 * 0.2**0.8
    v2 = 0.5 * 2 * 0.2**2 + 0.5 * 2 * z0**2
    expected = v2**0.1 / (2**0.9 * 50 * 0.1)
    t = settling_time_bound([0.2, 0.2], [z0, z0], 50, 50, 0.8)
    assert t == pytest.approx(expected)
    assert 0.15 < t < 0.17


def _ideal_closed_loop(x1, z, k1, k2, alpha, t_end, h=1e-4):
    """RK4 of ẋ1 = −K1 Sig(x1)^α + z, ż = −x1 − K2 Sig(z)^α (eq. 11 with eq. 18, w = 0)."""

    def f(s):
        a, b = s[: len(x1)], s[len(x1):]
        return np.concatenate((-k1 * sig(a, alpha) + b, -a - k2 * sig(b, alpha)))

    s = np.concatenate((x1, z)).astype(float)
    for _ in range(int(round(t_end / h))):
        k1_ = f(s)
        k2_ = f(s + 0.5 * h * k1_)
        k3_ = f(s + 0.5 * h * k2_)
        k4_ = f(s + h * k3_)
        s = s + h / 6 * (k1_ + 2 * k2_ + 2 * k3_ + k4_)
    return s


def test_bound_of_eq23_holds_for_the_ideal_loop():
    # Lemma 2.3 applied to V̇2 ≤ −k V2^μ: at T the ideal continuous loop is at the origin.
    x1, z = np.array([0.3, -0.1]), np.array([1.0, 0.5])
    k1, k2, alpha = np.array([2.0, 3.0]), np.array([2.5, 2.0]), 0.7
    t = settling_time_bound(x1, z, k1, k2, alpha)
    s = _ideal_closed_loop(x1, z, k1, k2, alpha, t)
    assert np.max(np.abs(s)) < 1e-6
    s_half = _ideal_closed_loop(x1, z, k1, k2, alpha, 0.1 * t)
    assert np.max(np.abs(s_half)) > 1e-2  # not trivially settled: the bound is not vacuous


@pytest.mark.parametrize("alpha", [1.0, 0.0, -0.5, 1.5, "x", None])
def test_alpha_outside_open_interval_is_an_error(alpha):
    with pytest.raises(ParameterError, match="alpha") as info:
        check_alpha(alpha)
    assert repr(alpha) in str(info.value)


def test_settling_time_bound_errors():
    with pytest.raises(ParameterError, match="k1"):
        settling_time_bound([0.1], [0.1], -1.0, 1.0, 0.8)
    with pytest.raises(DimensionError, match="k2"):
        settling_time_bound([0.1, 0.2], [0.1, 0.2], 1.0, [1.0, 2.0, 3.0], 0.8)
    with pytest.raises(DimensionError, match="z_0"):
        settling_time_bound([0.1, 0.2], [0.1], 1.0, 1.0, 0.8)
    with pytest.raises(ParameterError, match="alpha"):
        settling_time_bound([0.1], [0.1], 1.0, 1.0, 1.0)
