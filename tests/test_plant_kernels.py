"""The compiled plant (ftnn.kernels.plant) against the NumPy code it replaced, the Coulomb box
solver's conditions, and the batched accelerations."""

from functools import partial

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ftnn import scenario
from ftnn.bench.measure import bench_scenario
from ftnn.errors import DimensionError
from ftnn.kernels.reference import solve_coulomb_box as reference_box
from ftnn.model.dynamics import Dynamics
from ftnn.model.friction import Friction
from ftnn.plants import PinocchioPlant
from ftnn.plants.disturbances import SinusoidalDisturbance, make_disturbance
from ftnn.plants.pinocchio import FLIGHT, STIFF, rk4, solve_coulomb_box, split_configurations, stiff_joints
from ftnn.simulation import simulate

# closed loops from an offset start command beyond the fixtures' URDF effort limits (tested
# in test_effort.py); the warning is not what these tests are about
pytestmark = pytest.mark.filterwarnings("ignore:.*URDF effort limit:ftnn.errors.EffortLimitWarning")

# ----------------------------------------------------------------- the whole step in NumPy
# (RK4 of pin.aba and the friction step, with the package's NumPy box solver as reference)


def reference_split(model, fv, h):
    """The viscous coefficients (explicit, implicit) of the plant's STIFF rule, in NumPy."""
    dyn = Dynamics(model)
    stiff = h * fv * np.diagonal(dyn.mass_matrix_inverse(pin.neutral(model))) > STIFF
    if np.any(fv > 0):
        for q in split_configurations(model):
            stiff = stiff_joints(dyn.mass_matrix_inverse(q), fv, h, stiff)
    return np.where(stiff, 0.0, fv), np.where(stiff, fv, 0.0)


class ReferencePlant(PinocchioPlant):
    """Plant.step as NumPy code (RK4 with the non-stiff viscous friction in its stages,
    backward-Euler friction of the rest, the box), before the kernels."""

    def step(self, t, q, v, tau, h):
        model, fc = self.model, np.array(self.friction.coulomb)
        fe, fv = reference_split(model, np.array(self.friction.viscous), h)
        if self.vector_space:
            def integrate(q, dq):
                return q + dq

            def difference(q0, q1):
                return q1 - q0
        else:
            integrate, difference = partial(pin.integrate, model), partial(pin.difference, model)
        d = self.disturbance
        data = model.createData()

        def aba(q, v, u):
            return pin.aba(model, data, q, v, u - fe * v)

        u0, u_mid, u1 = tau - d(t), tau - d(t + 0.5 * h), tau - d(t + h)
        held, a1 = np.zeros(len(v)), None
        damped = pin.Model(model)
        damped.armature = np.array(model.armature) + h * fv
        predict = (fc > 0).any() and (((fv > 0) & (fc > 0)).any()
                                      or self.free_flight(h) > FLIGHT)
        if predict:  # one backward-Euler velocity step from (q, v): the friction held in the stages
            k_inv = Dynamics(damped).mass_matrix_inverse(q)
            a1 = aba(q, v, u0)
            v_star = v + h * a1
            b = v_star - h * (k_inv @ (fv * v_star))
            lam, v_pred, _ = reference_box(h * k_inv, b, fc, fc > 0)
            held = fv * v_pred + lam
            a1 = (v_pred - v) / h
            u_mid, u1 = u_mid - held, u1 - held
        q_new, v_new = rk4(aba, integrate, q, v, u0, u_mid, u1, h, a1)
        if not (fc > 0).any() and not (fv > 0).any():
            return q_new, v_new
        if not predict:
            k_inv = Dynamics(damped).mass_matrix_inverse(q_new)
        b = v_new - h * (k_inv @ (fv * v_new - held))
        if (fc > 0).any():
            _, v_plus, stuck = reference_box(h * k_inv, b, fc, fc > 0)
        else:
            v_plus, stuck = b, np.zeros(len(b), dtype=bool)
        dq = difference(q, q_new) + 0.5 * h * (v_plus - v_new)
        if stuck.any():
            dq[stuck] = 0.5 * h * v[stuck]
        return integrate(q, dq), v_plus


def _relative(x, y):
    return np.max(np.abs(x - y)) / max(np.max(np.abs(y)), 1e-300)


# ----------------------------------------------------------------- the step


def test_closed_loop_on_the_bench_scenario_agrees_with_the_numpy_step():
    """2000 steps (2 s) of the bench scenario (NNFTC on the Panda, viscous + Coulomb friction,
    sine disturbance), once with each step: q and v agree within 1e-9 relative at every sample
    (in practice ~1e-16), and the joints stick at the same samples."""
    runs = []
    for reference in (False, True):
        setup = scenario.build(bench_scenario("panda", "nnftc", 2.0))
        plant = setup.plant
        if reference:
            plant = ReferencePlant(plant.model, friction=plant.friction,
                                   disturbance=plant.disturbance, effort_limit=plant.effort_limit)
        s = setup.scenario
        runs.append(simulate(plant, setup.controller, setup.reference, s.duration,
                             control_dt=s.control_dt, q0=setup.q0, v0=setup.v0))
    new, old = runs
    assert new.steps == 2000
    np.testing.assert_array_equal(new.v == 0.0, old.v == 0.0)
    assert (old.v == 0.0).any()  # joints stuck at some samples: the box's slow path ran
    for k in range(1, new.steps + 1):
        assert _relative(new.q[k], old.q[k]) < 1e-9
        assert _relative(new.v[k], old.v[k]) < 1e-9


@pytest.mark.parametrize("viscous", [0.2, 30.0])
@pytest.mark.parametrize("robot", ["panda", "pendulum_continuous"])
def test_single_steps_agree_with_the_numpy_step(robot, viscous, panda, pendulum_continuous, rng):
    """Random states, one step each, with friction (several joints at rest, some of them
    sticking) and a disturbance: vector space (Panda) and pin.integrate (continuous joints);
    viscous 0.2 is in the RK4 stages everywhere, 30 makes some joints stiff (implicit)."""
    r = {"panda": panda, "pendulum_continuous": pendulum_continuous}[robot]
    nv = r.nv
    kw = {"friction": Friction.create(nv, viscous=viscous, coulomb=1.0),
          "disturbance": SinusoidalDisturbance(np.full(nv, 0.5), 10.0)}
    new, old = PinocchioPlant(r.model, **kw), ReferencePlant(r.model, **kw)
    assert new.vector_space == (robot == "panda")
    explicit, implicit = new.viscous_split(1e-3)
    assert (implicit > 0).any() == (viscous == 30.0)
    assert (explicit > 0).any() == (viscous < 30 or robot == "panda")
    stuck = 0
    for k in range(200):
        q = r.configuration(r.home() + 0.5 * rng.standard_normal(nv))
        v = rng.standard_normal(nv) * (rng.random(nv) < 0.5)  # about half the joints at rest
        tau = 2.0 * rng.standard_normal(nv)
        (qn, vn), (qo, vo) = new.step(k * 1e-3, q, v, tau, 1e-3), old.step(k * 1e-3, q, v, tau, 1e-3)
        np.testing.assert_allclose(qn, qo, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(vn, vo, rtol=1e-12, atol=1e-14)
        np.testing.assert_array_equal(vn == 0.0, vo == 0.0)
        stuck += int((vo == 0.0).any())
    assert stuck > 20


def test_frictionless_rk4_is_numpys_arithmetic_bit_for_bit(panda, rng):
    """Without friction the compiled step is rk4() with q + dq, the same numbers bit for bit."""
    d = SinusoidalDisturbance(np.full(7, 0.5), 10.0)
    plant, old = PinocchioPlant(panda.model, disturbance=d), ReferencePlant(panda.model, disturbance=d)
    q, v = panda.configuration(panda.home()), np.zeros(7)
    qo, vo = q, v
    for k in range(300):
        tau = rng.standard_normal(7)
        q, v = plant.step(k * 1e-3, q, v, tau, 1e-3)
        qo, vo = old.step(k * 1e-3, qo, vo, tau, 1e-3)
    np.testing.assert_array_equal(q, qo)
    np.testing.assert_array_equal(v, vo)


def test_the_step_returns_fresh_arrays(panda):
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=0.3))
    q0, v0 = panda.configuration(panda.home()), np.ones(7)
    q1, v1 = plant.step(0.0, q0, v0, np.zeros(7), 1e-3)
    q1_before, v1_before = q1.copy(), v1.copy()
    plant.step(1e-3, q1, v1, np.ones(7), 1e-3)  # the next step must not overwrite them
    np.testing.assert_array_equal(q1, q1_before)
    np.testing.assert_array_equal(v1, v1_before)
    assert not np.shares_memory(q1, q0) and not np.shares_memory(v1, v0)


# ----------------------------------------------------------------- the Coulomb box


def _box_problem(seed, n, stick):
    """A random SPD a (n, n), b, fc and mask; ``stick`` scales fc up so that several stick."""
    rng = np.random.default_rng(seed)
    m = rng.standard_normal((n, n))
    a = m @ m.T + 0.1 * n * np.eye(n)
    a *= 10.0 ** rng.uniform(-3, 1)
    b = rng.standard_normal(n) * 10.0 ** rng.uniform(-2, 2)
    has = rng.random(n) < 0.8
    fc = np.where(has, rng.uniform(0.1, 1.0, n) * stick * np.abs(b).max() / a.diagonal(), 0.0)
    b[rng.random(n) < 0.2] = 0.0  # joints at rest
    return a, b, fc, has


def _check_box_conditions(a, b, fc, has, lam, b_plus, stuck):
    scale = np.abs(b).max() + np.abs(a).max() * np.abs(fc).max() + 1e-300
    assert np.all(np.abs(lam) <= fc * (1 + 1e-12) + 1e-300)  # |λ| ≤ fc
    np.testing.assert_array_equal(lam[~has], 0.0)
    np.testing.assert_array_equal(stuck[has], b_plus[has] == 0.0)  # stuck ⇔ b⁺ = 0 (exactly)
    assert not stuck[~has].any()
    np.testing.assert_allclose(b_plus, b - a @ lam, rtol=0, atol=1e-12 * scale)  # b⁺ = b − aλ
    moving = b_plus != 0.0
    np.testing.assert_allclose(lam[moving & has], (fc * np.sign(b_plus))[moving & has],
                               rtol=1e-15)  # λ = fc sgn(b⁺) where b⁺ ≠ 0


@settings(max_examples=300, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 9),
       stick=st.sampled_from([0.1, 0.5, 1.0, 2.0, 5.0, 50.0]))
def test_coulomb_box_conditions_on_random_spd_matrices(seed, n, stick):
    a, b, fc, has = _box_problem(seed, n, stick)
    lam, b_plus, stuck = solve_coulomb_box(a, b, fc, has)
    _check_box_conditions(a, b, fc, has, lam, b_plus, stuck)
    lam_ref, b_ref, stuck_ref = reference_box(a, b, fc, has)  # the NumPy solver it replaced
    np.testing.assert_array_equal(stuck, stuck_ref)
    np.testing.assert_allclose(lam, lam_ref, rtol=1e-9, atol=1e-12 * np.abs(fc).max())
    np.testing.assert_allclose(b_plus, b_ref, rtol=1e-9, atol=1e-12 * np.abs(b).max())


def test_coulomb_box_with_several_joints_stuck():
    """Many draws where fc is large next to b: several joints stick at once (a real solve of
    the stuck subsystem), some break away; every solution meets the box conditions."""
    counts = {}
    for seed in range(400):
        a, b, fc, has = _box_problem(seed, 7, [0.5, 1.0, 2.0, 5.0][seed % 4])
        lam, b_plus, stuck = solve_coulomb_box(a, b, fc, has)
        _check_box_conditions(a, b, fc, has, lam, b_plus, stuck)
        n_stuck = int(stuck.sum())
        counts[n_stuck] = counts.get(n_stuck, 0) + 1
        if 0 < n_stuck:  # a stuck joint's force holds it: (a λ)_S = b_S within its bound
            np.testing.assert_allclose((a @ lam)[stuck], b[stuck], rtol=1e-10,
                                       atol=1e-12 * np.abs(b).max())
    assert sum(c for k, c in counts.items() if k >= 2) > 50, counts
    assert sum(c for k, c in counts.items() if 0 < k < 7) > 50, counts


def test_coulomb_box_returns_fresh_arrays_and_keeps_its_inputs():
    a, b, fc, has = _box_problem(3, 5, 2.0)
    copies = [x.copy() for x in (a, b, fc, has)]
    out = solve_coulomb_box(a, b, fc, has)
    for x, y in zip((a, b, fc, has), copies):
        np.testing.assert_array_equal(x, y)
    assert out[2].dtype == bool and all(o.shape == (5,) for o in out)
    assert not any(np.shares_memory(o, x) for o in out for x in (a, b, fc, has))


# ----------------------------------------------------------------- accelerations over a log


@pytest.mark.parametrize("disturbed", [False, True])
def test_accelerations_equal_acceleration_row_by_row(panda, disturbed):
    """A logged run with Coulomb friction where joints stick (v = 0 exactly at many samples):
    every row of the batch equals acceleration() at that instant, the at-rest rows included."""
    from ftnn.controllers import make_controller
    from ftnn.references.trajectories import Quintic

    d = SinusoidalDisturbance(np.full(7, 0.5), 10.0) if disturbed else None
    coulomb = [3.0, 3.0, 3.0, 0.0, 0.0, 0.0, 0.0]  # joints 4-7 keep moving, 1-3 stick and slip
    plant = PinocchioPlant(panda.model, friction=Friction.create(7, viscous=0.1, coulomb=coulomb),
                  disturbance=d, effort_limit=panda.effort_limit)
    ctrl = make_controller("pd-gravity", panda.model, bandwidth=5.0)
    home = panda.home()
    ref = Quintic(start=home, goal=home + 0.2, duration=0.5, t0=0.2)
    r = simulate(plant, ctrl, ref, 1.0, q0=panda.configuration(home))
    batch = plant.accelerations(r.t, r.q, r.v, r.tau_applied)
    rest = (r.v == 0.0).any(axis=1)
    assert rest.sum() > 100 and (~rest).sum() > 100  # both kinds of rows
    assert (batch.a[r.v == 0.0] == 0.0).sum() > 100  # joints at rest that stick
    for i in range(len(r.t)):
        one = plant.acceleration(r.t[i], r.q[i], r.v[i], r.tau_applied[i])
        for got, want in zip(batch, one):
            np.testing.assert_allclose(got[i], want, rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(batch.a[i][r.v[i] == 0.0] == 0.0, one.a[r.v[i] == 0.0] == 0.0)
    np.testing.assert_allclose(batch.a, r.a, rtol=1e-10, atol=1e-10)  # what simulate() logged
    assert all(x.shape == r.v.shape and x.flags.writeable for x in batch)


def test_accelerations_of_continuous_joints_and_threads(pendulum_continuous, rng):
    r = pendulum_continuous
    plant = PinocchioPlant(r.model, friction=Friction.create(2, viscous=0.1, coulomb=0.5),
                  disturbance=make_disturbance("noise", 2, seed=3, std=0.2))
    n = 50
    t = np.arange(n) * 1e-3
    q = np.array([r.configuration(x) for x in rng.standard_normal((n, 2))])
    v = rng.standard_normal((n, 2)) * (rng.random((n, 2)) < 0.6)
    tau = rng.standard_normal((n, 2))
    for threads in (1, 2):
        batch = plant.accelerations(t, q, v, tau, threads=threads)
        for i in range(n):
            for got, want in zip(batch, plant.acceleration(t[i], q[i], v[i], tau[i])):
                np.testing.assert_allclose(got[i], want, rtol=1e-10, atol=1e-12)
    empty = plant.accelerations(t[:0], q[:0], v[:0], tau[:0])
    assert all(x.shape == (0, 2) for x in empty)
    with pytest.raises(DimensionError, match="accelerations needs"):
        plant.accelerations(t, q[:, :2], v, tau)


def test_accelerations_of_a_one_joint_arm():
    """abaInParallel hands back (N,) for one joint: still (N, 1) rows, the at-rest rows too."""
    from pathlib import Path

    from ftnn.robot import load_robot

    robot = load_robot(Path(__file__).parent / "fixtures" / "mimic_gripper.urdf",
                       lock=["joint2", "joint3"])
    assert robot.nv == 1
    plant = PinocchioPlant(robot.model, friction=Friction.create(1, viscous=0.1, coulomb=0.2))
    n = 40
    t = np.arange(n) * 1e-3
    q = np.linspace(-0.2, 0.3, n)[:, None]
    v = np.where(np.arange(n) % 3 == 0, 0.0, np.linspace(-1.0, 1.0, n))[:, None]
    tau = np.linspace(-0.5, 0.5, n)[:, None]
    batch = plant.accelerations(t, q, v, tau)
    assert all(x.shape == (n, 1) for x in batch)
    for i in range(n):
        for got, want in zip(batch, plant.acceleration(t[i], q[i], v[i], tau[i])):
            np.testing.assert_allclose(got[i], want, rtol=1e-10, atol=1e-12)
