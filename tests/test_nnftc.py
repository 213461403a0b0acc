"""NNFTC (Theorem 4.1, eqs. 46–47): torque and adaptation by hand, errors, closed loops."""

import math
from pathlib import Path

import numpy as np
import pytest

from ftnn.analysis.metrics import chattering, rms_error, settling_time
from ftnn.controllers import CONTROLLERS, make_controller
from ftnn.controllers.finite_time import settling_time_bound
from ftnn.controllers.nnftc import NNFTC, NNFTCParams
from ftnn.errors import DimensionError, ParameterError
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import StepDisturbance
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint
from ftnn.robot import load_nominal_urdf, load_robot
from ftnn.scenario import Scenario, run
from ftnn.simulation import simulate

# The closed loops here run default (or the paper's) gains, which pass some arms' URDF effort
# limits in the first milliseconds; the plant applies the torque unclipped and warns (the report
# itself is tested in tests/test_sensors.py). Any other ftnn warning fails (pyproject).
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

# Same fixed two-link state as tests/test_ftc.py (q2 = 0: eq. 51 by hand).
Q = np.array([0.25, 0.0])
V = np.array([1.5, -0.5])
REF = TrajectoryPoint(np.array([0.21, -0.09]), np.array([1.0, 0.5]), np.array([2.0, -1.0]))
M0 = np.array([[0.0394, 0.0011], [0.0011, 0.0026]])
H0 = np.array([0.010125, 0.018225])
Z = np.array([0.9, 0.2])  # z = ė + K1 Sig(e)^½ = [0.5 + 2·0.2, −1 + 4·0.3]
A0 = np.array([2.0 - 0.04 - math.sqrt(0.9) - 2.5, -1.0 - 0.09 - 3 * math.sqrt(0.2) + 20.0 / 3.0])
NORM_Z = math.sqrt(0.85)  # ‖z‖ = √(0.81 + 0.04) = 0.92195…
# Network: span (1, 1) -> x̄ = [e; ė] = [0.04, 0.09, 0.5, −1.0]; node 1 sits on x̄, node 2 at
# distance² 1 + 1 = 2 with σ = 1 -> φ = [1, e^(−1)].
CENTERS = [[0.04, 0.09, 0.5, -1.0], [1.04, 0.09, 0.5, 0.0]]
PHI = np.array([1.0, math.exp(-1.0)])
# eq. (20)/(46) as printed: no friction feed-forward (the two-link URDF has <dynamics> values)
GAINS = dict(friction_feedforward=False, k1=(2.0, 4.0), k2=(1.0, 3.0), k3=(0.5, 0.25), alpha=0.5,
             delta=0.5, lam=1e-3,
             Delta=1e-3, gamma=2.0, input="error", span=(1.0, 1.0), centers=CENTERS, widths=1.0)


def make(two_link, **over):
    return NNFTC(two_link.model, **{**GAINS, **over})


def test_registered_and_defaults(two_link, panda):
    assert CONTROLLERS["nnftc"] is NNFTC
    p = NNFTCParams()
    assert (p.gamma, p.alpha, p.k1, p.k2, p.delta, p.k3) == (None, 0.8, None, None, None, None)
    assert (p.network, p.input, p.boundary, p.nodes, p.layout, p.leakage) == (
        "ftnn", None, "linear", None, None, 0.0)
    c = make_controller("nnftc", panda.model)
    assert (c.input, c.layout) == ("reference", "per-joint")
    assert c.jointwise.m == 25 and c.jointwise.width == pytest.approx(0.5)  # 5 x 5, σ = spacing
    assert c.theta.shape == (25, 7) and not c.theta.any()
    # before a plan: the joint limits and velocity limits
    lo, hi = panda.model.lowerPositionLimit, panda.model.upperPositionLimit
    np.testing.assert_allclose(c.input_span, np.r_[(hi - lo) / 2, panda.model.velocityLimit])


def test_paper_network_preset(panda):
    c = make_controller("nnftc", panda.model, network="paper")
    assert (c.input, c.layout, c.network.m, c.network.dim) == ("error", "diagonal", 5, 14)
    np.testing.assert_allclose(c.network.widths, 10.0)
    np.testing.assert_allclose(c.input_span, 1.0)  # raw [e; ė]
    np.testing.assert_allclose(c.network.centers[:, 0], [-1, -0.5, 0, 0.5, 1])
    # a preset's parts can be overridden one by one
    c = make_controller("nnftc", panda.model, network="paper", nodes=3)
    assert c.network.m == 3 and c.input == "error"


def test_default_gamma_by_hand(two_link):
    # ω = 100 rad/s at 1 ms; m = [0.0394, 0.0026], fv = [0.534684, 0.001] (URDF <dynamics>)
    c = NNFTC(two_link.model)
    m, fv = np.array([0.0394, 0.0026]), np.array([0.534684, 0.001])
    damped = 0.25 * 100.0**2 * (1 + fv / (m * 100.0))
    # ‖φ‖² is largest on the centre node of the 5 x 5 grid (σ = spacing = 0.5):
    # Σ_a exp(−(a·0.5)²/0.25) over a = −2..2, squared
    peak = sum(math.exp(-(a * 0.5) ** 2 / 0.25) for a in range(-2, 3)) ** 2
    assert c.max_feature_norm2() == pytest.approx(peak, rel=1e-12)
    np.testing.assert_allclose(c.gamma, damped, rtol=1e-12)  # fv/(m ω) = 0.136: far from the cap
    # a joint damped 200 N·m·s/rad: (ω²/4)(1 + 200/(0.0394·100)) passes the cap 1/(4 dt² ‖φ‖²)
    model = two_link.model.copy()
    model.damping = np.array([200.0, 0.001])
    c = NNFTC(model)
    assert c.gamma[0] == pytest.approx(0.25 / (1e-6 * peak), rel=1e-12)
    assert c.gamma[1] == pytest.approx(damped[1], rel=1e-12)
    # δ = max_i K3_i/(ω (1 + fv_i dt/m_i)): inside the layer the robust term is a velocity gain
    # of at most ω (1 + fv_i dt/m_i) on joint i (K3 = max(ω² e_s, fc/m) = [20.8, 10] here)
    credit = 1 + np.array([200.0, 0.001]) * 1e-3 / m
    assert c.delta == pytest.approx(float(np.max(c.k3 / credit)) / 100.0, rel=1e-12)
    # the scenario's friction sets the nominal <dynamics>: none takes no credit (the Allegro
    # hand's URDF damping on 1e-5 kg·m² links made δ far too thin without the plant's damping)
    from ftnn.scenario import Scenario, build

    bare = build(Scenario(robot="two_link_planar", controller="nnftc", friction="none",
                          perturb=0.0, duration=0.1)).controller
    np.testing.assert_allclose(bare.gamma, 0.25 * 100.0**2, rtol=1e-12)
    assert bare.delta == pytest.approx(float(np.max(bare.k3)) / 100.0, rel=1e-12)


def test_plan_places_the_box_on_the_references_range(two_link):
    c = NNFTC(two_link.model)
    ref = Sinusoid(amplitude=[0.5, 0.01], omega=2.0, offset=[0.3, -1.0])
    c.plan(ref, 5.0)  # q_d ∈ offset ± amplitude, |q̇_d| ≤ amplitude · ω
    np.testing.assert_allclose(c.input_mid, [0.3, -1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(c.input_span, [1.1 * 0.5, 0.05, 1.1 * 1.0, 0.5], rtol=1e-5)
    explicit = NNFTC(two_link.model, span=(1.0, 2.0))
    explicit.plan(ref, 5.0)  # an explicit span is kept
    np.testing.assert_allclose(explicit.input_span, [1.0, 1.0, 2.0, 2.0])


def test_per_joint_network_torque_and_adaptation_by_hand(two_link):
    # reference input, 2 x 2 grid per joint on [−1, 1]², σ = 1, span (1, 1): x̄_i = (q_d,i, q̇_d,i)
    c = NNFTC(two_link.model, **{**GAINS, "input": "reference", "centers": None, "widths": 1.0,
                                 "nodes": 2, "gamma": (2.0, 5.0)})
    assert c.layout == "per-joint" and c.m == 4
    xq, xv = REF.q, REF.v  # [0.21, −0.09], [1.0, 0.5]
    g = np.array([-1.0, 1.0])
    phi = np.array([[math.exp(-((xq[i] - a) ** 2 + (xv[i] - b) ** 2) / 2) for i in range(2)]
                    for a in g for b in g])  # (4, 2): node (a, b) -> row 2·a_idx + b_idx
    c.compute(0.0, Q, V, REF)
    np.testing.assert_allclose(c.diagnostics()["w_hat"], 0.0)
    tau = c.compute(0.01, Q, V, REF)
    theta = 0.01 * phi * (np.array([2.0, 5.0]) * Z)  # column i: dt Γ_i φ_i z_i
    np.testing.assert_allclose(c.theta, theta, rtol=1e-12)
    w_hat = np.sum(phi * theta, axis=0)  # ŵ_i = θ_iᵀ φ_i
    u2 = -np.array([0.45, 0.05]) / NORM_Z
    np.testing.assert_allclose(tau, M0 @ (A0 - w_hat + u2) + H0, rtol=1e-12)


def test_features_by_hand(two_link):
    c = make(two_link)
    x = c.network_input(Q, V, Q - REF.q, V - REF.v)
    np.testing.assert_allclose(x, [0.04, 0.09, 0.5, -1.0], atol=1e-15)
    np.testing.assert_allclose(c.network.features(x), PHI, rtol=1e-12)


def test_torque_first_call_by_hand_outside_boundary_layer(two_link):
    c = make(two_link)  # δ = 0.5 < ‖z‖: τ2 = −M0 K3 z/‖z‖
    tau = c.compute(0.0, Q, V, REF)
    u2 = -np.array([0.5 * 0.9, 0.25 * 0.2]) / NORM_Z
    np.testing.assert_allclose(tau, M0 @ (A0 + u2) + H0, rtol=1e-12)  # θ̂0 = 0: τ1 = 0
    d = c.diagnostics()
    np.testing.assert_allclose(d["z"], Z, rtol=1e-12)
    np.testing.assert_array_equal(d["w_hat"], [0.0, 0.0])
    np.testing.assert_array_equal(d["tau1"], [0.0, 0.0])
    np.testing.assert_allclose(d["tau2"], M0 @ u2, rtol=1e-12)
    assert d["theta_norm"] == 0.0


def test_torque_inside_boundary_layer_paper_reading(two_link):
    c = make(two_link, delta=1.0, boundary="paper")  # ‖z‖ = 0.922 < δ: −M0 K3 z/(‖z‖ + δ)
    tau = c.compute(0.0, Q, V, REF)
    u2 = -np.array([0.5 * 0.9, 0.25 * 0.2]) / (NORM_Z + 1.0)
    np.testing.assert_allclose(tau, M0 @ (A0 + u2) + H0, rtol=1e-12)
    c = make(two_link, delta=1.0, boundary="linear")  # z / max(‖z‖, δ) = z / 1
    tau = c.compute(0.0, Q, V, REF)
    np.testing.assert_allclose(tau, M0 @ (A0 - np.array([0.45, 0.05])) + H0, rtol=1e-12)


def test_adaptive_law_two_calls_by_hand(two_link):
    c = make(two_link)
    c.compute(0.0, Q, V, REF)
    tau = c.compute(0.01, Q, V, REF)
    # θ̂1 = θ̂0 + dt Γ φ(x0) z0ᵀ = 0.01·2·[1; e⁻¹][0.9, 0.2]
    theta1 = 0.02 * np.array([[0.9, 0.2], [0.9 * math.exp(-1), 0.2 * math.exp(-1)]])
    np.testing.assert_allclose(c.theta, theta1, rtol=1e-12)
    # ŵ = θ̂1ᵀ φ = 0.02·z·(1 + e⁻²)
    w_hat = np.array([0.018, 0.004]) * (1 + math.exp(-2))
    u2 = -np.array([0.45, 0.05]) / NORM_Z
    np.testing.assert_allclose(tau, M0 @ (A0 - w_hat + u2) + H0, rtol=1e-12)
    d = c.diagnostics()
    np.testing.assert_allclose(d["w_hat"], w_hat, rtol=1e-12)
    np.testing.assert_allclose(d["tau1"], -M0 @ w_hat, rtol=1e-12)
    np.testing.assert_allclose(d["tau0"], M0 @ A0 + H0, rtol=1e-12)
    np.testing.assert_allclose(d["tau0"] + d["tau1"] + d["tau2"], tau, rtol=1e-12)
    assert d["theta_norm"] == pytest.approx(0.02 * math.sqrt(1 + math.exp(-2)) * NORM_Z)
    # a repeated instant (dt = 0) does not adapt; going back in time is an error; reset zeroes
    c.compute(0.01, Q, V, REF)
    np.testing.assert_allclose(c.theta, theta1, rtol=1e-12)
    with pytest.raises(ParameterError, match="reset"):
        c.compute(0.005, Q, V, REF)
    c.reset()
    assert not c.theta.any()
    c.compute(0.02, Q, V, REF)  # first call after reset: no update, whatever t is
    assert not c.theta.any()


def test_leakage_step_by_hand(two_link):
    c = make(two_link, leakage=3.0)
    c.compute(0.0, Q, V, REF)
    c.compute(0.01, Q, V, REF)
    theta1 = 0.02 * np.outer(PHI, Z)
    c.compute(0.02, Q, V, REF)
    # θ̂2 = θ̂1 + dt (Γ φ zᵀ − 3 θ̂1), dt = 0.01, Γ = 2: the forgetting rate does not scale with Γ
    np.testing.assert_allclose(c.theta, theta1 + 0.02 * np.outer(PHI, Z) - 0.03 * theta1)


def test_w_sign_convention_eq45(two_link):
    """ŵ estimates w = q̈ − M0⁻¹(τ − τ_f − C0q̇ − G0) = −M0⁻¹(ρ + τd − τ_f), eq. (45) with the
    friction feed-forward τ_f (the nominal URDF's friction on q̇r; this plant has none).
    """
    nominal = load_nominal_urdf(two_link, "robots/two_link_planar_estimated.urdf")
    tau_d = np.array([0.3, -0.2])
    plant = PinocchioPlant(two_link.model, disturbance=StepDisturbance(amplitude=tau_d, t_start=0.0))
    c = NNFTC(nominal)
    c.plan(Sinusoid(amplitude=np.ones(2)), 1.0)  # the network on the paper's reference
    tau = c.compute(0.0, Q, V, REF)
    a_true = plant.acceleration(0.0, Q, V, tau).a
    w = a_true - c.diagnostics()["a_cmd"]  # what the simulation logs as w
    m_nom, m_true = c.dynamics.mass_matrix(Q), plant.dynamics.mass_matrix(Q)
    h_nom, h_true = c.dynamics.nonlinear_effects(Q, V), plant.dynamics.nonlinear_effects(Q, V)
    tau_f = c.diagnostics()["tau_f"]
    assert np.all(np.abs(tau_f) > 5e-3)  # the estimated arm's fc = 0.92, 0.045 N·m and damping
    np.testing.assert_allclose(w, a_true - np.linalg.solve(m_nom, tau - tau_f - h_nom), rtol=1e-10)
    rho = (m_true - m_nom) @ a_true + (h_true - h_nom)  # eq. (43)
    np.testing.assert_allclose(w, -np.linalg.solve(m_nom, rho + tau_d - tau_f), rtol=1e-9)


@pytest.mark.parametrize(("kw", "err", "words"), [
    (dict(alpha=1.0), ParameterError, ["alpha", "1.0"]),
    (dict(alpha=0), ParameterError, ["alpha", "0"]),
    (dict(k1=-50.0), ParameterError, ["k1"]),
    (dict(k3=(1.0, 2.0, 3.0)), DimensionError, ["k3", "(2,)"]),
    (dict(gamma=0.0), ParameterError, ["gamma"]),
    (dict(leakage=-1.0), ParameterError, ["leakage"]),
    (dict(boundary="tanh"), ParameterError, ["boundary", "tanh"]),
    (dict(input="torque"), ParameterError, ["input", "torque"]),
    (dict(layout="random"), ParameterError, ["layout"]),
    (dict(nodes=1), ParameterError, ["nodes", "integer ≥ 2"]),
    (dict(nodes=1, layout="diagonal"), ParameterError, ["nodes m must"]),
    (dict(network="huge"), ParameterError, ["network", "huge", "paper"]),
    (dict(span=(1.0,)), DimensionError, ["span"]),
    (dict(span=0.5), DimensionError, ["span", "pair"]),
    (dict(span=(1.0, -1.0)), ParameterError, ["span (velocity)"]),
    (dict(centers=np.zeros((3, 5)), widths=1.0), DimensionError, ["centers", "(m, 4)"]),
    (dict(centers=np.zeros((3, 4))), ParameterError, ["widths"]),
    (dict(widths=(1.0, 2.0), layout="diagonal"), DimensionError, ["widths", "(5,)"]),
    (dict(widths=(1.0, 2.0)), DimensionError, ["widths", "one scalar"]),
    (dict(widths=-1.0), ParameterError, ["widths", "> 0"]),
    (dict(bogus=1), ParameterError, ["unknown parameter", "bogus"]),
])
def test_parameter_errors(two_link, kw, err, words):
    with pytest.raises(err) as info:
        NNFTC(two_link.model, **kw)
    msg = str(info.value)
    assert all(w in msg for w in words), msg


def test_state_input_and_grid_layout(two_link):
    c = NNFTC(two_link.model, input="state", layout="grid", nodes=3)
    assert c.network.m == 81
    # nominal joint limits ±3.14159, velocity limits 20 rad/s
    np.testing.assert_allclose(c.input_span, [3.14159, 3.14159, 20.0, 20.0])
    np.testing.assert_allclose(c.network_input(Q, V, Q - REF.q, V - REF.v),
                               [0.25 / 3.14159, 0.0, 1.5 / 20.0, -0.5 / 20.0])
    with pytest.raises(ParameterError, match=r"call plan\(reference, duration\)"):
        c.compute(0.0, Q, V, REF)  # never silently on that joint-limit box
    c.plan(Sinusoid(amplitude=np.ones(2)), 1.0)
    assert np.all(np.isfinite(c.compute(0.0, Q, V, REF)))


# -- closed loop: exact nominal model, no friction, no disturbance (w ≡ 0) ------------------------

TOL_E = 1e-3  # rad
TOL_Z = 3e-3  # rad/s (z = ė + K1 Sig(e)^α magnifies the ZOH residual, see tests/test_ftc.py)


#: The paper's gains (K1 = K2 = 50, Γ = 100) with K3 = 1, δ = 0.01, the paper's boundary-layer
#: reading and 7 Gaussians on the diagonal of the normalised [e; ė] (half-spans 0.5 rad, 5 rad/s).
PAPER = dict(friction_feedforward=False, k1=50.0, k2=50.0, k3=1.0, delta=0.01, gamma=100.0,
             boundary="paper", input="error", layout="diagonal", nodes=7, span=(0.5, 5.0))


def paper_loop(model, controller, duration=2.0):
    ref = Sinusoid(amplitude=np.ones(2), omega=2 * np.pi)
    res = simulate(PinocchioPlant(model), controller, ref, duration, q0=np.array([0.2, 0.2]))
    e0, de0 = np.array([0.2, 0.2]), -np.array([2 * np.pi] * 2)
    c = controller
    bound = settling_time_bound(e0, de0 + c.k1 * np.abs(e0) ** c.alpha, c.k1, c.k2, c.alpha)
    return res, bound


def test_closed_loop_exact_model_x1_settles_before_bound(two_link):
    """x1 meets the eq. (23) bound; z does not reach 3e-3 until the network unlearns.

    With w ≡ 0 the large transient z (z(0) ≈ 7.5) still drives θ̂ (eq. 47), so ‖ŵ‖ ≈ 13 rad/s² is
    learned from nothing and persists; it exceeds K3, violating Remark 7's K3 > ‖θ̃ᵀφ‖, so the
    finite-time argument does not apply to z. ŵ then decays slowly (only as fast as z integrates).
    """
    c = NNFTC(two_link.model, **PAPER)
    res, bound = paper_loop(two_link.model, c)
    d = res.diagnostics
    z, w, w_hat = d["z"], d["w"], d["w_hat"]
    assert np.max(np.abs(w)) < 1e-9
    t_e = settling_time(res.error, res.t, TOL_E)
    assert np.all(t_e < bound), (t_e, bound)  # measured ≈ 0.08 s < 0.160 s
    late = res.t >= 1.0
    assert np.max(np.abs(res.error[late])) < 1e-4
    assert np.all(settling_time(z, res.t, 1e-2) < 1.5)  # measured ≈ 1.2 s
    assert np.all(settling_time(z, res.t, TOL_Z) > bound)  # the documented shortfall
    k = int(0.1 / 1e-3)
    assert np.linalg.norm(w_hat[k]) > c.k3.max()  # spurious ŵ larger than K3 ...
    assert d["theta_norm"][-1] < d["theta_norm"][k]  # ... being unlearned


def test_closed_loop_with_leakage_meets_bound(two_link):
    """σ-modification (off by default) forgets the transient-learned ŵ: z meets the bound too."""
    res, bound = paper_loop(two_link.model, NNFTC(two_link.model, **PAPER, leakage=100.0))
    t_e = settling_time(res.error, res.t, TOL_E)
    t_z = settling_time(res.diagnostics["z"], res.t, TOL_Z)
    assert np.all(t_e < bound) and np.all(t_z < bound), (t_e, t_z, bound)


@pytest.mark.parametrize("boundary", ["paper", "linear", "none"])
@pytest.mark.parametrize("k3", [0.05, 1.0])
def test_closed_loop_small_k3_every_boundary(two_link, boundary, k3):
    res, bound = paper_loop(two_link.model,
                            NNFTC(two_link.model, **{**PAPER, "k3": k3, "boundary": boundary}))
    assert np.all(settling_time(res.error, res.t, TOL_E) < bound)
    assert np.max(np.abs(res.error[res.t >= 1.0])) < 1e-4
    assert np.all(chattering(res) < 20.0)  # N·m/s; the reference alone gives ≈ 10


# -- Panda: the network must help ----------------------------------------------------------------

PANDA = dict(robot="panda", duration=2.0, perturb=0.3, seed=0, friction="explicit",
             viscous=0.1, coulomb=0.5, disturbance={"type": "sine", "amplitude": 0.5})


def test_panda_nnftc_bounded_and_better_than_ftc():
    res_nn = run(Scenario(controller="nnftc", **PANDA))
    res_ftc = run(Scenario(controller="ftc", **PANDA))
    for res in (res_nn, res_ftc):
        assert res.status == "ok"
        assert np.all(np.isfinite(res.tau))
        # the 0.1 rad initial offset is the largest error, but for a small first overshoot
        assert np.max(np.abs(res.error)) <= 0.105  # measured: nnftc 0.1024
    rms_nn = np.sqrt(np.mean(rms_error(res_nn, 1.0) ** 2))
    rms_ftc = np.sqrt(np.mean(rms_error(res_ftc, 1.0) ** 2))
    assert rms_nn < 0.8 * rms_ftc, (rms_nn, rms_ftc)  # measured ≈ 0.6
    # the network does estimate the lumped uncertainty: the residual w − ŵ is smaller than w
    late = res_nn.t >= 1.0
    w, w_hat = res_nn.diagnostics["w"][late], res_nn.diagnostics["w_hat"][late]
    assert np.linalg.norm(w - w_hat) < 0.9 * np.linalg.norm(w)


def test_closed_loop_where_remark7_holds_x1_and_z_settle_before_bound(two_link):
    """Theorem 4.1 needs Remark 7's K3 > ‖θ̃ᵀφ‖. With the exact model θ* = 0, so θ̃ᵀφ = ŵ: at
    K3 = 50 (measured max ‖ŵ‖ ≈ 7) the condition holds for the whole run, and at a 0.1 ms
    control period (close to the continuous time of the theorem) both x1 and z settle before
    the eq. (23) bound (measured: e 0.066 s, z 0.053 s, bound 0.160 s)."""
    c = NNFTC(two_link.model, **{**PAPER, "k3": 50.0})
    ref = Sinusoid(amplitude=np.ones(2), omega=2 * np.pi)
    res = simulate(PinocchioPlant(two_link.model), c, ref, 1.0, control_dt=1e-4, q0=np.array([0.2, 0.2]))
    z = res.diagnostics["z"]
    assert np.linalg.norm(res.diagnostics["w_hat"], axis=1).max() < 50.0  # Remark 7
    bound = settling_time_bound(res.error[0], z[0], 50.0, 50.0, 0.8)
    assert bound == pytest.approx(0.1604, abs=1e-4)
    assert np.all(settling_time(res.error, res.t, TOL_E) < bound)
    assert np.all(settling_time(z, res.t, TOL_Z) < bound)


# ------------------------------------------------------------------ units: the gantry fixture

GANTRY = str(Path(__file__).parent / "fixtures" / "units_gantry.urdf")  # rail m, shoulder rad,
PRISMATIC, REVOLUTE = [0, 2], [1, 3]  # quill m, wrist rad


def _gantry_step(controller, e, de):
    """One compute() at q = e, q̇ = ė on the reference at rest at 0: (z, u2 = M0⁻¹ τ2)."""
    zero = np.zeros(4)
    controller.compute(0.0, e, de, TrajectoryPoint(zero, zero, zero))
    d = controller.diagnostics()
    return d["z"], np.linalg.solve(controller.dynamics.mass_matrix(e), d["tau2"])


def test_the_robust_term_norm_is_per_unit_on_a_mixed_robot_by_hand():
    """−K3 z_i/‖z_g‖ with ‖z_g‖ over the joints of i's unit (m: rail, quill; rad: shoulder,
    wrist), never over (m/s)² + (rad/s)²: the revolute joints' robust term does not move when
    only a prismatic joint's z changes."""
    gantry = load_robot(GANTRY)
    gains = dict(k1=1.0, k2=1.0, k3=(2.0, 3.0, 5.0, 7.0), alpha=0.5, delta=0.01, lam=1e-3,
                 Delta=1e-3, gamma=1.0, boundary="linear", input="error", span=(1.0, 1.0))
    c = NNFTC(gantry.model, **gains)
    assert c.unit_groups.tolist() == [0, 1, 0, 1]
    e, de = np.array([0.04, 0.09, -0.01, 0.25]), np.array([0.5, -1.0, 0.2, 0.3])
    z, u2 = _gantry_step(c, e, de)
    z_hand = de + np.sign(e) * np.sqrt(np.abs(e))  # eq. (10), K1 = 1, α = ½
    np.testing.assert_allclose(z, z_hand, rtol=1e-12)
    norm_m, norm_rad = math.hypot(*z_hand[PRISMATIC]), math.hypot(*z_hand[REVOLUTE])
    norm = np.array([norm_m, norm_rad, norm_m, norm_rad])
    np.testing.assert_allclose(u2, -np.array([2.0, 3.0, 5.0, 7.0]) * z_hand / norm, rtol=1e-9)
    # the paper's ‖z‖ over all four joints would give another term
    assert not np.allclose(u2, -np.array([2.0, 3.0, 5.0, 7.0]) * z_hand / math.hypot(*z_hand))
    # the rail's error alone changes: the revolute joints' robust term stays
    _, u2_rail = _gantry_step(NNFTC(gantry.model, **gains), e + [0.3, 0, 0, 0], de)
    np.testing.assert_allclose(u2_rail[REVOLUTE], u2[REVOLUTE], rtol=1e-9)
    assert not np.allclose(u2_rail[PRISMATIC], u2[PRISMATIC])
    # NumPy's robust_term says the same
    np.testing.assert_allclose(c.robust_term(z), u2, rtol=1e-9)
    # inside the layer of one unit only: the prismatic joints' z/δ, the revolute ones' z/‖z‖
    small = np.array([1e-7, 0.09, -1e-7, 0.25])
    z, u2 = _gantry_step(NNFTC(gantry.model, **gains), small, np.zeros(4))
    np.testing.assert_allclose(u2[PRISMATIC], -np.array([2.0, 5.0]) * z[PRISMATIC] / 0.01,
                               rtol=1e-9)
    np.testing.assert_allclose(u2[REVOLUTE], -np.array([3.0, 7.0]) * z[REVOLUTE]
                               / math.hypot(*z[REVOLUTE]), rtol=1e-9)


def test_the_default_boundary_layer_is_per_unit_on_a_mixed_robot():
    """δ = max k3_i/(ω (1 + fv_i dt/m_i)) over the joints of one unit: k3 in m/s² is never
    compared with k3 in rad/s²."""
    gantry = load_robot(GANTRY)
    for name in ("nnftc", "ftc"):
        c = make_controller(name, gantry.model, k3=(20.0, 3.0, 50.0, 7.0))
        ratio = c.k3 / (1.0 + c.viscous * c.control_dt / c.inertia)
        for group in (PRISMATIC, REVOLUTE):
            expected = ratio[group].max() / c.bandwidth
            np.testing.assert_allclose(c.delta[group], expected, rtol=1e-15)
        np.testing.assert_allclose(c.delta, np.array([50.0, 7.0, 50.0, 7.0]) / c.bandwidth,
                                   rtol=0.02)  # the gantry's URDF damping is small
        assert isinstance(c.gains()["delta"], np.ndarray)
    assert isinstance(make_controller("ftc", load_robot("ur5").model).gains()["delta"], float)
