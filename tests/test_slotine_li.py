"""Slotine–Li: polarised regressor, one step by hand, adaptation sign, closed loop, Lyapunov."""

import numpy as np
import pinocchio as pin
import pytest

from ftnn.controllers import CONTROLLERS, make_controller
from ftnn.controllers.slotine_li import SlotineLi, parameter_scales
from ftnn.errors import DimensionError, ParameterError
from ftnn.model.dynamics import Dynamics
from ftnn.model.friction import Friction
from ftnn.model.uncertainty import perturb
from ftnn.plants import PinocchioPlant
from ftnn.references.trajectories import TrajectoryPoint, default_reference
from ftnn.robot import load_robot
from ftnn.simulation import simulate


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def pendulum():
    robot = load_robot("double_pendulum_continuous")
    assert (robot.nq, robot.nv) == (4, 2)  # continuous joints: (cos, sin) per joint
    return robot


def random_state(robot, rng):
    q = robot.configuration(robot.home() + rng.uniform(-1.0, 1.0, robot.nv))
    return (q, *rng.normal(size=(3, robot.nv)))


def test_registered():
    assert CONTROLLERS["slotine-li"] is SlotineLi


@pytest.mark.parametrize("name", ["panda", "pendulum"])
def test_polarised_regressor_equals_mixed_dynamics(name, request):
    robot = request.getfixturevalue(name)
    true = Dynamics(robot.model)
    pi_true = true.parameters()
    # The controller's nominal inertias are wrong, its kinematics exact: Y is the true regressor.
    ctrl = make_controller("slotine-li", perturb(robot.model, 0.3, seed=1))
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v, vr, ar = random_state(robot, rng)
        expected = (true.mass_matrix(q) @ ar + true.coriolis_matrix(q, v) @ vr
                    + true.gravity(q))
        y = ctrl.regressor(q, v, vr, ar)
        assert y.shape == (robot.nv, 10 * (robot.model.njoints - 1))
        np.testing.assert_allclose(y @ pi_true, expected, rtol=1e-10, atol=1e-10)
        # ... and with the nominal parameters it gives the nominal model's terms.
        nom = ctrl.dynamics
        np.testing.assert_allclose(
            y @ ctrl.pi0,
            nom.mass_matrix(q) @ ar + nom.coriolis_matrix(q, v) @ vr + nom.gravity(q),
            rtol=1e-10, atol=1e-10)
        # q̇r = q̇ recovers Pinocchio's Y(q, v, a) = RNEA.
        np.testing.assert_allclose(y := ctrl.regressor(q, v, v, ar), true.regressor(q, v, ar),
                                   atol=1e-10)
        np.testing.assert_allclose(y @ pi_true, true.inverse_dynamics(q, v, ar), atol=1e-10)


def test_parameter_scales_by_hand(pendulum):
    pi0 = Dynamics(pendulum.model).parameters()
    scales = parameter_scales(pi0).reshape(-1, 10)
    for body, s in zip(pi0.reshape(-1, 10), scales):
        m = body[0]
        ell = np.sqrt((body[4] + body[6] + body[9]) / (2 * m))  # RMS distance of the mass
        assert ell >= np.linalg.norm(body[1:4]) / m  # ≥ |c|
        np.testing.assert_allclose(s, [m] + [m * ell] * 3 + [m * ell**2] * 6, rtol=1e-14)


def make_panda_controller(panda, **params):
    nominal = perturb(panda.model, 0.3, seed=0)
    friction = Friction.create(panda.nv, 0.1, 0.2)
    return make_controller("slotine-li", nominal, friction=friction, **params), nominal, friction


def test_one_step_torque_by_hand(panda):
    ctrl, nominal, friction = make_panda_controller(panda, lam=(5.0, 6, 7, 8, 9, 10, 11), kd=3.0)
    np.testing.assert_array_equal(ctrl.pi0, Dynamics(nominal).parameters())
    rng = np.random.default_rng(3)
    coords_d = panda.home() + rng.uniform(-0.5, 0.5, 7)
    e = rng.uniform(-0.1, 0.1, 7)
    vd, ad, de = rng.normal(size=(3, 7))
    q, qd = panda.configuration(coords_d + e), panda.configuration(coords_d)
    v = vd + de
    tau = ctrl.compute(0.0, q, v, TrajectoryPoint(qd, vd, ad))
    lam = np.array([5.0, 6, 7, 8, 9, 10, 11])
    s = de + lam * e
    vr, ar = vd - lam * e, ad - lam * de
    nom = Dynamics(nominal)
    by_hand = (nom.mass_matrix(q) @ ar + nom.coriolis_matrix(q, v) @ vr + nom.gravity(q)
               - 3.0 * s + 0.1 * v + 0.2 * np.sign(v))
    np.testing.assert_allclose(tau, by_hand, rtol=1e-10, atol=1e-10)
    diag = ctrl.diagnostics()
    np.testing.assert_allclose(diag["s"], s, atol=1e-12)
    np.testing.assert_array_equal(diag["tau"], tau)
    assert diag["pi_hat_norm"] == 0.0  # π̂ = π0 at the first call


def test_adaptation_step_sign_by_hand(panda):
    ctrl, _, _ = make_panda_controller(panda, gamma=2.0, lam=10.0)
    gain = 2.0 * parameter_scales(ctrl.pi0) ** 2
    np.testing.assert_allclose(ctrl.adaptation_gain, gain, rtol=1e-14)
    rng = np.random.default_rng(5)
    q0 = panda.configuration(panda.home())
    ref = TrajectoryPoint(q0, np.zeros(7), np.zeros(7))
    # Every joint lags (e = −0.05) and moves backwards (ė = −0.3): s = ė + Λe = −0.8.
    q = panda.configuration(panda.home() - 0.05)
    v = -0.3 * np.ones(7)
    ctrl.compute(0.0, q, v, ref)
    s = v + 10.0 * (-0.05)
    y = ctrl.regressor(q, v, -10.0 * -0.05 * np.ones(7), -10.0 * v)
    np.testing.assert_allclose(ctrl.diagnostics()["s"], s, atol=1e-12)
    # Second call 1 ms later: π̂ = π0 − dt Γ Yᵀ s (forward Euler with the first call's Y, s).
    dt = 1e-3
    ctrl.compute(dt, *random_state(panda, rng)[:2], ref)
    expected = ctrl.pi0 - dt * gain * (y.T @ s)
    np.testing.assert_allclose(ctrl.pi_hat, expected, rtol=1e-12, atol=1e-15)
    # The minus sign makes the adapted torque change oppose s: sᵀ Y Δπ̂ = −dt sᵀ Y Γ Yᵀ s < 0.
    dpi = ctrl.pi_hat - ctrl.pi0
    assert s @ (y @ dpi) < 0
    np.testing.assert_allclose(ctrl.diagnostics()["pi_hat_norm"], np.linalg.norm(dpi))
    # Same time again: no update; time going backwards is an error; reset restores π0.
    before = ctrl.pi_hat.copy()
    ctrl.compute(dt, q, v, ref)
    np.testing.assert_array_equal(ctrl.pi_hat, before)
    with pytest.raises(ParameterError, match="backwards"):
        ctrl.compute(0.0, q, v, ref)
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.pi_hat, ctrl.pi0)


def test_mass_projection(panda):
    ctrl, _, _ = make_panda_controller(panda, gamma=1e3, min_mass_ratio=0.5, lam=10.0)
    q = panda.configuration(panda.home() + 0.3)
    zero = np.zeros(7)
    y_g = ctrl.dynamics.regressor(q, zero, zero)  # gravity regressor: Y_g π = G(q)
    # At rest on the reference (e = 0, q̇ = 0) with q̇d = −s and q̈d = Λ s: q̇r = −s, q̈r = 0, so
    # Y = Y_g. With s along body 3's mass column, the step lowers that mass: −dt Γ |Y_g,m3|² < 0.
    s = y_g[:, 30] / np.linalg.norm(y_g[:, 30])
    ref = TrajectoryPoint(q.copy(), -s, 10.0 * s)
    ctrl.compute(0.0, q, zero, ref)
    np.testing.assert_allclose(ctrl.diagnostics()["s"], s, atol=1e-14)
    raw = ctrl.pi0 - 1e-3 * ctrl.adaptation_gain * (y_g.T @ s)
    ctrl.compute(1e-3, q, zero, ref)
    masses0 = ctrl.pi0[::10]
    assert raw[30] < 0.0  # unprojected, the mass would turn negative
    np.testing.assert_allclose(ctrl.pi_hat[::10], np.maximum(raw[::10], 0.5 * masses0),
                               rtol=1e-12)
    assert ctrl.pi_hat[30] == 0.5 * masses0[3]
    others = np.ones_like(raw, bool)
    others[::10] = False
    np.testing.assert_allclose(ctrl.pi_hat[others], raw[others], rtol=1e-12, atol=1e-15)
    free, _, _ = make_panda_controller(panda, gamma=1e3, min_mass_ratio=None, lam=10.0)
    free.compute(0.0, q, zero, ref)
    free.compute(1e-3, q, zero, ref)
    np.testing.assert_allclose(free.pi_hat, raw, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize(("params", "error", "match"), [
    ({"lam": 0.0}, ParameterError, r"lam must be > 0"),
    ({"lam": (1.0, 2.0)}, DimensionError, r"lam must be a scalar or have shape \(7,\)"),
    ({"kd": -1.0}, ParameterError, r"kd must be > 0"),
    ({"kd": (1.0,) * 6}, DimensionError, r"kd must be a scalar or have shape \(7,\) or \(7, 7\)"),
    ({"kd": -np.eye(7)}, ParameterError, r"kd must be positive definite"),
    ({"kd": np.triu(np.ones((7, 7)))}, ParameterError, r"kd must be symmetric"),
    ({"gamma": -1.0}, ParameterError, r"gamma must be finite and ≥ 0"),
    ({"gamma": (1.0, 2.0)}, DimensionError, r"gamma must be a scalar or have shape \(70,\)"),
    ({"scaling": "log"}, ParameterError, r"scaling must be one of"),
    ({"min_mass_ratio": 1.0}, ParameterError, r"min_mass_ratio must lie in \[0, 1\)"),
    ({"Gamma": 1.0}, ParameterError, r"unknown parameter"),
])
def test_validation(panda, params, error, match):
    with pytest.raises(error, match=match):
        make_controller("slotine-li", panda.model, **params)


def test_default_gains_follow_the_bandwidth(panda):
    """Rule 3/5 (docs/tuning.md): Λ = ω, KD(q) = ω M0(q), γ = 50/ω²; at 1 ms ω = 100 rad/s."""
    ctrl = make_controller("slotine-li", panda.model, scaling="none")
    np.testing.assert_array_equal(ctrl.lam, np.full(7, 100.0))
    q_mid = panda.configuration(panda.home())  # the mid-range configuration q̄
    np.testing.assert_allclose(ctrl.kd, 100.0 * ctrl.dynamics.mass_matrix(q_mid), rtol=1e-14)
    assert ctrl.damping_rate == 100.0
    np.testing.assert_allclose(ctrl.adaptation_gain, np.full(70, 50.0 / 100.0**2), rtol=1e-14)
    slow = make_controller("slotine-li", panda.model, scaling="none", bandwidth=10.0)
    np.testing.assert_array_equal(slow.lam, np.full(7, 10.0))
    np.testing.assert_allclose(slow.adaptation_gain, np.full(70, 0.5), rtol=1e-14)
    gains = slow.gains()
    assert set(gains) == {"lam", "kd", "gamma", "damping_rate"} and gains["damping_rate"] == 10.0


def test_default_damping_is_the_inertia_at_q(panda):
    """τ = Y π̂ − ω M0(q) s: the damping follows the configuration (e = ė = 0 → s = 0)."""
    ctrl = make_controller("slotine-li", panda.model, friction_feedforward=False)
    rng = np.random.default_rng(2)
    coords = panda.home() + rng.uniform(-1, 1, 7)
    q, v = panda.configuration(coords), rng.normal(size=7)
    e = rng.uniform(-0.01, 0.01, 7)
    qd = panda.configuration(coords - e)
    vd, ad = v - 0.1, rng.normal(size=7)
    tau = ctrl.compute(0.0, q, v, TrajectoryPoint(qd, vd, ad))
    s = 0.1 + 100.0 * e
    nom = ctrl.dynamics
    vr, ar = vd - 100.0 * e, ad - 100.0 * 0.1
    by_hand = (nom.mass_matrix(q) @ ar + nom.coriolis_matrix(q, v) @ vr + nom.gravity(q)
               - 100.0 * nom.mass_matrix(q) @ s)
    np.testing.assert_allclose(tau, by_hand, rtol=1e-9, atol=1e-9)


def test_explicit_kd_matrix_is_constant(panda):
    m = make_controller("slotine-li", panda.model).dynamics.mass_matrix(pin.neutral(panda.model))
    ctrl = make_controller("slotine-li", panda.model, kd=(5 * m).tolist())
    np.testing.assert_allclose(ctrl.kd, 5 * m, rtol=1e-14)
    assert ctrl.damping_rate is None and "damping_rate" not in ctrl.gains()


def panda_setup(panda):
    nominal = perturb(panda.model, 0.3, seed=0)
    plant = PinocchioPlant(panda.model)  # no friction, no disturbance
    reference = default_reference(panda.home(), panda.joint_range())
    q0 = panda.configuration(reference.evaluate(0.0)[0] + 0.1)
    return nominal, plant, reference, q0


def test_closed_loop_beats_computed_torque(panda):
    """Where the feedback loop is soft (ω = 10 rad/s for both), the adaptation shows."""
    nominal, plant, reference, q0 = panda_setup(panda)
    runs = {}
    for name in ("computed-torque", "slotine-li"):
        ctrl = make_controller(name, nominal, bandwidth=10.0)
        runs[name] = simulate(plant, ctrl, reference, 3.0, q0=q0)
    err = {k: np.linalg.norm(r.error, axis=1) for k, r in runs.items()}
    t = runs["slotine-li"].t
    last = t >= 2.0

    def rms(x):
        return float(np.sqrt(np.mean(x[last] ** 2)))

    # Measured: computed torque ≈ 0.19 rad, Slotine–Li ≈ 0.048 rad over the last second
    # (default γ = 50/ω² = 0.5 at ω = 10).
    assert rms(err["slotine-li"]) < 0.35 * rms(err["computed-torque"])
    assert err["slotine-li"][last].max() < 0.5 * err["slotine-li"][t < 1.0].max()
    diag = runs["slotine-li"].diagnostics
    assert diag["s"].shape == (len(t), 7) and diag["pi_hat_norm"].shape == (len(t),)
    assert diag["pi_hat_norm"][0] == 0.0 and diag["pi_hat_norm"][-1] > 0.0
    np.testing.assert_array_equal(diag["tau"], runs["slotine-li"].tau)


def test_lyapunov_function_decreases(panda):
    """V = ½ sᵀ M(q) s + ½ π̃ᵀ Γ⁻¹ π̃ with the true M and π: V̇ = −sᵀ KD(q) s ≤ 0.

    KD(q) = ω M0(q) (the default) is positive definite at every q, which is all the proof needs.
    """
    nominal, plant, reference, q = panda_setup(panda)
    ctrl = make_controller("slotine-li", nominal, bandwidth=10.0, gamma=5.0)
    true = Dynamics(panda.model)
    pi_true = true.parameters()
    dt, v = 1e-3, np.zeros(7)
    values, dissipation = [], []
    for k in range(1500):
        t = k * dt
        qd_c, vd, ad = reference.evaluate(t)
        tau = ctrl.compute(t, q, v, TrajectoryPoint(panda.configuration(qd_c), vd, ad))
        s = ctrl.diagnostics()["s"]
        pt = ctrl.pi_hat - pi_true
        values.append(0.5 * s @ true.mass_matrix(q) @ s
                      + 0.5 * pt @ (pt / ctrl.adaptation_gain))
        dissipation.append(ctrl.damping_rate * s @ ctrl.dynamics.mass_matrix(q) @ s)
        q, v = plant.step(t, q, v, tau, dt)
    values, dissipation = np.array(values), np.array(dissipation)
    steps = np.diff(values)
    # Non-increasing up to the sampling error, which is small against the dissipation per step.
    assert np.all(steps <= 1e-3 * values[:-1])
    assert np.all(steps <= -0.5 * dt * dissipation[:-1] + 1e-6 * values[0])
    assert values[-1] < 0.5 * values[0]
