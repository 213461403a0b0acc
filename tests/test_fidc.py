"""FIDC, eq. (52): torque by hand on the paper's two-link arm, validation, closed loop."""

import numpy as np
import pytest

from ftnn.analysis.metrics import chattering
from ftnn.controllers import CONTROLLERS, make_controller
from ftnn.controllers.fidc import FIDC, FIDCParams
from ftnn.errors import DimensionError, ParameterError
from ftnn.model.friction import Friction
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import SinusoidalDisturbance
from ftnn.references.trajectories import Sinusoid, TrajectoryPoint
from ftnn.robot import load_nominal_urdf, load_robot
from ftnn.simulation import simulate

# closed loops from an offset start command beyond the fixtures' URDF effort limits (tested
# in test_effort.py); the warning is not what these tests are about
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

# The paper's FIDC gains (Section 5.1); the generic defaults follow the tuning rule instead.
PAPER = {"kp": 1000.0, "kd": 500.0}

# The paper's actual arm, eq. (51): p1..p4 [kg·m²] and friction (Section 5.1).
P1, P2, P3, P4 = 0.0398, 0.0026, -0.0015, 0.0081
FV, FC = (0.534684, 0.001), (0.81958, 0.002)


@pytest.fixture(scope="module")
def arm():
    return load_robot("two_link_planar")


def hand_state():
    """q2 = 0, so cos q2 = 1, sin q2 = 0: M = [[p1+p2+2p3, p2+p3], [p2+p3, p2]], b = p4."""
    q = np.array([0.3, 0.0])
    v = np.array([0.5, -0.2])
    ref = TrajectoryPoint(q=np.array([0.26, 0.01]), v=np.array([0.41, -0.11]), a=np.array([1.0, -2.0]))
    return q, v, ref  # e = [0.04, -0.01], ė = [0.09, -0.09]


def hand_torque(sig_e, sig_de, kp=1000.0, kd=500.0):
    m11, m12, m22 = P1 + P2 + 2 * P3, P2 + P3, P2  # 0.0394, 0.0011, 0.0026
    a_cmd = np.array([1.0, -2.0]) - kp * np.asarray(sig_e) - kd * np.asarray(sig_de)
    m_a = np.array([m11 * a_cmd[0] + m12 * a_cmd[1], m12 * a_cmd[0] + m22 * a_cmd[1]])
    b, v1, v2 = P4, 0.5, -0.2
    c_v = np.array([-2 * b * v2 * v1 - b * v2 * v2, b * v1 * v1])  # eq. (51)'s C q̇
    return m_a + c_v


def test_registered():
    assert CONTROLLERS["fidc"] is FIDC


def test_torque_by_hand_square_root_exponents(arm):
    # α1 = α2 = 0.5: Sig(e)^½ = [0.2, -0.1], Sig(ė)^½ = [0.3, -0.3]
    # a_cmd = [1 - 200 - 150, -2 + 100 + 150] = [-349, 248]
    # M a = [0.0394·(-349) + 0.0011·248, 0.0011·(-349) + 0.0026·248] = [-13.4778, 0.2609]
    # C q̇ = [-2·0.0081·(-0.2)·0.5 - 0.0081·0.04, 0.0081·0.25] = [0.001296, 0.002025]
    ctrl = make_controller("fidc", arm.model, alpha1=0.5, alpha2=0.5, **PAPER,
                           friction_feedforward=False)  # eq. (52) as printed
    q, v, ref = hand_state()
    tau = ctrl.compute(0.0, q, v, ref)
    np.testing.assert_allclose(tau, [-13.476504, 0.262925], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tau, hand_torque([0.2, -0.1], [0.3, -0.3]), atol=1e-12)


def test_torque_by_hand_with_paper_friction(arm):
    # F0 = [0.534684·0.5 + 0.81958·sgn(0.5), 0.001·(-0.2) + 0.002·sgn(-0.2)] = [1.086922, -0.0022]
    friction = Friction.create(2, FV, FC)
    ctrl = make_controller("fidc", arm.model, friction=friction, alpha1=0.5, alpha2=0.5,
                           **PAPER)
    q, v, ref = hand_state()
    tau = ctrl.compute(0.0, q, v, ref)
    np.testing.assert_allclose(tau, [-13.476504 + 1.086922, 0.262925 - 0.0022], atol=1e-12)


def test_torque_by_hand_paper_exponents(arm):
    # Default α1 = 0.7, α2 = 2·0.7/1.7 = 0.8235...; Sig(x)^α = |x|^α sgn(x), sgn(0) = 0.
    ctrl = make_controller("fidc", arm.model, **PAPER, friction_feedforward=False)
    assert ctrl.alpha1 == 0.7
    assert ctrl.alpha2 == pytest.approx(1.4 / 1.7)
    a2 = 1.4 / 1.7
    q, v, ref = hand_state()
    expected = hand_torque([0.04**0.7, -(0.01**0.7)], [0.09**a2, -(0.09**a2)])
    np.testing.assert_allclose(ctrl.compute(0.0, q, v, ref), expected, atol=1e-12)


def test_zero_error_gives_feedforward(arm):
    # e = ė = 0: Sig(0) = 0, τ = M0 q̈d + C0 q̇ (+ G0 = 0 on the horizontal arm), plus the
    # URDF's friction fed forward on q̇d (fv q̇d + fc sgn q̇d; none with friction_feedforward off).
    ctrl = make_controller("fidc", arm.model)
    q, v = np.array([0.3, 0.0]), np.array([0.5, -0.2])
    ref = TrajectoryPoint(q.copy(), v.copy(), np.array([1.0, -2.0]))
    fv, fc = np.array(arm.model.damping), np.array(arm.model.friction)
    assert np.any(fv > 0) and np.any(fc > 0)
    np.testing.assert_allclose(ctrl.compute(0.0, q, v, ref),
                               hand_torque([0, 0], [0, 0]) + fv * v + fc * np.sign(v), atol=1e-12)
    off = make_controller("fidc", arm.model, friction_feedforward=False)
    np.testing.assert_allclose(off.compute(0.0, q, v, ref), hand_torque([0, 0], [0, 0]),
                               atol=1e-12)


def test_gravity_included_on_panda():
    panda = load_robot("panda")
    ctrl = make_controller("fidc", panda.model)
    q = panda.configuration(panda.home())
    zero = np.zeros(panda.nv)
    tau = ctrl.compute(0.0, q, zero, TrajectoryPoint(q.copy(), zero, zero))
    np.testing.assert_allclose(tau, ctrl.dynamics.gravity(q), atol=1e-12)
    assert np.abs(tau).max() > 1.0


@pytest.mark.parametrize("alpha1", [0.0, 1.0, 1.5, -0.3, float("nan")])
def test_alpha1_outside_open_interval(arm, alpha1):
    with pytest.raises(ParameterError, match=r"alpha1.*\(0, 1\)"):
        make_controller("fidc", arm.model, alpha1=alpha1)


def test_alpha2_outside_open_interval(arm):
    with pytest.raises(ParameterError, match=r"alpha2.*\(0, 1\)"):
        make_controller("fidc", arm.model, alpha2=1.2)


@pytest.mark.parametrize("name", ["kp", "kd"])
@pytest.mark.parametrize("value", [-1.0, 0.0, (100.0, -5.0)])
def test_gains_must_be_positive(arm, name, value):
    with pytest.raises(ParameterError, match=rf"{name} must be > 0"):
        make_controller("fidc", arm.model, **{name: value})


@pytest.mark.parametrize("name", ["kp", "kd"])
def test_gain_shape(arm, name):
    with pytest.raises(DimensionError, match=rf"{name} must be a scalar or have shape \(2,\)"):
        make_controller("fidc", arm.model, **{name: (1.0, 2.0, 3.0)})


def test_per_joint_gains_and_params_instance(arm):
    ctrl = FIDC(arm.model, FIDCParams(kp=(1000.0, 800.0), kd=(500.0, 400.0)))
    np.testing.assert_array_equal(ctrl.kp, [1000.0, 800.0])
    np.testing.assert_array_equal(ctrl.kd, [500.0, 400.0])
    with pytest.raises(ParameterError, match="unknown parameter"):
        make_controller("fidc", arm.model, k1=3.0)


def paper_run(arm, control_dt, duration=2.0):
    """The paper's simulation (Section 5.1): actual arm with friction and disturbance, estimated
    arm (and its friction) as nominal, qd = sin(2πt), q(0) = [0.2, 0.2], the paper's gains."""
    nominal = load_nominal_urdf(arm, "two_link_planar_estimated")
    plant = PinocchioPlant(arm.model, friction=Friction.create(2, FV, FC),
                  disturbance=SinusoidalDisturbance(amplitude=[0.2, 0.1], omega=10.0))
    ctrl = make_controller("fidc", nominal, friction=Friction.from_model(nominal), **PAPER)
    reference = Sinusoid(amplitude=[1.0, 1.0], omega=2 * np.pi)
    return simulate(plant, ctrl, reference, duration, control_dt=control_dt,
                    q0=np.array([0.2, 0.2]))


def test_closed_loop_paper_setup_at_0_1ms_bounded_without_chatter(arm):
    res = paper_run(arm, 1e-4)
    assert res.status == "ok"
    err = np.abs(res.error)
    assert err.max() <= 0.21  # never worse than the initial offset of 0.2 rad
    assert err[res.t >= 1.0].max() < 0.02
    # The start (ė(0) = −2π rad/s) commands ~110 N·m for a few samples; then it settles below
    # the arm's 20 N·m effort limit, without chattering.
    late = res.t >= 0.1
    assert np.abs(res.tau[late]).max() < 10.0
    assert np.abs(np.diff(res.tau[late], axis=0)).max() < 2.0


def test_sampled_velocity_loop_gain(arm):
    """Why 1 ms fails: with τ held over dt, ė_{k+1} ≈ (1 − λ Kd dt) ė_k along an eigenvector of
    M⁻¹M0 (eigenvalue λ); stable only if λ Kd dt < 2 (less still with Sig^α2, whose gain grows
    as ė → 0)."""
    nominal = load_nominal_urdf(arm, "two_link_planar_estimated")
    true, nom = make_controller("fidc", arm.model), make_controller("fidc", nominal)
    lam = []
    for q2 in np.linspace(-1.0, 1.0, 21):  # the range of the reference qd2 = sin(2πt)
        q = np.array([0.0, q2])
        m, m0 = true.dynamics.mass_matrix(q), nom.dynamics.mass_matrix(q)
        lam.append(np.linalg.eigvals(np.linalg.solve(m, m0)).real.max())
    kd = 500.0
    assert min(lam) * kd * 1e-3 > 3.0  # 1 ms: unstable everywhere along the reference
    assert max(lam) * kd * 1e-4 < 1.0  # 0.1 ms: well inside the margin


def test_paper_setup_is_unstable_at_1ms(arm):
    """A finding, pinned: with the estimated arm as nominal, FIDC's paper gains are unstable under
    a 1 ms zero-order hold (the estimated M0 overestimates the inertia, λmax(M⁻¹M0) ≈ 6–14 along
    the reference, so the velocity loop gain λmax·Kd·dt ≈ 3–7 > 2; see
    test_sampled_velocity_loop_gain). The error grows to radians and the torque to kN·m (with
    the viscous friction in a backward-Euler step the run stayed bounded; with it in the RK4
    stages it grows until the divergence check stops the run); at 0.1 ms the same law tracks
    (test above)."""
    from ftnn.errors import SimulationDiverged

    try:
        res = paper_run(arm, 1e-3)
    except SimulationDiverged as exc:
        res = exc.result
    assert np.abs(res.error).max() > 1.0  # rad
    assert np.abs(res.tau).max() > 1e3  # N·m
    assert np.all(chattering(res) > 1e5)  # N·m/s


def test_closed_loop_exact_nominal_at_1ms(arm):
    plant = PinocchioPlant(arm.model, friction=Friction.create(2, FV, FC),
                  disturbance=SinusoidalDisturbance(amplitude=[0.2, 0.1], omega=10.0))
    ctrl = make_controller("fidc", arm.model, friction=Friction.create(2, FV, FC), **PAPER)
    reference = Sinusoid(amplitude=[1.0, 1.0], omega=2 * np.pi)
    res = simulate(plant, ctrl, reference, 2.0, q0=np.array([0.2, 0.2]))
    err = np.abs(res.error)
    assert err.max() <= 0.21
    assert err[res.t >= 1.0].max() < 0.02


def test_default_gains_by_hand_from_the_bandwidth(arm):
    # Rule 4 (docs/tuning.md): Kp = ω² e0^(1−α1), Kd = 2ω (ω e0)^(1−α2), e0 = 1e-3 rad.
    # 1 ms → ω = 100: Kp = 1e4 · 10^-0.9 = 1258.925, Kd = 200 · 0.1^(0.3/1.7) = 200 · 0.6660846.
    ctrl = make_controller("fidc", arm.model)
    np.testing.assert_allclose(ctrl.kp, [1258.925411794167] * 2, rtol=1e-12)
    np.testing.assert_allclose(ctrl.kd, [133.21693] * 2, rtol=1e-7)
    # ω = 20 rad/s (5 ms): Kp = 400 · 10^-0.9 = 50.357, Kd = 40 · 0.02^(0.3/1.7) = 40 · 0.501397.
    slow = make_controller("fidc", arm.model, control_dt=5e-3)
    np.testing.assert_allclose(slow.kp, [50.35702] * 2, rtol=1e-6)
    np.testing.assert_allclose(slow.kd, [20.05588] * 2, rtol=1e-6)
    # At |e| = e0 and |ė| = ω e0 the secant gains equal the linear loop's ω² and 2ω.
    e0 = 1e-3
    assert ctrl.kp[0] * e0**ctrl.alpha1 / e0 == pytest.approx(1e4)
    assert ctrl.kd[0] * (100 * e0) ** ctrl.alpha2 / (100 * e0) == pytest.approx(200.0)
    assert ctrl.gains() == {"kp": ctrl.kp, "kd": ctrl.kd, "alpha1": 0.7, "alpha2": ctrl.alpha2}
    # Another error scale: e0 = 0.01 → Kp = 1e4 · 0.01^0.3 = 2511.886, Kd = 200 · 1^… = 200.
    wide = make_controller("fidc", arm.model, error_scale=0.01)
    np.testing.assert_allclose(wide.kp, [2511.886431509580] * 2, rtol=1e-12)
    np.testing.assert_allclose(wide.kd, [200.0] * 2, rtol=1e-12)
    with pytest.raises(ParameterError, match="error_scale must be finite and > 0"):
        make_controller("fidc", arm.model, error_scale=0.0)


def test_explicit_gains_win_over_the_bandwidth(arm):
    ctrl = make_controller("fidc", arm.model, bandwidth=7.0, **PAPER)
    np.testing.assert_array_equal(ctrl.kp, [1000.0, 1000.0])
    np.testing.assert_array_equal(ctrl.kd, [500.0, 500.0])


def test_paper_preset_keeps_the_paper_gains():
    """The paper's presets pass Kp = 1000, Kd = 500 explicitly: the rule never touches them."""
    from ftnn.paper import scenario as paper_scenario
    from ftnn.scenario import build

    for experiment in (False, True):
        ctrl = build(paper_scenario("fidc", experiment=experiment)).controller
        np.testing.assert_array_equal(ctrl.kp, [1000.0, 1000.0])
        np.testing.assert_array_equal(ctrl.kd, [500.0, 500.0])
        assert ctrl.alpha1 == 0.7
