"""FTC, the finite-time law without the network (Theorem 3.1, eq. 20 with eq. 25)."""

import math

import numpy as np
import pytest

from ftnn.analysis.metrics import chattering, settling_time
from ftnn.controllers import CONTROLLERS, make_controller
from ftnn.controllers.finite_time import settling_time_bound
from ftnn.controllers.ftc import FTC, FTCParams
from ftnn.errors import DimensionError, ParameterError
from ftnn.model.friction import Friction
from ftnn.plants import PinocchioPlant
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint
from ftnn.simulation import simulate

# closed loops from an offset start command beyond the fixtures' URDF effort limits (tested
# in test_effort.py); the warning is not what these tests are about
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

# A fixed state of the two-link arm with q2 = 0, so that eq. (51) is easy by hand:
# m11 = p1 + p2 + 2 p3 = 0.0398 + 0.0026 − 0.0030 = 0.0394, m12 = p2 + p3 = 0.0011, m22 = 0.0026,
# b = p3 sin 0 + p4 cos 0 = 0.0081, no gravity (horizontal plane).
Q = np.array([0.25, 0.0])
V = np.array([1.5, -0.5])
REF = TrajectoryPoint(np.array([0.21, -0.09]), np.array([1.0, 0.5]), np.array([2.0, -1.0]))
M0 = np.array([[0.0394, 0.0011], [0.0011, 0.0026]])
B = 0.0081
# C0 q̇ of eq. (51): [−2b q̇2 q̇1 − b q̇2², b q̇1²] = [0.01215 − 0.002025, 0.018225]
H0 = np.array([-2 * B * (-0.5) * 1.5 - B * 0.25, B * 2.25])
# eq. (20)/(46) as printed: no friction feed-forward (the two-link URDF has <dynamics> values)
GAINS = dict(friction_feedforward=False, k1=(2.0, 4.0), k2=(1.0, 3.0), k3=(0.5, 0.25), alpha=0.5,
             delta=0.5, lam=1e-3,
             Delta=1e-3)
# e = [0.04, 0.09], ė = [0.5, −1.0]; Sig(e)^0.5 = [0.2, 0.3]; z = ė + K1 Sig(e) = [0.9, 0.2]
Z = np.array([0.9, 0.2])
# φ̇ = −K1 α |e|^(−½) ė = [−2·0.5·5·0.5, −4·0.5·(1/0.3)·(−1)] = [−2.5, 6.6667]
# a0 = q̈d − e − K2 Sig(z) + φ̇ = [2 − 0.04 − 1·√0.9 − 2.5, −1 − 0.09 − 3·√0.2 + 20/3]
A0 = np.array([2.0 - 0.04 - math.sqrt(0.9) - 2.5, -1.0 - 0.09 - 3 * math.sqrt(0.2) + 20.0 / 3.0])
# sat(z/δ) = [sat(1.8), sat(0.4)] = [1, 0.4] -> −K3 sat = [−0.5, −0.1]
U2 = np.array([-0.5, -0.1])


def test_registered(two_link):
    assert CONTROLLERS["ftc"] is FTC
    c = make_controller("ftc", two_link.model, k3=2.0)
    assert isinstance(c, FTC) and c.params.k3 == 2.0


def test_arm_terms_match_eq51(two_link):
    c = FTC(two_link.model)
    np.testing.assert_allclose(c.dynamics.mass_matrix(Q), M0, atol=1e-15)
    np.testing.assert_allclose(c.dynamics.nonlinear_effects(Q, V), H0, atol=1e-15)
    np.testing.assert_allclose(H0, [0.010125, 0.018225])


def test_torque_by_hand(two_link):
    c = FTC(two_link.model, **GAINS)
    tau = c.compute(0.0, Q, V, REF)
    expected = M0 @ (A0 + U2) + H0
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-15)
    # the same with the numbers written out: a = [−1.98868…, 4.13502…]
    a = [2.0 - 0.04 - 0.9486832980505138 - 2.5 - 0.5,
         -1.0 - 0.09 - 1.3416407864998738 + 6.666666666666667 - 0.1]
    np.testing.assert_allclose(tau, [0.0394 * a[0] + 0.0011 * a[1] + 0.010125,
                                     0.0011 * a[0] + 0.0026 * a[1] + 0.018225], rtol=1e-12)
    d = c.diagnostics()
    np.testing.assert_allclose(d["z"], Z, rtol=1e-12)
    np.testing.assert_allclose(d["tau0"], M0 @ A0 + H0, rtol=1e-12)
    np.testing.assert_allclose(d["tau2"], M0 @ U2, rtol=1e-12)
    np.testing.assert_allclose(d["tau0"] + d["tau2"], tau, rtol=1e-12)


def test_torque_with_saturated_and_linear_sat_branches(two_link):
    # δ = 0.1: both joints saturated (z/δ = [9, 2]) -> −K3 sgn(z) = [−0.5, −0.25]
    c = FTC(two_link.model, **{**GAINS, "delta": 0.1})
    tau = c.compute(0.0, Q, V, REF)
    np.testing.assert_allclose(tau, M0 @ (A0 + np.array([-0.5, -0.25])) + H0, rtol=1e-12)
    # δ = 2: both linear (z/δ = [0.45, 0.1]) -> [−0.225, −0.025]
    c = FTC(two_link.model, **{**GAINS, "delta": 2.0})
    tau = c.compute(0.0, Q, V, REF)
    np.testing.assert_allclose(tau, M0 @ (A0 + np.array([-0.225, -0.025])) + H0, rtol=1e-12)


def test_commanded_acceleration_is_the_nominal_inverse_of_tau(two_link):
    # a_cmd = M0⁻¹(τ − C0 q̇ − G0): what the simulation subtracts from q̈ to log w (eq. 45)
    c = FTC(two_link.model, **GAINS)
    tau = c.compute(0.0, Q, V, REF)
    np.testing.assert_allclose(c.diagnostics()["a_cmd"], np.linalg.solve(M0, tau - H0),
                               rtol=1e-10)


def test_w_logged_by_the_simulation_is_qdd_minus_a_cmd(two_link):
    plant = PinocchioPlant(two_link.model, friction=Friction.create(2, viscous=0.1, coulomb=0.05))
    ref = Sinusoid(amplitude=np.ones(2), omega=2 * np.pi)
    res = simulate(plant, FTC(two_link.model), ref, 0.2)
    d = res.diagnostics
    np.testing.assert_array_equal(d["w"], res.a - d["a_cmd"])
    assert np.abs(d["w"][1:]).max() > 1.0  # friction makes it non-zero


def test_no_diagnostics_before_compute(two_link):
    assert FTC(two_link.model).diagnostics() == {}


def test_defaults_documented():
    p = FTCParams()
    assert (p.k1, p.k2, p.k3, p.alpha, p.delta, p.lam, p.Delta, p.error_scale) == (
        None, None, None, 0.8, None, 1e-4, 1e-4, 1e-3)


def test_default_gains_follow_the_bandwidth_by_hand(two_link):
    # ω = 0.1/dt = 200 rad/s at dt = 0.5 ms; e_s = 1e-3 rad, α = 0.8
    c = FTC(two_link.model, control_dt=5e-4)
    assert c.bandwidth == pytest.approx(200.0)
    np.testing.assert_allclose(c.k1, 200.0 * 1e-3**0.2)  # secant gain ω at |x1| = e_s
    np.testing.assert_allclose(c.k2, 200.0 * 0.2**0.2)  # secant gain ω at |z| = ω e_s
    # two-link URDF: m = diag M0(q = 0) = [p1 + p2 + 2 p3, p2] = [0.0394, 0.0026] (eq. 51),
    # fc = [0.81958, 0.002], fv = [0.534684, 0.001]: K3 = max(ω² e_s, fc/m) = [40, 40]
    np.testing.assert_allclose(c.inertia, [0.0394, 0.0026], rtol=1e-12)
    np.testing.assert_allclose(c.k3, [max(40.0, 0.81958 / 0.0394), max(40.0, 0.002 / 0.0026)])
    # δ = max K3/(ω (1 + fv dt/m)): inside the layer K3/δ ≤ ω (1 + fv dt/m), the rule's velocity
    # gain raised by what the joint's damping absorbs within a period
    expected = np.max(c.k3 / (1 + np.array([0.534684, 0.001]) * 5e-4 / c.inertia)) / 200.0
    assert c.delta == pytest.approx(expected, rel=1e-12)


def test_explicit_gains_and_bandwidth_override_the_rule(two_link):
    c = FTC(two_link.model, k1=3.0, k2=4.0, k3=5.0, delta=0.2)
    np.testing.assert_array_equal(np.r_[c.k1, c.k2, c.k3], [3, 3, 4, 4, 5, 5])
    assert c.delta == 0.2
    fast, slow = FTC(two_link.model, bandwidth=50.0), FTC(two_link.model, bandwidth=25.0)
    np.testing.assert_allclose(fast.k1, 2 * slow.k1)
    np.testing.assert_allclose(fast.k2, 2 ** 1.2 * slow.k2)


@pytest.mark.parametrize("alpha", [1.0, 0.0, 1.2])
def test_alpha_errors(two_link, alpha):
    with pytest.raises(ParameterError, match="alpha") as info:
        FTC(two_link.model, alpha=alpha)
    assert str(alpha) in str(info.value)


def test_parameter_errors(two_link):
    m = two_link.model
    with pytest.raises(ParameterError, match="k1"):
        FTC(m, k1=-1.0)
    with pytest.raises(ParameterError, match="k3"):
        FTC(m, k3=0.0)
    with pytest.raises(DimensionError, match="k2"):
        FTC(m, k2=(1.0, 2.0, 3.0))
    with pytest.raises(DimensionError, match="Delta"):
        FTC(m, Delta=(1e-3, 1e-3, 1e-3))
    with pytest.raises(ParameterError, match="delta"):
        FTC(m, delta=-0.1)
    with pytest.raises(ParameterError, match="lam"):
        FTC(m, lam=0.0)
    with pytest.raises(ParameterError, match="unknown parameter"):
        FTC(m, gamma=1.0)


# -- closed loop: exact nominal model, no friction, no disturbance (w ≡ 0) ------------------------

TOL_E = 1e-3  # band for x1 = e [rad]
# Band for z [rad/s]. z = ė + K1 Sig(e)^α magnifies residual errors: the 1 ms zero-order hold
# leaves |e| of a few 1e-6 rad, and K1 |e|^0.8 = 50·(4e-6)^0.8 ≈ 2.5e-3. So the z band is 3e-3.
TOL_Z = 3e-3


def paper_loop(model, controller, duration=2.0):
    """Paper reference qd = sin(2πt) on both joints from q(0) = [0.2, 0.2], q̇(0) = 0."""
    ref = Sinusoid(amplitude=np.ones(2), omega=2 * np.pi)
    res = simulate(PinocchioPlant(model), controller, ref, duration, q0=np.array([0.2, 0.2]))
    e0 = np.array([0.2, 0.2])
    de0 = -np.array([2 * np.pi, 2 * np.pi])
    c = controller
    z0 = de0 + c.k1 * np.abs(e0) ** c.alpha
    bound = settling_time_bound(e0, z0, c.k1, c.k2, c.alpha)
    return res, bound


#: The paper's finite-time gains (K1 = K2 = 50) with K3 = 1 and δ = 0.01.
PAPER = dict(friction_feedforward=False, k1=50.0, k2=50.0, k3=1.0, delta=0.01)


def test_closed_loop_settles_before_eq23_bound(two_link):
    res, bound = paper_loop(two_link.model, FTC(two_link.model, **PAPER))
    assert bound == pytest.approx(0.1604, abs=1e-4)
    z = res.diagnostics["z"]
    np.testing.assert_allclose(res.diagnostics["z"][0], [-2 * np.pi + 50 * 0.2**0.8] * 2)
    assert np.max(np.abs(res.diagnostics["w"])) < 1e-9  # exact model: no uncertainty
    t_e = settling_time(res.error, res.t, TOL_E)
    t_z = settling_time(z, res.t, TOL_Z)
    assert np.all(t_e < bound), (t_e, bound)  # measured ≈ 0.088 s
    assert np.all(t_z < bound), (t_z, bound)  # measured ≈ 0.11 s
    late = res.t >= 1.0
    assert np.max(np.abs(res.error[late])) < 1e-5
    assert np.max(np.abs(z[late])) < TOL_Z


@pytest.mark.parametrize("k3", [0.05, 5.0])
def test_closed_loop_small_and_large_k3(two_link, k3):
    res, bound = paper_loop(two_link.model, FTC(two_link.model, **{**PAPER, "k3": k3}))
    t_e = settling_time(res.error, res.t, TOL_E)
    assert np.all(t_e < bound), (t_e, bound)
    late = res.t >= 1.0
    assert np.max(np.abs(res.error[late])) < 2e-5
    assert np.all(chattering(res) < 20.0)  # N·m/s: smooth (the reference alone gives ≈ 10)
