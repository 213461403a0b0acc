import numpy as np
import pinocchio as pin
import pytest

from ftnn.errors import ParameterError
from ftnn.model.dynamics import Dynamics
from ftnn.model.friction import Friction
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import SinusoidalDisturbance, StepDisturbance
from ftnn.plants.pinocchio import FLIGHT
from ftnn.robot import load_robot
from ftnn.validation import check_steps


def energy(dyn, q, v):
    return dyn.kinetic_energy(q, v) + dyn.potential_energy(q)


def test_passive_plant_conserves_energy_over_5s(panda):
    """No friction, no disturbance, zero torque: RK4 at 1 ms keeps the total energy within
    1e-5 of the peak kinetic energy over 5 s (the Panda falling and swinging under gravity)."""
    plant = PinocchioPlant(panda.model)
    dyn = Dynamics(panda.model)
    q = panda.configuration(panda.home() + 0.3)
    v = np.zeros(7)
    e0 = energy(dyn, q, v)
    h, drift, zero = 1e-3, 0.0, np.zeros(7)
    speed, peak_kinetic = 0.0, 0.0
    for k in range(5000):
        q, v = plant.step(k * h, q, v, zero, h)
        drift = max(drift, abs(energy(dyn, q, v) - e0))
        speed = max(speed, np.abs(v).max())
        peak_kinetic = max(peak_kinetic, dyn.kinetic_energy(q, v))
    assert speed > 1.0 and peak_kinetic > 1.0  # it really moved [rad/s], [J]
    assert drift < 1e-5 * peak_kinetic


def test_continuous_joint_energy_and_wrapping(pendulum_continuous):
    r = pendulum_continuous
    plant, dyn = PinocchioPlant(r.model), Dynamics(r.model)
    q, v = r.configuration(np.array([3.0, 0.0])), np.array([4.0, 0.0])
    e0 = energy(dyn, q, v)
    for k in range(3000):
        q, v = plant.step(k * 1e-3, q, v, np.zeros(2), 1e-3)
    assert abs(energy(dyn, q, v) - e0) < 1e-6
    np.testing.assert_allclose(q[0::2] ** 2 + q[1::2] ** 2, 1.0, atol=1e-12)  # (cos, sin) pairs


def test_viscous_friction_dissipates_at_the_rate_fv_v2(panda):
    """Passive arm with viscous friction: the energy only decreases, and the loss equals
    ∫ fv v² dt up to the error of the trapezoid quadrature of that integral (the step itself
    is fourth order: the friction is in the RK4 stages): 10x shorter step, ~100x smaller
    mismatch (a first-order friction step would give ~10x)."""
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.5))
    dyn = Dynamics(panda.model)

    def mismatch(h, duration=0.5):
        q, v = panda.configuration(panda.home()), np.ones(7)
        e0 = e_prev = energy(dyn, q, v)
        dissipated = 0.0
        for k in range(int(round(duration / h))):
            q_next, v_next = plant.step(k * h, q, v, np.zeros(7), h)
            dissipated += 0.5 * h * 0.5 * (v @ v + v_next @ v_next)
            q, v = q_next, v_next
            e = energy(dyn, q, v)
            assert e <= e_prev + 1e-9
            e_prev = e
        return abs((e0 - e_prev) / dissipated - 1.0)

    coarse, fine = mismatch(1e-3), mismatch(1e-4)
    assert fine < 1e-5
    assert 50 < coarse / fine < 200


def _tracking_run(plant, robot, h, duration=2.0):
    """q (2001, nq) every 1 ms of 2 s under τ = G(q) + 2 sin(3t + j), computed each 1 ms and
    held over it (so every step length sees the same input), from home + 0.2 at rest."""
    dyn = Dynamics(robot.model)
    n = int(round(1e-3 / h))
    q, v = robot.configuration(robot.home() + 0.2), np.zeros(robot.nv)
    out = [q]
    for k in range(int(round(duration / 1e-3))):
        tau = dyn.gravity(q) + 2.0 * np.sin(3.0 * k * 1e-3 + np.arange(robot.nv))
        for i in range(n):
            q, v = plant.step(k * 1e-3 + i * h, q, v, tau, h)
        out.append(q)
    return np.array(out)


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_viscous_friction_is_integrated_to_fourth_order(name, two_link, panda):
    """Viscous friction 0.5 at 1 ms: the trajectory stays within 1e-6 rad of a 1e-4 s run over
    2 s (issue 22: within 1e-6 of 1e-5 s; RK4's own error at 1e-4 s is 1e4 times smaller than
    at 1 ms, so the 1e-4 s run is as good a reference), and halving the step divides the error
    by ~16 (a backward-Euler friction step: by 2, with an error of 2e-4 rad here)."""
    robot = {"two_link": two_link, "panda": panda}[name]
    plant = PinocchioPlant(robot.model, friction=Friction.create(robot.nv, viscous=0.5))
    explicit, implicit = plant.viscous_split(1e-3)
    np.testing.assert_array_equal(explicit, 0.5)  # not stiff: in the RK4 stages
    np.testing.assert_array_equal(implicit, 0.0)
    reference = _tracking_run(plant, robot, 1e-4)
    e1 = np.abs(_tracking_run(plant, robot, 1e-3) - reference).max()
    e2 = np.abs(_tracking_run(plant, robot, 5e-4) - reference).max()
    assert e1 < 1e-6
    assert 10 < e1 / e2 < 24


def test_stiff_joints_only_are_implicit():
    """xarm7's URDF damping at 1 ms: the stiff wrist (h fv (M⁻¹)_jj > STIFF) goes to the
    implicit step, the shoulder pitch (joint 2) stays in the RK4 stages; at 0.1 ms fewer joints are stiff."""
    from ftnn.plants.pinocchio import STIFF

    r = load_robot("xarm7")
    friction = Friction.from_model(r.model)
    plant = PinocchioPlant(r.model, friction=friction)
    m_inv = np.diagonal(Dynamics(r.model).mass_matrix_inverse(pin.neutral(r.model)))
    fv = np.array(friction.viscous)
    for h in (1e-3, 1e-4):
        explicit, implicit = plant.viscous_split(h)
        stiff = h * fv * m_inv > STIFF
        np.testing.assert_array_equal(implicit, np.where(stiff, fv, 0.0))
        np.testing.assert_array_equal(explicit + implicit, fv)
    assert plant.viscous_split(1e-3)[1][-1] > 0 and plant.viscous_split(1e-3)[0][1] > 0
    assert np.count_nonzero(plant.viscous_split(1e-4)[1]) < np.count_nonzero(
        plant.viscous_split(1e-3)[1])


def test_a_damping_mode_shared_by_joints_is_implicit():
    """Four joints each at h fv (M⁻¹)_jj = 0.45 (under STIFF) coupled by 0.44: together a mode at
    0.45 + 3·0.44 = 1.77 > STIFF_MODE, so one joint goes implicit and the other three's mode is
    0.45 + 2·0.44 = 1.33. The diagonal rule alone kept all four explicit."""
    from ftnn.plants.pinocchio import STIFF, STIFF_MODE, stiff_joints

    h, fv = 1e-3, np.ones(4)
    m_inv = (np.full((4, 4), 0.44) + 0.01 * np.eye(4)) / h
    diagonal = h * fv * np.diagonal(m_inv) > STIFF
    assert not diagonal.any()
    stiff = stiff_joints(m_inv, fv, h, diagonal)
    assert stiff.sum() == 1
    e = ~stiff
    assert np.linalg.eigvalsh(h * m_inv[np.ix_(e, e)]).max() <= STIFF_MODE
    assert not diagonal.any()  # the joints given are not changed in place


def test_split_configurations_are_valid_configurations(pendulum_continuous, two_link):
    """Continuous joints keep unit (cos, sin) (their ±1.01 'limits' are not a range to centre:
    PR2's centre was (0, 0), a NaN M⁻¹); bounded joints stay within their limits."""
    from ftnn.plants.pinocchio import split_configurations

    for robot in (pendulum_continuous, two_link):
        model = robot.model
        qs = split_configurations(model)
        assert len(qs) == 10
        for q in qs:
            assert np.isfinite(Dynamics(model).mass_matrix_inverse(q)).all()
            for joint in model.joints[1:]:
                x = q[joint.idx_q:joint.idx_q + joint.nq]
                if joint.nq == 2:
                    assert np.hypot(*x) == pytest.approx(1.0)
                else:
                    lo = model.lowerPositionLimit[joint.idx_q]
                    hi = model.upperPositionLimit[joint.idx_q]
                    assert lo <= x[0] <= hi


def test_icub_damping_modes_stay_explicit_only_where_stable():
    """iCub's URDF gives fv = 1 N·m·s/rad on every joint. No joint is stiff on the diagonal at
    the neutral configuration, but at the centre of its limits the arms' coupled modes reach
    h λmax(M⁻¹ Fe) = 6 at 1 ms, past RK4's 2.8: every controller diverged within 13 ms (issue 30).
    The split now holds h λmax ≤ STIFF_MODE for the explicit joints at every configuration it
    checks, and a default computed-torque run with the exact model stays bounded."""
    import warnings

    from ftnn.plants.pinocchio import STIFF_MODE, split_configurations
    from ftnn.scenario import Scenario, build, simulate_setup

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = load_robot("icub_reduced", repair_inertia=True)
        plant = PinocchioPlant(r.model, friction=Friction.from_model(r.model))
        explicit, implicit = plant.viscous_split(1e-3)
        np.testing.assert_array_equal(explicit + implicit, 1.0)
        dyn = Dynamics(r.model)
        e = explicit > 0
        for q in split_configurations(r.model):
            m_inv = dyn.mass_matrix_inverse(q)
            assert 1e-3 * np.linalg.eigvalsh(m_inv[np.ix_(e, e)]).max() <= STIFF_MODE + 1e-12
        centre = split_configurations(r.model)[1]
        assert 1e-3 * np.linalg.eigvalsh(dyn.mass_matrix_inverse(centre)).max() > 2.8
        setup = build(Scenario(robot="icub_reduced", repair_inertia=True,
                               controller="computed-torque", perturb=0.0, duration=0.1))
        result = simulate_setup(setup)
    assert result.status == "ok"
    assert np.abs(result.error).max() < 0.01


def test_stiff_urdf_damping_stays_stable_at_1ms():
    """xarm7's URDF gives its wrist fv = 2 N·m·s/rad on a link of 1.4e-4 kg·m² (fv/M ≈ 1.5e4 /s):
    explicit RK4 at 1 ms would blow up; the implicit friction step decays like the exact motion."""
    r = load_robot("xarm7")
    plant = PinocchioPlant(r.model, friction=Friction.from_model(r.model))
    dyn = Dynamics(r.model)
    q, v = r.configuration(r.home()), np.full(r.nv, 0.5)
    e_prev = energy(dyn, q, v)
    for k in range(1000):  # passive: friction may only remove energy
        q, v = plant.step(k * 1e-3, q, v, np.zeros(r.nv), 1e-3)
        e = energy(dyn, q, v)
        assert np.all(np.isfinite(v)) and e <= e_prev + 1e-9
        e_prev = e
    assert abs(v[-1]) < 0.5  # the stiffly damped wrist did not run away


def _single_joint():
    """The Panda with every joint but joint 1 locked: a vertical axis, no gravity torque."""
    return load_robot("panda", lock=[f"panda_joint{i}" for i in range(2, 8)])


def test_coulomb_sticks_without_chatter_or_creep():
    r = _single_joint()
    plant = PinocchioPlant(r.model, friction=Friction.create(1, coulomb=2.0))
    q, v = r.configuration(np.array([0.1])), np.zeros(1)
    q0 = q.copy()
    for k in range(5000):  # 5 s of a 1.5 N·m push under 2 N·m of Coulomb friction
        q, v = plant.step(k * 1e-3, q, v, np.array([1.5]), 1e-3)
        assert v[0] == 0.0
    np.testing.assert_array_equal(q, q0)


def test_coulomb_slides_with_net_torque_and_stops():
    r = _single_joint()
    dyn = Dynamics(r.model)
    plant = PinocchioPlant(r.model, friction=Friction.create(1, coulomb=2.0))
    q, v = r.configuration(np.array([0.0])), np.zeros(1)
    m = dyn.mass_matrix(q)[0, 0]
    for k in range(1000):  # 1 s at 3 N·m: accelerates at (3 − 2)/m
        q, v = plant.step(k * 1e-3, q, v, np.array([3.0]), 1e-3)
    np.testing.assert_allclose(v[0], 1.0 / m, rtol=1e-9)
    np.testing.assert_allclose(q[0], 0.5 / m, rtol=1e-3)
    speeds = []
    for k in range(3000):  # released: decelerates at 2/m, stops at t = v m / 2 and stays stopped
        q, v = plant.step(k * 1e-3, q, v, np.zeros(1), 1e-3)
        speeds.append(v[0])
    speeds = np.array(speeds)
    assert np.all(speeds >= 0) and np.all(speeds[-1000:] == 0.0)
    stop = np.argmax(speeds == 0.0) * 1e-3
    assert abs(stop - 0.5) < 2e-3  # v = 1/m, deceleration 2/m → 0.5 s


def test_coulomb_holds_panda_against_gravity_when_strong_enough(panda):
    dyn = Dynamics(panda.model)
    q = panda.configuration(panda.home() + 0.2)
    g = np.abs(dyn.gravity(q))
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, coulomb=g + 1.0))
    v = np.zeros(7)
    q_start = q.copy()
    for k in range(2000):
        q, v = plant.step(k * 1e-3, q, v, np.zeros(7), 1e-3)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_allclose(q, q_start, atol=1e-12)


def test_disturbance_sign_of_eq_40(panda):
    """τd enters as M q̈ + C q̇ + G + τd = τ: applying τ = G + τd gives q̈ = 0."""
    dyn = Dynamics(panda.model)
    d = StepDisturbance(amplitude=np.arange(1.0, 8.0), t_start=0.0)
    plant = PinocchioPlant(panda.model, disturbance=d)
    q, v = panda.configuration(panda.home()), np.zeros(7)
    a = plant.acceleration(0.0, q, v, dyn.gravity(q) + d(0.0)).a
    np.testing.assert_allclose(a, 0.0, atol=1e-9)
    a_minus, _, tau_d = plant.acceleration(0.0, q, v, dyn.gravity(q))
    np.testing.assert_array_equal(tau_d, d(0.0))
    np.testing.assert_allclose(dyn.mass_matrix(q) @ a_minus, -d(0.0), atol=1e-9)


def test_sinusoidal_disturbance_values():
    d = SinusoidalDisturbance(amplitude=[0.2, 0.1], omega=10.0)
    np.testing.assert_allclose(d(0.3), [0.2 * np.sin(3.0), 0.1 * np.sin(3.0)])


def test_saturation_clips_at_effort_limits(panda):
    plant = PinocchioPlant(panda.model, effort_limit=panda.effort_limit)
    tau = np.array([100.0, -100, 10, 10, 20, -20, 5])
    np.testing.assert_array_equal(plant.saturate(tau), [87, -87, 10, 10, 12, -12, 5])
    assert PinocchioPlant(panda.model).saturate(tau) is tau


def test_control_period_must_be_multiple_of_physics_step():
    assert check_steps(1e-3, 1e-3) == 1 and check_steps(2e-3, 5e-4) == 4
    with pytest.raises(ParameterError, match="integer multiple.*ratio is 2.5"):
        check_steps(2.5e-3, 1e-3)
    with pytest.raises(ParameterError, match="physics_dt must be finite and > 0"):
        check_steps(1e-3, 0.0)


def test_rk4_convergence_order(two_link):
    """Halving the step divides the error of a smooth free motion by ~16 (fourth order)."""
    plant = PinocchioPlant(two_link.model)

    def run(h, T=0.5):
        q, v = np.array([0.2, 0.4]), np.array([3.0, -2.0])
        for k in range(int(round(T / h))):
            q, v = plant.step(k * h, q, v, np.array([0.1, 0.05]), h)
        return np.concatenate([q, v])

    ref = run(1.25e-4)
    e1, e2 = np.linalg.norm(run(4e-3) - ref), np.linalg.norm(run(2e-3) - ref)
    assert 12 < e1 / e2 < 20


def test_sample_equation_of_motion_holds_while_joints_stick(panda):
    """At every recorded sample, M a + C v + G + tau_friction + tau_disturbance = tau_applied, also
    when Coulomb friction holds a joint (then a = 0 there, not the unresisted load)."""
    from ftnn.controllers import make_controller
    from ftnn.references.trajectories import Quintic
    from ftnn.simulation import simulate

    dyn = Dynamics(panda.model)
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=3.0))
    ctrl = make_controller("pd-gravity", panda.model, bandwidth=5.0)
    home = panda.home()
    ref = Quintic(start=home, goal=home + 0.2, duration=0.5, t0=0.2)
    r = simulate(plant, ctrl, ref, 1.5, q0=panda.configuration(home))
    stuck_samples = 0
    for k in range(0, r.steps + 1, 7):
        lhs = dyn.inverse_dynamics(r.q[k], r.v[k], r.a[k]) + r.tau_friction[k] + r.tau_disturbance[k]
        np.testing.assert_allclose(lhs, r.tau_applied[k], atol=1e-8)
        rest = r.v[k] == 0.0
        np.testing.assert_array_equal(r.a[k][rest], 0.0)
        assert np.all(np.abs(r.tau_friction[k][rest]) <= 3.0 + 1e-9)
        stuck_samples += int(rest.any())
    assert stuck_samples > 5  # the case under test really happened


def test_vector_space_shortcut_is_pinocchios_arithmetic(panda, pendulum_continuous):
    """Where every joint is revolute/prismatic the step adds with NumPy instead of calling
    pin.integrate/difference: the same numbers bit for bit, with friction and a disturbance."""
    assert PinocchioPlant(panda.model).vector_space
    assert not PinocchioPlant(pendulum_continuous.model).vector_space
    def make():
        return PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=0.3),
                     disturbance=SinusoidalDisturbance(np.full(7, 0.5), 10.0))

    fast, slow = make(), make()
    slow._vector_space = False  # the general path: pin.integrate / pin.difference
    q, v, tau = panda.configuration(panda.home() + 0.2), np.linspace(-1, 1, 7), np.full(7, 2.0)
    qf, vf, qs, vs = q, v, q, v
    for k in range(200):
        qf, vf = fast.step(k * 1e-3, qf, vf, tau, 1e-3)
        qs, vs = slow.step(k * 1e-3, qs, vs, tau, 1e-3)
    np.testing.assert_array_equal(qf, qs)
    np.testing.assert_array_equal(vf, vs)
    assert (vf == 0.0).any()  # the zero joint velocity stuck at some point: the box's slow path ran


def test_disturbance_is_evaluated_once_per_instant_and_read_only(panda):
    """A step asks for τd at its three RK4 instants in one ``at_times`` call (a subclass with
    its own ``__call__`` is called once per instant); acceleration() once, read-only."""
    calls = []

    class Counted(SinusoidalDisturbance):
        def __call__(self, t):
            calls.append(t)
            return super().__call__(t)

    d = Counted(np.full(7, 0.5), 10.0)
    plant = PinocchioPlant(panda.model, disturbance=d)
    q, v, tau = panda.configuration(panda.home()), np.zeros(7), np.zeros(7)
    plant.step(0.0, q, v, tau, 1e-3)
    assert calls == [0.0, 0.5e-3, 1e-3]
    calls.clear()
    instant = plant.acceleration(1e-3, q, v, tau)
    assert calls == [1e-3]
    np.testing.assert_array_equal(instant.disturbance, SinusoidalDisturbance(np.full(7, 0.5))(1e-3))
    with pytest.raises(ValueError, match="read-only"):
        instant.disturbance[0] += 1.0


def test_a_zero_effort_limit_is_no_limit(two_link):
    """A URDF's effort 0 means "not given": the plant does not clip that joint, the controller's
    anti-windup does not pause it (both as ftnn.plants.effort's report reads it)."""
    from ftnn.controllers import make_controller

    plant = PinocchioPlant(two_link.model, effort_limit=[0.0, 5.0])
    np.testing.assert_array_equal(plant.saturate(np.array([100.0, -100.0])), [100.0, -5.0])
    c = make_controller("nnftc", two_link.model, effort_limit=[0.0, 5.0])
    np.testing.assert_array_equal(c.unsaturated(np.array([100.0, 6.0])), [True, False])


# ----------------------------------------------------------------- Coulomb friction ≫ inertia

_LIGHT_FINGER = """<robot name="finger">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.02 0 0"/><mass value="0.02"/>
    <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.015 0 0"/><mass value="0.01"/>
    <inertia ixx="1e-7" iyy="1e-7" izz="1e-7" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="15" velocity="10"/><dynamics damping="5" friction="8"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.04 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="15" velocity="10"/>
    <dynamics damping="3" friction="5"/></joint>
</robot>
"""


def test_a_light_finger_with_large_coulomb_friction_moves_as_its_friction_lets_it(tmp_path):
    """A planar two-joint finger (axes along gravity: no gravity torque) of 1e-5..1e-4 kg·m²
    with fc = 8 and 5 N·m, pushed 0.3 N·m past each joint's Coulomb level for 20 ms from rest:
    its friction's time constant M/fv is ~1e-5 s, so it slides at v = 0.3/fv (quasi-static).
    One 1 ms step of free flight under fc would move the light joint by ½ h² fc (M⁻¹)_jj ≈ 0.1
    rad (> FLIGHT: the plant predicts its friction); the motion at 1 ms agrees with the
    quasi-static one and with a 10 µs run to 3 %. Before the prediction the 1 ms run moved the
    finger by about a radian."""
    path = tmp_path / "finger.urdf"
    path.write_text(_LIGHT_FINGER)
    model = pin.buildModelFromUrdf(str(path))
    fv, fc = np.array([5.0, 3.0]), np.array([8.0, 5.0])
    friction = Friction.create(2, viscous=fv, coulomb=fc)
    tau, duration = fc + 0.3, 0.02
    expected = 0.3 / fv * duration  # less a transient of ~M/fv ≈ 1e-5 s

    def motion(h):
        plant = PinocchioPlant(model, friction=friction)
        q, v = np.zeros(2), np.zeros(2)
        for k in range(int(round(duration / h))):
            q, v = plant.step(k * h, q, v, tau, h)
        return q, plant

    q_ms, plant = motion(1e-3)
    assert plant.free_flight(1e-3) > FLIGHT and plant.predicts_friction(1e-3)
    # at 1 µs the flight is under FLIGHT, and the stiff viscous friction keeps the prediction
    assert plant.free_flight(1e-6) < FLIGHT and plant.predicts_friction(1e-6)
    q_fine, _ = motion(1e-5)
    np.testing.assert_allclose(q_fine, expected, rtol=0.03)
    np.testing.assert_allclose(q_ms, q_fine, rtol=0.03)


def test_the_prediction_is_off_below_the_flight_rule(two_link):
    """The paper's two-link arm (fc 0.82, 0.002) at 1 ms: one step of free flight under its
    Coulomb torques moves it by ~3e-5 rad < FLIGHT, so its step is the unpredicted one
    (Table 1 unchanged)."""
    fc = np.array([0.82, 0.002])
    plant = PinocchioPlant(two_link.model, friction=Friction.create(2, viscous=0.5, coulomb=fc))
    assert 0.0 < plant.free_flight(1e-3) < FLIGHT
    assert not plant.predicts_friction(1e-3)


def test_the_batch_plant_predicts_as_the_single_plant(tmp_path):
    """PinocchioBatch of the light finger (one run predicting its friction, one with friction
    too weak for the FLIGHT rule, so not predicting) agrees with each run's own step to
    round-off, joints sticking and sliding under an alternating torque."""
    path = tmp_path / "finger.urdf"
    path.write_text(_LIGHT_FINGER)
    model = pin.buildModelFromUrdf(str(path))
    fv = np.array([5.0, 3.0])
    plants = [PinocchioPlant(model, friction=Friction.create(2, viscous=fv, coulomb=fc))
              for fc in (np.array([8.0, 5.0]), np.array([1e-5, 1e-5]))]
    predicts = [p.free_flight(1e-3) > FLIGHT for p in plants]
    assert predicts == [True, False]
    batch = PinocchioPlant.batch(plants)
    assert type(batch).__name__ == "PinocchioBatch"
    q, v = np.zeros((2, 2)), np.zeros((2, 2))
    singles = [(np.zeros(2), np.zeros(2)) for _ in plants]
    for k in range(60):
        tau = np.array([[8.3, -5.3], [0.01, 0.005]]) * (-1) ** (k // 20)
        q, v = batch.step(k * 1e-3, q, v, tau, 1e-3)
        singles = [p.step(k * 1e-3, *s, tau[i], 1e-3) for i, (p, s) in enumerate(zip(plants, singles))]
        for i, (qs, vs) in enumerate(singles):
            # K⁻¹'s round-off (ABA's columns against computeMinverse) is amplified by the
            # stiffness: v⁺ ~ 0.1 rad/s is what the box leaves of b ~ h fc/m ~ 1e3 rad/s
            # (~3e-13 rad/s apart), and that error held in the stages moves q by
            # ~h² (M⁻¹)_jj fv δv ~ 1e-12 rad; neither grows from step to step
            np.testing.assert_allclose(q[i], qs, rtol=1e-10, atol=1e-11)
            np.testing.assert_allclose(v[i], vs, rtol=1e-10, atol=1e-11)
